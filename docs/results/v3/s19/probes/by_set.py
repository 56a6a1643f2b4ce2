"""Ad-hoc (session 19): a wg_consensus.py file's agreement with the references' consensus at one step, pooled and by
(dataset, D, fingers), with the directions of the disagreements.

    python docs/results/v3/s19/probes/by_set.py FILE.jsonl [DT]
"""
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

dt = sys.argv[2] if len(sys.argv) > 2 else "0.002"
g = defaultdict(lambda: np.zeros(4, int))
for line in Path(sys.argv[1]).read_text().splitlines():
    r = json.loads(line)
    row = json.loads(Path(r["row"]).read_text())
    mj, bt = (np.array(row["labels"][e]["shake"], bool).ravel() for e in ("mujoco", "bullet"))
    s = np.array(r["dt"][dt]["labels"], bool)
    c = mj == bt
    for key in ("all", f"all {r['fingers']}", f"{row['objects'][0].split('/')[0]} D={r['difficulty']:g} {r['fingers']}"):
        g[key] += [(s == mj)[c].sum(), c.sum(), (~s & mj & c).sum(), (s & ~mj & c).sum()]
print(Path(sys.argv[1]).stem, "dt", dt)
for k, (same, n, drops, holds) in sorted(g.items()):
    print(f"  {k:28s} consensus agreement {same / n:.3f} of {n}; wgripper drops what both hold {drops}, holds what both drop {holds}")
