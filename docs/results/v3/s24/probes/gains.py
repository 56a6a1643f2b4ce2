"""Ad-hoc (session 24): the designed-minus-flat gain of ``relabel.py``'s wgripper labels (the candidate's), on the
same trials, beside the gains the reports store for wgripper (their revision's), MuJoCo and Bullet; score =
(grasp + shake) / 2, 95% intervals over objects (``wgripper.stats.paired_gains``, trials nested).

    python docs/results/v3/s24/probes/gains.py RELABEL.jsonl
"""
import json
import sys
from pathlib import Path

import numpy as np

from wgripper.stats import paired_gains

rows = {(r["report"], r["fingers"]): r for r in map(json.loads, Path(sys.argv[1]).read_text().splitlines()) if r}
out = {}
for report in sorted({k[0] for k in rows}):
    rep = json.loads(Path(report).read_text())
    labels = {}
    for f in ("flat", "designed"):
        g = np.array(rows[(report, f)]["variant_grasp"], float)
        s = np.array(rows[(report, f)]["variant"], float)
        labels[f] = {"grasp": g, "shake": s, "score": (g + s) / 2}
    gain = paired_gains(labels["designed"], labels["flat"])
    out[rep["dataset"]] = {
        "candidate": {k: round(v, 4) if isinstance(v, float) else [round(x, 4) for x in v] for k, v in gain.items()},
        "flat_score_candidate": round(float(labels["flat"]["score"].mean()), 4),
        "designed_score_candidate": round(float(labels["designed"]["score"].mean()), 4),
        "stored": {e: {"score": round(rep["gain"][e]["score"], 4), "score_ci": [round(x, 4) for x in rep["gain"][e]["score_ci"]]}
                   for e in ("wgripper", "mujoco", "bullet") if e in rep["gain"]},
        "overrides": rows[(report, "flat")]["overrides"]}
print(json.dumps(out, indent=1))
