"""Ad-hoc (session 20): a variant's wgripper labels against the defaults' on the same three-engine rows, scored
on the references' consensus (the trials where MuJoCo and Bullet give the same shake label), with a 95%
interval that resamples objects.

    python docs/results/v3/s20/probes/paired.py BASE.jsonl VARIANT.jsonl [--dt 0.002] [--by-set]

BASE and VARIANT are ``s19/probes/wg_consensus.py`` outputs over the same rows (a row's labels are
[objects x trials], object-major). An object is one cluster wherever it appears (its dataset and name: flat
and designed rows, every seed's report of that dataset), so the interval counts objects, not trials.
"""
import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np


def load(path):
    return {r["row"]: r for r in map(json.loads, Path(path).read_text().splitlines()) if r}


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("base")
    p.add_argument("variant")
    p.add_argument("--dt", default="0.002")
    p.add_argument("--base-dt", default=None, help="the defaults' step (default: --dt)")
    p.add_argument("--by-set", action="store_true", help="also per (dataset, D, fingers)")
    p.add_argument("--draws", type=int, default=10000)
    a = p.parse_args()
    base, var = load(a.base), load(a.variant)
    rows = sorted(set(base) & set(var))
    if not rows:
        raise SystemExit(f"no rows in common between {a.base} and {a.variant}")
    # Per object cluster: [consensus trials, base right, variant right]
    clusters = defaultdict(lambda: np.zeros(3, int))
    sets = defaultdict(lambda: np.zeros(5, int))  # consensus, base right, variant right, fixed, broken
    for k in rows:
        row = json.loads(Path(k).read_text())
        rep = json.loads(Path(row["report"]).read_text())
        mj = np.array(row["labels"]["mujoco"]["shake"], bool)
        bt = np.array(row["labels"]["bullet"]["shake"], bool)
        n_obj = len(row["objects"])
        mj, bt = mj.reshape(n_obj, -1), bt.reshape(n_obj, -1)
        b = np.array(base[k]["dt"][a.base_dt or a.dt]["labels"], bool).reshape(n_obj, -1)
        v = np.array(var[k]["dt"][a.dt]["labels"], bool).reshape(n_obj, -1)
        cons = mj == bt
        key = (rep["dataset"], row["difficulty"], row["fingers"])
        for o, name in enumerate(row["objects"]):
            c = cons[o]
            br, vr = (b[o] == mj[o])[c], (v[o] == mj[o])[c]
            clusters[(rep["dataset"], name)] += [c.sum(), br.sum(), vr.sum()]
            sets[key] += [c.sum(), br.sum(), vr.sum(), (vr & ~br).sum(), (br & ~vr).sum()]
    arr = np.array(list(clusters.values()))
    n, bsum, vsum = arr.sum(0)
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(arr), size=(a.draws, len(arr)))
    s = arr[idx].sum(1)
    diff = (s[:, 2] - s[:, 1]) / s[:, 0]
    tot = np.array(list(sets.values())).sum(0)
    out = {"rows": len(rows), "objects": len(arr), "consensus_trials": int(n), "base": round(bsum / n, 4),
           "variant": round(vsum / n, 4), "difference": round((vsum - bsum) / n, 4),
           "ci95_over_objects": [round(float(x), 4) for x in np.percentile(diff, [2.5, 97.5])],
           "fixed": int(tot[3]), "broken": int(tot[4])}
    if a.by_set:
        out["by_set"] = {f"{d} D={D:g} {f}": {"consensus_trials": int(t[0]), "base": round(t[1] / t[0], 3),
                                             "variant": round(t[2] / t[0], 3), "fixed": int(t[3]), "broken": int(t[4])}
                         for (d, D, f), t in sorted(sets.items()) if t[0]}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
