"""``wgripper reference RUN``: choose a run's fingers in MuJoCo on training objects, judge them on held-out ones."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

PLOT = "reference_selection.png"


def add_reference_parser(sub) -> None:
    from ..cli_common import HelpFormatter, add_device_argument

    r = sub.add_parser(
        "reference", formatter_class=HelpFormatter,
        help="choose a run's fingers in MuJoCo on its training objects, then judge them on held-out ones in both engines",
        description="Replay the designs a finished run passed through (its final design and its incumbent every "
        "--every generations) and flat fingers on fresh trials of the run's training objects in stock MuJoCo; "
        "keep the one with the largest paired MuJoCo gain whose 95% interval over objects lies above zero, "
        "else flat fingers (RUN/reference_selection.json, RUN/reference_design.json, its printable fingers in "
        "RUN/reference_fingers/, a plot). Then judge the "
        "kept design against flat fingers on the run's held-out trials in MuJoCo and wgripper "
        "(RUN/reference_heldout.json). Needs the 'validate' extra (MuJoCo, coacd).")
    r.add_argument("run", help="a finished design-run directory")
    r.add_argument("--trials", type=int, default=8, help="trials per training object")
    r.add_argument("--objects", type=int, default=20, help="training objects to choose on (the run's first N)")
    r.add_argument("--every", type=int, default=10, help="candidates: the incumbent of every N-th generation")
    r.add_argument("--heldout-trials", type=int, default=8, help="trials per held-out object (0: skip the judgement)")
    r.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples of the intervals")
    r.add_argument("--envs", type=int, default=16, help="MuJoCo trials side by side in one model")
    add_device_argument(r)
    r.set_defaults(func=cmd_reference)


def check_mujoco() -> None:
    """A clear error where MuJoCo (the 'validate' extra) is missing."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        raise ValueError("MuJoCo is not installed: pip install 'wgripper[validate]' (mujoco, coacd, pybullet)") from None


def _plot(path: Path, report: dict) -> None:
    from ..plots import score_bars

    labels = list(report["candidates"])
    series = [(name, [report["candidates"][k][engine]["gain"] for k in labels])
              for engine, name in (("mujoco", "MuJoCo"), ("wgripper", "wgripper"))]
    lo = min(min(t["score_ci"][0] for t in tables) for _, tables in series)
    hi = max(max(t["score_ci"][1] for t in tables) for _, tables in series)
    pad = 0.1 * max(hi - lo, 0.05)
    score_bars(path, [k.replace("generation ", "gen ") for k in labels], series,
               ylabel="gain over flat, training (95% CI)", ylim=(min(lo, 0.0) - pad, max(hi, 0.0) + pad),
               title=f"{report['dataset']}: kept {report['chosen']}")


def cmd_reference(args: argparse.Namespace) -> int:
    for name in ("trials", "objects", "every", "resamples", "envs"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name} must be >= 1, got {getattr(args, name)}")
    if args.heldout_trials < 0:
        raise ValueError(f"--heldout-trials must be >= 0, got {args.heldout_trials}")
    return reference_and_report(Path(args.run), trials=args.trials, objects=args.objects, every=args.every,
                                heldout_trials=args.heldout_trials, resamples=args.resamples, envs=args.envs,
                                device=args.device)


def reference_and_report(run: Path, *, trials: int = 8, objects: int = 20, every: int = 10, heldout_trials: int = 8,
                         resamples: int = 2000, envs: int = 16, device: str | None = None) -> int:
    """``validate.select.reference_stage`` on a finished run, with progress bars, a plot and a printed account
    (``wgripper reference`` and ``wgripper design --reference``)."""
    from ..cli_common import stage_bars
    from .select import HELDOUT, REFERENCE_DESIGN, SELECTION, reference_stage

    if not (run / "config.toml").is_file():
        raise FileNotFoundError(f"run {run}: expected a finished design-run directory with config.toml")
    check_mujoco()
    report, held = reference_stage(run, trials=trials, max_objects=objects, every=every, heldout_trials=heldout_trials,
                                   resamples=resamples, envs_per_model=envs, device=device, progress_fn=stage_bars())
    if report["candidates"]:
        _plot(run / PLOT, report)
    print(f"{run}: kept {report['chosen']} of {len(report['candidates'])} candidate(s) "
          f"({report['object_count']} training objects x {report['trials_per_object']} trials; flat fingers "
          f"{report['flat']['mujoco']['score']:.3f} in MuJoCo, {report['flat']['wgripper']['score']:.3f} in wgripper)")
    for label, c in report["candidates"].items():
        m, w = c["mujoco"]["gain"], c["wgripper"]["gain"]
        print(f"  {label:14s} gain MuJoCo {m['score']:+.3f} [{m['score_ci'][0]:+.3f}, {m['score_ci'][1]:+.3f}]"
              f"  wgripper {w['score']:+.3f} [{w['score_ci'][0]:+.3f}, {w['score_ci'][1]:+.3f}]")
    if held is not None:
        g = held["gain"]
        print(f"  held out ({held['object_count']} test objects x {held['trials_per_object']}): gain MuJoCo "
              f"{g['mujoco']['score']:+.3f} [{g['mujoco']['score_ci'][0]:+.3f}, {g['mujoco']['score_ci'][1]:+.3f}], "
              f"wgripper {g['wgripper']['score']:+.3f} [{g['wgripper']['score_ci'][0]:+.3f}, "
              f"{g['wgripper']['score_ci'][1]:+.3f}] -> {run / HELDOUT}")
    print(json.dumps({"chosen": report["chosen"], "selection": str(run / SELECTION),
                      "design": str(run / REFERENCE_DESIGN), "fingers": report["fingers"]}))
    return 0
