"""A second reference engine: a cross-check's trials replayed in Bullet beside wgripper and MuJoCo.

    python scripts/second_opinion.py docs/results/v3/refstep/labels/*.json --fingers flat,designed \\
        --out runs/bullet

PROTOCOL v2 names pybullet as the second opinion. For each report and fingers ('flat', 'designed') this
replays the report's trials (its objects, or ``--max-objects`` of them after the first ``--skip-objects``,
each with its own trials) in wgripper with the current code and in Bullet (``wgripper.validate.bullet_ref``),
reads MuJoCo's labels from the report, and writes one JSON per (report, fingers) to ``--out``: each engine's
grasp and shake rate, per-trial agreement of every pair of engines, and with both fingers each engine's
paired designed-minus-flat gain with a 95% interval over objects. Rows already in ``--out`` are skipped
(``--force`` redoes them), so an interrupted sweep resumes. A last line of JSON summarises the rows: pooled
agreement per engine pair. ``--summary`` pools a folder's rows, with wgripper's agreement on the trials
where the two references agree (their consensus, ``crosscheck.consensus_agreement``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from replay_labels import report_inputs, report_mujoco_dt  # noqa: E402

ENGINES = ("wgripper", "mujoco", "bullet")


def _row_name(path: Path, fingers: str) -> str:
    return f"{path.parent.name}_{path.stem}_{fingers}.json"


def replay_row(rep: dict, fingers: str, max_objects: int | None, bullet_kw: dict, nudge: float = 0.0,
               skip_objects: int = 0) -> dict:
    from wgripper.sim.scenario import make_scenario
    from wgripper.sim.trials import run_trials
    from wgripper.validate.bullet_ref import run_bullet_trials
    from wgripper.validate.crosscheck import _agreement, report_labels
    from wgripper.validate.mujoco_ref import nudge_scenario, object_geometry

    objs, preset, trials, scenario, u, space = report_inputs(rep, fingers)
    mg, ms = report_labels(rep, fingers, "mujoco")
    if skip_objects or (max_objects is not None and max_objects < len(objs)):
        end = len(objs) if max_objects is None else skip_objects + max_objects
        if skip_objects >= len(objs):
            raise ValueError(f"--skip-objects {skip_objects} leaves none of the report's {len(objs)} objects")
        objs = objs[skip_objects:end]
        mg, ms = mg[skip_objects:end], ms[skip_objects:end]
        # Each object's trials are drawn from its own name (scenario.trial_rng): a subset keeps its trials.
        scenario = make_scenario(objs, trials, preset.trial, float(rep["difficulty"]), int(rep["seed"]))
    t0 = time.perf_counter()
    ours = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=scenario, design_space=space)
    wg_s = time.perf_counter() - t0
    control = space.to_control(u)
    warp = space.to_warp(u) if space.warped else None
    t0 = time.perf_counter()
    if nudge > 0:  # Bullet alone on moved poses: its agreement with itself (compare with a row made without)
        scenario = nudge_scenario(scenario, nudge, 0.1)
    bt = run_bullet_trials(objs, scenario, control, preset, geometries=[object_geometry(o) for o in objs], warp=warp,
                           **bullet_kw)
    labels = {"wgripper": (ours.grasp[0], ours.shake[0]), "mujoco": (mg, ms), "bullet": (bt.grasp, bt.shake)}
    agreement = {}
    for i, a in enumerate(ENGINES):
        for b in ENGINES[i + 1:]:
            agreement[f"{a}-{b}"] = _agreement(*labels[a], *labels[b], names=(a, b))
    pen = bt.hold_penetration[bt.grasp]
    return {
        "fingers": fingers, "objects": [o.name for o in objs], "trials_per_object": int(trials),
        "difficulty": float(rep["difficulty"]), "mujoco_dt": report_mujoco_dt(rep), "bullet_nudge_m": nudge,
        "rates": {e: {"grasp": float(g.mean()), "shake": float(s.mean())} for e, (g, s) in labels.items()},
        "agreement": agreement,
        "labels": {e: {"grasp": g.astype(int).tolist(), "shake": s.astype(int).tolist()}
                   for e, (g, s) in labels.items()},
        "bullet": {**bt.info, "hold_penetration_p95_mm": float(np.percentile(pen, 95) * 1e3) if pen.size else None},
        "time_s": {"wgripper": wg_s, "bullet": time.perf_counter() - t0},
    }


def gains(rows: dict) -> dict:
    """Paired designed-minus-flat gain per engine, with a 95% bootstrap interval over objects."""
    from wgripper.stats import paired_gains
    from wgripper.validate.crosscheck import trial_labels

    out = {}
    for e in ENGINES:
        lab = {k: trial_labels(*(np.array(rows[k]["labels"][e][x], bool) for x in ("grasp", "shake")))
               for k in ("flat", "designed")}
        g = paired_gains(lab["designed"], lab["flat"], keys=("score",))
        out[e] = {"score": g["score"], "score_ci": g["score_ci"]}
    return out


def _pool(rows: list[dict], key) -> dict:
    """Trial-weighted agreement per engine pair over ``rows`` (key(row) -> the row's agreement dict)."""
    n = [len(r["objects"]) * r["trials_per_object"] for r in rows]
    return {pair: {k: round(float(np.average([key(r)[pair][k] for r in rows], weights=n)), 4)
                   for k in ("grasp", "shake")}
            for pair in key(rows[0])}


def _consensus(rows: list[dict]) -> dict:
    """wgripper's agreement with the two references where they agree with each other, pooled over rows
    (``crosscheck.consensus_agreement``)."""
    from wgripper.validate.crosscheck import consensus_agreement

    return consensus_agreement(*({k: [r["labels"][e][k] for r in rows] for k in ("grasp", "shake")}
                                 for e in ENGINES))  # ours, then the two references


def summarise(folder: Path, against: Path | None = None) -> dict:
    """Pooled agreement of a folder's rows: all, by fingers, by difficulty, by (dataset, D, fingers); with
    ``against``, the per-trial agreement of this folder's Bullet labels with the same rows' Bullet labels
    there, on their common objects (a finer step, a nudge: Bullet's convergence and its agreement with
    itself)."""
    rows = {f.name: json.loads(f.read_text()) for f in sorted(folder.glob("*.json"))}
    if not rows:
        raise ValueError(f"{folder} holds no rows")
    every = list(rows.values())
    out = {"rows": len(rows), "trials": int(sum(len(r["objects"]) * r["trials_per_object"] for r in every)),
           "pooled": _pool(every, lambda r: r["agreement"]), "consensus": _consensus(every)}
    for name, sel in (("fingers", lambda r: r["fingers"]), ("difficulty", lambda r: str(r["difficulty"])),
                      ("set", lambda r: f"{r['objects'][0].split('/')[0]} D={r['difficulty']:g} {r['fingers']}")):
        groups = {}
        for r in every:
            groups.setdefault(sel(r), []).append(r)
        out[f"by_{name}"] = {g: {**_pool(rs, lambda r: r["agreement"]), "consensus": _consensus(rs)}
                             for g, rs in sorted(groups.items())}
    if against is not None:
        same, total = {"grasp": 0, "shake": 0}, 0
        for name, r in rows.items():
            file = against / name
            if not file.is_file():
                continue
            o = json.loads(file.read_text())
            n = min(len(r["objects"]), len(o["objects"]))
            if r["objects"][:n] != o["objects"][:n]:
                raise ValueError(f"{file} replays other objects than {folder / name}")
            for k in same:
                same[k] += int((np.array(r["labels"]["bullet"][k][:n]) == np.array(o["labels"]["bullet"][k][:n])).sum())
            total += n * r["trials_per_object"]
        out["bullet_against"] = {"folder": str(against), "trials": total,
                                 **{k: round(v / total, 4) if total else None for k, v in same.items()}}
    return out


def main(argv=None) -> int:
    from wgripper.util import atomic_write_text, quiet_warp
    from wgripper.validate.bullet_ref import DT, MARGIN, SOLVER_ITERATIONS

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("reports", nargs="*", help="crosscheck_mujoco.py JSON reports (MuJoCo labels at the reference step)")
    p.add_argument("--fingers", default="flat,designed", help="comma list of 'flat', 'designed'")
    p.add_argument("--max-objects", type=int, default=None, help="replay only each report's first N objects")
    p.add_argument("--skip-objects", type=int, default=0,
                   help="leave out each report's first N objects (with --max-objects: replay objects N+1..N+M)")
    p.add_argument("--dt", type=float, default=DT, help=f"Bullet's step [s] (default {DT:g})")
    p.add_argument("--iterations", type=int, default=SOLVER_ITERATIONS, help="Bullet solver iterations per step")
    p.add_argument("--margin", type=float, default=MARGIN, help="convex shapes' collision margin [m]")
    p.add_argument("--nudge", type=float, default=0.0,
                   help="replay Bullet with every pose moved by this much [m] and turned 0.1 degrees (self-agreement)")
    p.add_argument("--out", required=True, help="folder for one JSON per (report, fingers)")
    p.add_argument("--force", action="store_true", help="redo rows already in --out")
    p.add_argument("--summary", action="store_true", help="only summarise the rows already in --out")
    p.add_argument("--against", default=None, help="with --summary: a folder of the same rows to compare Bullet with")
    args = p.parse_args(argv)
    if args.summary:
        try:
            print(json.dumps(summarise(Path(args.out), Path(args.against) if args.against else None), indent=1))
        except ValueError as e:
            p.error(str(e))
        return 0
    if not args.reports:
        p.error("give reports to replay, or --summary")
    fingers = [f.strip() for f in args.fingers.split(",") if f.strip()]
    if not fingers or any(f not in ("flat", "designed") for f in fingers):
        p.error(f"--fingers must be a comma list of 'flat', 'designed', got {args.fingers!r}")
    if not args.nudge >= 0:
        p.error(f"--nudge must be >= 0 m, got {args.nudge}")
    if args.max_objects is not None and args.max_objects < 1:
        p.error(f"--max-objects must be >= 1, got {args.max_objects}")
    if args.skip_objects < 0:
        p.error(f"--skip-objects must be >= 0, got {args.skip_objects}")
    paths = [Path(r) for r in args.reports]
    for path in paths:
        if not path.is_file():
            p.error(f"report {path} does not exist")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    quiet_warp()
    kw = {"dt": args.dt, "solver_iterations": args.iterations, "margin": args.margin}
    done = []
    for path in paths:
        rep = json.loads(path.read_text())
        rows = {}
        for f in fingers:
            file = out / _row_name(path, f)
            if file.is_file() and not args.force:
                rows[f] = json.loads(file.read_text())
            else:
                try:
                    rows[f] = {"report": str(path), "settings": kw,
                               **replay_row(rep, f, args.max_objects, kw, args.nudge, args.skip_objects)}
                except ValueError as e:
                    p.error(f"{path}: {e}")
                atomic_write_text(file, json.dumps(rows[f], indent=1))
            r = rows[f]
            print(f"{path} {f}: shake " + " ".join(f"{e} {r['rates'][e]['shake']:.3f}" for e in ENGINES)
                  + "; agreement " + " ".join(f"{k} {v['shake']:.3f}" for k, v in r["agreement"].items()),
                  file=sys.stderr, flush=True)
            done.append(r)
        if len(rows) == 2:
            g = gains(rows)
            rows["designed"]["gain"] = g
            atomic_write_text(out / _row_name(path, "designed"), json.dumps(rows["designed"], indent=1))
    pooled = {}
    for pair in done[0]["agreement"]:
        n = [len(r["objects"]) * r["trials_per_object"] for r in done]
        pooled[pair] = {k: float(np.average([r["agreement"][pair][k] for r in done], weights=n))
                        for k in ("grasp", "shake")}
    print(json.dumps({"rows": len(done), "trials": int(sum(len(r["objects"]) * r["trials_per_object"] for r in done)),
                      "settings": kw, "pooled_agreement": pooled}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
