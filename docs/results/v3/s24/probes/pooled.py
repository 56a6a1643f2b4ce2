"""Ad-hoc (session 24): NEXT_PLAN's rule 2, a candidate's agreement with the references' consensus against the
stored revision's, pooled over row sets of two kinds, with a 95% interval over objects (an object, by dataset
and name, is one cluster wherever it appears).

    python docs/results/v3/s24/probes/pooled.py --rows BASE.jsonl VARIANT.jsonl [--rows ...] [--relabel FILE.jsonl ...]

--rows: a pair of ``s19/probes/wg_consensus.py`` outputs (2 ms) over the same row files; --relabel: a
``relabel.py`` output (its variant against the labels its reports store).
"""
import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from relabel import stored


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--rows", nargs=2, action="append", default=[], metavar=("BASE", "VARIANT"))
    p.add_argument("--relabel", action="append", default=[])
    a = p.parse_args()
    clusters = defaultdict(lambda: np.zeros(3, int))  # consensus trials, base right, variant right
    parts = {}
    for base_path, var_path in a.rows:
        load = lambda f: {r["row"]: r for r in map(json.loads, Path(f).read_text().splitlines()) if r}  # noqa: E731
        base, var = load(base_path), load(var_path)
        tot = np.zeros(3, int)
        for k in sorted(set(base) & set(var)):
            row = json.loads(Path(k).read_text())
            rep = json.loads(Path(row["report"]).read_text())
            n = len(row["objects"])
            mj = np.array(row["labels"]["mujoco"]["shake"], bool).reshape(n, -1)
            bt = np.array(row["labels"]["bullet"]["shake"], bool).reshape(n, -1)
            b = np.array(base[k]["dt"]["0.002"]["labels"], bool).reshape(n, -1)
            v = np.array(var[k]["dt"]["0.002"]["labels"], bool).reshape(n, -1)
            for o, name in enumerate(row["objects"]):
                c = mj[o] == bt[o]
                x = np.array([c.sum(), (b[o] == mj[o])[c].sum(), (v[o] == mj[o])[c].sum()])
                clusters[(rep["dataset"], name)] += x
                tot += x
        parts[f"{base_path} -> {var_path}"] = tot
    for path in a.relabel:
        tot = np.zeros(3, int)
        for row in map(json.loads, Path(path).read_text().splitlines()):
            rep = json.loads(Path(row["report"]).read_text())
            f = row["fingers"]
            b, v = stored(rep, f, "wgripper"), np.array(row["variant"], bool)
            mj, bt = stored(rep, f, "mujoco"), stored(rep, f, "bullet")
            for o, name in enumerate(row["objects"]):
                c = mj[o] == bt[o]
                x = np.array([c.sum(), (b[o] == mj[o])[c].sum(), (v[o] == mj[o])[c].sum()])
                clusters[(rep["dataset"], name)] += x
                tot += x
        parts[path] = tot
    arr = np.array(list(clusters.values()))
    n, bs, vs = arr.sum(0)
    s = arr[np.random.default_rng(0).integers(0, len(arr), size=(10000, len(arr)))].sum(1)
    print(json.dumps({
        "parts": {k: {"consensus_trials": int(t[0]), "base": round(t[1] / t[0], 4), "variant": round(t[2] / t[0], 4)}
                  for k, t in parts.items()},
        "objects": len(arr), "consensus_trials": int(n), "base": round(bs / n, 4), "variant": round(vs / n, 4),
        "difference": round((vs - bs) / n, 4),
        "ci95_over_objects": [round(float(x), 4) for x in np.percentile((s[:, 2] - s[:, 1]) / s[:, 0], [2.5, 97.5])],
    }, indent=1))


if __name__ == "__main__":
    main()
