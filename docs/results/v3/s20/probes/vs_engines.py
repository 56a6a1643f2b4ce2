"""Ad-hoc (session 20): wgripper's per-trial agreement with MuJoCo and with Bullet (shake, and grasp where the file kept wgripper's grasp labels) for
wg_consensus.py outputs over three-engine rows, pooled, by fingers.

    python docs/results/v3/s20/probes/vs_engines.py FILE.jsonl [FILE.jsonl ...] [--dt 0.002]
"""
import argparse
import json
from pathlib import Path

import numpy as np

p = argparse.ArgumentParser()
p.add_argument("files", nargs="+")
p.add_argument("--dt", default="0.002")
a = p.parse_args()
for f in a.files:
    tot = {}
    for line in Path(f).read_text().splitlines():
        r = json.loads(line)
        row = json.loads(Path(r["row"]).read_text())
        L = row["labels"]
        s = np.array(r["dt"][a.dt]["labels"], bool)
        has_g = "grasp_labels" in r["dt"][a.dt]  # older files kept no grasp labels
        g = np.array(r["dt"][a.dt].get("grasp_labels", []), bool).ravel()
        for key in ("all", r["fingers"]):
            t = tot.setdefault(key, np.zeros(6))
            t += [s.size, (s == np.array(L["mujoco"]["shake"], bool).ravel()).sum(),
                  (g == np.array(L["mujoco"]["grasp"], bool).ravel()).sum() if has_g else 0,
                  (s == np.array(L["bullet"]["shake"], bool).ravel()).sum(),
                  (np.array(L["mujoco"]["shake"], bool) == np.array(L["bullet"]["shake"], bool)).sum(), g.size]
    print(Path(f).name, {k: {"trials": int(t[0]), "shake_vs_mujoco": round(float(t[1] / t[0]), 3),
                             "grasp_vs_mujoco": round(float(t[2] / t[5]), 3) if t[5] else None,
                             "shake_vs_bullet": round(float(t[3] / t[0]), 3), "mujoco_vs_bullet": round(float(t[4] / t[0]), 3)} for k, t in tot.items()})
