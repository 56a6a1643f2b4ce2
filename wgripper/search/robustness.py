"""How a design holds up when the real world differs: friction and grip force off their nominal values.

Printed materials and real grippers differ from the simulated ones: a PLA pad grips less than the
protocol's mu 0.5, a rubber-coated one more; a gripper's force setting is seldom what its data sheet
says. A design run therefore also judges the designed and the flat fingers at mu 0.3 and 0.8 and at
0.7 x and 1.3 x the grip force, on the same held-out trials as its main evaluation: the same objects,
poses, yaws, offsets and shakes (the trial draw does not depend on friction or force), so the paired gain
design - flat per trial is comparable across the conditions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..config import Preset, get_preset
from ..gripper.design import DesignSpace
from ..sim.executor import BatchRequest, evaluate_with_progress, make_executor
from ..stats import paired_gain, success_table


@dataclass(frozen=True)
class Condition:
    """One perturbation of the run's physics."""

    name: str
    """Label in summary.json, e.g. 'mu 0.3' or 'grip force x0.7'."""
    mu: float | None = None
    """Friction coefficient to use instead of the preset's (None: the preset's)."""
    grip_scale: float = 1.0
    """Factor on the preset's grip force F_grip [1]."""

    def preset(self, base: Preset) -> Preset:
        """``base`` with this condition's friction and grip force."""
        over: dict = {"grip_force": base.trial.grip_force * self.grip_scale}
        if self.mu is not None:
            over["mu"] = self.mu
        return get_preset(base, **over)


CONDITIONS = (
    Condition("mu 0.3", mu=0.3),
    Condition("mu 0.8", mu=0.8),
    Condition("grip force x0.7", grip_scale=0.7),
    Condition("grip force x1.3", grip_scale=1.3),
)
"""Lower and higher friction, and +-30% grip force (issue 14, "Robustness")."""


def robustness(
    u: np.ndarray,
    objects,
    preset: Preset,
    space: DesignSpace,
    trials_per_object: int,
    difficulty: float,
    seed: int,
    *,
    workers: int = 1,
    device: str | None = None,
    executor: str = "auto",
    address: str = "",
    method: str = "design",
    conditions: tuple[Condition, ...] = CONDITIONS,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """The flat ('neutral') and designed fingers under each of ``conditions``, on the same trials.

    u: the designed fingers' vector in ``space``. objects: the held-out ``ObjectSet``. The trials are
    those of ``heldout_comparison`` with the same ``trials_per_object``, ``difficulty`` [m/s] and
    ``seed``. Returns {"conditions": [{"name", "mu", "grip_force", "neutral": table, method: table,
    "gain": {"score", "score_ci"}}, ...], ...}, each table a ``success_table`` (score, CI, grasp, shake,
    trials). ``progress(done, total)`` counts trials over all conditions.
    """
    designs = np.stack([space.neutral, space.validate(u, "design")])
    n_obj = len(objects)
    per_condition = len(designs) * n_obj * trials_per_object
    total = per_condition * len(conditions)
    if progress is not None:
        progress(0, total)
    rows = []
    for k, cond in enumerate(conditions):
        p = cond.preset(preset)

        def step(done: int, _total: int, base: int = k * per_condition) -> None:
            if progress is not None:
                progress(base + done, total)

        with make_executor(objects.objects, p, workers, device=device, kind=executor, address=address or None) as ex:
            req = BatchRequest(designs, tuple(range(n_obj)), trials_per_object, difficulty, seed, space)
            res = evaluate_with_progress(ex, req, step)
        rows.append({
            "name": cond.name, "mu": p.trial.mu, "grip_force": p.trial.grip_force,
            "neutral": success_table(res.score[0], res.grasp[0], res.shake[0]),
            method: success_table(res.score[1], res.grasp[1], res.shake[1]),
            "gain": paired_gain(res.score[1], res.score[0]),
            "nonfinite": int(res.nonfinite.sum()),
        })
    return {"nominal": {"mu": preset.trial.mu, "grip_force": preset.trial.grip_force},
            "difficulty": difficulty, "seed": seed, "test_objects": n_obj, "trials_per_object": trials_per_object,
            "conditions": rows}


def format_robustness(block: dict, method: str) -> list[str]:
    """The robustness block as lines for a terminal summary."""
    lines = []
    for row in block["conditions"]:
        g = row["gain"]
        lines.append(f"  {row['name']:16s} neutral {row['neutral']['score']:.3f}  {method} {row[method]['score']:.3f}"
                     f"  paired {g['score']:+.3f} [{g['score_ci'][0]:+.3f}, {g['score_ci'][1]:+.3f}]")
    return lines


__all__ = ["CONDITIONS", "Condition", "format_robustness", "robustness"]
