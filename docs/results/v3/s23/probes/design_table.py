"""Ad-hoc (session 23): the cross-check reports of design runs (``crosscheck_mujoco.py --run RUN --trials 8 --nudge
0.0001 --bullet``) as one table: per dataset and fingers the per-trial agreement of wgripper with MuJoCo (grasp /
shake), with Bullet and with the references' consensus, MuJoCo's with Bullet and with itself nudged, each engine's
score, and the designed-minus-flat gain in each engine with its 95% interval over objects.

    python docs/results/v3/s23/probes/design_table.py REPORT.json [...]
"""
import json
import sys
from pathlib import Path

import numpy as np

print("| dataset | fingers | wg vs MuJoCo (grasp / shake) | wg vs Bullet (shake) | wg vs consensus (shake, trials) "
      "| MuJoCo vs Bullet (shake) | MuJoCo vs itself nudged (shake) | wg vs itself nudged (shake) "
      "| score wg / MuJoCo / Bullet |")
print("|---|---|---|---|---|---|---|---|---|")
gains = []
for path in sys.argv[1:]:
    rep = json.loads(Path(path).read_text())
    ds = rep["dataset"]
    for f in ("flat", "designed"):
        t = [x for x in rep["trials"] if f in x]
        lab = {e: np.array([[x[f][e][k] for k in ("grasp", "shake")] for x in t], bool)
               for e in ("wgripper", "mujoco", "bullet")}
        w, m, b = lab["wgripper"], lab["mujoco"], lab["bullet"]
        cons = m[:, 1] == b[:, 1]
        a = rep["agreement"][f]
        s = rep["success"]
        print(f"| {ds} | {f} | {a['grasp']:.3f} / {a['shake']:.3f} | {(w[:, 1] == b[:, 1]).mean():.3f} | "
              f"{(w[:, 1] == m[:, 1])[cons].mean():.3f} ({cons.sum()}) | {cons.mean():.3f} | "
              f"{rep['self_agreement'][f]['shake']:.3f} | {rep['wgripper_self_agreement'][f]['shake']:.3f} | "
              f"{s['wgripper'][f]['score']:.3f} / {s['mujoco'][f]['score']:.3f} / {s['bullet'][f]['score']:.3f} |")
    gains.append((ds, rep["gain"]))
print()
print("| dataset | gain in wgripper | gain in MuJoCo | gain in Bullet | MuJoCo over wgripper |")
print("|---|---|---|---|---|")
for ds, g in gains:
    cell = {e: f"{g[e]['score']:+.3f} [{g[e]['score_ci'][0]:+.3f}, {g[e]['score_ci'][1]:+.3f}]" for e in ("wgripper", "mujoco", "bullet")}
    ratio = g["mujoco"]["score"] / g["wgripper"]["score"] if abs(g["wgripper"]["score"]) > 1e-9 else float("nan")
    print(f"| {ds} | {cell['wgripper']} | {cell['mujoco']} | {cell['bullet']} | {ratio:+.2f} |")
