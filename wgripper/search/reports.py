"""Reports on finished design runs, for ``scripts/gen_calibration.py`` and ``scripts/compare_methods.py``.

- ``gen_calibration``: how the learned model's predictions of the designs a ``--method gen`` run checked
  held up in the simulator (``gen_search.json``): per round, the predicted gain over flat fingers (the
  members' mean prediction minus theirs for neutral that round) beside the simulated gain on the same
  training trials, their difference (optimism) and rank correlation.
- ``compare_designs``: two runs' designs on the same replayed held-out trials (their ``crosscheck.json``),
  in wgripper and MuJoCo: the paired difference of designed scores with a bootstrap over test objects.
- ``curriculum_summary``: where a run's curriculum spent its generations (at and below D, d's quartiles,
  the target's path) and at what shake its incumbent was crowned, for ``scripts/curriculum_report.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

ENGINES = ("wgripper", "mujoco")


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


def gen_calibration(run: Path) -> dict:
    """One gen run's rounds: predicted and simulated gains of the checked proposals over neutral, their
    mean difference ('optimism'), the best simulated gain and the rank correlation; and the run's held-out
    gain (summary.json) and MuJoCo gain (crosscheck.json) where present."""
    run = Path(run)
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
    if (run / "summary.json").is_file():
        out["heldout_gain"] = json.loads((run / "summary.json").read_text())["gain"]["score"]
    if (run / "crosscheck.json").is_file():
        out["mujoco_gain"] = json.loads((run / "crosscheck.json").read_text())["gain"]["mujoco"]["score"]
    return out


def pooled_calibration(runs: list[dict]) -> list[dict]:
    """Per round, ``gen_calibration``'s figures over the proposals of several runs together."""
    pooled = []
    for r in range(len(runs[0]["rounds"])):
        pairs = np.array([pq for run in runs for pq in run["rounds"][r]["pairs"]])
        pooled.append({"round": r + 1, "proposals": len(pairs),
                       "predicted_gain": float(pairs[:, 0].mean()), "simulated_gain": float(pairs[:, 1].mean()),
                       "optimism": float((pairs[:, 0] - pairs[:, 1]).mean()),
                       "rank_correlation": spearman(pairs[:, 0], pairs[:, 1])})
    return pooled


def designed_scores(report: dict) -> tuple[list[str], dict[str, np.ndarray]]:
    """(object names, {engine: designed score (grasp + shake) / 2 [objects, trials]}) of a cross-check report."""
    from ..validate.crosscheck import report_labels, trial_labels

    names = [o["name"] for o in report["objects"]]
    return names, {e: trial_labels(*report_labels(report, "designed", e))["score"] for e in ENGINES}


def _paired(a: np.ndarray, b: np.ndarray, seed: int = 0) -> dict:
    from ..stats import bootstrap_over_objects

    m, lo, hi = bootstrap_over_objects((a - b)[None], seed=seed)
    return {"difference": float(m[0]), "ci": [float(lo[0]), float(hi[0])]}


def compare_designs(pairs: dict[int, tuple[dict, dict]]) -> dict:
    """Method A's designs against method B's: ``pairs`` maps a seed to (A's, B's) cross-check reports,
    which must replay the same trials (seed, trials per object, test objects). Per seed, each engine's
    designed score of A and B and their paired difference; and all seeds together, each object's trials
    of every seed pooled and resampled by object. A ValueError names a pair replayed on other trials."""
    per_seed, pooled, names0 = {}, {e: ([], []) for e in ENGINES}, None
    for seed, (ra, rb) in pairs.items():
        if ra["seed"] != rb["seed"] or ra["trials_per_object"] != rb["trials_per_object"]:
            raise ValueError(f"seed {seed}: the two runs were replayed on different trials "
                             f"({ra.get('run')}, {rb.get('run')})")
        (na, sa), (nb, sb) = designed_scores(ra), designed_scores(rb)
        if na != nb or (names0 is not None and na != names0):
            raise ValueError(f"seed {seed}: the runs' test objects differ")
        names0 = na
        per_seed[seed] = {e: {"a": float(sa[e].mean()), "b": float(sb[e].mean()), **_paired(sa[e], sb[e], seed)}
                          for e in ENGINES}
        for e in ENGINES:
            pooled[e][0].append(sa[e])
            pooled[e][1].append(sb[e])
    return {
        "objects": len(names0), "per_seed": per_seed,
        "all_seeds": {e: _paired(np.concatenate(pooled[e][0], 1), np.concatenate(pooled[e][1], 1)) for e in ENGINES},
        "interval": "95% bootstrap over test objects, trials (and, pooled, seeds) nested",
    }


def curriculum_summary(run: Path) -> dict:
    """Where a run's curriculum spent its generations and at what shake its incumbent was crowned
    (``scripts/curriculum_report.py`` documents the fields)."""
    from ..gripper.io import BEST_DESIGN
    from .design_run import CONFIG, GENERATIONS, SUMMARY, DesignRunConfig, logged_incumbent

    run = Path(run)
    for name in (CONFIG, GENERATIONS):
        if not (run / name).is_file():
            raise FileNotFoundError(f"{run}: no {name}; expected a design run directory")
    cur = DesignRunConfig.from_toml(run / CONFIG).curriculum  # a run's record from before a field reads as it ran
    D = cur.target
    rows = [json.loads(line) for line in (run / GENERATIONS).read_text().splitlines() if line.strip()]
    if not rows:
        raise ValueError(f"{run / GENERATIONS}: no generations")
    d = np.array([r["d"] for r in rows])
    p = np.array([r["p"] for r in rows])
    at = d >= D - 1e-9
    first = int(np.argmax(at)) if at.any() else None
    judged = [r.get("incumbent_at", r["d"]) for r in rows]
    out = {
        "run": str(run), "method": "cl" if cur.enabled else "es", "D": D,
        "p_patience": cur.p_patience, "generations": len(rows),
        "first_at_D": None if first is None else rows[first]["generation"],
        "at_D": int(at.sum()), "below_D": int((~at).sum()),
        "below_D_after_first": 0 if first is None else int((~at[first:]).sum()),
        "d_below": [round(float(q), 3) for q in np.quantile(d[~at], [0.25, 0.5, 0.75])] if (~at).any() else None,
        "p_max": float(p.max()), "p_final": float(rows[-1]["next_p"]),
        "p_lowered": int(sum(r["next_p"] < r["p"] - 1e-12 for r in rows)),
        "incumbent_at": {"d": int(sum(j < D - 1e-9 for j in judged)), "D": int(sum(j >= D - 1e-9 for j in judged))},
        "simulated_trials": int(sum(r["trials"] for r in rows)),
    }
    if (run / BEST_DESIGN).is_file():
        out["selected"] = json.loads((run / BEST_DESIGN).read_text()).get("selected")
    logs = sorted((run / "trials").glob("gen_*.npz"))
    if len(logs) == len(rows):
        inc = [logged_incumbent(path) for path in logs]
        changed = [not np.array_equal(a, b) for a, b in zip(inc, inc[1:])]
        # generation g + 1 starts with a new incumbent iff generation g's challenge crowned the mean
        out["incumbent_changes"] = int(sum(changed))
        out["incumbent_changes_below_D"] = int(sum(c and not a for c, a in zip(changed, at[:-1])))
    if (run / SUMMARY).is_file():
        s = json.loads((run / SUMMARY).read_text())
        m = s["method"]
        out["heldout"] = {"neutral": s["neutral"]["score"], "design": s[m]["score"], "gain": s["gain"]["score"],
                          "gain_ci": s["gain"]["score_ci"], "wall_s": s.get("wall_s")}
    return out
