"""MuJoCo contact forces on one trial of the v3.3 xboxes design (session 17): per finger, normal and friction
force on the object and the contact count, every 10 ms from 1.9 s.  python mjstep.py 024 0 [flat]
(object suffix, trial)."""
import sys
import numpy as np
import mujoco
from pathlib import Path
import wgripper.validate.mujoco_ref as mr
from wgripper.validate.crosscheck import run_replay
from wgripper.sim.scenario import make_scenario
from wgripper.util import quiet_warp
quiet_warp()
run = Path(__file__).resolve().parents[5] / "docs/results/v3/refstep/runs/xboxes-es-s0"
cfg, u, space, objs, seed, D = run_replay(run, 8)
objs = [o for o in objs if o.name.endswith(sys.argv[1])]
k = int(sys.argv[2])
preset = cfg.protocol()
if len(sys.argv) > 3 and sys.argv[3] == "flat": u = space.neutral
scen = make_scenario(objs, 8, preset.trial, D, seed)
orig = mujoco.mj_step
f6 = np.zeros(6)
def step(m, d):
    orig(m, d)
    n = int(round(d.time / m.opt.timestep))
    if d.time > 1.9 and n % 40 == 0:
        ob = m.body(f"obj{k}").id; fb = (m.body(f"finger0_{k}").id, m.body(f"finger1_{k}").id)
        N = {0: np.zeros(3), 1: np.zeros(3)}; Fr = {0: np.zeros(3), 1: np.zeros(3)}; cnt = [0, 0]; other = np.zeros(3)
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if ob not in (b1, b2): continue
            mujoco.mj_contactForce(m, d, i, f6)
            fr = c.frame.reshape(3, 3)
            sign = 1.0 if b2 == ob else -1.0   # force on body2 is +f (contact frame points from geom1 to geom2)
            fn = sign * f6[0] * fr[0]; ft = sign * (f6[1] * fr[1] + f6[2] * fr[2])
            oth = b1 if b2 == ob else b2
            if oth in fb:
                j = fb.index(oth); N[j] += fn; Fr[j] += ft; cnt[j] += 1
            else:
                other += fn + ft
        q = d.xpos[ob]; qu = d.xquat[ob]
        import math
        yaw = math.degrees(math.atan2(2*(qu[0]*qu[3]+qu[1]*qu[2]), 1-2*(qu[2]**2+qu[3]**2)))
        roll = math.degrees(math.atan2(2*(qu[0]*qu[1]+qu[2]*qu[3]), 1-2*(qu[1]**2+qu[2]**2)))
        s0 = d.qpos[m.joint(f"slide0_{k}").qposadr[0]]; s1 = d.qpos[m.joint(f"slide1_{k}").qposadr[0]]
        print(f"t {d.time:.3f} obj z {q[2]*1e3:6.1f} yaw {yaw:6.1f} roll {roll:6.1f} slides {s0*1e3:5.1f} {s1*1e3:5.1f} | L n {np.round(N[0],1)} f {np.round(Fr[0],1)} ({cnt[0]}) | R n {np.round(N[1],1)} f {np.round(Fr[1],1)} ({cnt[1]}) | other {np.round(other,1)}")
mujoco.mj_step = step
objs8 = objs
mj = mr.run_mujoco_trials(objs, scen, space.to_control(u[None])[0], preset, envs_per_model=8)
print(mj.shake)
