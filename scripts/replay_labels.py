"""Replay a cross-check's trials in wgripper with other numerics; agreement with its stored MuJoCo labels.

    python scripts/replay_labels.py runs/fig2v3/boxes-es-s0/crosscheck.json dt=0.002 contact_stiffness=4e4
    python scripts/replay_labels.py docs/results/v2/crosscheck_bottles.json --design designed torsion_length=0.02
    python scripts/replay_labels.py REPORT --mujoco-geometry

With --mujoco-geometry every object is replayed with MuJoCo's geometry of it (its convex hull or the
union of its convex parts, ``mujoco_ref.as_simulated``): what agreement is left then is the engines'
dynamics, not the reference's approximation of the shape.

A cheap way to try a setting against the reference engine: MuJoCo is not rerun, its per-trial labels
come from the report of ``scripts/crosscheck_mujoco.py`` (which names its dataset, objects, seed,
trials per object and difficulty; a report made with ``--run`` also has the run's design). Every
KEY=VALUE is a TrialConfig or SimConfig field (``wgripper.config.get_preset``). Prints JSON: both
engines' rates, per-trial agreement, non-finite worlds, hold penetration. The labels compared are those
of the protocol version the report was made under, so compare only reports of the code's version.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def report_inputs(rep: dict, fingers: str, overrides: dict | None = None, mujoco_geometry: bool = False) -> tuple:
    """What a cross-check report replays: (objects, preset, trials per object, scenario, design vector u,
    design space) for ``fingers`` 'flat' or 'designed' (the report's run's best design), with
    ``overrides`` (TrialConfig / SimConfig fields) on the run's or report's preset; with
    ``mujoco_geometry`` each object as MuJoCo simulates it. Raises ValueError naming what is missing."""
    from wgripper.config import get_preset
    from wgripper.gripper.design import DesignSpace
    from wgripper.gripper.io import load_design
    from wgripper.objects.datasets import load_dataset
    from wgripper.sim.scenario import make_scenario

    names = [o["name"] for o in rep["objects"]]
    if "run" in rep and rep.get("split") in ("test", "train") and (Path(rep["run"]) / "config.toml").is_file():
        from wgripper.search.design_run import CONFIG, DesignRunConfig
        from wgripper.validate.crosscheck import split_objects

        # The report's labels are of the version it was made under (module text), so no version check.
        cfg = DesignRunConfig.from_toml(Path(rep["run"]) / CONFIG)
        preset = get_preset(cfg.protocol(), **(overrides or {}))
        pool = split_objects(cfg, rep["split"], sampling=preset.sim.object_sampling())
    else:
        base = get_preset(rep.get("preset", "design") if isinstance(rep.get("preset"), str) else "design")
        preset = get_preset(base, **(overrides or {}))
        pool = load_dataset(rep["dataset"], sampling=preset.sim.object_sampling()).objects
    by_name = {o.name: o for o in pool}
    missing = [n for n in names if n not in by_name]
    if missing:
        raise ValueError(f"objects {missing[:3]} are not in dataset {rep['dataset']!r}")
    objs = [by_name[n] for n in names]
    if mujoco_geometry:
        from wgripper.validate.mujoco_ref import as_simulated
        objs = [as_simulated(o) for o in objs]
    trials = int(rep["trials_per_object"])
    if fingers == "designed":
        if "run" not in rep:
            raise ValueError("designed fingers need a report made with --run")
        u, space = load_design(rep["run"])
    else:
        space = DesignSpace()
        u = space.neutral
    scenario = make_scenario(objs, trials, preset.trial, float(rep["difficulty"]), int(rep["seed"]))
    return objs, preset, trials, scenario, u, space


def report_mujoco_dt(rep: dict) -> float | None:
    """The MuJoCo step [s] a cross-check report's MuJoCo labels were made at: its relabelling's
    (``reference_convergence.py --write-reports``), else its replay's; None for a report that names none."""
    return (rep.get("relabelled") or {}).get("mujoco_dt", (rep.get("mujoco") or {}).get("dt"))


def main(argv=None) -> int:
    import numpy as np

    from wgripper.config import parse_overrides
    from wgripper.sim.trials import run_trials
    from wgripper.util import quiet_warp
    from wgripper.validate.crosscheck import report_labels

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("report", help="a crosscheck_mujoco.py JSON report")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="TrialConfig / SimConfig fields")
    p.add_argument("--design", choices=["flat", "designed"], default="flat",
                   help="which fingers to replay ('designed' needs a report made with --run)")
    p.add_argument("--mujoco-geometry", action="store_true",
                   help="replay each object with MuJoCo's geometry of it (hull or union of convex parts)")
    args = p.parse_args(argv)
    path = Path(args.report)
    if not path.is_file():
        p.error(f"report {path} does not exist")
    rep = json.loads(path.read_text())
    try:
        over = parse_overrides(args.overrides)
    except ValueError as e:
        p.error(str(e))
    quiet_warp()
    from wgripper.validate.mujoco_ref import DT

    mujoco_dt = report_mujoco_dt(rep)
    if mujoco_dt is not None and abs(float(mujoco_dt) - DT) > 1e-12:
        print(f"warning: {path}'s MuJoCo labels were made at dt {float(mujoco_dt):g} s, the reference now steps at "
              f"{DT:g} s (docs/protocol.md, 'Validation'); relabel it with scripts/reference_convergence.py "
              f"--write-reports", file=sys.stderr)
    try:
        objs, preset, trials, scenario, u, space = report_inputs(rep, args.design, over, args.mujoco_geometry)
        mg, ms = report_labels(rep, args.design, "mujoco")
    except ValueError as e:
        p.error(f"{path}: {e}")
    res = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=scenario, design_space=space)
    g, s = res.grasp[0], res.shake[0]
    pen = res.hold_penetration[0][g]
    print(json.dumps({
        "report": str(path), "design": args.design, "overrides": over, "mujoco_geometry": args.mujoco_geometry,
        "mujoco_dt": mujoco_dt,
        "wgripper": {"grasp": float(g.mean()), "shake": float(s.mean())},
        "mujoco": {"grasp": float(mg.mean()), "shake": float(ms.mean())},
        "agreement": {"grasp": float((g == mg).mean()), "shake": float((s == ms).mean())},
        "nonfinite": int(res.nonfinite.sum()),
        "hold_penetration_p95_mm": float(np.percentile(pen, 95) * 1000) if pen.size else None,
    }, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
