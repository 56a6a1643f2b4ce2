"""Does the reference's verdict hang on its own solver settings? A cross-check's trials in MuJoCo under others.

    python scripts/reference_settings.py runs/d2v33/xboxes-es-s0/crosscheck.json --fingers designed \\
        --objects xboxes/024,xboxes/049 --variants "dt=6.25e-5;impratio=100;noslip_iterations=20;field_tolerance=1e-4"

Where wgripper and MuJoCo disagree on a trial, the first question is whether MuJoCo's label is the
trial's or its settings'. For each fingers ('flat', 'designed') this replays the report's trials (its
objects, or only ``--objects``; the same scenario, ``replay_labels.report_inputs``) in wgripper with the
current code, in MuJoCo at the reference's settings, and in MuJoCo under every variant: a comma list of
KEY=VALUE of ``mujoco_ref.run_mujoco_trials``' ``dt``, ``impratio``, ``noslip_iterations`` (MuJoCo's
post-solve that removes its soft friction's slip) and ``field_tolerance`` (how closely the finger pieces
follow the design). Prints JSON per fingers: each replay's grasp and shake rate, its per-trial agreement
with the reference's settings and with wgripper, and how far the grasped objects slid down in the hand over the shake
(median, from the grasp test at t = 2.0 s to the end [mm]).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from replay_labels import report_inputs  # noqa: E402


def _agree(a, b) -> dict:
    """Per-trial agreement of two replays' (grasp, shake) label arrays."""
    return {"grasp": float((a[0] == b[0]).mean()), "shake": float((a[1] == b[1]).mean())}


def _sink_mm(times: np.ndarray, rel: np.ndarray, grasp: np.ndarray) -> float | None:
    """Median over grasped trials of how far the object sank in the hand from t = 2.0 s to the end [mm];
    rel: [n, O, T, 3] object position minus palm position."""
    i0 = int(np.argmin(np.abs(times - 2.0)))
    sink = (rel[i0, ..., 2] - rel[-1, ..., 2]) * 1e3
    return round(float(np.median(sink[grasp])), 1) if grasp.any() else None


def replay(rep: dict, fingers: str, objects: list[str] | None, variants: list[dict]) -> dict:
    from wgripper.sim.scenario import make_scenario
    from wgripper.sim.trials import run_trials
    from wgripper.validate.mujoco_ref import DT, object_geometry, run_mujoco_trials

    objs, preset, trials, scenario, u, space = report_inputs(rep, fingers)
    if objects:
        missing = sorted(set(objects) - {o.name for o in objs})
        if missing:
            raise ValueError(f"--objects {missing} are not among the report's objects")
        objs = [o for o in objs if o.name in objects]
        # Each object's trials are drawn from its own name (scenario.trial_rng): a subset keeps its trials.
        scenario = make_scenario(objs, trials, preset.trial, float(rep["difficulty"]), int(rep["seed"]))
    ours = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=scenario, design_space=space,
                      record_every=5)
    traj = ours.info["trajectory"]
    wg = {"grasp": float(ours.grasp.mean()), "shake": float(ours.shake.mean()),
          "sink_mm": _sink_mm(traj["time"], traj["body_q"][:, 0, ..., :3] - traj["hand"][:, 0], ours.grasp[0])}
    geometries = [object_geometry(o) for o in objs]
    control = space.to_control(u)
    warp = space.to_warp(u) if space.warped else None
    rows, ref = [], None
    for v in [{}] + variants:
        dt = v.get("dt", DT)
        r = run_mujoco_trials(objs, scenario, control, preset, geometries=geometries, warp=warp,
                              record_every=max(1, int(round(0.01 / dt))), **v)
        t = r.info["trajectory"]
        row = {"settings": v or "reference", "grasp": float(r.grasp.mean()), "shake": float(r.shake.mean()),
               "sink_mm": _sink_mm(t["time"], t["body_q"][..., :3] - t["hand"], r.grasp),
               "unstable_trials": int(r.unstable.sum())}
        row["agreement_with_wgripper"] = _agree((r.grasp, r.shake), (ours.grasp[0], ours.shake[0]))
        if ref is None:
            ref = r
        else:
            row["agreement_with_reference"] = _agree((r.grasp, r.shake), (ref.grasp, ref.shake))
        rows.append(row)
        print(f"{fingers} {row['settings']}: shake {row['shake']:.3f}", file=sys.stderr)
    return {"fingers": fingers, "objects": [o.name for o in objs], "trials": int(ours.grasp.size),
            "wgripper": wg, "mujoco": rows}


def main(argv: list[str] | None = None) -> int:
    from wgripper.util import quiet_warp

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("report", type=Path, help="a crosscheck_mujoco.py JSON report")
    p.add_argument("--fingers", default="flat,designed", help="comma list of flat, designed (default: %(default)s)")
    p.add_argument("--objects", default="", help="comma list of the report's object names (default: all)")
    p.add_argument("--variants", default="dt=0.000125;impratio=100;noslip_iterations=20;field_tolerance=0.0002",
                   help="semicolon list of variants, each a comma list of KEY=VALUE (default: %(default)s)")
    p.add_argument("--out", type=Path, default=None, help="also write the JSON to this file")
    a = p.parse_args(argv)
    if not a.report.is_file():
        p.error(f"{a.report}: no such report")
    fingers = [f for f in a.fingers.split(",") if f]
    if not fingers or set(fingers) - {"flat", "designed"}:
        p.error(f"--fingers must list flat and/or designed, got {a.fingers!r}")
    try:
        from wgripper.validate.mujoco_ref import parse_solver_variants

        variants = parse_solver_variants(a.variants)
        rep = json.loads(a.report.read_text())
        quiet_warp()
        rows = [replay(rep, f, [o for o in a.objects.split(",") if o] or None, variants) for f in fingers]
    except (ValueError, KeyError, json.JSONDecodeError) as exc:
        p.error(f"{a.report}: {exc}")
    out = {"command": "python scripts/reference_settings.py " + " ".join(argv if argv is not None else sys.argv[1:]),
           "report": str(a.report), "difficulty": rep["difficulty"], "rows": rows}
    text = json.dumps(out, indent=1)
    if a.out:
        from wgripper.util import atomic_write_text
        atomic_write_text(a.out, text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
