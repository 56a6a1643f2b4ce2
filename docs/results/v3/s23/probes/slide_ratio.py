"""Ad-hoc (session 23): how much of its Coulomb bound wgripper's grip delivers while the held object slides along
the pads in the shake. One object of a cross-check report, stepped uncaptured at 2 ms: over the steps of
2.0-2.5 s where the object's centre slides along the pads faster than 0.2 m/s relative to the hand, the median
of |F_yz| / (mu N) (the resolved contact force on the object in the pads' plane over mu times the fingers'
summed normal force), and each trial's drop in the hand by 2.5 s [mm] and its shake label.

    python docs/results/v3/s23/probes/slide_ratio.py REPORT OBJECT flat|designed [field=value ...]
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from loaded_sim import loaded_sim  # noqa: E402

from wgripper.sim import trials as T  # noqa: E402

name, fingers = sys.argv[2], sys.argv[3]
rep, objs, preset, trials, u, space, sc, over, sim = loaded_sim(sys.argv[1], name, fingers, sys.argv[4:])
mu = preset.trial.mu
dt = preset.sim.dt
steps = int(round(T.TRIAL_DURATION / dt))
ratios = [[] for _ in range(trials)]
z0 = None
drop = np.zeros(trials)
for i in range(steps):
    a = i % 2
    sim._step(a)
    tt = (i + 1) * dt
    if tt < 1.999 or tt > 2.501:
        continue
    q = sim.states[1 - a].body_q.numpy()
    hand = sim.buffers[1 - a].hand.numpy()
    rel_z = q[:, 2] - hand[:, 2]
    if z0 is None:
        z0 = rel_z.copy()
    drop = (z0 - rel_z) * 1e3
    f = sim.states[a].body_f.numpy()
    nrm = sim.sums.normal.numpy()[:, :, 0]
    qd = sim.states[1 - a].body_qd.numpy()
    hv = sim.buffers[1 - a].hand_vel.numpy()
    for w in range(trials):
        N = nrm[w][[0, 1, 4, 5]].sum()
        if abs(qd[w, 1] - hv[w, 1]) > 0.2 and N > 1.0:
            ratios[w].append(np.linalg.norm(f[w, 1:3]) / (mu * N))
r = T.run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space)
print(f"{name} {fingers} {over}: shake {r.shake[0, 0].astype(int)} held {int(r.shake[0, 0].sum())}/{trials}")
print("  median |F_yz|/(mu N) sliding:", " ".join(f"{np.median(x):.2f}" if x else "-" for x in ratios),
      "| drop by 2.5 s [mm]:", " ".join(f"{x:.0f}" for x in drop))
