"""Does friction stay inside its cone? The shake of a run's held-out trials, step by step; prints JSON.

    python scripts/friction_cone.py runs/d2/xboxes-es-s0 --fingers designed --max-objects 4

Replays the trials of the run's cross-check (``validate.crosscheck.run_replay``: its test objects, its
held-out seed, 8 trials per object) in wgripper, uncaptured, and at every step of the shake (t >= 2 s)
compares the contact force across the closing axis (y, z: what friction carries while the pads face
each other) with mu times the normal force the fingers press with. That normal force is measured on the
finger slide, independently of the contact kernels: while the drive is saturated at F_grip,
2 F_grip - N = m_slide dv/dt. Coulomb's law asks the ratio to stay at or under 1.

Per trial held through the shake: the largest ratio, the share of steps above 1.05, and the mean
friction against mu times the mean normal force. What is measured across the closing axis is all of the
contact force there: where a designed face carries the part on a slope (its normal tilted off the
closing axis) that includes normal force, which no cone bounds, so a ratio a little over 1 is a
violation only where the part's touched faces are parallel to the pads (a console's sides, a box's). Contact v3.1 clamped friction at mu times each
sample's explicit spring force; a crowned pad on a flat face made that force chatter, and designed
fingers held consoles at up to 3.4 x the cone (docs/history.md, "Contact v3.2").
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def cone_ratios(run: Path, fingers: str, trials: int, max_objects: int | None) -> dict:
    import numpy as np

    from wgripper.sim.layout import WorldLayout
    from wgripper.sim.scenario import make_scenario
    from wgripper.sim.trials import TRIAL_DURATION, get_simulator
    from wgripper.validate.crosscheck import run_replay

    cfg, u, space, objects, seed, D = run_replay(run, trials)
    if fingers == "flat":
        u = space.neutral
    preset = cfg.protocol()
    # Each object's trials are drawn from its own name (``scenario.trial_rng``): the first objects alone
    # get the trials they have in the full cross-check.
    objects = objects[:max_objects]
    scenario = make_scenario(objects, trials, preset.trial, D, seed)
    layout = WorldLayout(1, len(objects), trials)
    d_idx, o_idx, t_idx = layout.decode()
    sim = get_simulator(layout.world_count, preset.sim)
    sim.load(d_idx, o_idx, t_idx, objects, space.to_control(u[None]), scenario, preset.trial)
    dt, trial = preset.sim.dt, preset.trial
    slide_mass = 2.0 * trial.finger_mass * preset.sim.finger_inertia_scale
    friction, normal = [], []
    for i in range(int(round(TRIAL_DURATION / dt))):
        sim._step(i % 2)
        if (i + 1) * dt >= 2.0:
            friction.append(np.linalg.norm(sim.states[i % 2].body_f.numpy()[:, 1:3], axis=1))
            normal.append(2.0 * trial.grip_force - slide_mass * sim.sums.slide_dv.numpy() / dt)
    friction, normal = np.array(friction), np.array(normal)
    ratio = friction / (trial.mu * np.maximum(normal, 1e-9))
    held = sim.shake.numpy().astype(bool)
    rows = []
    for w in np.flatnonzero(held):
        rows.append({"object": objects[o_idx[w]].name, "trial": int(t_idx[w]),
                     "max_ratio": round(float(ratio[:, w].max()), 3),
                     "steps_over_1.05": round(float(np.mean(ratio[:, w] > 1.05)), 4),
                     "mean_friction_N": round(float(friction[:, w].mean()), 3),
                     "mu_mean_normal_N": round(float(trial.mu * normal[:, w].mean()), 3)})
    maxima = np.array([r["max_ratio"] for r in rows])
    return {
        "command": "python scripts/friction_cone.py " + " ".join(sys.argv[1:]),
        "run": str(run), "fingers": fingers, "difficulty": D, "seed": seed, "trials": int(layout.world_count),
        "held_through_the_shake": len(rows),
        "max_ratio (median, max over held trials)": [float(np.median(maxima)), float(maxima.max())] if rows else None,
        "held trials whose mean friction exceeds mu x mean normal": int(sum(
            r["mean_friction_N"] > r["mu_mean_normal_N"] for r in rows)),
        "per_trial": rows,
    }


def main(argv=None) -> int:
    from wgripper.util import quiet_warp

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", type=Path, help="a finished design run")
    p.add_argument("--fingers", choices=["designed", "flat"], default="designed")
    p.add_argument("--trials", type=int, default=8, help="trials per test object (default: %(default)s)")
    p.add_argument("--max-objects", type=int, default=None, help="only the first N test objects")
    args = p.parse_args(argv)
    if not (args.run / "best_design.json").is_file():
        p.error(f"{args.run}: not a finished design run (no best_design.json)")
    if args.trials < 1:
        p.error(f"--trials must be >= 1, got {args.trials}")
    if args.max_objects is not None and args.max_objects < 1:
        p.error(f"--max-objects must be >= 1, got {args.max_objects}")
    quiet_warp()
    json.dump(cone_ratios(args.run, args.fingers, args.trials, args.max_objects), sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
