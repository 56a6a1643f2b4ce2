"""Why trials fail, from their trajectories: missed, lost in the lift or in the shake, and how; prints JSON.

    python scripts/failure_modes.py --datasets boxes,bottles,adversarial --design neutral --trials 8
    python scripts/failure_modes.py --datasets chairs --design runs/chairs-es --out chairs_modes.json

Runs the design on each dataset's test objects at d = D (the v2 protocol, ``extent`` placement unless
--placement com), keeps every 10th step's object pose and hand position, and sorts each trial:

- success: grasp and shake hold;
- missed: the object never rose 2 cm with the hand (the fingers did not take it);
- a lost grasp, in the lift (grasp fails) or in the shake (shake fails), named by the first of these to
  happen, measured from the start of that phase in the frame of the hand (which does not turn):
  - swing: the object turned more than 20 degrees about the closing axis (x);
  - roll: it turned more than 20 degrees about an axis across it (in y-z);
  - slip along the pad: the object's point that sat at the pinch centre moved more than 1.5 cm along
    the pads (y) in the hand's frame (slip at the grip, not the swing of its centre about it);
  - slip down: that point sank more than 1.5 cm (z) in the hand's frame;
  - release: none of these before it had moved 4 cm in the hand (thrown out or let go at once).

It also sorts the trials by how far the placed object reaches past a finger's inner face (x = +-5 cm)
at grasp height: a finger that comes down on the object instead of beside it.
"""

from __future__ import annotations

import argparse
import json
import sys

LIFT_START, SHAKE_START = 1.10, 2.00
TURN_DEG, SLIP_M, MISSED_RISE_M = 20.0, 0.015, 0.02
MODES = ("success", "missed", "lift: swing", "lift: roll", "lift: slip along the pad", "lift: slip down",
         "lift: release", "shake: swing", "shake: roll", "shake: slip along the pad", "shake: slip down",
         "shake: release")


def classify(time, body_q, hand, rest_z, grasp, shake, *, pinch_drop: float, shake_radius: float = 0.04):
    """The failure mode (an entry of MODES) of one trial from its recorded trajectory: time [n] s,
    body_q [n, 7] (position, quaternion x y z w), hand [n, 3] (palm centre), rest_z the object's resting
    centre height [m], grasp / shake its labels. pinch_drop: the pinch centre's depth below the palm [m]."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    if grasp and shake:
        return "success"
    pinch = hand - np.array([0.0, 0.0, pinch_drop])
    rel = body_q[:, :3] - pinch
    if (body_q[:, 2] - rest_z).max() < MISSED_RISE_M:
        return "missed"
    phase, start = ("lift", LIFT_START) if not grasp else ("shake", SHAKE_START)
    i0 = int(np.searchsorted(time, start))
    # Gone: moved shake_radius in the hand since the phase began (the v3 shake test, applied throughout).
    gone = np.flatnonzero((np.linalg.norm(rel - rel[i0], axis=1) > shake_radius) & (np.arange(len(time)) >= i0))
    i1 = int(gone[0]) if gone.size else len(time)
    r0 = Rotation.from_quat(body_q[i0, 3:])
    # Slip is measured at the grip: the object's material point that sat at the pinch centre when the
    # phase began, against the pinch centre now (a swing about the grip moves the centre of mass, not it).
    grip = r0.inv().apply(pinch[i0] - body_q[i0, :3])
    for i in range(i0, i1):
        r = Rotation.from_quat(body_q[i, 3:])
        turn = np.degrees((r * r0.inv()).as_rotvec())
        slip = body_q[i, :3] + r.apply(grip) - pinch[i]
        if abs(turn[0]) > TURN_DEG:
            return f"{phase}: swing"
        if np.hypot(turn[1], turn[2]) > TURN_DEG:
            return f"{phase}: roll"
        if abs(slip[1]) > SLIP_M:
            return f"{phase}: slip along the pad"
        if slip[2] < -SLIP_M:
            return f"{phase}: slip down"
    return f"{phase}: release"


def failure_report(dataset: str, design: str, trials: int, difficulty: float, seed: int, placement: str) -> dict:
    """The report of one dataset (see the module text)."""
    import numpy as np

    from wgripper.config import get_preset
    from wgripper.gripper.design import FINGER_DROP
    from wgripper.gripper.io import load_design
    from wgripper.objects.datasets import load_dataset
    from wgripper.sim.scenario import reach_past_fingers
    from wgripper.sim.trials import run_trials

    u, space = load_design(design)
    objects = load_dataset(dataset).subset("test").objects
    preset = get_preset("design", placement=placement)
    res = run_trials(u, objects, trials, difficulty, preset, seed=seed, design_space=space, record_every=10)
    traj = res.info["trajectory"]
    grasp, shake = res.grasp[0], res.shake[0]
    rest_z = res.scenario.position[..., 2]
    modes = np.empty(grasp.shape, dtype=object)
    for o in range(len(objects)):
        for t in range(trials):
            modes[o, t] = classify(traj["time"], traj["body_q"][:, 0, o, t], traj["hand"][:, 0, o, t], rest_z[o, t],
                                   bool(grasp[o, t]), bool(shake[o, t]), pinch_drop=FINGER_DROP,
                                   shake_radius=preset.trial.shake_radius)
    # The v2 shake test (|com - pinch| < shake_radius at t = 3.0) against the v3 one: which grasped trials
    # already sat outside the v2 radius when the shake began (docs/protocol.md, "v3 changes v2").
    i2 = int(np.searchsorted(traj["time"], SHAKE_START - 1e-9))
    pinch2 = traj["hand"][i2, 0] - np.array([0.0, 0.0, FINGER_DROP])
    off_pinch = np.linalg.norm(traj["body_q"][i2, 0, ..., :3] - pinch2, axis=-1) > preset.trial.shake_radius
    pinch3 = traj["hand"][-1, 0] - np.array([0.0, 0.0, FINGER_DROP])
    up3 = traj["body_q"][-1, 0, ..., 2] > rest_z + preset.trial.grasp_margin
    v2_shake = grasp & up3 & (np.linalg.norm(traj["body_q"][-1, 0, ..., :3] - pinch3, axis=-1) < preset.trial.shake_radius)
    reach = reach_past_fingers(objects, res.scenario)
    bins = {"inside the gap": reach <= 0, "0-5 mm into a finger": (reach > 0) & (reach <= 0.005),
            "5-10 mm": (reach > 0.005) & (reach <= 0.01), "over 10 mm": reach > 0.01}
    per_object = {m: float(np.mean([(modes[o] == m).mean() for o in range(len(objects))])) for m in MODES}
    return {
        "dataset": dataset, "design": design, "placement": placement, "trials": int(grasp.size),
        "objects": len(objects), "difficulty": difficulty, "seed": seed, "nonfinite": int(res.nonfinite.sum()),
        "score": float(res.score[0].mean()), "grasp": float(grasp.mean()), "shake": float(shake.mean()),
        "modes": {m: float((modes == m).mean()) for m in MODES},
        "v2_shake_test": {"shake": float(v2_shake.mean()),
                          "grasped_outside_radius_at_2s": float((grasp & off_pinch).mean()),
                          "of_those_held_by_v3": float(shake[grasp & off_pinch].mean()) if (grasp & off_pinch).any() else None},
        "modes_mean_over_objects": per_object,
        "objects_with_mode": {m: int(sum((modes[o] == m).any() for o in range(len(objects)))) for m in MODES},
        "by_reach": {k: {"fraction": float(m.mean()), "score": float(res.score[0][m].mean()) if m.any() else None,
                         "grasp": float(grasp[m].mean()) if m.any() else None} for k, m in bins.items()},
    }


def main(argv=None) -> int:
    from wgripper.util import quiet_warp, write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--datasets", default="boxes", help="comma-separated dataset names (default: %(default)s)")
    p.add_argument("--design", default="neutral", help="'neutral', a design .json or a run directory")
    p.add_argument("--trials", type=int, default=8, help="trials per test object (default: %(default)s)")
    p.add_argument("--difficulty", type=float, default=1.0)
    p.add_argument("--seed", type=int, default=99)
    p.add_argument("--placement", default="extent", choices=["com", "extent"])
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    if args.trials < 1:
        p.error(f"--trials must be >= 1, got {args.trials}")
    quiet_warp()
    reports = {name: failure_report(name, args.design, args.trials, args.difficulty, args.seed, args.placement)
               for name in args.datasets.split(",") if name}
    out = {"command": " ".join(["python", "scripts/failure_modes.py"] + (argv if argv is not None else sys.argv[1:])),
           "thresholds": {"turn_deg": TURN_DEG, "slip_m": SLIP_M, "missed_rise_m": MISSED_RISE_M},
           "datasets": reports}
    if args.out:
        write_json(args.out, out)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
