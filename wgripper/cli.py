"""The ``wgripper`` command line: one entry point, a subcommand per stage."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

log = logging.getLogger("wgripper")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="wgripper",
        description="Design custom parallel-jaw gripper fingers: simulate, search, learn, export.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--verbose", "-v", action="store_true", help="debug logging")
    sub = p.add_subparsers(dest="command", required=True)
    fmt = argparse.ArgumentDefaultsHelpFormatter

    o = sub.add_parser("objects", help="list a dataset and render it to a PNG grid", formatter_class=fmt)
    o.add_argument("--dataset", required=True, help="built-in dataset name, 'bench', or a folder of meshes")
    o.add_argument("--count", type=int, default=None, help="only the first COUNT objects")
    o.add_argument("--out", default=None, help="PNG path (default: DATASET.png in the working directory)")
    o.add_argument("--seed", type=int, default=0, help="dataset seed")

    e = sub.add_parser("evaluate", help="success of one design on datasets (table + JSON)", formatter_class=fmt)
    e.add_argument("--design", default="neutral", help="'neutral', a design JSON, or a run directory")
    e.add_argument("--dataset", required=True, help="comma-separated dataset names or folders ('all' = every built-in)")
    e.add_argument("--split", default="test", choices=["train", "test", "all"], help="which objects")
    e.add_argument("--count", type=int, default=None, help="only the first COUNT objects of each dataset")
    e.add_argument("--trials", type=int, default=8, help="trials per object")
    e.add_argument("--difficulty", type=float, default=1.0, help="shake speed d [m/s]")
    e.add_argument("--preset", default="design", help="protocol preset")
    e.add_argument("--seed", type=int, default=12345, help="trial seed (held-out by default)")
    e.add_argument("--workers", type=int, default=1, help="worker processes (one core each)")
    e.add_argument("--out", default=None, help="JSON output path (default: evaluate.json)")

    from .export.cli import add_export_parser
    from .search.cli import add_design_parser

    from .learn.cli import add_gen_parser
    from .refine.cli import add_refine_parser

    add_design_parser(sub)
    add_export_parser(sub)
    add_gen_parser(sub)
    add_refine_parser(sub)

    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    for noisy in ("trimesh", "matplotlib", "PIL"):
        logging.getLogger(noisy).setLevel(logging.ERROR)
    from .util import quiet_warp

    quiet_warp()
    try:
        return args.func(args) if hasattr(args, "func") else _dispatch(args)
    except (ValueError, FileNotFoundError) as exc:
        print(f"wgripper {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"wgripper {args.command}: interrupted", file=sys.stderr)
        return 130


def _dispatch(args: argparse.Namespace) -> int:
    if args.command == "objects":
        return _cmd_objects(args)
    if args.command == "evaluate":
        return _cmd_evaluate(args)
    raise ValueError(f"unknown command {args.command}")


def _cmd_objects(args: argparse.Namespace) -> int:
    from .objects.datasets import load_dataset
    from .objects.render import render_grid

    objs = load_dataset(args.dataset, seed=args.seed, count=args.count)
    for o, split in zip(objs.objects, objs.split):
        ext = (o.vertices.max(0) - o.vertices.min(0)) * 100
        print(f"{o.name:24s} {split:5s} mass {o.mass * 1000:6.1f} g  extent {ext[0]:5.1f} x {ext[1]:5.1f} x {ext[2]:5.1f} cm  poses {len(o.poses)}")
    out = Path(args.out or f"{Path(args.dataset).name}.png")
    render_grid(objs, out)
    print(f"wrote {out}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from .config import get_preset
    from .gripper.io import load_design
    from .objects.datasets import BUILTIN, load_dataset
    from .sim.executor import BatchRequest, make_executor
    from .stats import success_table
    from .util import write_json

    if args.trials < 1:
        raise ValueError(f"--trials must be >= 1, got {args.trials}")
    design, space = load_design(args.design)
    preset = get_preset(args.preset)
    names = list(BUILTIN) if args.dataset == "all" else [n for n in args.dataset.split(",") if n]
    table = {}
    for name in names:
        objs = load_dataset(name, count=args.count).subset(args.split)
        if len(objs) == 0:
            raise ValueError(f"dataset {name} has no {args.split} objects (count={args.count})")
        with make_executor(objs.objects, preset, args.workers) as ex:
            res = ex.evaluate(BatchRequest(design[None], tuple(range(len(objs))), args.trials, args.difficulty, args.seed))
        row = success_table(res.score, res.grasp, res.shake)
        row["trials_per_s"] = res.layout.world_count / max(res.wall_time, 1e-9)
        table[name] = row
        print(f"{name:12s} score {row['score']:.3f} [{row['score_ci'][0]:.3f}, {row['score_ci'][1]:.3f}]  "
              f"grasp {row['grasp']:.3f}  shake {row['shake']:.3f}  ({row['trials']} trials)", flush=True)
    out = Path(args.out or "evaluate.json")
    write_json(out, {"design": str(args.design), "preset": args.preset, "difficulty": args.difficulty,
                     "split": args.split, "trials_per_object": args.trials, "seed": args.seed, "datasets": table})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
