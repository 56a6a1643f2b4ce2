"""Ad-hoc (session 19): one flat-finger trial of a report stepped by hand in wgripper through a window, at several
steps: the object's height relative to the palm, its vertical velocity relative to the hand, each pair's
explicit normal force (left, right finger samples in the object; the object's samples on left, right, floor,
palm), the friction cone (resolved normal force) the next step clamps with, and the direction of each
finger pair's mean contact normal (weighted by the samples' implicit normal weights).

    python docs/results/v3/s19/probes/lift_trace.py REPORT OBJECT TRIAL T0 T1 [DT ...]
"""
import json
import sys

import numpy as np

sys.path.insert(0, "scripts")
from replay_labels import report_inputs  # noqa: E402

from wgripper.sim.layout import WorldLayout  # noqa: E402
from wgripper.sim.scenario import make_scenario  # noqa: E402
from wgripper.sim.trials import get_simulator  # noqa: E402
from wgripper.util import quiet_warp  # noqa: E402

quiet_warp()
rep, name, trial, t0, t1 = json.load(open(sys.argv[1])), sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
for dt in [float(x) for x in sys.argv[6:]] or [0.002, 0.001]:
    objs, preset, trials, _, u, space = report_inputs(rep, "flat", {"dt": dt})
    objs = [o for o in objs if o.name == name]
    sc = make_scenario(objs, trials, preset.trial, float(rep["difficulty"]), int(rep["seed"]))
    layout = WorldLayout(1, 1, trials)
    d_idx, o_idx, t_idx = layout.decode()
    sim = get_simulator(layout.world_count, preset.sim, "cpu")
    sim.load(d_idx, o_idx, t_idx, objs, space.to_control(u[None]), sc, preset.trial)
    every = max(1, int(round(0.01 / dt)))
    print(f"dt {dt:g}")
    for i in range(int(round(t1 / dt))):
        sim._step(i % 2)
        t = (i + 1) * dt
        if t < t0 - 1e-9 or (i + 1) % every:
            continue
        a = (i + 1) % 2
        q = sim.states[a].body_q.numpy()[trial]
        qd = sim.states[a].body_qd.numpy()[trial]
        hand = sim.buffers[a].hand.numpy()[trial]
        hv = sim.buffers[a].hand_vel.numpy()[trial]
        slide = sim.buffers[a].slide.numpy()[trial]
        normal = sim.sums.normal.numpy()[trial][:, 0]
        cone = sim.buffers[a].cone.numpy()[trial]
        rows = sim.sums.normal_row.numpy()[trial]  # sum of imp_n (n, r x n) per pair: its linear part's direction
        nz = [rows[k][:3] / (np.linalg.norm(rows[k][:3]) + 1e-12) for k in (4, 5)]
        print(f"  t {t:.3f} z-palm {1e3 * (q[2] - hand[2]):7.1f} mm  vz-hand {qd[2] - hv[2]:+.3f} m/s  slide "
              f"{1e3 * slide:5.1f} mm  normal L,R,floor,palm,fL,fR " + " ".join(f"{x:5.1f}" for x in normal)
              + "  cone " + " ".join(f"{x:5.1f}" for x in cone)
              + "  pad normals " + " ".join(f"({n[0]:+.2f},{n[1]:+.2f},{n[2]:+.2f})" for n in nz))
