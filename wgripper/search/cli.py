"""``wgripper design``: the command-line front of a design run."""

from __future__ import annotations

import argparse
import dataclasses
import logging
from pathlib import Path

log = logging.getLogger(__name__)


def add_design_parser(sub) -> None:
    from ..cli_common import GRIPPER_HELP, HelpFormatter, add_device_argument

    d = sub.add_parser("design", help="design run: CMA-ES with the automated curriculum, or the learned model",
                       formatter_class=HelpFormatter)
    src = d.add_mutually_exclusive_group()
    src.add_argument("--dataset", default=None, help="built-in dataset (default: adversarial, where designed fingers "
                     "beat flat ones in MuJoCo too; or the --config file's)")
    src.add_argument("--objects", default=None, help="a folder of meshes to design for, instead of --dataset "
                     "(default: none)")
    d.add_argument("--units", default=None, choices=["mm", "m"],
                   help="the --objects meshes are at true scale in these units: nothing is rescaled, and a part "
                   "that cannot fit the open gripper is refused (default: normalised to the research "
                   "protocol's sizes, or the --config file's)")
    weight = d.add_mutually_exclusive_group()
    weight.add_argument("--mass", type=float, default=None, metavar="KG",
                        help="mass of every part [kg] (default: from the density)")
    weight.add_argument("--density", type=float, default=None, metavar="KG_PER_M3",
                        help="density of the parts [kg/m^3] (default: 500, or the --config file's)")
    d.add_argument("--mu", type=float, default=None, help="friction of object-finger and object-floor contact "
                   "(default: the preset's, 0.5, or the --config file's)")
    d.add_argument("--out", required=True, help="run directory")
    d.add_argument("--budget", default=None, choices=["tiny", "small", "default", "large"],
                   help="search budget preset (default: default, or the --config file's search table)")
    d.add_argument("--config", default=None, help="TOML file with DesignRunConfig fields; flags override it "
                   "(default: none; with --resume, the run's own config.toml)")
    d.add_argument("--seed", type=int, default=None, help="seed of CMA-ES and the trials (default: 0, or the --config file's)")
    d.add_argument("--workers", type=int, default=None, help="worker processes, one core each "
                   "(default: 2, or the --config file's)")
    d.add_argument("--executor", default=None, choices=["auto", "inprocess", "process", "ray"],
                   help="how trials are spread over workers (default: auto, or the --config file's)")
    d.add_argument("--address", default=None, help="Ray cluster address ('auto' joins this node's cluster); "
                   "implies --executor ray (default: none, a local cluster with --executor ray)")
    d.add_argument("--target-difficulty", type=float, default=None,
                   help="D: shake speed to design for [m/s] (default: 1.0, or the --config file's)")
    d.add_argument("--no-curriculum", action="store_true", help="plain ES at fixed d = D (the paper's ablation)")
    d.add_argument("--method", default=None, choices=["cma", "gen", "es-gen"],
                   help="cma: CMA-ES (with the curriculum unless --no-curriculum); gen: the learned model proposes "
                   "fingers and the simulator checks a few (at most 1,800 trials); es-gen: plain ES whose candidates "
                   "the model screens, simulating 6 of each 16 (default: cma, or the --config file's)")
    d.add_argument("--model", default=None, help="for --method gen / es-gen: a model folder from 'wgripper gen "
                   "train', or a folder of them (an ensemble) (default: the shipped ensemble)")
    d.add_argument("--mirrored", action="store_true", help="both fingers share one field (25 design values, not 50)")
    d.add_argument("--warped", action="store_true", help="search the warped space: the inner face's relief plus a "
                   "warp of the whole finger solid (its sides widen, narrow or lean; its tip curls in; 8 more values "
                   "a finger; docs/protocol.md, 'Designed finger')")
    d.add_argument("--placement", default=None, choices=["com", "extent"],
                   help="object offset from the middle of its extent (PROTOCOL v2) or its centre of mass (v1) "
                   "(default: extent, or the --config file's)")
    d.add_argument("--shake-turn-limit", type=float, default=None, metavar="DEG",
                   help="the shake test also asks that the object turned less than DEG degrees in the hand "
                   "(default: 180, no bound as in PROTOCOL v3, or the --config file's)")
    d.add_argument("--gripper", default=None, help=f"{GRIPPER_HELP} (default: generic, or the --config file's)")
    d.add_argument("--generations", type=int, default=None,
                   help="override the budget's generation count (default: the budget's)")
    d.add_argument("--count", type=int, default=None, help="use only the first COUNT objects of the dataset "
                   "(default: all)")
    d.add_argument("--no-robustness", action="store_true", help="skip judging both fingers at mu 0.3 / 0.8 and "
                   "0.7 / 1.3 x grip force after the held-out evaluation")
    d.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    d.add_argument("--reference", action="store_true", help="then choose the run's fingers in MuJoCo on its training "
                   "objects and judge them on the held-out ones in both engines, as 'wgripper reference RUN' does "
                   "(needs the 'validate' extra)")
    add_device_argument(d, default=None, note="cpu, or the --config file's")
    d.set_defaults(func=cmd_design)


def build_config(args: argparse.Namespace):
    from .curriculum import CurriculumConfig
    from .design_run import BUDGETS, CONFIG, DesignRunConfig

    if args.resume and args.config is None and (Path(args.out) / CONFIG).is_file():
        cfg = DesignRunConfig.from_toml(Path(args.out) / CONFIG)
    elif args.config:
        cfg = DesignRunConfig.from_toml(args.config)
    else:
        cfg = DesignRunConfig()
    kw = {}
    if args.dataset or args.objects:
        kw["dataset"] = args.dataset or args.objects
        if args.objects and not Path(args.objects).is_dir():
            raise ValueError(f"--objects {args.objects}: not a folder")
    if args.seed is not None:
        kw["seed"] = args.seed
    if args.workers is not None:
        kw["workers"] = args.workers
    if args.count is not None:
        kw["dataset_count"] = args.count
    if args.executor is not None:
        kw["executor"] = args.executor
    if args.placement is not None:
        kw["placement"] = args.placement
    if args.shake_turn_limit is not None:
        kw["shake_turn_limit"] = args.shake_turn_limit
    if args.gripper is not None:
        kw["gripper"] = args.gripper
    if args.address is not None:
        kw["ray_address"] = args.address
        kw.setdefault("executor", "ray")
    if args.device is not None:
        kw["device"] = args.device
    if args.units is not None:
        kw["units"] = args.units
    if args.mass is not None:  # one of the two replaces the other, whichever the --config file gave
        kw["mass"], kw["density"] = args.mass, None
    if args.density is not None:
        kw["density"], kw["mass"] = args.density, None
    if args.mu is not None:
        kw["mu"] = args.mu
    if args.no_robustness:
        kw["evaluation"] = dataclasses.replace(cfg.evaluation, robustness=False)
    search = cfg.search if args.budget is None else BUDGETS[args.budget]
    if args.generations is not None:
        search = dataclasses.replace(search, generations=args.generations)
    if args.mirrored:
        search = dataclasses.replace(search, mirrored=True)
    if args.warped:
        search = dataclasses.replace(search, warped=True)
    kw["search"] = search
    cur = cfg.curriculum
    if args.target_difficulty is not None:
        cur = CurriculumConfig(**{**dataclasses.asdict(cur), "target": args.target_difficulty})
    if args.method is not None:
        kw["method"] = args.method
    method = kw.get("method", cfg.method)
    if args.no_curriculum or method == "es-gen":  # es-gen is plain ES at D
        cur = dataclasses.replace(cur, enabled=False)
    kw["curriculum"] = cur
    if args.model is not None:
        if method == "cma":
            raise ValueError("--model is for --method gen or es-gen")
        kw["surrogate"] = dataclasses.replace(cfg.surrogate, model=args.model)
    return dataclasses.replace(cfg, **kw)


def cmd_design(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from .design_run import run_design

    cfg = build_config(args)
    if args.reference:
        from ..validate.cli import check_mujoco

        check_mujoco()  # before the search, not after it
    bar = tqdm(total=cfg.search.generations, desc=f"design {cfg.dataset}", unit="gen", dynamic_ncols=True,
               disable=cfg.method == "gen")  # the model's search reports stages of its own
    stages: dict[str, tqdm] = {}

    def progress(gen: int, r: dict) -> None:
        bar.n = gen
        bar.set_postfix(best=f"{r['best']:.2f}", mean=f"{r['mean']:.2f}", d=f"{r['d']:.2f}", p=f"{r['p']:.2f}",
                        tps=f"{r['trials_per_s']:.0f}")
        bar.refresh()

    def finish(stage: str, done: int, total: int) -> None:
        if stage not in stages:
            bar.close()  # the search is over; each step after it gets a bar of its own
            for other in stages.values():
                other.close()
            unit = "file set" if stage == "export" else "step" if stage.startswith("gen proposals") else "trial"
            stages[stage] = tqdm(total=total, desc=stage, unit=unit, dynamic_ncols=True)
        stages[stage].total = total
        stages[stage].n = done
        stages[stage].refresh()

    try:
        summary = run_design(cfg, args.out, resume=args.resume, progress_fn=progress, finish_fn=finish)
    finally:
        bar.close()
        for b in stages.values():
            b.close()
    if summary.get("finished") is False:
        return 0
    from .robustness import format_robustness

    m = summary["method"]
    n = summary["test_objects"]
    print(f"held out: {summary.get('held_out', 'test objects')} ({n} object{'s' * (n != 1)} x "
          f"{summary['trials_per_object']} trials each)")
    print("\n".join(format_heldout(summary)))
    if "robustness" in summary:
        print("robustness, the same held-out trials:")
        print("\n".join(format_robustness(summary["robustness"], m)))
    spent = (f"{summary['generations']} generations" if summary["generations"]
             else f"the model's proposals and a {summary['simulated_trials']}-trial check")
    print(f"run directory: {args.out}  (wall {summary['wall_s']:.0f} s of search: {spent})")
    if args.reference:
        from ..validate.cli import reference_and_report

        return reference_and_report(Path(args.out), heldout_trials=cfg.evaluation.trials_per_object, device=cfg.device)
    # A gain counts only if a reference engine shows it too (README, "Where it stands"): say how to check.
    print("before printing these fingers, choose and check them in MuJoCo (the 'validate' extra): "
          f"wgripper reference {args.out}")
    return 0


def format_heldout(result: dict) -> list[str]:
    """The lines of a held-out comparison (``design_run.heldout_comparison``): neutral and designed
    success, then their paired gain on the same trials."""
    m = result["method"]
    lines = []
    for name in ("neutral", m):
        row = result[name]
        lines.append(f"{name:8s} score {row['score']:.3f} [{row['score_ci'][0]:.3f}, {row['score_ci'][1]:.3f}]  "
                     f"grasp {row['grasp']:.3f}  shake {row['shake']:.3f}  ({row['trials']} held-out trials)")
    g = result["gain"]
    lines.append(f"paired   {m} - neutral {g['score']:+.3f} [{g['score_ci'][0]:+.3f}, {g['score_ci'][1]:+.3f}] "
                 "on the same trials")
    return lines
