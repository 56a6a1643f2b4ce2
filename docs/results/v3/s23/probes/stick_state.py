"""Ad-hoc (session 23): the friction springs of one trial while the object slides in the shake. At chosen steps, for
each finger's two touching pairs (the object's samples inside it, its own surface samples inside the object):
how many samples touch, the share of them at their Coulomb limit (|stick| at mu x cone / kt, the clamped length),
and the alignment of their sticks (friction directions), |sum s| / sum |s|.

    python docs/results/v3/s23/probes/stick_state.py REPORT OBJECT flat|designed TRIAL T0,T1,... [field=value ...]
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from loaded_sim import loaded_sim  # noqa: E402

name, fingers, w = sys.argv[2], sys.argv[3], int(sys.argv[4])
times = [float(x) for x in sys.argv[5].split(",")]
rep, objs, preset, trials, u, space, sc, over, sim = loaded_sim(sys.argv[1], name, fingers, sys.argv[6:])
mu, dt = preset.trial.mu, preset.sim.dt
kt = preset.sim.contact_stiffness * preset.sim.friction_ratio
targets = {int(round(x / dt)) for x in times}
for i in range(max(targets) + 1):
    a = i % 2
    sim._step(a)
    if i not in targets:
        continue
    b_in, b_out = sim.buffers[a], sim.buffers[1 - a]
    step = int(b_out.step.numpy()[w]) - 1
    cone = b_in.cone.numpy()[w]
    qd = sim.states[1 - a].body_qd.numpy()[w]
    hv = b_out.hand_vel.numpy()[w]
    line = [f"t {(i + 1) * dt:.3f} v_rel {np.round((qd[:3] - hv) , 2)} w {np.round(qd[3:], 1)}"]
    fs = b_out.finger_stick.numpy()[w]
    fst = b_out.finger_stamp.numpy()[w]
    st = b_out.stick.numpy()[w]
    sst = b_out.stamp.numpy()[w]
    for finger in (0, 1):
        for label, s, on, slot in (("obj", st[:, finger], sst == step, finger),
                                   ("fin", fs[finger], fst[finger] == step, 4 + finger)):
            s = s[on]
            s = s[np.linalg.norm(s, axis=1) > 0]
            if len(s) == 0:
                line.append(f"{label}{finger} -")
                continue
            L = mu * cone[slot] / kt
            n = np.linalg.norm(s, axis=1)
            align = np.linalg.norm(s.sum(0)) / n.sum()
            line.append(f"{label}{finger} n {len(s)} cone {cone[slot]:.1f} at-limit {np.mean(n > 0.98 * L):.2f} "
                        f"|s|/L {np.median(n) / L:.2f} align {align:.2f} dir {np.round(s.sum(0) / np.linalg.norm(s.sum(0)), 2)}")
    print(" | ".join(line))
