"""The learned grasp-success model as a designer (docs/gen.md, "Designing with the model").

Two methods of ``wgripper design`` use it:

- ``--method gen``: many designs climb the model's predicted success at once (multi-start gradient
  ascent, each start held in a box trust region around itself), the best few predictions and neutral are
  checked in the simulator on a small budget, and the one that scores best there is judged on held-out
  trials like every design run. No CMA-ES.
- ``--method es-gen``: CMA-ES at d = D whose candidates the model screens: of each population only the
  ``keep`` it ranks highest are simulated; the rest are told to CMA-ES as worse than every simulated one,
  in the model's order. Every ``adapt_every`` generations the model is fitted to the run's own recent
  trials (GEN: node positions and decoder; DeepSets: decoder), as the paper adapts it to real data.

The model is an ensemble (``--model``: one model folder from ``wgripper gen train``, or a folder of such
folders; default the shipped one in ``wgripper/assets/gen``). The score of a design is the members' mean
predicted (sigmoid(grasp) + sigmoid(shake)) / 2 over fixed object clouds minus ``penalty`` times their
spread: where the members disagree, the prediction is not trusted.

Batching: what an object cloud writes onto a model's mesh does not depend on the fingers, so it is computed
once (``GEN.scatter``); each step pairs every start's finger write with every cloud's (``combine``), and
one backward pass gives every start's gradient.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import torch

from .. import assets as _assets
from .. import provenance
from ..gripper.design import DesignSpace
from ..learn.gen import combine
from ..learn.points import FLAG_OBJECT, finger_cloud, finger_flags, object_cloud, pad_samples

log = logging.getLogger(__name__)

SHIPPED_MODEL = Path(_assets.__file__).resolve().parent / "gen"
"""The shipped ensemble (package data of ``wgripper.assets``, the repository's assets/): one folder per member."""


def member_dirs(spec: str | Path) -> list[Path]:
    """The model folders of ``spec``: itself if it holds a model, else its sub-folders that do; empty
    ``spec``: the shipped ensemble."""
    root = Path(spec) if str(spec) else SHIPPED_MODEL
    if not root.is_dir():
        raise FileNotFoundError(f"--model {root}: not a folder (expected a model folder from 'wgripper gen train' "
                                "or a folder of them)")
    if (root / "model.pt").is_file():
        return [root]
    members = sorted(p for p in root.iterdir() if (p / "model.pt").is_file())
    if not members:
        raise FileNotFoundError(f"--model {root}: holds no model.pt, nor folders that do (train one with "
                                "'wgripper gen train')")
    return members


def load_ensemble(spec: str | Path, device: str = "cpu") -> tuple[list, list[str]]:
    """(models, their folder names); a member made under another protocol version is refused."""
    from ..learn.train import load_model, model_version

    models, names = [], []
    for d in member_dirs(spec):
        provenance.require_current(model_version(d), f"the model {d}",
                                   "train a model on data of this version ('wgripper gen dataset', 'gen train')")
        m, _ = load_model(d, device)
        m.eval()
        models.append(m)
        names.append(d.name)
    return models, names


def training_clouds(train, cfg, preset, difficulty: float, seed: int) -> tuple[np.ndarray, list[int]]:
    """Object clouds [objects x poses, M, 3] of ``cfg.objects`` training objects in ``cfg.poses`` protocol
    poses each (``cfg``: a ``design_run.SurrogateConfig``), and the objects' indices."""
    from ..sim.scenario import make_scenario

    rng = np.random.default_rng(seed)
    idx = sorted(int(i) for i in rng.choice(len(train), size=min(cfg.objects, len(train)), replace=False))
    objs = [train.objects[i] for i in idx]
    scenario = make_scenario(objs, cfg.poses, preset.trial, difficulty, seed)
    clouds = np.stack([object_cloud(o, scenario, k, t, 128, seed=k) for k, o in enumerate(objs)
                       for t in range(cfg.poses)])
    return clouds, idx


def _pair(fingers: dict, objects: dict) -> dict:
    """Writes of K finger sets and C object clouds paired into K x C rows (``combine``, broadcast)."""
    K = next(iter(fingers.values())).shape[0]
    C = next(iter(objects.values())).shape[0]
    both = combine({k: v.unsqueeze(1) for k, v in fingers.items()}, {k: v.unsqueeze(0) for k, v in objects.items()})
    return {k: v.expand(K, C, *v.shape[2:]).reshape(K * C, *v.shape[2:]) for k, v in both.items()}


class Surrogate:
    """An ensemble's predicted score of designs on fixed object clouds at one difficulty."""

    def __init__(self, models: list, clouds: np.ndarray, difficulty: float, space: DesignSpace,
                 penalty: float = 1.0) -> None:
        self.models = list(models)
        self.space = space
        self.penalty = float(penalty)
        self.difficulty = float(difficulty)
        self.device = next(self.models[0].parameters()).device
        self.clouds = torch.tensor(clouds, dtype=torch.float32, device=self.device)
        self.pad = torch.tensor(pad_samples(), device=self.device)
        self.finger_flags = torch.tensor(finger_flags(self.pad.shape[0]), dtype=torch.long, device=self.device)
        self.refresh()

    def refresh(self) -> None:
        """Recompute the object clouds' writes (after the models changed)."""
        flags = torch.full(self.clouds.shape[:2], FLAG_OBJECT, dtype=torch.long, device=self.device)
        with torch.no_grad():
            self.object_parts = [m.scatter(self.clouds, flags) for m in self.models]

    def predict(self, u: torch.Tensor) -> torch.Tensor:
        """Mean predicted score over the clouds of designs u [K, n], per member: [members, K]
        (differentiable in u)."""
        fingers = finger_cloud(u, self.space, self.pad)  # [K, 2S, 3]
        K, C = u.shape[0], self.clouds.shape[0]
        flags = self.finger_flags.expand(K, -1)
        d = torch.full((K * C,), self.difficulty, device=self.device)
        out = []
        for m, parts in zip(self.models, self.object_parts):
            logits = m.finish(_pair(m.scatter(fingers, flags), parts), d)  # [K C, 2]
            out.append(torch.sigmoid(logits).mean(-1).reshape(K, C).mean(1))
        return torch.stack(out)

    def objective(self, per_member: torch.Tensor) -> torch.Tensor:
        """Score [K] from per-member predictions [members, K]: mean - penalty x spread."""
        score = per_member.mean(0)
        if per_member.shape[0] > 1 and self.penalty > 0:
            score = score - self.penalty * per_member.std(0)
        return score

    def score(self, u: np.ndarray, chunk: int = 16) -> tuple[np.ndarray, np.ndarray]:
        """(score, mean prediction) of designs u [K, n], without gradients."""
        scores, means = [], []
        with torch.no_grad():
            for i in range(0, len(u), chunk):
                p = self.predict(torch.tensor(u[i:i + chunk], dtype=torch.float32, device=self.device))
                scores.append(self.objective(p).cpu().numpy())
                means.append(p.mean(0).cpu().numpy())
        return np.concatenate(scores).astype(np.float64), np.concatenate(means).astype(np.float64)

    def ascend(self, starts: np.ndarray, steps: int, lr: float, radius: float, progress=None) -> tuple[np.ndarray, list[float]]:
        """Every start climbs the score at once (Adam), kept within ``radius`` of itself in every value and
        in [0, 1]; returns the final designs and the mean score over starts after each step."""
        start = torch.tensor(starts, dtype=torch.float32, device=self.device)
        lo, hi = (start - radius).clamp(min=0.0), (start + radius).clamp(max=1.0)
        u = start.clone().requires_grad_(True)
        opt = torch.optim.Adam([u], lr=lr)
        for m in self.models:
            for p in m.parameters():
                p.requires_grad_(False)
        curve = []
        try:
            for step in range(steps):
                score = self.objective(self.predict(u))
                opt.zero_grad()
                (-score.sum()).backward()  # each start's score depends on its own design only
                opt.step()
                with torch.no_grad():
                    u.copy_(torch.max(torch.min(u, hi), lo))
                curve.append(float(score.detach().mean()))
                if progress is not None:
                    progress(step + 1, steps)
        finally:
            for m in self.models:
                for p in m.parameters():
                    p.requires_grad_(True)
        return u.detach().cpu().numpy().astype(np.float64), curve

    def state(self) -> list[dict]:
        """The members' weights (for a checkpoint)."""
        return [{k: v.detach().cpu().clone() for k, v in m.state_dict().items()} for m in self.models]

    def load_state(self, states: list[dict]) -> None:
        for m, s in zip(self.models, states):
            m.load_state_dict(s)
        self.refresh()

    def adapt(self, rows: dict, steps: int, lr: float, seed: int) -> dict:
        """Fit the members to simulated trials ``rows`` (GEN dataset columns: design in the two-finger
        space, object_points, difficulty, grasp, shake): GEN node positions and decoder, DeepSets decoder.
        Returns the mean loss of the first and last steps."""
        from ..learn.train import Batches, fit_some

        batches = Batches(rows).to(self.device)
        idx = np.arange(len(rows["grasp"]))
        first, last = [], []
        for k, m in enumerate(self.models):
            head = m.decoder if hasattr(m, "decoder") else m.rho
            params = list(head.parameters()) + ([m.node_pos] if hasattr(m, "node_pos") else [])
            losses = fit_some(m, params, batches, idx, steps, lr, seed=seed + k)
            m.eval()
            first.append(losses[0])
            last.append(float(np.mean(losses[-3:])))
        self.refresh()
        return {"loss_first": float(np.mean(first)), "loss_last": float(np.mean(last)), "rows": int(len(idx))}


def starts_around(neutral: np.ndarray, count: int, sigma: float, seed: int) -> np.ndarray:
    """Neutral and count - 1 Gaussian perturbations of it, clipped to [0, 1]."""
    rng = np.random.default_rng(seed)
    pert = np.clip(neutral + rng.normal(0.0, sigma, (count - 1, neutral.size)), 0.0, 1.0)
    return np.concatenate([neutral[None], pert])


def trial_rows(designs: np.ndarray, space: DesignSpace, objects: list, res) -> dict:
    """GEN dataset columns of every trial of a simulated batch (designs [D, n], objects in the request's
    order), for ``Surrogate.adapt``."""
    D, O, T = res.layout.shape
    clouds = {(o, t): object_cloud(objects[o], res.scenario, o, t, 128, seed=o) for o in range(O) for t in range(T)}
    cols: dict[str, list] = {k: [] for k in ("design", "object_points", "difficulty", "grasp", "shake")}
    two = space.expand(designs)
    for j in range(D):
        for o in range(O):
            for t in range(T):
                cols["design"].append(two[j].astype(np.float32))
                cols["object_points"].append(clouds[(o, t)])
                cols["difficulty"].append(float(res.scenario.difficulty[o, t]))
                cols["grasp"].append(bool(res.grasp[j, o, t]))
                cols["shake"].append(bool(res.shake[j, o, t]))
    out = {k: np.asarray(v) for k, v in cols.items()}
    out["difficulty"] = out["difficulty"].astype(np.float32)
    return out


def merge_rows(a: dict | None, b: dict, limit: int | None = None) -> dict:
    """Rows of a then b, keeping the last ``limit`` (all of them without one)."""
    rows = b if a is None else {k: np.concatenate([a[k], b[k]]) for k in b}
    return rows if limit is None else {k: v[-limit:] for k, v in rows.items()}


__all__ = ["SHIPPED_MODEL", "Surrogate", "load_ensemble", "member_dirs", "starts_around",
           "training_clouds", "trial_rows"]
