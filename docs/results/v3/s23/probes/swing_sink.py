"""Ad-hoc (session 23): one trial through the shake in wgripper (2 ms) and in MuJoCo (0.25 ms; the reference's
settings and, with noslip iterations, its friction made hard): every 20 ms the object's turn about the closing
axis since t = 2.0 [deg] and its drop in the hand since then [mm].

    python docs/results/v3/s23/probes/swing_sink.py REPORT OBJECT flat|designed TRIAL [field=value ...]

(NOMJ=1 in the environment: wgripper alone.)
"""
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "s21" / "probes"))
from report_setup import report_trials  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from loaded_sim import number  # noqa: E402

from wgripper.sim.trials import run_trials  # noqa: E402
from wgripper.validate.mujoco_ref import run_mujoco_trials  # noqa: E402

name, fingers, k = sys.argv[2], sys.argv[3], int(sys.argv[4])
over = {a.split("=")[0]: number(a.split("=")[1]) for a in sys.argv[5:]}
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], name, fingers, over)
r = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space, record_every=10)
control = space.to_control(np.atleast_2d(u))[0]
rows = [("wg", r.info["trajectory"], lambda a: a[:, 0, 0, k], int(r.shake[0, 0, k]))]
for label, kw in (() if "NOMJ" in __import__("os").environ else (("mj", {}), ("mj-noslip", {"noslip_iterations": 10}))):
    mj = run_mujoco_trials(objs, sc, control, preset, record_every=80, dt=0.00025, **kw)
    rows.append((label, mj.info["trajectory"], lambda a: a[:, 0, k], int(np.asarray(mj.shake).reshape(-1)[k])))
grid = np.arange(2.0, 3.0001, 0.02)
out = {}
for label, tr, get, shake in rows:
    t = tr["time"]
    q = get(tr["body_q"])
    rel_z = (q[:, 2] - get(tr["hand"])[:, 2]) * 1e3
    i2 = np.argmin(abs(t - 2.0))
    R0 = Rotation.from_quat(q[i2, 3:7])  # x y z w
    idx = [np.argmin(abs(t - x)) for x in grid]
    turn = [np.degrees((Rotation.from_quat(q[i, 3:7]) * R0.inv()).as_rotvec()[0]) for i in idx]
    out[label] = (turn, [rel_z[i2] - rel_z[i] for i in idx], shake)
print(f"{name} {fingers} trial {k} {over}; shake: " + ", ".join(f"{lb} {v[2]}" for lb, v in out.items()))
print("  t     " + "  ".join(f"{lb:>16s}" for lb in out))
for j, x in enumerate(grid):
    print(f"  {x:.2f}  " + "  ".join(f"{out[lb][0][j]:+6.1f}d {out[lb][1][j]:5.1f}mm" for lb in out))
