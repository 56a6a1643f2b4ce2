"""Custom finger contact vs Newton's own contact pipeline, neutral box fingers; prints JSON.

    python scripts/crosscheck_newton.py --grip-force 1.5 --trials 20

Both simulations share the scenario (poses, masses, shakes) and the slide/schedule kernel; only contact
differs (ours: stick-spring friction with torsion against the field; Newton: CollisionPipeline +
SolverSemiImplicit with viscous friction). Reports per-trial agreement of grasp and shake labels.
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime, timezone


def main(argv=None) -> int:
    from wgripper.config import get_preset
    from wgripper.gripper.design import DesignSpace
    from wgripper.objects.datasets import bench_objects
    from wgripper.sim.newton_reference import run_reference_trials
    from wgripper.sim.trials import run_trials
    from wgripper.util import quiet_warp

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--grip-force", type=float, default=1.5)
    p.add_argument("--trials", type=int, default=20, help="trials per bench object")
    p.add_argument("--difficulties", default="0", help="comma-separated shake speeds cycled over trials")
    p.add_argument("--seed", type=int, default=11)
    p.add_argument("--newton-ke", type=float, default=5e3)
    p.add_argument("--newton-kd", type=float, default=10.0)
    p.add_argument("--newton-kf", type=float, default=50.0)
    args = p.parse_args(argv)
    quiet_warp()
    objs = bench_objects().objects
    preset = get_preset("bench", grip_force=args.grip_force,
                        difficulties=tuple(float(x) for x in args.difficulties.split(",")))
    ours = run_trials(DesignSpace().neutral, objs, args.trials, preset=preset, seed=args.seed)
    ref = run_reference_trials(objs, args.trials, preset=preset, seed=args.seed, contact_ke=args.newton_ke,
                               contact_kd=args.newton_kd, contact_kf=args.newton_kf)
    g, s = ours.grasp[0], ours.shake[0]
    out = {
        "command": " ".join(["python", "scripts/crosscheck_newton.py"] + (argv if argv is not None else sys.argv[1:])),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "trials": int(g.size), "grip_force": args.grip_force, "difficulties": args.difficulties,
        "ours": {"grasp": float(g.mean()), "shake": float(s.mean())},
        "newton": {"grasp": float(ref["grasp"].mean()), "shake": float(ref["shake"].mean()),
                   "ke": args.newton_ke, "kd": args.newton_kd, "kf": args.newton_kf},
        "agreement": {"grasp": float((g == ref["grasp"]).mean()), "shake": float((s == ref["shake"]).mean())},
        "agreement_per_object": {o.name: {"grasp": float((g[i] == ref["grasp"][i]).mean()),
                                          "shake": float((s[i] == ref["shake"][i]).mean())} for i, o in enumerate(objs)},
    }
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
