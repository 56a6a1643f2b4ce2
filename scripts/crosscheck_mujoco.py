"""Flat and designed fingers on the same trials in wgripper and in stock MuJoCo; prints JSON.

    python scripts/crosscheck_mujoco.py --run runs/fruits_cl --trials 4 --max-objects 10 --nudge 0.0001
    python scripts/crosscheck_mujoco.py --dataset boxes --design neutral --split test --trials 4 --count 20
    python scripts/crosscheck_mujoco.py --dataset mugs --design best.json --difficulty 0.5 --out mugs.json

With --run the run's config, best design, held-out test objects, target difficulty and seed are used as
``wgripper.search.design_run.reevaluate`` uses them (seed = run seed + evaluation seed offset + trials,
unless --seed is given). Both engines replay one scenario (``wgripper.validate.crosscheck``); the report
holds per-trial labels, agreement per design, success per engine, the paired designed-minus-flat gain per
engine with a 95% bootstrap interval over objects, the finger pieces' deviation from the field and timings.
--nudge D also replays every pose moved by D metres and --nudge-angle degrees in MuJoCo (MuJoCo vs itself).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from datetime import datetime, timezone


def _inputs(args, protocol_overrides: dict):
    """With --dataset: (objects, design vector, design space, preset, difficulty, seed, source description)."""
    from wgripper.config import get_preset
    from wgripper.gripper.io import load_design
    from wgripper.objects.datasets import load_dataset

    if not args.dataset:
        raise SystemExit("give --run RUN_DIR or --dataset NAME")
    u, space = load_design(args.design)
    objs = load_dataset(args.dataset, count=args.count).subset(args.split).objects
    seed = args.seed if args.seed is not None else 0
    difficulty = args.difficulty if args.difficulty is not None else 1.0
    preset = get_preset(args.preset, **protocol_overrides)
    source = {"dataset": args.dataset, "split": args.split, "count": args.count, "max_objects": args.max_objects,
              "design": str(args.design)}
    if args.max_objects:
        objs = objs[: args.max_objects]
    if not objs:
        raise SystemExit(f"no objects in split {args.split!r}")
    return objs, u, space, preset, difficulty, seed, source


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--run", help="a finished design run directory (config.toml, best_design.json)")
    src.add_argument("--dataset", help="a built-in dataset name or a folder of meshes")
    p.add_argument("--design", default="neutral", help="with --dataset: 'neutral' or a design .json file")
    p.add_argument("--preset", default="design", help="with --dataset: the preset (default: %(default)s)")
    p.add_argument("--split", choices=["test", "train", "all"], default="test")
    p.add_argument("--trials", type=int, default=4, help="trials per object (default: %(default)s)")
    p.add_argument("--seed", type=int, default=None, help="scenario seed (default: the run's held-out seed, or 0)")
    p.add_argument("--difficulty", type=float, default=None, help="d [m/s] (default: the run's target, or 1.0)")
    p.add_argument("--count", type=int, default=None, help="with --dataset: use its first N objects")
    p.add_argument("--max-objects", type=int, default=None, help="use at most N objects of the split")
    p.add_argument("--shake-turn-limit", type=float, default=None, metavar="DEG",
                   help="both engines' shake test also asks that the object turned less than DEG degrees in the "
                   "hand (default: the run's or preset's; 180 = no bound, PROTOCOL v3)")
    p.add_argument("--nudge", type=float, default=0.0, help="also replay poses moved by this [m] in MuJoCo")
    p.add_argument("--nudge-angle", type=float, default=0.1, help="and turned by this [deg] (default: %(default)s)")
    p.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples (default: %(default)s)")
    p.add_argument("--mujoco-dt", type=float, default=None, metavar="S",
                   help="MuJoCo's time step [s] (default: wgripper.validate.mujoco_ref.DT)")
    p.add_argument("--bullet", action="store_true",
                   help="also replay the trials in Bullet, the second reference (needs pybullet)")
    p.add_argument("--envs", type=int, default=16, help="MuJoCo trials per model (default: %(default)s)")
    p.add_argument("--device", default=None, help="Warp device of the wgripper run, e.g. cpu or cuda:0")
    p.add_argument("--out", default=None, help="also write the JSON to this file")
    p.add_argument("-v", "--verbose", action="store_true")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if args.trials < 1:
        raise SystemExit(f"--trials must be >= 1, got {args.trials}")

    from wgripper.util import quiet_warp, write_json
    from wgripper.validate.crosscheck import crosscheck, crosscheck_run

    quiet_warp()
    from wgripper.cli_common import stage_bars

    common = dict(nudge=args.nudge, nudge_angle=args.nudge_angle, resamples=args.resamples,
                  envs_per_model=args.envs, device=args.device, progress_fn=stage_bars(), bullet=args.bullet)
    if args.mujoco_dt is not None:
        common["mujoco_dt"] = args.mujoco_dt
    over = {} if args.shake_turn_limit is None else {"shake_turn_limit": args.shake_turn_limit}
    if args.run:
        try:
            report = crosscheck_run(args.run, args.trials, split=args.split, seed=args.seed,
                                    difficulty=args.difficulty, max_objects=args.max_objects,
                                    protocol_overrides=over, **common)
        except (ValueError, FileNotFoundError) as e:
            raise SystemExit(f"--run: {e}") from None
        source = {}
    else:
        objs, u, space, preset, difficulty, seed, source = _inputs(args, over)
        report = crosscheck(objs, u, args.trials, preset, difficulty, seed, space=space, **common)
    out = {
        "command": " ".join(["python", "scripts/crosscheck_mujoco.py"] + (argv if argv is not None else sys.argv[1:])),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        **source, **report,
    }
    if args.out:
        write_json(args.out, out)
    print(json.dumps(out, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
