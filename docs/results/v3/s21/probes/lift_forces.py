"""Ad-hoc (session 21): one trial of one object through the lift (1.2-1.5 s, every 10 ms) in wgripper, stepped
uncaptured: height, spin, the resolved contact force and torque, each pair's explicit normal force (left and right
feature samples, floor, palm, left and right finger samples), how many samples touch, and the deepest
penetration so far. Overrides as field=value.

    python docs/results/v3/s21/probes/lift_forces.py REPORT OBJECT flat|designed TRIAL [field=value ...]

With STEPS=T0,T1 in the environment it prints every step from T0 to T1 [s] instead.
"""
import sys
import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from report_setup import report_trials
from wgripper.sim import trials as T
from wgripper.sim.layout import WorldLayout
name, fingers, k = sys.argv[2], sys.argv[3], int(sys.argv[4])
ov = {a.split("=")[0]: float(a.split("=")[1]) for a in sys.argv[5:]}
window = __import__("os").environ.get("STEPS")
t0, t1, every = (*map(float, window.split(",")), 1) if window else (1.2, 1.5, 5)
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], name, fingers, ov)
layout = WorldLayout(1, 1, trials); d, o, t = layout.decode()
sim = T.TrialSimulator(trials, preset.sim)
sim.load(d, o, t, objs, space.to_control(np.atleast_2d(u)), sc, preset.trial)
steps = int(round(T.TRIAL_DURATION / preset.sim.dt))
for i in range(steps):
    a = i % 2
    sim._step(a)
    tt = (i + 1) * preset.sim.dt
    if t0 - 1e-9 <= tt <= t1 + 1e-9 and (i + 1) % every == 0:
        b = sim.buffers[1 - a]
        f = sim.states[a].body_f.numpy()[k]; q = sim.states[1 - a].body_q.numpy()[k]; qd = sim.states[1 - a].body_qd.numpy()[k]
        nrm = sim.sums.normal.numpy()[k, :, 0]
        st = b.step.numpy()[k]
        fin = (b.finger_stamp.numpy()[k] == st - 1).sum(-1)
        obj_in = (b.stamp.numpy()[k] == st - 1).sum()
        print(f"t {tt:.3f} z {q[2]*1e3:5.1f} omega {qd[3:].round(2)} F {f[:3].round(1)} tau {f[3:].round(3)} normal(L,R,floor,palm,fL,fR) {nrm.round(1)} finger samples in {fin} obj samples in {obj_in} pen {sim.penetration.numpy()[k]*1e3:.2f}")
