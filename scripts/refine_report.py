"""Refinement figure: GEN-gradient and diff-sim-gradient refinement of CMA-ES designs, same simulator budget.

    python scripts/refine_report.py --model assets/gen/gen \
        --runs runs/fig2c/boxes-es-s0 runs/fig2c/boxes-es-s1 ... --budget 1200 --out runs/refine

For every run and gradient source, ``wgripper.refine.refine`` starts from the run's best design and
spends at most --budget simulator trials (checks, plus the diff-sim's own simulation); the result and
the start are then judged on the same held-out trials (test objects, fresh seed, d = D), with 95%
intervals over test objects (trials nested). Runs of one dataset with different search seeds are the
seeds of the table: OUT/refine.md gives each run's row, then per dataset and gradient the mean over
seeds and the per-seed values. Writes OUT/refine.json, OUT/refine.md and OUT/refine.png (grouped bars
with 95% intervals; the first seed of each dataset). Each refinement's own folder is OUT/RUNNAME-GRADIENT.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from datetime import datetime, timezone
from pathlib import Path

from tqdm import tqdm


def main(argv=None) -> int:
    from wgripper.learn.train import load_model
    from wgripper.refine.objectives import run_diffsim_objective, run_gen_objective
    from wgripper.refine.refine import RefineConfig, RunInfo, refine
    from wgripper.util import quiet_warp, write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", required=True)
    p.add_argument("--runs", nargs="+", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--budget", type=int, default=1200)
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--eval-trials", type=int, default=16)
    p.add_argument("--gradients", default="gen,diffsim")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--mujoco", action="store_true",
                   help="replay each refined design that left its start, and its start, on the run's held-out "
                        "cross-check trials in MuJoCo too (needs the 'validate' extra)")
    p.add_argument("--mujoco-trials", type=int, default=8, help="cross-check trials per test object")
    args = p.parse_args(argv)
    quiet_warp()
    out = Path(args.out)
    rows = []
    model = None  # loaded on the first GEN refinement that is not finished yet
    jobs = [(run, gradient) for run in args.runs for gradient in args.gradients.split(",")]
    for run, gradient in tqdm(jobs, desc="refinements"):
        info = RunInfo.from_run(run)
        cfg = RefineConfig(steps=args.steps, budget=args.budget, eval_trials=args.eval_trials, workers=args.workers)
        folder = out / f"{Path(run).name}-{gradient}"
        rep = finished(folder, run, gradient, json.loads(json.dumps(asdict(cfg))), args.model)
        if rep is None:  # not refined yet under these settings (an interrupted report resumes here)
            if gradient == "gen":
                model = model or load_model(args.model)[0]
                objective = run_gen_objective(info, [model])
            else:
                objective = run_diffsim_objective(info, info.objects()[0].objects[:8], "lift", 400)
            rep = refine(info, objective, cfg, folder, progress=False)
            write_json(folder / "model.json", {"model": str(args.model)})
            (folder / "crosscheck.json").unlink(missing_ok=True)  # a replay of an earlier refined design
        h = rep["held_out"]
        summary = json.loads((Path(run) / "summary.json").read_text())
        rows.append({"run": run, "dataset": info.dataset, "seed": info.seed, "gradient": gradient, "start": h["start"],
                     "start_sim_trials": summary.get("simulated_trials"),
                     "refined": h["refined"], "paired_difference": h["paired_difference"],
                     "paired_difference_ci": h["paired_difference_ci"], "sim_trials": rep["sim_trials"],
                     "last_iterate_difference": h["last_iterate_difference"],
                     "last_iterate_difference_ci": h["last_iterate_difference_ci"],
                     "held_out_trials_per_design": rep["held_out_trials_per_design"], "last_iterate": h["last_iterate"],
                     "steps": rep["steps"], "stopped": rep["stopped"],
                     "distance": rep["distance"], "search_wall_s": rep["search_wall_s"],
                     "check": rep["check"]})
        print(json.dumps({k: rows[-1][k] for k in ("dataset", "gradient", "paired_difference", "sim_trials",
                                                     "steps", "stopped")}), flush=True)
    result = {"command": " ".join(["python", "scripts/refine_report.py"] + (argv if argv is not None else sys.argv[1:])),
              "date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "interval": h["interval"],
              "rows": rows, "over_seeds": over_seeds(rows)}
    if args.mujoco:
        result["mujoco"] = in_mujoco(rows, out, args.mujoco_trials)
    write_json(out / "refine.json", result)
    (out / "refine.md").write_text(table(result))
    _plot(out / "refine.png", rows)
    return 0


def finished(folder: Path, run: str, gradient: str, cfg: dict, model: str) -> dict | None:
    """The refinement report already in ``folder`` if it was made from ``run`` with ``gradient``, these
    settings and (for the GEN) this model; else None."""
    try:
        rep = json.loads((folder / "refine.json").read_text())
        used = json.loads((folder / "model.json").read_text())["model"]
    except (OSError, ValueError, KeyError):
        return None
    same = rep.get("run") == str(run) and rep.get("objective") == gradient and rep.get("config") == cfg
    return rep if same and (gradient != "gen" or used == str(model)) else None


def in_mujoco(rows: list[dict], out: Path, trials: int) -> list[dict]:
    """Refined minus start in both engines on the run's held-out cross-check trials, per dataset and
    gradient over seeds (``compare_designs``), for the datasets and gradients where some seed left its
    start design (elsewhere every difference is exactly 0 and nothing is replayed). A seed that kept its
    start differs from it by exactly 0 there too; each replay is kept in OUT and reused."""
    from wgripper.search.reports import compare_designs
    from wgripper.util import write_json
    from wgripper.validate.crosscheck import crosscheck_run

    def replay(path: Path, run: str, design: Path | None) -> dict:
        try:
            rep = json.loads(path.read_text())
            if rep["run"] == run and rep["trials_per_object"] == trials:
                return rep
        except (OSError, ValueError, KeyError):
            pass
        rep = crosscheck_run(run, trials, design=design)
        write_json(path, rep)
        return rep

    groups = {(r["dataset"], r["gradient"]) for r in rows if r["distance"] > 0}
    pairs: dict[tuple, dict] = {}
    for r in tqdm([r for r in rows if (r["dataset"], r["gradient"]) in groups], desc="MuJoCo replays"):
        folder = out / f"{Path(r['run']).name}-{r['gradient']}"
        start = replay(out / f"{Path(r['run']).name}-start-crosscheck.json", r["run"], None)
        refined = replay(folder / "crosscheck.json", r["run"], folder / "refined_design.json") if r["distance"] > 0 else start
        pairs.setdefault((r["dataset"], r["gradient"]), {})[r["seed"]] = (refined, start)
    return [{"dataset": ds, "gradient": g, **compare_designs(p)} for (ds, g), p in pairs.items()]


def over_seeds(rows: list[dict]) -> list[dict]:
    """Per dataset and gradient: the paired held-out differences (refined - start, last iterate - start)
    of every seed, their mean and range, how many seeds moved off their start design, and how many seeds'
    intervals exclude zero either way."""
    out = []
    for key in dict.fromkeys((r["dataset"], r["gradient"]) for r in rows):
        rs = [r for r in rows if (r["dataset"], r["gradient"]) == key]
        entry = {"dataset": key[0], "gradient": key[1], "seeds": [r["seed"] for r in rs],
                 "moved": sum(r["distance"] > 0 for r in rs)}
        for name in ("paired_difference", "last_iterate_difference"):
            vals = [r[name] for r in rs]
            cis = [r[f"{name}_ci"] for r in rs]
            entry[name] = {"per_seed": vals, "mean": float(sum(vals) / len(vals)), "min": min(vals), "max": max(vals),
                           "ci_above_0": sum(c[0] > 0 for c in cis), "ci_below_0": sum(c[1] < 0 for c in cis)}
        out.append(entry)
    return out


def table(result: dict) -> str:
    """OUT/refine.md: a row per run, then the seeds summarised per dataset and gradient."""
    def cell(t: dict) -> str:
        return f"{t['score']:.3f} [{t['score_ci'][0]:.3f}, {t['score_ci'][1]:.3f}]"

    lines = [f"Held-out score, 95% intervals: {result['interval']}.", "",
             "| run | gradient | start (CMA-ES) | refined | refined - start | last iterate (unchecked) | "
             "last iterate - start | CMA-ES trials | refinement trials | steps |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        ci, lci = r["paired_difference_ci"], r["last_iterate_difference_ci"]
        lines.append(f"| {Path(r['run']).name} | {r['gradient']} | {cell(r['start'])} | {cell(r['refined'])} | "
                     f"{r['paired_difference']:+.3f} [{ci[0]:+.3f}, {ci[1]:+.3f}] | {cell(r['last_iterate'])} | "
                     f"{r['last_iterate_difference']:+.3f} [{lci[0]:+.3f}, {lci[1]:+.3f}] | {r['start_sim_trials']} | "
                     f"{r['sim_trials']} | {r['steps']} ({r['stopped']}) |")
    lines += ["", "Over seeds (mean [min, max]; per-seed values; seeds whose interval excludes 0, above / below):", "",
              "| dataset | gradient | seeds | moved off start | refined - start | last iterate - start |", "|---|---|---|---|---|---|"]
    for e in result["over_seeds"]:
        cells = []
        for name in ("paired_difference", "last_iterate_difference"):
            v = e[name]
            cells.append(f"{v['mean']:+.3f} [{v['min']:+.3f}, {v['max']:+.3f}] ({', '.join(f'{x:+.3f}' for x in v['per_seed'])}; "
                         f"{v['ci_above_0']} / {v['ci_below_0']})")
        lines.append(f"| {e['dataset']} | {e['gradient']} | {len(e['seeds'])} | {e['moved']} | {cells[0]} | {cells[1]} |")
    if result.get("mujoco"):
        lines += ["", "Refined - start on the runs' held-out cross-check trials, both engines (per seed; seeds pooled, "
                  "95% over objects):", "", "| dataset | gradient | wgripper per seed | wgripper pooled | MuJoCo per seed | "
                  "MuJoCo pooled |", "|---|---|---|---|---|---|"]
        for m in result["mujoco"]:
            cells = []
            for e in ("wgripper", "mujoco"):
                per = ", ".join(f"{m['per_seed'][s][e]['difference']:+.3f}" for s in m["per_seed"])
                a = m["all_seeds"][e]
                cells += [per, f"{a['difference']:+.3f} [{a['ci'][0]:+.3f}, {a['ci'][1]:+.3f}]"]
            lines.append(f"| {m['dataset']} | {m['gradient']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _plot(path: Path, rows: list[dict]) -> None:
    from wgripper.plots import score_bars

    datasets = list(dict.fromkeys(r["dataset"] for r in rows))
    grads = list(dict.fromkeys(r["gradient"] for r in rows))

    def table(ds, g):
        r = next(r for r in rows if r["dataset"] == ds and (g is None or r["gradient"] == g))
        return r["start"] if g is None else r["refined"]

    series = [("CMA-ES start", None)] + [(f"refined ({g})", g) for g in grads]
    score_bars(path, datasets, [(label, [table(ds, g) for ds in datasets]) for label, g in series], ylim=(0.5, 1.02))


if __name__ == "__main__":
    sys.exit(main())
