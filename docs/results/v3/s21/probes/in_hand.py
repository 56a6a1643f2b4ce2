"""Ad-hoc (session 21): chosen trials of one object through the shake in wgripper (2 ms) and MuJoCo (0.25 ms): the
object's centre relative to the palm at t = 2.0 s [mm], then every 60 ms its move along the pads (y) and down (z)
since then [mm]; and both engines' shake labels.

    python docs/results/v3/s21/probes/in_hand.py REPORT OBJECT TRIAL[,TRIAL...] [flat|designed]
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from report_setup import report_trials  # noqa: E402

from wgripper.sim.trials import run_trials  # noqa: E402
from wgripper.validate.mujoco_ref import run_mujoco_trials  # noqa: E402

name, chosen = sys.argv[2], [int(x) for x in sys.argv[3].split(",")]
fingers = sys.argv[4] if len(sys.argv) > 4 else "flat"
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], name, fingers)
r = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space, record_every=10)
mj = run_mujoco_trials(objs, sc, space.to_control(np.atleast_2d(u))[0], preset, record_every=80, dt=0.00025)
print("wg shake", r.shake[0, 0].astype(int), "mj shake", np.asarray(mj.shake).reshape(-1).astype(int))
for label, tr, get in (("wg", r.info["trajectory"], lambda a, k: a[:, 0, 0, k]),
                       ("mj", mj.info["trajectory"], lambda a, k: a[:, 0, k])):
    t = tr["time"]
    for k in chosen:
        rel = (get(tr["body_q"], k)[:, :3] - get(tr["hand"], k)) * 1e3
        i2 = np.argmin(abs(t - 2.0))
        sel = [np.argmin(abs(t - x)) for x in np.arange(1.9, 3.001, 0.06)]
        print(f" {label} trial {k} rel palm at 2.0: {rel[i2].round(1)}; then dy/dz:",
              " ".join(f"{t[i]:.2f}:{rel[i, 1] - rel[i2, 1]:+.0f}/{rel[i, 2] - rel[i2, 2]:+.0f}" for i in sel))
