"""Ad-hoc (session 24): MuJoCo's object contacts of one trial at chosen times: per contact the body it touches, its
position in that finger's frame [mm], its normal (world), depth [mm] and force (normal, tangential) [N]; per finger
the summed force on the object (world) [N].

    python docs/results/v3/s24/probes/mj_contacts.py REPORT OBJECT flat|designed TRIAL T0,T1,... [VARIANT]
"""
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "s21" / "probes"))
from report_setup import report_trials  # noqa: E402

from wgripper.validate import mujoco_ref as M  # noqa: E402

name, fingers, k = sys.argv[2], sys.argv[3], int(sys.argv[4])
times = [float(x) for x in sys.argv[5].split(",")]
kw = M.parse_solver_variants(sys.argv[6])[0] if len(sys.argv) > 6 else {}
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], name, fingers, None)
dt = 0.00025
per_trial = int(round(3.0 / dt))
targets = {int(round(x / dt)) for x in times}
orig = mujoco.mj_step
count = {"i": 0}


def step(m, d):
    orig(m, d)
    count["i"] += 1
    trial, i = divmod(count["i"] - 1, per_trial)
    if trial != k or i + 1 not in targets:
        return
    obj = m.body("obj0").id
    fz = np.zeros(6)
    print(f"t {(i + 1) * dt:.4f} obj z {d.xpos[obj][2] * 1e3:.1f} mm, hand z {d.xpos[m.body('hand0').id][2] * 1e3:.1f} mm, vel {np.round(d.cvel[obj][3:] , 3)}")
    total = {}
    for c in range(d.ncon):
        con = d.contact[c]
        b1, b2 = m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]
        if obj not in (b1, b2):
            continue
        other = b2 if b1 == obj else b1
        sign = 1.0 if b2 == obj else -1.0  # the contact frame's normal points from geom1 to geom2
        mujoco.mj_contactForce(m, d, c, fz)
        frame = con.frame.reshape(3, 3)
        f_world = sign * (fz[0] * frame[0] + fz[1] * frame[1] + fz[2] * frame[2])
        oname = m.body(other).name
        total[oname] = total.get(oname, 0) + f_world
        R = d.xmat[other].reshape(3, 3)
        local = R.T @ (con.pos - d.xpos[other]) * 1e3
        print(f"  {oname:10s} geom {m.geom(con.geom1 if other == b1 else con.geom2).name or con.geom1:>4} "
              f"at {np.round(local, 1)} n {np.round(sign * frame[0], 2)} depth {-con.dist * 1e3:.2f} "
              f"fn {fz[0]:.2f} ft {np.hypot(fz[1], fz[2]):.2f}")
    for oname, f in total.items():
        print(f"  sum {oname}: {np.round(f, 2)}")


mujoco.mj_step = step
try:
    mj = M.run_mujoco_trials(objs, sc, space.to_control(np.atleast_2d(u))[0], preset, dt=dt, envs_per_model=1, **kw)
finally:
    mujoco.mj_step = orig
print("shake", np.asarray(mj.shake).reshape(-1).astype(int), "grasp", np.asarray(mj.grasp).reshape(-1).astype(int))
