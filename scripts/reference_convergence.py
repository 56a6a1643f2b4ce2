"""Is the reference converged? A cross-check's trials in MuJoCo at several time steps, beside wgripper.

    python scripts/reference_convergence.py runs/d2v32/xboxes-es-s1/crosscheck.json --fingers flat,designed
    python scripts/reference_convergence.py REPORT [REPORT ...] --dt 0.002,0.0005,0.00025 --nudge 1e-4 --out FILE

A label that changes when MuJoCo's step is halved is a label of MuJoCo's integration, not of the
trial. For every report (``scripts/crosscheck_mujoco.py --run ...`` JSON) and fingers, this replays the
report's trials (same objects, scenario, design; ``replay_labels.report_inputs``) in MuJoCo at every
``--dt`` (the contact's solref time constant fixed, ``mujoco_ref.SOLREF_TIMECONST``, so each step
integrates the same contact model) and in wgripper with the current code, and prints JSON per row:

- each engine's grasp and shake rate, and the wgripper-minus-flat gain where both fingers are replayed;
- per-trial agreement of wgripper with MuJoCo at each dt, and of MuJoCo at each dt with MuJoCo at the
  finest dt (its convergence);
- with ``--nudge D``: MuJoCo at the finest dt again with every pose moved by D [m] and turned by
  0.1 degrees, and its agreement with itself (the trials' own sensitivity, the floor for the rest).

and the mean of each figure over the rows. Prints a progress line per replay on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from replay_labels import report_inputs  # noqa: E402


def _rates(grasp, shake) -> dict:
    return {"grasp": float(grasp.mean()), "shake": float(shake.mean())}


def _agree(a: tuple, b: tuple) -> dict:
    return {"grasp": float((a[0] == b[0]).mean()), "shake": float((a[1] == b[1]).mean())}


def row(rep: dict, fingers: str, dts: list[float], nudge: float, log) -> dict:
    """One (report, fingers) row: rates and agreements at every dt (module docstring)."""
    from wgripper.sim.trials import run_trials
    from wgripper.validate.mujoco_ref import nudge_scenario, object_geometry, run_mujoco_trials

    objs, preset, trials, scenario, u, space = report_inputs(rep, fingers)
    t0 = time.perf_counter()
    ours = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=scenario, design_space=space)
    wg = (ours.grasp[0], ours.shake[0])
    log(f"wgripper {time.perf_counter() - t0:.0f} s")
    geometries = [object_geometry(o) for o in objs]
    control = space.to_control(u)
    warp = space.to_warp(u) if space.warped else None
    mj = {}
    for dt in dts:
        t0 = time.perf_counter()
        r = run_mujoco_trials(objs, scenario, control, preset, geometries=geometries, dt=dt, warp=warp)
        mj[dt] = (r.grasp, r.shake, r.unstable)
        log(f"mujoco dt={dt:g} {time.perf_counter() - t0:.0f} s")
    fine = mj[min(dts)]
    out = {
        "report": rep.get("_path"), "run": rep.get("run"), "dataset": rep.get("dataset"), "fingers": fingers,
        "difficulty": float(rep["difficulty"]), "trials": int(wg[0].size), "objects": len(objs),
        "wgripper": _rates(*wg),
        "mujoco": {f"{dt:g}": {**_rates(*mj[dt][:2]), "unstable_trials": int(mj[dt][2].sum())} for dt in dts},
        "agreement_wgripper_mujoco": {f"{dt:g}": _agree(wg, mj[dt]) for dt in dts},
        "agreement_with_finest_dt": {f"{dt:g}": _agree(mj[dt], fine) for dt in dts if dt != min(dts)},
    }
    out["_finest_labels"] = (fine[0], fine[1])
    if nudge > 0:
        t0 = time.perf_counter()
        r = run_mujoco_trials(objs, nudge_scenario(scenario, nudge, 0.1, int(rep["seed"])), control, preset, warp=warp,
                              geometries=geometries, dt=min(dts))
        out["finest_dt_nudged_self_agreement"] = _agree((r.grasp, r.shake), fine)
        log(f"mujoco nudged {time.perf_counter() - t0:.0f} s")
    return out


def relabelled(rep: dict, labels: dict, dt: float) -> dict:
    """A copy of cross-check report ``rep`` whose MuJoCo labels are ``labels`` ({fingers: (grasp, shake)},
    arrays [objects, trials]) from a replay at time step ``dt``: ``replay_labels.py`` compares against it."""
    names = [o["name"] for o in rep["objects"]]
    index = {n: i for i, n in enumerate(names)}
    out = json.loads(json.dumps({k: v for k, v in rep.items() if k != "_path"}))
    for t in out["trials"]:
        for f, (grasp, shake) in labels.items():
            o, k = index[t["object"]], int(t["trial"])
            t[f]["mujoco"] = {"grasp": bool(grasp[o, k]), "shake": bool(shake[o, k])}
    out["relabelled"] = {"from": rep.get("_path"), "mujoco_dt": dt, "fingers": sorted(labels),
                         "by": "scripts/reference_convergence.py"}
    for stale in ("agreement", "success", "gain"):
        out.pop(stale, None)
    return out


def _mean(rows: list[dict], *keys) -> float | None:
    vals = []
    for r in rows:
        v = r
        for k in keys:
            v = v.get(k) if isinstance(v, dict) else None
        if v is not None:
            vals.append(v)
    return float(sum(vals) / len(vals)) if vals else None


def main(argv=None) -> int:
    from wgripper.util import quiet_warp, write_json
    from wgripper.validate.mujoco_ref import DT, SOLREF_TIMECONST

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("reports", nargs="+", type=Path, help="crosscheck_mujoco.py JSON reports")
    p.add_argument("--fingers", default="flat,designed", help="comma list of flat, designed (default: %(default)s)")
    p.add_argument("--dt", default=f"{DT:g},0.001,0.0005,0.00025",
                   help="comma list of MuJoCo time steps [s] (default: %(default)s)")
    p.add_argument("--nudge", type=float, default=0.0, help="also replay the finest dt with poses moved by this [m]")
    p.add_argument("--out", type=Path, default=None, help="also write the JSON to this file")
    p.add_argument("--write-reports", type=Path, default=None, metavar="DIR",
                   help="write each report again into DIR with MuJoCo's labels at the finest dt, for replay_labels.py")
    args = p.parse_args(argv)
    fingers = [f.strip() for f in args.fingers.split(",") if f.strip()]
    bad = [f for f in fingers if f not in ("flat", "designed")]
    if bad or not fingers:
        p.error(f"--fingers: expected a comma list of 'flat' and 'designed', got {args.fingers!r}")
    try:
        dts = sorted({float(x) for x in args.dt.split(",") if x.strip()}, reverse=True)
    except ValueError:
        p.error(f"--dt: expected a comma list of time steps in seconds, got {args.dt!r}")
    if not dts or not all(0.0 < dt <= SOLREF_TIMECONST / 2 for dt in dts):
        p.error(f"--dt: every step must be in (0, {SOLREF_TIMECONST / 2:g}] s, got {args.dt!r}")
    if args.nudge < 0:
        p.error(f"--nudge must be >= 0, got {args.nudge}")
    reports = []
    for path in args.reports:
        if not path.is_file():
            p.error(f"report {path} does not exist")
        rep = json.loads(path.read_text())
        if not isinstance(rep, dict) or "trials_per_object" not in rep or "objects" not in rep:
            p.error(f"{path}: not a crosscheck_mujoco.py report (no 'objects' / 'trials_per_object')")
        if "designed" in fingers and "run" not in rep:
            p.error(f"{path}: designed fingers need a report made with --run")
        rep["_path"] = str(path)
        reports.append(rep)
    quiet_warp()
    rows = []
    total = len(reports) * len(fingers)
    for rep in reports:
        labels = {}
        for f in fingers:
            tag = f"[{len(rows) + 1}/{total}] {rep['_path']} {f}"
            try:
                rows.append(row(rep, f, dts, args.nudge, lambda msg: print(f"{tag}: {msg}", file=sys.stderr, flush=True)))
            except ValueError as e:
                p.error(f"{rep['_path']}: {e}")
            labels[f] = rows[-1].pop("_finest_labels")
        if args.write_reports:
            name = rep["_path"].replace("/", "_").removesuffix(".json") + f"_dt{min(dts):g}.json"
            write_json(args.write_reports / name, relabelled(rep, labels, min(dts)))
    keys = [f"{dt:g}" for dt in dts]
    summary = {
        "rows": len(rows),
        "wgripper_shake": _mean(rows, "wgripper", "shake"),
        "mujoco_shake": {k: _mean(rows, "mujoco", k, "shake") for k in keys},
        "agreement_wgripper_mujoco_shake": {k: _mean(rows, "agreement_wgripper_mujoco", k, "shake") for k in keys},
        "agreement_wgripper_mujoco_grasp": {k: _mean(rows, "agreement_wgripper_mujoco", k, "grasp") for k in keys},
        "agreement_with_finest_dt_shake": {k: _mean(rows, "agreement_with_finest_dt", k, "shake") for k in keys[:-1]},
        "finest_dt_nudged_self_agreement_shake": _mean(rows, "finest_dt_nudged_self_agreement", "shake"),
    }
    out = {"command": " ".join(["python", "scripts/reference_convergence.py"] + (argv if argv is not None else sys.argv[1:])),
           "solref_timeconst": SOLREF_TIMECONST, "dts": dts, "summary": summary, "rows": rows}
    if args.out:
        write_json(args.out, out)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
