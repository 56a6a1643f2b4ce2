"""Ad-hoc (session 24): one trial's object pose through the schedule in wgripper (2 ms) and MuJoCo (0.25 ms, the
reference's settings): at chosen times the object's position relative to the hand [mm] and its rotation since
t = 0 (rotation vector) [deg].

    python docs/results/v3/s24/probes/track.py REPORT OBJECT flat|designed TRIAL T0,T1,... [field=value ...]
"""
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "s21" / "probes"))
from report_setup import report_trials  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "s23" / "probes"))
from loaded_sim import number  # noqa: E402

from wgripper.sim.trials import run_trials  # noqa: E402
from wgripper.validate.mujoco_ref import run_mujoco_trials  # noqa: E402

name, fingers, k = sys.argv[2], sys.argv[3], int(sys.argv[4])
times = [float(x) for x in sys.argv[5].split(",")]
over = {a.split("=")[0]: number(a.split("=")[1]) for a in sys.argv[6:]}
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], name, fingers, over)
r = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space, record_every=5)
control = space.to_control(np.atleast_2d(u))[0]
mj = run_mujoco_trials(objs, sc, control, preset, record_every=40, dt=0.00025)
rows = [("wg", r.info["trajectory"], lambda a: a[:, 0, 0, k]), ("mj", mj.info["trajectory"], lambda a: a[:, 0, k])]
print(f"{name} {fingers} trial {k}: grasp wg {int(r.grasp[0, 0, k])} mj {int(np.asarray(mj.grasp).reshape(-1)[k])}, "
      f"shake wg {int(r.shake[0, 0, k])} mj {int(np.asarray(mj.shake).reshape(-1)[k])}")
for x in times:
    line = [f"t {x:.3f}"]
    for label, tr, get in rows:
        i = int(np.argmin(abs(tr["time"] - x)))
        q, h = get(tr["body_q"])[i], get(tr["hand"])[i]
        rel = (q[:3] - h[:3]) * 1e3
        rot = np.degrees((Rotation.from_quat(q[3:7]) * Rotation.from_quat(get(tr["body_q"])[0, 3:7]).inv()).as_rotvec())
        line.append(f"{label} rel {np.round(rel, 1)} rot {np.round(rot, 1)}")
    print("  " + " | ".join(line))
