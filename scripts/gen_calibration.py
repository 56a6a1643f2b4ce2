"""How well the learned model's predictions of designs held up in `--method gen` runs: JSON on stdout.

    python scripts/gen_calibration.py runs/fig2i/*-gen-s*

For each run (``gen_search.json``, written by every `wgripper design --method gen` run) and each round of
proposals, the model's predicted gain of its checked proposals over flat fingers (the ensemble members'
mean prediction, minus the same for neutral that round) beside their simulated gain on the same training
trials (simulated score minus neutral's): the optimism is predicted minus simulated. Round 1 is the
shipped model as it comes; in later rounds it has been fitted to the earlier rounds' checks. The rank
correlation of predicted and simulated scores over a round's checked proposals says whether the model can
at least order them. Per dataset (the run's config), the same pooled over its runs, and the run's held-out
gain (summary.json) and MuJoCo gain (crosscheck.json) where present.
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path

import numpy as np


def _rank(v: np.ndarray) -> np.ndarray:
    order = np.argsort(v, kind="stable")
    r = np.empty(len(v))
    r[order] = np.arange(len(v))
    for x in np.unique(v):  # ties share their mean rank
        r[v == x] = r[v == x].mean()
    return r


def spearman(a, b) -> float | None:
    """Spearman's rank correlation (None for fewer than 3 points or a constant side)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return None
    return float(np.corrcoef(_rank(a), _rank(b))[0, 1])


def run_calibration(run: Path) -> dict:
    """One run's rounds: predicted and simulated gains of the checked proposals over neutral."""
    rec = json.loads((run / "gen_search.json").read_text())
    if "neutral_mean_prediction" not in rec["rounds"][0]:
        raise ValueError(f"{run}/gen_search.json predates the per-round neutral prediction; rerun the design")
    neutral_sim = next(c["simulated"] for c in rec["checked"] if c["design"] == "neutral")
    rounds = []
    for r, info in enumerate(rec["rounds"], start=1):
        chk = [c for c in rec["checked"] if c["round"] == r and c["design"] != "neutral"]
        pred = np.array([c["predicted_mean"] for c in chk]) - info["neutral_mean_prediction"]
        sim = np.array([c["simulated"] for c in chk]) - neutral_sim
        rounds.append({
            "round": r, "proposals": len(chk),
            "predicted_gain": float(pred.mean()), "simulated_gain": float(sim.mean()),
            "optimism": float((pred - sim).mean()), "best_simulated_gain": float(sim.max()),
            "rank_correlation": spearman(pred, sim),
            "pairs": [[float(p), float(s)] for p, s in zip(pred, sim)],
        })
    out = {"run": str(run), "chosen": rec["chosen"], "rounds": rounds}
    summary = run / "summary.json"
    if summary.is_file():
        out["heldout_gain"] = json.loads(summary.read_text())["gain"]["score"]
    cc = run / "crosscheck.json"
    if cc.is_file():
        out["mujoco_gain"] = json.loads(cc.read_text())["gain"]["mujoco"]["score"]
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path, help="run directories of --method gen runs")
    args = p.parse_args(argv)
    by_dataset: dict[str, list[dict]] = {}
    for run in args.runs:
        if not (run / "gen_search.json").is_file():
            p.error(f"{run}: no gen_search.json (expected the directory of a --method gen run)")
        dataset = tomllib.loads((run / "config.toml").read_text())["dataset"]
        by_dataset.setdefault(Path(dataset).name, []).append(run_calibration(run))
    report = {}
    for name, runs in by_dataset.items():
        pooled = []
        for r in range(len(runs[0]["rounds"])):
            pairs = np.array([pq for run in runs for pq in run["rounds"][r]["pairs"]])
            pooled.append({"round": r + 1, "proposals": len(pairs),
                           "predicted_gain": float(pairs[:, 0].mean()), "simulated_gain": float(pairs[:, 1].mean()),
                           "optimism": float((pairs[:, 0] - pairs[:, 1]).mean()),
                           "rank_correlation": spearman(pairs[:, 0], pairs[:, 1])})
        report[name] = {"runs": runs, "pooled": pooled}
    json.dump(report, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
