"""Ad-hoc (session 21): three-engine cross-check reports (``crosscheck_mujoco.py --bullet``) summed up per report and
fingers and pooled: wgripper's shake and grasp agreement with MuJoCo, with Bullet and with the references'
consensus (the trials where both give one label), and MuJoCo's with Bullet; pooled intervals are 95% bootstraps
over objects (an object is one cluster across fingers).

    python docs/results/v3/s21/probes/fresh_summary.py REPORT.json [...]
"""
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

rows, clusters = [], defaultdict(lambda: np.zeros(3))
tot = defaultdict(lambda: np.zeros(2))
for path in sys.argv[1:]:
    rep = json.loads(Path(path).read_text())
    for fingers in ("flat", "designed"):
        t = [x for x in rep["trials"] if fingers in x]
        lab = {e: np.array([[x[fingers][e][k] for k in ("grasp", "shake")] for x in t], bool) for e in ("wgripper", "mujoco", "bullet")}
        w, m, b = lab["wgripper"], lab["mujoco"], lab["bullet"]
        cons = m[:, 1] == b[:, 1]
        row = {"report": Path(path).name, "fingers": fingers, "trials": len(t),
               "shake vs mujoco": round(float((w[:, 1] == m[:, 1]).mean()), 3),
               "grasp vs mujoco": round(float((w[:, 0] == m[:, 0]).mean()), 3),
               "shake vs bullet": round(float((w[:, 1] == b[:, 1]).mean()), 3),
               "shake, mujoco vs bullet": round(float(cons.mean()), 3),
               "shake vs consensus": round(float((w[:, 1] == m[:, 1])[cons].mean()), 3), "consensus trials": int(cons.sum())}
        rows.append(row)
        for k, x in zip(("mj", "bt", "mb"), ((w[:, 1] == m[:, 1]), (w[:, 1] == b[:, 1]), cons)):
            tot[k] += [x.sum(), len(x)]
        for i, x in enumerate(t):
            key = (rep["dataset"], x["object"])
            clusters[key] += [cons[i], cons[i] and w[i, 1] == m[i, 1], w[i, 1] == m[i, 1]]
arr = np.array(list(clusters.values()))
rng = np.random.default_rng(0)
idx = rng.integers(0, len(arr), size=(10000, len(arr)))
s = arr[idx].sum(1)
n_trials = int(tot["mj"][1])
vs_mj = s[:, 2] / n_trials  # approximate: equal trials per object
pooled = {"objects": len(arr), "trials": n_trials,
          "shake vs mujoco": round(tot["mj"][0] / tot["mj"][1], 3),
          "shake vs mujoco ci95 over objects": [round(float(x), 3) for x in np.percentile(vs_mj, [2.5, 97.5])],
          "shake vs bullet": round(tot["bt"][0] / tot["bt"][1], 3),
          "shake, mujoco vs bullet": round(tot["mb"][0] / tot["mb"][1], 3),
          "shake vs consensus": round(float(arr[:, 1].sum() / arr[:, 0].sum()), 3),
          "shake vs consensus ci95 over objects": [round(float(x), 3) for x in np.percentile(s[:, 1] / s[:, 0], [2.5, 97.5])]}
print(json.dumps({"rows": rows, "pooled": pooled}, indent=1))
