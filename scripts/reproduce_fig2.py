"""The paper's Figure 2: neutral vs ES vs CL (curriculum) success on every built-in dataset.

    python scripts/reproduce_fig2.py --budget default --out runs/fig2

Each (dataset, method) is a full design run in OUT/<dataset>-<method>; finished runs are reused and
interrupted ones resumed, so the script can be stopped and restarted. Writes OUT/fig2.json, OUT/fig2.md
(the table) and OUT/fig2.png (grouped bars with 95% intervals). All success figures are held-out: test
objects, new seeds, d = D, 8 trials per object (the runs' own evaluation).

    python scripts/reproduce_fig2.py --budget default --out runs/fig2 --eval-trials 64

re-evaluates every finished run's best design against neutral with 64 new trials per test object
(``RUN/heldout_t64.json``, reused when present) and tabulates those instead; the search is not rerun.
The table also gives the paired gain (designed - neutral on the same trials) with its 95% interval.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    from wgripper.objects.datasets import BUILTIN
    from wgripper.search.curriculum import CurriculumConfig
    from wgripper.search.design_run import (
        BUDGETS, CHECKPOINT, SUMMARY, DesignRunConfig, reevaluate, run_design,
    )
    from wgripper.util import quiet_warp, write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--budget", default="default", choices=sorted(BUDGETS))
    p.add_argument("--out", default="runs/fig2")
    p.add_argument("--datasets", default=",".join(BUILTIN))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--eval-trials", type=int, default=0,
                   help="re-evaluate finished runs with this many new trials per test object (0 = the runs' own)")
    args = p.parse_args(argv)
    if args.eval_trials < 0:
        p.error(f"--eval-trials must be >= 0, got {args.eval_trials}")
    quiet_warp()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = {}
    for name in [d for d in args.datasets.split(",") if d]:
        row = {}
        for method, enabled in (("es", False), ("cl", True)):
            cfg = DesignRunConfig(dataset=name, seed=args.seed, workers=args.workers, search=BUDGETS[args.budget],
                                  curriculum=dataclasses.replace(CurriculumConfig(), enabled=enabled))
            run = out / f"{name}-{method}"
            t0 = time.time()
            if (run / SUMMARY).is_file():
                summary = json.loads((run / SUMMARY).read_text())
            else:
                summary = run_design(cfg, run, resume=(run / CHECKPOINT).is_file())
            search = summary
            if args.eval_trials:
                summary = {**reevaluate(run, args.eval_trials, workers=args.workers),
                           "wall_s": search["wall_s"], "simulated_trials": search["simulated_trials"]}
            print(f"{name}-{method}: {summary[method]['score']:.3f} vs neutral {summary['neutral']['score']:.3f} "
                  f"({time.time() - t0:.0f} s this call, {summary['wall_s']:.0f} s of search)", flush=True)
            row["neutral"] = summary["neutral"]
            row[method] = summary[method]
            row[f"{method}_wall_s"] = summary["wall_s"]
            row[f"{method}_trials"] = summary["simulated_trials"]
            row[f"{method}_gain"] = summary.get("gain")
            row["trials_per_object"] = summary["trials_per_object"]
        rows[name] = row
    write_json(out / "fig2.json", {"budget": args.budget, "seed": args.seed, "eval_trials": args.eval_trials or None,
                                    "datasets": rows})
    (out / "fig2.md").write_text(_table(rows, args.budget))
    _plot(rows, out / "fig2.png")
    print((out / "fig2.md").read_text())
    return 0


def _fmt(r: dict) -> str:
    return f"{r['score']:.3f} [{r['score_ci'][0]:.3f}, {r['score_ci'][1]:.3f}]"


def _gain(g: dict | None) -> str:
    return "" if not g else f"{g['score']:+.3f} [{g['score_ci'][0]:+.3f}, {g['score_ci'][1]:+.3f}]"


def _table(rows: dict, budget: str) -> str:
    trials = sorted({r["trials_per_object"] for r in rows.values()})
    lines = [f"Held-out success (score = (grasp + shake) / 2, 95% CI), budget `{budget}`, "
             f"{'/'.join(map(str, trials))} trials per test object", "",
             "| dataset | neutral | ES | CL | ES - neutral (paired) | CL - neutral (paired) | CL - ES "
             "| ES wall s | CL wall s |", "|---|---|---|---|---|---|---|---|---|"]
    gains, low_gains = [], []
    for name, r in rows.items():
        gain = max(r["es"]["score"], r["cl"]["score"]) - r["neutral"]["score"]
        gains.append(gain)
        if r["neutral"]["score"] < 0.85:
            low_gains.append(gain)
        lines.append(f"| {name} | {_fmt(r['neutral'])} | {_fmt(r['es'])} | {_fmt(r['cl'])} | {_gain(r.get('es_gain'))} "
                     f"| {_gain(r.get('cl_gain'))} | {r['cl']['score'] - r['es']['score']:+.3f} "
                     f"| {r['es_wall_s']:.0f} | {r['cl_wall_s']:.0f} |")
    ceiling = sum(1 - r["neutral"]["score"] for r in rows.values()) / len(rows)
    lines += ["", f"Mean improvement of the better designed fingers over neutral, all datasets: "
                  f"{sum(gains) / len(gains):+.3f} (the most possible, every dataset at 1.0: {ceiling:+.3f})"]
    if low_gains:
        lines.append(f"Mean improvement on the {len(low_gains)} datasets where neutral scores below 0.85: "
                     f"{sum(low_gains) / len(low_gains):+.3f}")
    lines.append("")
    return "\n".join(lines)


def _plot(rows: dict, path: Path) -> None:
    from wgripper.plots import score_bars

    names = list(rows)
    score_bars(path, names, [(label, [rows[n][m] for n in names])
                             for m, label in (("neutral", "neutral"), ("es", "ES"), ("cl", "CL (curriculum)"))],
               ylabel="held-out success", colours=["0.6", "tab:blue", "tab:orange"])


if __name__ == "__main__":
    sys.exit(main())
