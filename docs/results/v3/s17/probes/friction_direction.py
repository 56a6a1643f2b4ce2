"""Does wgripper's friction point against the slip? Over the shake of one object's 8 trials: the contact force's
mean z against the z of a force of the same size opposing the slip, at the centre of mass and at the pinch
point (PINCH_DROP below the palm centre, the object's rotation included); and how much of the z impulse comes
from steps where the force exceeds 1.05 x mu x the normal force (measured on the finger slide).
    python friction_direction.py 024 [designed|flat] [PINCH_DROP=0.04]"""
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
PINCH_DROP = float(sys.argv[3]) if len(sys.argv) > 3 else 0.04  # pinch point below the palm centre [m]
scen = make_scenario(objs, 8, preset.trial, D, seed)
layout = WorldLayout(1, len(objs), 8)
d_idx, o_idx, t_idx = layout.decode()
sim = get_simulator(layout.world_count, preset.sim)
sim.load(d_idx, o_idx, t_idx, objs, space.to_control(u[None]), scen, preset.trial)
dt = preset.sim.dt
F, V, VP, N = [], [], [], []
trial = preset.trial
slide_mass = 2.0 * trial.finger_mass * preset.sim.finger_inertia_scale
for i in range(int(round(TRIAL_DURATION / dt))):
    sim._step(i % 2)
    if (i + 1) * dt > 2.0:
        s = sim.states[(i + 1) % 2]; b = sim.buffers[(i + 1) % 2]
        F.append(s.body_f.numpy()[:, 1:3].copy())
        V.append(s.body_qd.numpy()[:, 1:3] - b.hand_vel.numpy()[:, 1:3])
        qd = s.body_qd.numpy(); q = s.body_q.numpy(); hp = b.hand.numpy(); hv = b.hand_vel.numpy()
        P = np.stack([q[:, 0], hp[:, 1], hp[:, 2] - PINCH_DROP], axis=1)
        vp = qd[:, :3] + np.cross(qd[:, 3:], P - q[:, :3]) - hv
        VP.append(vp[:, 1:3])
        N.append(2.0 * trial.grip_force - slide_mass * sim.sums.slide_dv.numpy() / dt)
F, V, VP, N = np.array(F), np.array(V), np.array(VP), np.array(N)   # [steps, worlds, 2]  (body_qd linear part: check layout below)
held = sim.shake.numpy().astype(bool)
sp = np.linalg.norm(V, axis=-1)
mag = np.linalg.norm(F, axis=-1)
slip = sp > 0.05
pred = -mag[..., None] * V / np.maximum(sp[..., None], 1e-9)
for w in range(layout.world_count):
    m = slip[:, w]
    print(f"world {w} held {int(held[w])} slipping steps {m.mean():.2f} mean fz actual {F[m, w, 1].mean():5.2f} coulomb-direction {pred[m, w, 1].mean():5.2f} | all steps fz {F[:, w, 1].mean():5.2f}")

spp = np.linalg.norm(VP, axis=-1)
predp = -mag[..., None] * VP / np.maximum(spp[..., None], 1e-9)
for w in range(layout.world_count):
    m = spp[:, w] > 0.05
    print(f"world {w} pinch-point slipping steps {m.mean():.2f}; mean fz over them {F[m, w, 1].mean():5.2f}, against the pinch point's slip {predp[m, w, 1].mean():5.2f}")

ratio = mag / (trial.mu * np.maximum(N, 1e-9))
over = ratio > 1.05
for w in range(layout.world_count):
    o = over[:, w]
    tot = F[:, w, 1].sum()
    print(f"world {w} steps over 1.05 x the cone {o.mean():.3f}: share of the shake's z impulse from them {F[o, w, 1].sum() / tot:+.2f}")
