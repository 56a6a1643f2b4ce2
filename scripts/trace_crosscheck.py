"""How each engine loses a run's held-out trials: failure modes in wgripper and MuJoCo, trial for trial.

    python scripts/trace_crosscheck.py runs/fig2i/boxes-gen-s0 --fingers designed

Replays the trials of the run's cross-check (``validate.crosscheck.crosscheck_run``: the run's test
objects, its held-out seed, 8 trials per object) in both engines with trajectories recorded, sorts every
trial of each engine into a failure mode (``scripts/failure_modes.py``'s ``classify``: success, missed,
swing, roll, slip along the pad, slip down, release) and prints JSON: how often each (wgripper mode,
MuJoCo mode) pair occurs, and MuJoCo's object-finger contacts at the grasp test (t = 2.0 s): how many per
finger and how far apart they lie along the pad (y) and up it (z), as medians over the grasped trials;
and how far each object turned in the hand from the grasp test (at the end of the trial, and at most),
with how many of each engine's shake successes turned past 30 degrees (``--shake-turn-limit``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from failure_modes import classify  # noqa: E402


TURN = 30.0
"""Turn [deg] the summary counts shake successes past (``--shake-turn-limit`` of the design scripts)."""


def _turned(shake, end, most, axis) -> dict:
    """Of the trials that pass the shake test, how many turned past TURN in the hand, at its end or at any
    time during it, their median turns [deg], and the median |x|, |y|, |z| of the axis of the largest turn
    of those that turned past TURN at some time (x is the closing axis, y the shake's)."""
    import numpy as np

    n = int(shake.sum())
    past = shake & (most > TURN)
    return {"shake_successes": n,
            f"axis_of_turns_past_{TURN:g}_deg (median |x|, |y|, |z|)":
                np.round(np.median(np.abs(axis[past]), axis=0), 3).tolist() if past.any() else None,
            f"turned_more_than_{TURN:g}_deg_at_the_end": int((shake & (end > TURN)).sum()),
            f"turned_more_than_{TURN:g}_deg_at_some_time": int(past.sum()),
            "median_turn_deg (end, most)": [float(np.median(end[shake])), float(np.median(most[shake]))] if n else None}


def trace(run: Path, fingers: str, trials: int) -> dict:
    import numpy as np

    from wgripper.gripper.design import FINGER_DROP
    from wgripper.sim.scenario import make_scenario
    from wgripper.sim.trials import run_trials
    from wgripper.validate.crosscheck import run_replay, turn_in_hand
    from wgripper.validate.mujoco_ref import run_mujoco_trials

    cfg, u, space, objects, seed, D = run_replay(run, trials)
    if fingers == "flat":
        u = space.neutral
    preset = cfg.protocol()
    scenario = make_scenario(objects, trials, preset.trial, D, seed)
    ours = run_trials(u[None], objects, trials, D, preset, seed=seed, design_space=space, record_every=10,
                      scenario=scenario)
    ref = run_mujoco_trials(objects, scenario, space.to_control(u), preset, record_every=10,
                            warp=space.to_warp(u) if space.warped else None)
    tw, tm = ours.info["trajectory"], ref.info["trajectory"]
    kw = dict(pinch_drop=FINGER_DROP, shake_radius=preset.trial.shake_radius)
    # How far each object turned in the hand from the grasp test: at the end and at most, per engine.
    turn_w = turn_in_hand(tw["time"], tw["body_q"][:, 0, ..., 3:])
    turn_m = turn_in_hand(tm["time"], tm["body_q"][..., 3:])
    pairs, per_trial = Counter(), []
    for o, obj in enumerate(objects):
        for k in range(trials):
            mw = classify(tw["time"], tw["body_q"][:, 0, o, k], tw["hand"][:, 0, o, k],
                          float(ours.scenario.position[o, k, 2]), bool(ours.grasp[0, o, k]), bool(ours.shake[0, o, k]), **kw)
            mm = classify(tm["time"], tm["body_q"][:, o, k], tm["hand"][:, o, k], float(ref.rest_z[o, k]),
                          bool(ref.grasp[o, k]), bool(ref.shake[o, k]), **kw)
            pairs[(mw, mm)] += 1
            per_trial.append({"object": obj.name, "trial": k, "wgripper": mw, "mujoco": mm,
                              "turn_deg (end, most)": {"wgripper": [round(float(t[o, k]), 2) for t in turn_w[:2]],
                                                       "mujoco": [round(float(t[o, k]), 2) for t in turn_m[:2]]},
                              "turn_axis (most)": {"wgripper": np.round(turn_w[2][o, k], 3).tolist(),
                                                   "mujoco": np.round(turn_m[2][o, k], 3).tolist()}})
    con = ref.info["grasp_contacts"]
    held = ref.grasp
    count, extent = con["count"][held], con["extent"][held]  # [n, 2], [n, 2, 2]
    return {
        "run": str(run), "fingers": fingers, "seed": seed, "trials": int(held.size), "difficulty": D,
        "modes (wgripper | mujoco)": {f"{a} | {b}": n for (a, b), n in pairs.most_common()},
        "mujoco_grasp_contacts": {
            "grasped_trials": int(held.sum()),
            "per_finger_median": float(np.median(count)) if count.size else None,
            "spread_y_mm_median": float(np.median(extent[..., 0]) * 1e3) if count.size else None,
            "spread_z_mm_median": float(np.median(extent[..., 1]) * 1e3) if count.size else None,
        },
        "shake_successes_turned": {
            name: _turned(shake, *turn) for name, shake, turn in
            (("wgripper", ours.shake[0], turn_w), ("mujoco", ref.shake, turn_m))},
        "per_trial": per_trial,
    }


def main(argv=None) -> int:
    from wgripper.util import quiet_warp

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", type=Path, help="a finished design run")
    p.add_argument("--fingers", choices=["designed", "flat"], default="designed")
    p.add_argument("--trials", type=int, default=8, help="trials per test object (default: %(default)s)")
    args = p.parse_args(argv)
    if not (args.run / "best_design.json").is_file():
        p.error(f"{args.run}: not a finished design run (no best_design.json)")
    if args.trials < 1:
        p.error(f"--trials must be >= 1, got {args.trials}")
    quiet_warp()
    json.dump(trace(args.run, args.fingers, args.trials), sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
