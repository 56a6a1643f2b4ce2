"""Refinement figure: GEN-gradient and diff-sim-gradient refinement of CMA-ES designs, same simulator budget.

    python scripts/refine_report.py --model runs/gen/report2/gen \
        --runs runs/fig2/boxes-es runs/fig2/chairs-es runs/fig2/adversarial-es --budget 1200 --out runs/refine

For every run and gradient source, ``wgripper.refine.refine`` starts from the run's best design and
spends at most --budget simulator trials (checks, plus the diff-sim's own simulation); the result and
the start are then judged on the same held-out trials (test objects, fresh seed, d = D). Writes
OUT/refine.json, OUT/refine.md and OUT/refine.png (grouped bars with 95% intervals).
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime, timezone
from pathlib import Path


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
    args = p.parse_args(argv)
    quiet_warp()
    out = Path(args.out)
    rows = []
    for run in args.runs:
        info = RunInfo.from_run(run)
        for gradient in args.gradients.split(","):
            if gradient == "gen":
                objective = run_gen_objective(info, [load_model(args.model)[0]])
            else:
                objective = run_diffsim_objective(info, info.objects()[0].objects[:8], "lift", 400)
            cfg = RefineConfig(steps=args.steps, budget=args.budget, eval_trials=args.eval_trials, workers=args.workers)
            rep = refine(info, objective, cfg, out / f"{info.dataset}-{gradient}", progress=False)
            h = rep["held_out"]
            summary = json.loads((Path(run) / "summary.json").read_text())
            rows.append({"run": run, "dataset": info.dataset, "gradient": gradient, "start": h["start"],
                         "start_sim_trials": summary.get("simulated_trials"),
                         "refined": h["refined"], "paired_difference": h["paired_difference"],
                         "paired_difference_ci": h["paired_difference_ci"], "sim_trials": rep["sim_trials"],
                         "held_out_trials_per_design": rep["held_out_trials_per_design"], "last_iterate": h["last_iterate"],
                         "steps": rep["steps"], "stopped": rep["stopped"],
                         "distance": rep["distance"], "search_wall_s": rep["search_wall_s"],
                         "check": rep["check"]})
            print(json.dumps({k: rows[-1][k] for k in ("dataset", "gradient", "paired_difference", "sim_trials",
                                                         "steps", "stopped")}), flush=True)
    result = {"command": " ".join(["python", "scripts/refine_report.py"] + (argv if argv is not None else sys.argv[1:])),
              "date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "rows": rows}
    write_json(out / "refine.json", result)
    lines = ["| dataset | gradient | start (CMA-ES) | refined | paired difference | last iterate (unchecked) | "
             "CMA-ES trials | refinement trials | steps |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        s, f, ci, last = r["start"], r["refined"], r["paired_difference_ci"], r["last_iterate"]
        lines.append(f"| {r['dataset']} | {r['gradient']} | {s['score']:.3f} [{s['score_ci'][0]:.3f}, {s['score_ci'][1]:.3f}] | "
                     f"{f['score']:.3f} [{f['score_ci'][0]:.3f}, {f['score_ci'][1]:.3f}] | {r['paired_difference']:+.3f} "
                     f"[{ci[0]:+.3f}, {ci[1]:+.3f}] | {last['score']:.3f} [{last['score_ci'][0]:.3f}, {last['score_ci'][1]:.3f}] | {r['start_sim_trials']} | {r['sim_trials']} | {r['steps']} ({r['stopped']}) |")
    (out / "refine.md").write_text("\n".join(lines) + "\n")
    _plot(out / "refine.png", rows)
    return 0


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
