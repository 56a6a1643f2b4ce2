"""The GEN's predicted success as a differentiable objective of the design vector."""

from __future__ import annotations

import numpy as np
import torch

from ..config import Preset, get_preset
from ..gripper.design import DesignSpace
from ..learn.points import FLAG_OBJECT, finger_cloud, finger_flags, object_cloud, pad_samples
from ..sim.scenario import make_scenario


def object_clouds(objects, trials: int, difficulty: float, preset: str | Preset, seed: int,
                  points: int = 128) -> np.ndarray:
    """Object clouds [len(objects) * trials, points, 3] in protocol poses (pinch frame), as in GEN datasets."""
    trial_cfg = get_preset(preset).trial
    scenario = make_scenario(objects, trials, trial_cfg, difficulty, seed)
    return np.stack([object_cloud(obj, scenario, o, t, points, seed=o) for o, obj in enumerate(objects)
                     for t in range(trials)])


class GenObjective:
    """Mean predicted score (sigmoid(grasp) + sigmoid(shake)) / 2 over fixed (object, pose) samples.

    ``penalty`` subtracts that times the spread of an ensemble's predictions when ``models`` holds more
    than one model (an uncertainty penalty); with one model it is the plain prediction.
    """

    name = "gen"

    def __init__(self, models, clouds: np.ndarray, difficulty: float, space: DesignSpace | None = None,
                 penalty: float = 0.0) -> None:
        self.models = list(models) if isinstance(models, (list, tuple)) else [models]
        for m in self.models:
            m.eval()
            for p in m.parameters():
                p.requires_grad_(False)
        self.space = space or DesignSpace()
        self.device = next(self.models[0].parameters()).device  # the tensors live where the models do
        self.objects = torch.tensor(clouds, dtype=torch.float32, device=self.device)
        self.d = torch.full((len(clouds),), float(difficulty), device=self.device)
        self.pad = torch.tensor(pad_samples(), device=self.device)
        S2 = 2 * self.pad.shape[0]
        self.flags = torch.tensor(np.concatenate([finger_flags(S2 // 2), np.full(clouds.shape[1], FLAG_OBJECT)]),
                                  dtype=torch.long, device=self.device).expand(len(clouds), -1)
        self.penalty = penalty

    def predict(self, u: torch.Tensor) -> torch.Tensor:
        """Predicted score of design u [n] per model, shape [models] (differentiable in u)."""
        fingers = finger_cloud(u[None], self.space, self.pad)  # [1, 2S, 3]
        pts = torch.cat([fingers.expand(len(self.objects), -1, -1), self.objects], 1)
        return torch.stack([torch.sigmoid(m(pts, self.flags, self.d)).mean() for m in self.models])

    def value_and_grad(self, u: np.ndarray) -> tuple[float, np.ndarray, int]:
        x = torch.tensor(u, dtype=torch.float32, device=self.device, requires_grad=True)
        scores = self.predict(x)
        value = scores.mean()
        if len(self.models) > 1 and self.penalty > 0:
            value = value - self.penalty * scores.std()
        value.backward()
        return float(value.detach()), x.grad.cpu().numpy().astype(np.float64), 0


def run_gen_objective(info, models, samples: int = 2, penalty: float = 0.0) -> GenObjective:
    """The GEN objective of a design run: ``samples`` poses of every training object at d = D."""
    train, _ = info.objects()
    clouds = object_clouds(train.objects, samples, info.difficulty, info.protocol(), info.seed + 31)
    return GenObjective(models, clouds, info.difficulty, info.space, penalty=penalty)


def run_diffsim_objective(info, objects, window: str = "lift", horizon: int = 400, device: str | None = None):
    """The diff-sim objective of a design run on ``objects`` (2 trials each, the run's physics and D)."""
    from .diffsim import DiffSimObjective, ShortHorizonSim

    model = ShortHorizonSim(objects, 2, info.difficulty, info.protocol(), seed=info.seed + 37, window=window,
                            horizon=horizon, device=device)
    return DiffSimObjective(model, info.space)
