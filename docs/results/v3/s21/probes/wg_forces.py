"""Ad-hoc (session 21): the first two trials of one object of a report in wgripper, stepped uncaptured: every 10 ms
through the shake the resolved contact force and torque on the object (after the implicit solve), each pair's
normal force and friction cone, |F_yz| / (mu N) resolved and explicit, the slip and the spin.

    python docs/results/v3/s21/probes/wg_forces.py REPORT OBJECT flat|designed [field=value ...]
"""
import json, sys
import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from report_setup import report_trials  # noqa: E402
from wgripper.sim import trials as T
from wgripper.sim.layout import WorldLayout
name, fingers = sys.argv[2], sys.argv[3]
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], name, fingers, {k: float(v) for k, v in (a.split("=") for a in sys.argv[4:])})
designs = np.atleast_2d(u)
layout = WorldLayout(1, 1, trials)
d, o, t = layout.decode()
sim = T.TrialSimulator(trials, preset.sim)
sim.load(d, o, t, objs, space.to_control(designs), sc, preset.trial)
mu = preset.trial.mu
steps = int(round(T.TRIAL_DURATION / preset.sim.dt))
rec = []
for i in range(steps):
    a = i % 2
    sim._step(a)
    tt = (i + 1) * preset.sim.dt
    if 1.9 <= tt <= 3.0:
        f = sim.states[a].body_f.numpy().copy()  # the resolved contact wrench: force, torque about the centre of mass
        nrm = sim.sums.normal.numpy()[:, :, 0].copy()
        q = sim.states[1 - a].body_q.numpy().copy(); qd = sim.states[1 - a].body_qd.numpy().copy()
        hand = sim.buffers[1 - a].hand.numpy().copy(); hv = sim.buffers[1 - a].hand_vel.numpy().copy()
        wr = sim.sums.wrench.numpy().copy(); cone = sim.buffers[1 - a].cone.numpy().copy(); wr = (wr, cone); rec.append((tt, f, nrm, q, qd, hand, hv, wr))
mass = np.asarray(sc.mass[0])
print("mass", mass[:2], "grip", preset.trial.grip_force, "mu", mu)
for w in (0, 1):
    print("trial", w)
    for (tt, f, nrm, q, qd, hand, hv, wr) in rec[::5][:40]:
        F = f[w, :3]   # check layout
        N = nrm[w][[0, 1, 4, 5]].sum()
        ratio = np.linalg.norm(F[1:]) / (mu * N + 1e-9)
        vrel = qd[w, :3] - hv[w]
        cone = wr[1]; wr = wr[0]; E = wr[w, :3]
        print(f"  t {tt:.2f} cone {cone[w].round(1)} normal {nrm[w].round(1)} torque_x {f[w,3]:+.3f} F {F.round(2)} resolved {np.linalg.norm(F[1:])/(mu*N+1e-9):.2f} explicit {np.linalg.norm(E[1:])/(mu*N+1e-9):.2f} N {N:.1f} vrel_yz {vrel[1:].round(2)} omega {qd[w,3:].round(1)}")
