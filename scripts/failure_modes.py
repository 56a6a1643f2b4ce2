"""Why trials fail: not grasped, dropped in the shake, or held but swung off the pinch; prints JSON.

    python scripts/failure_modes.py --dataset chairs --design neutral --trials 8

Runs the design on the dataset's test objects at d = D and sorts every trial into: success (grasp and
shake), not grasped (grasp fails), dropped (grasped, then below 5 cm above rest at the end), and held
off-centre (still up at the end, but its centre of mass is more than 4 cm from the pinch centre: it
turned or slid in the grip). Rotation is the angle between the initial and final orientation.

It also sorts the trials by how far the placed object reaches past a finger's inner face (x = +-5 cm)
at grasp height: a finger that comes down on the object instead of beside it. --placement extent runs
the same trials with the object centred on its extent instead of its centre of mass (see
``TrialConfig.placement``).
"""

from __future__ import annotations

import argparse
import json
import sys


def main(argv=None) -> int:
    import numpy as np
    from scipy.spatial.transform import Rotation

    from wgripper.config import get_preset
    from wgripper.gripper.io import load_design
    from wgripper.objects.datasets import load_dataset
    from wgripper.sim.scenario import reach_past_fingers
    from wgripper.sim.trials import run_trials
    from wgripper.util import quiet_warp, write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--dataset", default="chairs")
    p.add_argument("--design", default="neutral", help="'neutral', a design .json or a run directory")
    p.add_argument("--trials", type=int, default=8)
    p.add_argument("--difficulty", type=float, default=1.0)
    p.add_argument("--seed", type=int, default=99)
    p.add_argument("--placement", default="com", choices=["com", "extent"])
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    quiet_warp()
    u, space = load_design(args.design)
    objects = load_dataset(args.dataset).subset("test").objects
    preset = get_preset("design", placement=args.placement)
    res = run_trials(u, objects, args.trials, args.difficulty, preset, seed=args.seed, design_space=space)
    grasp, shake = res.grasp[0], res.shake[0]
    up = res.final_position[0, ..., 2] > res.scenario.position[..., 2] + 0.05
    turn = np.degrees(np.array([[(Rotation.from_quat(res.final_quat[0, o, t])
                                  * Rotation.from_quat(res.scenario.quat[o, t]).inv()).magnitude()
                                 for t in range(args.trials)] for o in range(len(objects))]))
    classes = {"success": grasp & shake, "not_grasped": ~grasp, "dropped": grasp & ~shake & ~up,
               "held_off_centre": grasp & ~shake & up}
    reach = reach_past_fingers(objects, res.scenario)
    bins = {"inside the gap": reach <= 0, "0-5 mm into a finger": (reach > 0) & (reach <= 0.005),
            "5-10 mm": (reach > 0.005) & (reach <= 0.01), "over 10 mm": reach > 0.01}
    report = {"dataset": args.dataset, "design": args.design, "placement": args.placement,
              "trials": int(grasp.size), "difficulty": args.difficulty,
              "nonfinite": int(res.nonfinite.sum()),
              "fractions": {k: float(v.mean()) for k, v in classes.items()},
              "median_rotation_deg": {k: float(np.median(turn[v])) if v.any() else None for k, v in classes.items()},
              "by_reach": {k: {"fraction": float(m.mean()), "score": float(res.score[0][m].mean()) if m.any() else None,
                               "grasp": float(grasp[m].mean()) if m.any() else None} for k, m in bins.items()},
              "score": float(res.score[0].mean())}
    if args.out:
        write_json(args.out, report)
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
