"""Local refinement of a design by gradient ascent, judged in the simulator.

Two gradient sources share one optimiser (Adam on the normalised design vector):

- ``GenObjective``: the GEN's predicted success, (sigmoid(grasp) + sigmoid(shake)) / 2 averaged over
  sampled (object, pose) pairs of the run's training objects at d = D, differentiated through the
  model, the point sampling (``learn.points.FingerPoints``) and the design-to-field function.
- ``DiffSimObjective`` (``wgripper.refine.diffsim``): minus a short-horizon slip surrogate,
  differentiated through our contact kernels and Newton's integrator under ``wp.Tape``.

Guard against over-optimism (ascending a model through its input finds the model's blind spots, as
adversarial examples do), in two layers:

1. A trust region: every coordinate stays within ``trust_radius`` of the start design (and in the
   design bounds [0, 1]). The GEN is trained on designs near those a search visits; far from them its
   prediction is an extrapolation. The refined fingers are exported with the printability checks, as
   a design run's are, and the report says whether they pass.
2. Interleaved simulator checks: every ``check_every`` steps the current design is simulated on
   validation trials of training objects (the same trials each time, so the comparison with the start
   design is paired). The refined design is the best design *by those checks*, never by the model's
   own prediction, and only one whose paired gain over the start exceeds ``check_margin`` standard
   errors; refinement stops after ``patience`` checks without improvement or when the simulator
   budget is spent.

The result is then judged once on held-out trials (the dataset's test objects, a new seed, d = D),
start and refined design on the very same trials.
"""

from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from ..config import Preset, check_positive_int, get_preset
from ..gripper.design import DesignSpace
from ..gripper.io import load_design, save_design
from ..sim.executor import BatchRequest, make_executor
from ..stats import OBJECT_INTERVAL, normal_ci, paired_gain, success_table
from ..util import check_device, write_json

log = logging.getLogger(__name__)

REFINED_DESIGN = "refined_design.json"
REPORT = "refine.json"


class Objective(Protocol):
    """A differentiable success estimate of a design (higher is better)."""

    name: str

    def value_and_grad(self, u: np.ndarray) -> tuple[float, np.ndarray, int]:
        """(estimate, d estimate / d u [n], simulator trials spent computing it)."""


@dataclass(frozen=True)
class RefineConfig:
    """How a design is refined: the optimiser, the trust region, the simulator checks and the judgement."""

    steps: int = 40
    """Gradient steps at most."""
    lr: float = 0.01
    """Adam step size in the normalised design space."""
    trust_radius: float = 0.1
    """Largest change of any design coordinate from the start design (L-infinity ball)."""
    check_every: int = 5
    """Simulator check every this many steps."""
    check_objects: int = 32
    """Training objects of a check."""
    check_trials: int = 4
    """Trials per object of a check."""
    check_margin: float = 1.0
    """A checked design replaces the best only if its paired gain over the start exceeds this many
    standard errors (a check of 128 trials has a standard error of about 0.02: without a margin the
    best of several checks is the luckiest, not the best)."""
    patience: int = 4
    """Checks without improvement before stopping."""
    budget: int = 0
    """Simulator trials at most (checks plus any the gradient itself simulates); 0 = no limit."""
    eval_trials: int = 8
    """Held-out trials per test object in the final judgement."""
    physics: tuple[tuple[str, float], ...] = ()
    """Physics changes for the checks and the held-out judgement (e.g. a shifted "reality")."""
    seed: int = 0
    """Seed of the check objects and trials."""
    workers: int = 2
    """Worker processes for the simulator checks and the judgement (one core each)."""
    device: str = "cpu"
    """Warp device of the simulator (and torch device of the GEN objective's models)."""

    def __post_init__(self) -> None:
        for name in ("steps", "check_every", "check_objects", "check_trials", "patience", "eval_trials", "workers"):
            check_positive_int(f"refine {name}", getattr(self, name))
        check_device("refine device", self.device)
        if not (0.0 < self.trust_radius <= 1.0):
            raise ValueError(f"refine trust_radius must be in (0, 1], got {self.trust_radius!r}")
        if not (self.lr > 0.0):
            raise ValueError(f"refine lr must be > 0, got {self.lr!r}")
        if not isinstance(self.budget, int) or self.budget < 0:
            raise ValueError(f"refine budget must be a non-negative integer, got {self.budget!r}")
        get_preset("design", **dict(self.physics))  # unknown or out-of-range physics fail here


@dataclass
class RunInfo:
    """What refinement needs from a design run: its config (objects, physics, target d) and start design."""

    run: Path
    config: object
    """The run's ``DesignRunConfig``."""
    start: np.ndarray
    space: DesignSpace

    @classmethod
    def from_run(cls, run: str | Path) -> RunInfo:
        """The run's config and best design; a run of another protocol version is refused."""
        from ..search.design_run import load_run_config

        run = Path(run)
        config = load_run_config(run, "refine a design searched under this version (start a new design run)")
        start, space = load_design(run)
        return cls(run, config, start, space)

    @property
    def dataset(self) -> str:
        return self.config.dataset

    def protocol(self, **physics) -> Preset:
        """The run's preset and placement, with TrialConfig / SimConfig fields replaced by ``physics``."""
        return get_preset(self.config.preset, placement=self.config.placement, **physics)

    @property
    def difficulty(self) -> float:
        return self.config.curriculum.target

    @property
    def seed(self) -> int:
        return self.config.seed

    @property
    def eval_seed(self) -> int:
        """A fresh held-out seed: not the run's own final-evaluation trials."""
        return self.config.seed + self.config.evaluation.seed_offset + 1

    def objects(self):
        from ..search.design_run import run_objects

        return run_objects(self.config)


class Adam:
    """Adam ascent in NumPy (the objectives hand back NumPy gradients from torch or Warp)."""

    def __init__(self, x: np.ndarray, lr: float, b1: float = 0.9, b2: float = 0.999, eps: float = 1e-8) -> None:
        self.x, self.lr, self.b1, self.b2, self.eps = x.astype(np.float64).copy(), lr, b1, b2, eps
        self.m = np.zeros_like(self.x)
        self.v = np.zeros_like(self.x)
        self.t = 0

    def ascend(self, grad: np.ndarray) -> np.ndarray:
        self.t += 1
        self.m = self.b1 * self.m + (1 - self.b1) * grad
        self.v = self.b2 * self.v + (1 - self.b2) * grad * grad
        m_hat = self.m / (1 - self.b1**self.t)
        v_hat = self.v / (1 - self.b2**self.t)
        self.x = self.x + self.lr * m_hat / (np.sqrt(v_hat) + self.eps)
        return self.x


def project(u: np.ndarray, start: np.ndarray, radius: float) -> np.ndarray:
    """u moved into the trust region around start and into the design bounds."""
    return np.clip(np.clip(u, start - radius, start + radius), 0.0, 1.0)


def refine(info: RunInfo, objective: Objective, cfg: RefineConfig, out: str | Path, progress: bool = True) -> dict:
    """Refine the run's best design with ``objective``'s gradient; writes OUT/refine.json and the design."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    train, test = info.objects()
    preset = info.protocol(**dict(cfg.physics))
    rng = np.random.default_rng(cfg.seed)
    check_objs = tuple(sorted(int(i) for i in rng.choice(len(train), min(cfg.check_objects, len(train)), replace=False)))
    check_seed = info.seed + 104729 + cfg.seed
    spent = 0
    history: list[dict] = []
    t0 = time.perf_counter()
    with make_executor(train.objects, preset, cfg.workers, device=cfg.device) as ex:

        def check(u: np.ndarray) -> np.ndarray:
            nonlocal spent
            res = ex.evaluate(BatchRequest(u[None], check_objs, cfg.check_trials, info.difficulty, check_seed,
                                           info.space))
            spent += res.layout.world_count
            return res.score[0].ravel()

        per_check = len(check_objs) * cfg.check_trials
        start_scores = check(info.start)
        start_check = float(start_scores.mean())
        best_u, best_check, best_margin, since_best = info.start.copy(), start_check, 0.0, 0
        opt = Adam(info.start, cfg.lr)
        u = info.start.copy()
        bar = tqdm(range(1, cfg.steps + 1), desc=f"refine ({objective.name})", disable=not progress)
        stop = "steps"
        for step in bar:
            value, grad, used = objective.value_and_grad(u)
            spent += used
            if not np.all(np.isfinite(grad)):
                log.warning("step %d: non-finite %s gradient; stopping", step, objective.name)
                stop = "non-finite gradient"
                break
            u = project(opt.ascend(grad), info.start, cfg.trust_radius)
            opt.x = u.copy()
            row = {"step": step, "estimate": float(value), "grad_norm": float(np.linalg.norm(grad)),
                   "distance": float(np.abs(u - info.start).max()), "sim_trials": spent,
                   "wall_s": time.perf_counter() - t0}
            if step % cfg.check_every == 0:
                if cfg.budget and spent + per_check > cfg.budget:
                    history.append(row)
                    stop = "budget"
                    break
                scores = check(u)
                row["check"] = float(scores.mean())
                row["sim_trials"] = spent
                # Paired with the start on the same trials; a design is taken only if it beats the start
                # by more than one standard error of the paired difference, and beats the best so far.
                margin = normal_ci(scores - start_scores, z=cfg.check_margin)[1]
                row["check_margin"] = margin
                if margin > 0.0 and margin > best_margin:
                    best_u, best_check, best_margin, since_best = u.copy(), row["check"], margin, 0
                else:
                    since_best += 1
            history.append(row)
            bar.set_postfix(est=f"{value:.3f}", check=f"{best_check:.3f}", trials=spent)
            if since_best >= cfg.patience:
                stop = "patience"
                break
            if cfg.budget and spent >= cfg.budget:
                stop = "budget"
                break
    search_s = time.perf_counter() - t0
    # Held-out judgement: test objects, a seed neither the run nor the checks used, start vs refined paired.
    # The last iterate is judged too: what the gradient alone would have shipped, without the checks.
    with make_executor(test.objects, preset, cfg.workers, device=cfg.device) as ex:
        res = ex.evaluate(BatchRequest(np.stack([info.start, best_u, u]), tuple(range(len(test))), cfg.eval_trials,
                                       info.difficulty, info.eval_seed, info.space))
    # Paired: both designs met the very same trials. The interval resamples test objects (trials nested):
    # a set's objects are the sample, and the trials of one object are not independent.
    diff = paired_gain(res.score[1], res.score[0])
    last = paired_gain(res.score[2], res.score[0])
    report = {
        "run": str(info.run), "dataset": info.dataset, "objective": objective.name, "config": asdict(cfg),
        "difficulty": info.difficulty, "stopped": stop, "steps": len(history),
        "check": {"start": start_check, "refined": best_check, "margin": best_margin, "objects": len(check_objs),
                  "trials_per_object": cfg.check_trials},
        "held_out": {"seed": info.eval_seed, "test_objects": len(test), "trials_per_object": cfg.eval_trials,
                     "start": success_table(res.score[0], res.grasp[0], res.shake[0]),
                     "refined": success_table(res.score[1], res.grasp[1], res.shake[1]),
                     "last_iterate": success_table(res.score[2], res.grasp[2], res.shake[2]),
                     "paired_difference": diff["score"], "paired_difference_ci": diff["score_ci"],
                     "last_iterate_difference": last["score"], "last_iterate_difference_ci": last["score_ci"],
                     "interval": OBJECT_INTERVAL},
        "sim_trials": spent, "held_out_trials": int(res.layout.world_count),
        "held_out_trials_per_design": int(res.layout.world_count) // 3, "search_wall_s": search_s,
        "distance": float(np.abs(best_u - info.start).max()), "history": history,
    }
    from ..search.design_run import export_run_fingers

    report["fingers"] = export_run_fingers(best_u, info.space, out / "fingers")
    save_design(out / REFINED_DESIGN, best_u, info.space, source=str(info.run), objective=objective.name)
    write_json(out / REPORT, report)
    _plot(out / "refine.png", history, start_check, objective.name)
    return report


def _plot(path: Path, history: list[dict], start_check: float, name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.2), dpi=110)
    steps = [h["step"] for h in history]
    ax.plot(steps, [h["estimate"] for h in history], label=f"{name} estimate")
    checks = [(h["step"], h["check"]) for h in history if "check" in h]
    ax.plot([0] + [c[0] for c in checks], [start_check] + [c[1] for c in checks], "o-", label="simulator check")
    ax.set_xlabel("step")
    ax.set_ylabel("success")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
