"""The ``wgripper`` command line: one entry point, a subcommand per stage."""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

log = logging.getLogger("wgripper")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    from .config import PROTOCOL_VERSION

    try:
        v = version("wgripper")
    except PackageNotFoundError:  # run from a source tree that was never installed
        v = "unknown (not installed)"
    return f"wgripper {v} (PROTOCOL v{PROTOCOL_VERSION})"


def _parser() -> argparse.ArgumentParser:
    from .cli_common import GRIPPER_HELP, HelpFormatter, add_device_argument

    fmt = HelpFormatter
    p = argparse.ArgumentParser(
        prog="wgripper",
        description="Design custom parallel-jaw gripper fingers: simulate, search, learn, export.",
        formatter_class=fmt,
    )
    p.add_argument("--version", action="version", version=_version(), help="print the version and exit")
    p.add_argument("--verbose", "-v", action="store_true", help="debug logging")
    sub = p.add_subparsers(dest="command", required=True)

    o = sub.add_parser("objects", help="list a dataset and render it to a PNG grid", formatter_class=fmt)
    o.add_argument("--dataset", required=True, help="built-in dataset name, 'bench', or a folder of meshes")
    o.add_argument("--count", type=int, default=None, help="only the first COUNT objects (default: all)")
    o.add_argument("--out", default=None, help="PNG path (default: DATASET.png in the working directory)")
    o.add_argument("--seed", type=int, default=0, help="dataset seed")
    o.add_argument("--units", default=None, choices=["mm", "m"], help="a folder's meshes at true scale in these "
                   "units, as 'design --units' reads them (default: normalised)")

    e = sub.add_parser("evaluate", help="success of one design on datasets (table + JSON)", formatter_class=fmt)
    e.add_argument("--design", default="neutral", help="'neutral', a design JSON, or a run directory (then its "
                   "placement, target difficulty, design space, friction and gripper are used unless given here, and "
                   "its own object folder is scaled and weighed as the run's)")
    e.add_argument("--dataset", required=True, help="comma-separated dataset names or folders ('all' = every built-in)")
    e.add_argument("--split", default="test", choices=["train", "test", "all"], help="which objects")
    e.add_argument("--count", type=int, default=None, help="only the first COUNT objects of each dataset (default: all)")
    e.add_argument("--trials", type=int, default=8, help="trials per object")
    e.add_argument("--difficulty", type=float, default=None,
                   help="shake speed d [m/s] (default: a run's target difficulty D, else 1.0)")
    e.add_argument("--placement", default=None, choices=["com", "extent"],
                   help="object offset from its extent (v2) or centre of mass (v1) (default: a run's, else extent)")
    e.add_argument("--shake-turn-limit", type=float, default=None, metavar="DEG",
                   help="the shake test also asks that the object turned less than DEG degrees in the hand "
                   "(default: a run's, else 180, no bound, as PROTOCOL v3)")
    e.add_argument("--preset", default=None, help="protocol preset, design or bench (default: a run's, else design)")
    e.add_argument("--gripper", default=None, help=f"{GRIPPER_HELP} (default: a run's, else generic)")
    e.add_argument("--seed", type=int, default=12345, help="trial seed; the default is one no design run uses, "
                   "so its trials are held out")
    e.add_argument("--workers", type=int, default=1, help="worker processes (one core each)")
    e.add_argument("--out", default=None, help="JSON output path (default: evaluate.json)")
    add_device_argument(e)

    r = sub.add_parser("reevaluate", help="held-out comparison of a finished run's design with more trials",
                       formatter_class=fmt)
    r.add_argument("run", help="a finished design-run directory")
    r.add_argument("--trials", type=int, required=True, help="trials per test object")
    r.add_argument("--seed-offset", type=int, default=None, help="added to the run seed for the trials (default: "
                   "the run's evaluation offset + TRIALS, so new trials)")
    r.add_argument("--workers", type=int, default=None, help="worker processes (default: the run's)")
    add_device_argument(r, default=None, note="the run's")
    r.set_defaults(func=_cmd_reevaluate)

    from .export.cli import add_export_parser
    from .search.cli import add_design_parser

    from .learn.cli import add_gen_parser
    from .refine.cli import add_refine_parser
    from .validate.cli import add_reference_parser

    add_design_parser(sub)
    add_export_parser(sub)
    add_gen_parser(sub)
    add_refine_parser(sub)
    add_reference_parser(sub)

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
    from .objects.parts import NORMALISED, load_objects
    from .objects.render import render_grid

    objs = load_objects(args.dataset, units=args.units or NORMALISED, seed=args.seed, count=args.count)
    for o, split in zip(objs.objects, objs.split):
        ext = (o.vertices.max(0) - o.vertices.min(0)) * 100
        print(f"{o.name:24s} {split:5s} mass {o.mass * 1000:6.1f} g  extent {ext[0]:5.1f} x {ext[1]:5.1f} x {ext[2]:5.1f} cm  poses {len(o.poses)}")
    out = Path(args.out or f"{Path(args.dataset).name}.png")
    render_grid(objs, out)
    print(f"wrote {out}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    import dataclasses

    from tqdm import tqdm

    from .config import PROTOCOL_VERSION, get_preset
    from .gripper.io import design_protocol_version, load_design
    from .gripper.presets import check_objects_fit, get_gripper, gripper_overrides
    from .objects.datasets import BUILTIN, load_dataset
    from .objects.parts import HELD_OUT_SAME_PARTS, NORMALISED, SMALL_FOLDER, load_objects
    from .provenance import require_current
    from .search.design_run import CONFIG, load_run_config
    from .sim.executor import BatchRequest, evaluate_with_progress, make_executor
    from .stats import success_table
    from .util import check_device, write_json

    if args.trials < 1:
        raise ValueError(f"--trials must be >= 1, got {args.trials}")
    check_device("--device", args.device)
    todo = "evaluate a design made under this version (or the neutral fingers)"
    run = Path(args.design) if (Path(args.design) / CONFIG).is_file() else None
    cfg = None
    if run is not None:
        cfg = load_run_config(run, todo)
        if args.gripper is not None:  # in place of the run's, so that its grip force goes too
            cfg = dataclasses.replace(cfg, gripper=args.gripper)
        preset_name, difficulty = cfg.preset, cfg.curriculum.target
        overrides = cfg.physics_overrides()  # placement, friction, mass bounds, the gripper's force and fit
        gripper = get_gripper(cfg.gripper)
    else:
        gripper = get_gripper(args.gripper or "generic")
        require_current(design_protocol_version(args.design), f"design {args.design}", todo)
        preset_name, difficulty, overrides = "design", 1.0, {}
    design, space = load_design(args.design)
    preset_name = args.preset or preset_name
    if run is None:
        overrides.update(gripper_overrides(gripper, get_preset(preset_name).trial.fit_clearance))
    if args.placement:
        overrides["placement"] = args.placement
    if args.shake_turn_limit is not None:
        overrides["shake_turn_limit"] = args.shake_turn_limit
    difficulty = difficulty if args.difficulty is None else args.difficulty
    preset = get_preset(preset_name, **overrides)
    names = list(BUILTIN) if args.dataset == "all" else [n for n in args.dataset.split(",") if n]
    sets = []
    sampling = preset.sim.object_sampling()
    for name in names:  # every dataset is loaded and checked before any simulation
        if cfg is not None and name == cfg.dataset:  # the run's own objects, at the run's scale and mass
            objs = load_objects(name, units=cfg.units, mass=cfg.mass, density=cfg.density, count=args.count,
                                sampling=sampling)
        else:
            objs = load_dataset(name, count=args.count, sampling=sampling)
        if args.split == "test" and len(objs) < SMALL_FOLDER:  # none held out: new poses of the same parts
            log.info("%s: %d objects, none held out; evaluating %s", name, len(objs), HELD_OUT_SAME_PARTS)
            objs = objs.subset("all")
        else:
            objs = objs.subset(args.split)
        if len(objs) == 0:
            raise ValueError(f"dataset {name} has no {args.split} objects (count={args.count})")
        if gripper.name != "generic":
            true_scale = cfg is not None and name == cfg.dataset and cfg.units != NORMALISED
            check_objects_fit(objs.objects, gripper, get_preset(preset_name).trial.fit_clearance, what=name,
                              true_scale=true_scale)
        sets.append((name, objs))
    table = {}
    bar = tqdm(total=sum(len(o) for _, o in sets) * args.trials, desc="evaluate", unit="trial", dynamic_ncols=True)
    try:
        for name, objs in sets:
            base = bar.n
            bar.set_postfix(dataset=name)

            def progress(done: int, total: int, base: int = base) -> None:
                bar.n = base + done
                bar.refresh()

            t0 = time.perf_counter()
            with make_executor(objs.objects, preset, args.workers, device=args.device) as ex:
                req = BatchRequest(design[None], tuple(range(len(objs))), args.trials, difficulty, args.seed, space)
                res = evaluate_with_progress(ex, req, progress)
            row = success_table(res.score, res.grasp, res.shake)
            row["trials_per_s"] = res.layout.world_count / max(time.perf_counter() - t0, 1e-9)
            table[name] = row
            bar.write(f"{name:12s} score {row['score']:.3f} [{row['score_ci'][0]:.3f}, {row['score_ci'][1]:.3f}]  "
                      f"grasp {row['grasp']:.3f}  shake {row['shake']:.3f}  ({row['trials']} trials)", file=sys.stdout)
    finally:
        bar.close()
    out = Path(args.out or "evaluate.json")
    write_json(out, {"design": str(args.design), "preset": preset.name, "placement": preset.trial.placement,
                     "shake_turn_limit": preset.trial.shake_turn_limit, "mu": preset.trial.mu,
                     "grip_force": preset.trial.grip_force, "gripper": gripper.describe(),
                     "difficulty": difficulty, "split": args.split, "trials_per_object": args.trials,
                     "seed": args.seed, "protocol_version": PROTOCOL_VERSION, "design_space": space.describe(),
                     "datasets": table})
    print(f"wrote {out}")
    return 0


def _cmd_reevaluate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from .search.design_run import reevaluate
    from .util import check_device

    if args.device is not None:
        check_device("--device", args.device)
    bar = tqdm(total=0, desc="reevaluate", unit="trial", dynamic_ncols=True)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.n = done
        bar.refresh()

    try:
        res = reevaluate(args.run, args.trials, seed_offset=args.seed_offset, workers=args.workers,
                         device=args.device, progress=progress)
    finally:
        bar.close()
    from .search.cli import format_heldout

    print("\n".join(format_heldout(res)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
