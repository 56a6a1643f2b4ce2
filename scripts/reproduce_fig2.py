"""The paper's Figure 2: neutral vs ES vs CL (curriculum) success on every built-in dataset.

    python scripts/reproduce_fig2.py --budget default --out runs/fig2

Each (dataset, method) is a full design run in OUT/<dataset>-<method>; finished runs are reused and
interrupted ones resumed, so the script can be stopped and restarted. Writes OUT/fig2.json, OUT/fig2.md
(the table) and OUT/fig2.png (grouped bars with 95% intervals). All success figures are held-out: test
objects, new seeds, d = D, 8 trials per object.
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
    from wgripper.search.design_run import BUDGETS, CHECKPOINT, SUMMARY, DesignRunConfig, run_design
    from wgripper.util import quiet_warp, write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--budget", default="default", choices=sorted(BUDGETS))
    p.add_argument("--out", default="runs/fig2")
    p.add_argument("--datasets", default=",".join(BUILTIN))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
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
            print(f"{name}-{method}: {summary[method]['score']:.3f} vs neutral {summary['neutral']['score']:.3f} "
                  f"({time.time() - t0:.0f} s this call, {summary['wall_s']:.0f} s of search)", flush=True)
            row["neutral"] = summary["neutral"]
            row[method] = summary[method]
            row[f"{method}_wall_s"] = summary["wall_s"]
            row[f"{method}_trials"] = summary["simulated_trials"]
        rows[name] = row
    write_json(out / "fig2.json", {"budget": args.budget, "seed": args.seed, "datasets": rows})
    (out / "fig2.md").write_text(_table(rows, args.budget))
    _plot(rows, out / "fig2.png")
    print((out / "fig2.md").read_text())
    return 0


def _fmt(r: dict) -> str:
    return f"{r['score']:.3f} [{r['score_ci'][0]:.3f}, {r['score_ci'][1]:.3f}]"


def _table(rows: dict, budget: str) -> str:
    lines = [f"Held-out success (score = (grasp + shake) / 2, 95% CI), budget `{budget}`", "",
             "| dataset | neutral | ES | CL | CL - ES | ES wall s | CL wall s |", "|---|---|---|---|---|---|---|"]
    gains = []
    for name, r in rows.items():
        best = max(r["es"]["score"], r["cl"]["score"])
        gains.append(best - r["neutral"]["score"])
        lines.append(f"| {name} | {_fmt(r['neutral'])} | {_fmt(r['es'])} | {_fmt(r['cl'])} | "
                     f"{r['cl']['score'] - r['es']['score']:+.3f} | {r['es_wall_s']:.0f} | {r['cl_wall_s']:.0f} |")
    lines += ["", f"Mean improvement of the better designed fingers over neutral: {sum(gains) / len(gains):+.3f}", ""]
    return "\n".join(lines)


def _plot(rows: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    names = list(rows)
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(names)), 3.6), dpi=120)
    for k, (m, colour) in enumerate((("neutral", "0.6"), ("es", "tab:blue"), ("cl", "tab:orange"))):
        s = np.array([rows[n][m]["score"] for n in names])
        lo = np.array([rows[n][m]["score_ci"][0] for n in names])
        hi = np.array([rows[n][m]["score_ci"][1] for n in names])
        ax.bar(x + (k - 1) * 0.27, s, 0.27, yerr=[s - lo, hi - s], capsize=2, color=colour,
               label={"neutral": "neutral", "es": "ES", "cl": "CL (curriculum)"}[m])
    ax.set_xticks(x)
    ax.set_xticklabels(names, fontsize=8)
    ax.set_ylabel("held-out success")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7, ncol=3, loc="lower right")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
