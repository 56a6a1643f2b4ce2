"""Ad-hoc (session 19): wgripper's agreement with the references' consensus (shake labels) by (dataset, D, fingers),
one column per (wg_consensus.py file, step), over the rows all columns share.

    python docs/results/v3/s19/probes/table.py FILE.jsonl:DT [FILE.jsonl:DT ...]
"""
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

cols = [a.rsplit(":", 1) for a in sys.argv[1:]]
data = [{r["row"]: r for r in map(json.loads, Path(f).read_text().splitlines())} for f, _ in cols]
rows = sorted(set.intersection(*(set(d) for d in data)))
cells = defaultdict(lambda: np.zeros((len(cols), 2), int))
for k in rows:
    row = json.loads(Path(k).read_text())
    mj, bt = (np.array(row["labels"][e]["shake"], bool).ravel() for e in ("mujoco", "bullet"))
    c = mj == bt
    d0 = data[0][k]
    keys = ("all", f"all {d0['fingers']}", f"{row['objects'][0].split('/')[0]} D={d0['difficulty']:g} {d0['fingers']}")
    for j, ((f, dt), d) in enumerate(zip(cols, data)):
        s = np.array(d[k]["dt"][dt]["labels"], bool)
        for key in keys:
            cells[key][j] += [(s == mj)[c].sum(), c.sum()]
print(f"{len(rows)} rows")
print("| set | consensus trials | " + " | ".join(f"{Path(f).stem} {dt}" for f, dt in cols) + " |")
print("|---|---|" + "---|" * len(cols))
for key, v in sorted(cells.items(), key=lambda kv: (not kv[0].startswith("all"), kv[0])):
    print(f"| {key} | {v[0, 1]} | " + " | ".join(f"{a / n:.3f}" for a, n in v) + " |")
