"""Ad-hoc (session 19): one flat-finger trial of a report in wgripper at several steps: the object's turn about the
closing axis (x) and its centre relative to the palm through the start of the shake.

    [WINDOW=lift] python docs/results/v3/s19/probes/swing_dt.py REPORT OBJECT TRIAL [field=value ...]
"""
import json
import sys

import numpy as np

sys.path.insert(0, "scripts")
from replay_labels import report_inputs  # noqa: E402

from wgripper.sim.scenario import make_scenario  # noqa: E402
from wgripper.sim.trials import run_trials  # noqa: E402
from wgripper.util import quiet_warp  # noqa: E402

quiet_warp()
# WINDOW=lift prints the close and lift (0.7-2.0 s) instead of the shake's start
TIMES = np.arange(0.7, 2.01, 0.1) if __import__("os").environ.get("WINDOW") == "lift" else np.arange(1.9, 2.61, 0.05)
rep, name, trial = json.load(open(sys.argv[1])), sys.argv[2], int(sys.argv[3])
extra = {k: float(v) for k, v in (a.split("=") for a in sys.argv[4:])}
for dt in (0.002, 0.001, 0.0005):
    objs, preset, trials, _, u, space = report_inputs(rep, "flat", {"dt": dt, **extra})
    objs = [o for o in objs if o.name == name]
    sc = make_scenario(objs, trials, preset.trial, float(rep["difficulty"]), int(rep["seed"]))
    every = int(round(0.01 / dt))
    r = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space,
                   record_every=every)
    tr = r.info["trajectory"]
    t, q, hand = tr["time"], tr["body_q"][:, 0, 0, trial], tr["hand"][:, 0, 0, trial]
    q0 = q[np.argmin(abs(t - 2.0)), 3:]
    out = []
    for ti in TIMES:
        i = np.argmin(abs(t - ti))
        qi = q[i, 3:]
        # rotation from q0 to qi as a rotation vector (x, y, z, w quaternions)
        x0, y0, z0, w0 = q0
        x1, y1, z1, w1 = qi
        # q_rel = qi * conj(q0)
        w = w1 * w0 + x1 * x0 + y1 * y0 + z1 * z0
        x = -w1 * x0 + x1 * w0 - y1 * z0 + z1 * y0
        y = -w1 * y0 + y1 * w0 - z1 * x0 + x1 * z0
        z = -w1 * z0 + z1 * w0 - x1 * y0 + y1 * x0
        ang = 2 * np.degrees(np.arctan2(np.linalg.norm([x, y, z]), abs(w))) * np.sign(w if w != 0 else 1)
        ax = np.array([x, y, z]) / (np.linalg.norm([x, y, z]) + 1e-12)
        rel = (q[i, :3] - hand[i]) * 1e3
        out.append(f"t {ti:.2f} turn {ang * np.sign(ax[0]):6.1f} deg (x-part {abs(ax[0]):.2f}) rel palm y {rel[1]:6.1f} z {rel[2]:7.1f} mm")
    print(f"dt {dt:g}: shake {int(r.shake[0, 0, trial])}")
    print("\n".join("   " + o for o in out))
