"""Ad-hoc (session 21): chosen trials of one object through the close and lift (0.5-2.0 s, every 0.1 s) in wgripper
(2 ms) and MuJoCo (0.25 ms): the object's centre relative to the palm in x (the closing axis) and y, its height [mm],
and how far it has turned since the start [deg]; and both engines' grasp labels.

    python docs/results/v3/s21/probes/grasp_trace.py REPORT OBJECT flat|designed TRIAL[,TRIAL...]
"""
import sys
from pathlib import Path

import numpy as np
sys.path.insert(0, str(Path(__file__).parent))
from report_setup import report_trials
from wgripper.sim.trials import run_trials
from wgripper.validate.mujoco_ref import run_mujoco_trials
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], sys.argv[2], sys.argv[3])
sel = [int(x) for x in sys.argv[4].split(",")]
r = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space, record_every=10)
mj = run_mujoco_trials(objs, sc, space.to_control(np.atleast_2d(u))[0], preset, record_every=80, dt=0.00025)
print("wg grasp", r.grasp[0, 0].astype(int), "mj grasp", np.asarray(mj.grasp).reshape(-1).astype(int))
for label, tr, get in (("wg", r.info["trajectory"], lambda a, k: a[:, 0, 0, k]), ("mj", mj.info["trajectory"], lambda a, k: a[:, 0, k])):
    t = tr["time"]
    for k in sel:
        q, hand = get(tr["body_q"], k), get(tr["hand"], k)
        rows = []
        for x in np.arange(0.5, 2.01, 0.1):
            i = np.argmin(abs(t - x))
            rel = (q[i, :3] - hand[i]) * 1e3
            ang = np.degrees(2 * np.arccos(min(1.0, abs(np.dot(q[i, 3:], q[0, 3:])))))
            rows.append(f"{t[i]:.1f}:({rel[0]:+.0f},{rel[1]:+.0f},{q[i,2]*1e3:.0f}) {ang:.0f}d")
        print(label, k, " ".join(rows))
