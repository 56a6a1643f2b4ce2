"""wgripper on the same trial: yaw, roll, position in the hand, finger travel, each touching pair's resolved
normal force (StepBuffers.cone: object samples on left/right/floor/palm, finger samples left/right) and the
contact wrench (body_f), every 20 ms from 1.9 s.  python wgstep.py 024 0"""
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
objs = [o for o in objs if o.name.endswith(sys.argv[1])]
preset = cfg.protocol()
scen = make_scenario(objs, 8, preset.trial, D, seed)
layout = WorldLayout(1, 1, 8)
d_idx, o_idx, t_idx = layout.decode()
sim = get_simulator(layout.world_count, preset.sim)
sim.load(d_idx, o_idx, t_idx, objs, space.to_control(u[None]), scen, preset.trial)
dt = preset.sim.dt
k = int(sys.argv[2])
for i in range(int(round(TRIAL_DURATION / dt))):
    sim._step(i % 2)
    t = (i + 1) * dt
    if t > 1.9 and (i % 10 == 0):
        b = sim.buffers[(i + 1) % 2]
        cone = b.cone.numpy()[k]
        f = sim.states[(i + 1) % 2].body_f.numpy()[k]
        q = sim.states[(i + 1) % 2].body_q.numpy()[k]
        h = b.hand.numpy()[k]
        import math
        qu = q[3:7]  # x y z w
        yaw = math.degrees(math.atan2(2*(qu[3]*qu[2]+qu[0]*qu[1]), 1-2*(qu[1]**2+qu[2]**2)))
        roll = math.degrees(math.atan2(2*(qu[3]*qu[0]+qu[1]*qu[2]), 1-2*(qu[0]**2+qu[1]**2)))
        print(f"t {t:.3f} yaw {yaw:6.1f} roll {roll:6.1f} rel z {(q[2]-h[2])*1e3:7.1f} y {(q[1]-h[1])*1e3:6.1f} slide {b.slide.numpy()[k]*1e3:5.1f} cone " + " ".join(f"{c:6.1f}" for c in cone) + f" | f {f[0]:6.1f} {f[1]:6.1f} {f[2]:6.1f} tq {f[3]:6.2f} {f[4]:6.2f} {f[5]:6.2f}")
