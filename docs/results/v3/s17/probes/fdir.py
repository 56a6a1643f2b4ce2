"""Does wgripper's friction point against the slip? Over the shake of the 8 trials of one object: the contact
force's mean z against the z that a force of the same size opposing the object's slip (its centre's velocity
relative to the hand) would have.  python fdir.py 024 [flat]"""
import sys
import numpy as np
from pathlib import Path
from wgripper.validate.crosscheck import run_replay
from wgripper.sim.layout import WorldLayout
from wgripper.sim.scenario import make_scenario
from wgripper.sim.trials import TRIAL_DURATION, get_simulator
from wgripper.util import quiet_warp
quiet_warp()
run = Path(__file__).resolve().parents[5] / "docs/results/v3/refstep/runs/xboxes-es-s0"
cfg, u, space, objs, seed, D = run_replay(run, 8)
objs = [o for o in objs if o.name.split("/")[-1] in sys.argv[1].split(",")]
preset = cfg.protocol()
if len(sys.argv) > 2 and sys.argv[2] == "flat": u = space.neutral
scen = make_scenario(objs, 8, preset.trial, D, seed)
layout = WorldLayout(1, len(objs), 8)
d_idx, o_idx, t_idx = layout.decode()
sim = get_simulator(layout.world_count, preset.sim)
sim.load(d_idx, o_idx, t_idx, objs, space.to_control(u[None]), scen, preset.trial)
dt = preset.sim.dt
F, V = [], []
for i in range(int(round(TRIAL_DURATION / dt))):
    sim._step(i % 2)
    if (i + 1) * dt > 2.0:
        s = sim.states[(i + 1) % 2]; b = sim.buffers[(i + 1) % 2]
        F.append(s.body_f.numpy()[:, 1:3].copy())
        V.append(s.body_qd.numpy()[:, 1:3] - b.hand_vel.numpy()[:, 1:3])
F, V = np.array(F), np.array(V)   # [steps, worlds, 2]  (body_qd linear part: check layout below)
print("body_qd sample", sim.states[0].body_qd.numpy()[0])
held = sim.shake.numpy().astype(bool)
sp = np.linalg.norm(V, axis=-1)
mag = np.linalg.norm(F, axis=-1)
slip = sp > 0.05
pred = -mag[..., None] * V / np.maximum(sp[..., None], 1e-9)
for w in range(layout.world_count):
    m = slip[:, w]
    print(f"world {w} held {int(held[w])} slipping steps {m.mean():.2f} mean fz actual {F[m, w, 1].mean():5.2f} coulomb-direction {pred[m, w, 1].mean():5.2f} | all steps fz {F[:, w, 1].mean():5.2f}")
