"""Ad-hoc (session 21): the same trials in MuJoCo at 0.25 ms (one trial a model): every 10 ms the object-finger
contacts of the first trial, their normal force per finger, the resolved force and torque about x, the finger
slides and actuator forces.

    python docs/results/v3/s21/probes/mj_forces.py REPORT OBJECT flat|designed
"""
import json, sys
import numpy as np
import mujoco
sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from report_setup import report_trials  # noqa: E402
from wgripper.validate import mujoco_ref as M
name, fingers = sys.argv[2], sys.argv[3]
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], name, fingers, None)
orig = mujoco.mj_step
state = {"i": 0, "rows": []}
dt = 0.00025
def step(m, d):
    orig(m, d)
    state["i"] += 1
    t = state["i"] * dt
    if state["i"] % 40 == 0 and 1.9 <= t <= 2.6:
        obj = m.body("obj0").id
        Nf = np.zeros(2); fz = np.zeros(6); F = np.zeros(3); N = 0.0; Tx = 0.0; n = 0
        com = d.xipos[obj]
        for c in range(d.ncon):
            con = d.contact[c]
            b1, b2 = m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]
            if obj not in (b1, b2):
                continue
            other = b2 if b1 == obj else b1
            if m.body(other).name.startswith("finger") and m.body(other).name.endswith("_0"):
                fi = int(m.body(other).name[6])
                mujoco.mj_contactForce(m, d, c, fz)
                frame = con.frame.reshape(3, 3)  # rows: normal, t1, t2
                f_world = frame.T @ fz[:3]
                sign = -1.0 if b1 == obj else 1.0   # force on geom2 from geom1 is +; on obj
                f_obj = sign * f_world
                F += f_obj; N += fz[0]; n += 1; Nf[fi] += fz[0]
                r = con.pos - com
                Tx += np.cross(r, f_obj)[0] + sign * frame[0, 0] * fz[3]
        sl = (d.qpos[m.joint('slide0_0').qposadr[0]], d.qpos[m.joint('slide1_0').qposadr[0]]); act = d.actuator_force[-2:].copy(); state['rows'].append((t, n, N, F.copy(), Tx, Nf.copy(), sl, act))
mujoco.mj_step = step
mj = M.run_mujoco_trials(objs, sc, space.to_control(np.atleast_2d(u))[0], preset, dt=dt, envs_per_model=1)
print("mj shake", np.asarray(mj.shake).reshape(-1).astype(int))
mu = preset.trial.mu
for t, n, N, F, Tx, Nf, sl, act in state['rows'][:40]:
    print(f"t {t:.2f} contacts {n} N {N:6.1f} F {F.round(2)} |F_yz|/(mu N) {np.linalg.norm(F[1:])/(mu*N+1e-9):.2f} torque_x {Tx:+.3f} N per finger {Nf.round(1)} slides mm {np.round(np.array(sl)*1e3,2)} finger act {act.round(1)}")
