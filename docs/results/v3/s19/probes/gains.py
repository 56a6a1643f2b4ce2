"""Ad-hoc (session 19): per report of a wg_consensus.py file (flat and designed rows both present), wgripper's
designed-minus-flat gain at one step beside MuJoCo's and Bullet's on the same trials (95% bootstrap over objects),
and wgripper's pooled per-trial agreement with each reference.

    python docs/results/v3/s19/probes/gains.py FILE.jsonl [DT]
"""
import json
import sys
from pathlib import Path

import numpy as np

from wgripper.stats import paired_gains
from wgripper.validate.crosscheck import trial_labels

dt = sys.argv[2] if len(sys.argv) > 2 else "0.002"
rows = [json.loads(line) for line in Path(sys.argv[1]).read_text().splitlines()]
by_report = {}
agree = {"mujoco": [0, 0], "bullet": [0, 0]}
for r in rows:
    row = json.loads(Path(r["row"]).read_text())
    shape = np.array(row["labels"]["mujoco"]["shake"]).shape
    lab = {e: {k: np.array(row["labels"][e][k], bool) for k in ("grasp", "shake")} for e in ("mujoco", "bullet")}
    lab["wgripper"] = {"grasp": np.array(r["dt"][dt].get("grasp_labels", row["labels"]["wgripper"]["grasp"]), bool).reshape(shape),
                       "shake": np.array(r["dt"][dt]["labels"], bool).reshape(shape)}
    for e in ("mujoco", "bullet"):
        agree[e][0] += int((lab["wgripper"]["shake"] == lab[e]["shake"]).sum())
        agree[e][1] += lab[e]["shake"].size
    by_report.setdefault(row["report"], {})[r["fingers"]] = lab
print(Path(sys.argv[1]).stem, "dt", dt, {e: round(a / n, 3) for e, (a, n) in agree.items()})
for rep, d in sorted(by_report.items()):
    if len(d) < 2:
        continue
    out = []
    for e in ("wgripper", "mujoco", "bullet"):
        g = paired_gains(trial_labels(d["designed"][e]["grasp"], d["designed"][e]["shake"]),
                         trial_labels(d["flat"][e]["grasp"], d["flat"][e]["shake"]), keys=("score",), seed=0)
        out.append(f"{e} {g['score']:+.3f} [{g['score_ci'][0]:+.3f}, {g['score_ci'][1]:+.3f}]")
    print(f"  {Path(rep).name.replace('_crosscheck_dt0.00025.json', '')[:40]:40s}", "  ".join(out))
