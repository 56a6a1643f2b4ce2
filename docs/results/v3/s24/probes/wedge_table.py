"""Ad-hoc (session 24): ``wedge.py``'s rows summarised: over the trials that wgripper and MuJoCo both grasp, by their
shake labels (wgripper / MuJoCo), the median over trials of each engine's wedge, the force-weighted vertical
share of the two fingers' normal forces (sum f_n n_z / sum f_n), and of its edge share.

    python docs/results/v3/s24/probes/wedge_table.py ROWS.jsonl [...]
"""
import json
import sys

import numpy as np

rows = [json.loads(line) for p in sys.argv[1:] for line in open(p)]


def wedge(fingers):
    fn = sum(f["fn"] for f in fingers)
    return (sum(f["fn"] * f["nz"] for f in fingers) / fn, sum(f["fn"] * f["edge"] for f in fingers) / fn) if fn else (0, 0)


print(f"{len(rows)} trials; both grasped: {sum(r['grasp'][0] and r['grasp'][1] for r in rows)}")
print("shake wg/mj  n   wedge wg  wedge mj  (p25 mj)  edge wg  edge mj   mj wedge < wg wedge - 0.05")
for lab in ((1, 1), (1, 0), (0, 1), (0, 0)):
    sel = [r for r in rows if r["grasp"][0] and r["grasp"][1] and tuple(r["shake"][:2]) == lab]
    if not sel:
        continue
    w = np.array([wedge(r["wg"]) for r in sel])
    m = np.array([wedge(r["mj"]) for r in sel])
    print(f"   {lab[0]}/{lab[1]}     {len(sel):3d}  {np.median(w[:, 0]):+.3f}    {np.median(m[:, 0]):+.3f}    "
          f"({np.percentile(m[:, 0], 25):+.3f})   {np.median(w[:, 1]):.2f}     {np.median(m[:, 1]):.2f}      "
          f"{np.mean(m[:, 0] < w[:, 0] - 0.05):.2f}")
