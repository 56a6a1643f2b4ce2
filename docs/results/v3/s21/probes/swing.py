"""Ad-hoc (session 21): the turn about the closing axis (deg, from t = 2.0 s, every 20 ms) of the first two trials
of one object, in MuJoCo (0.25 ms) and in wgripper (2 ms), and MuJoCo's contacts per finger at t = 2.0 s.

    python docs/results/v3/s21/probes/swing.py REPORT OBJECT flat|designed
"""
import json, sys
import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from report_setup import report_trials  # noqa: E402
from wgripper.sim.trials import run_trials
from wgripper.validate.mujoco_ref import run_mujoco_trials
name, fingers = sys.argv[2], sys.argv[3]
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], name, fingers, None)
mj = run_mujoco_trials(objs, sc, space.to_control(np.atleast_2d(u))[0], preset, record_every=40, dt=0.00025)
print("mj shake", np.asarray(mj.shake).reshape(-1).astype(int))
gc = mj.info["grasp_contacts"]; print("contacts per finger at 2.0", gc["count"][0, :2], "extent y,z mm", (gc["extent"][0, :2] * 1e3).round(1))
r = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space, record_every=5)
def turn_x(q):
    # rotation angle about x relative to first sample, from quaternions (x y z w)
    x, w = q[..., 0], q[..., 3]
    return np.degrees(2 * np.arctan2(x, w))
for label, tr, get in (("mj", mj.info["trajectory"], lambda a, k: a[:, 0, k]), ("wg", r.info["trajectory"], lambda a, k: a[:, 0, 0, k])):
    t = tr["time"]
    for k in (0, 1):
        q = get(tr["body_q"], k); ax = turn_x(q[:, 3:7]); i2 = np.argmin(abs(t - 2.0))
        sel = [np.argmin(abs(t - x)) for x in np.arange(2.0, 2.61, 0.02)]
        print(label, k, "turn about x (deg, from t=2):", " ".join(f"{ax[i]-ax[i2]:+.0f}" for i in sel))
