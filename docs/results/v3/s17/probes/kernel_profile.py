"""Where a step's time goes: wp.launch timed per kernel over an uncaptured bench batch of 256 worlds (CPU launches
are synchronous).  python kernel_profile.py [DATASET]"""
import time, collections, sys
import numpy as np
import warp as wp
from wgripper.util import quiet_warp
quiet_warp()
from wgripper.config import get_preset
from wgripper.objects.datasets import load_dataset
from wgripper.gripper.design import DesignSpace
from wgripper.sim.layout import WorldLayout
from wgripper.sim.scenario import make_scenario
from wgripper.sim.trials import TRIAL_DURATION, get_simulator, run_trials
objs = load_dataset(sys.argv[1] if len(sys.argv) > 1 else "bench").objects[:4]
preset = get_preset("bench")
T = 64
space = DesignSpace()
run_trials(space.neutral[None], objs, 4, 1.0, preset)  # warm-up compile
layout = WorldLayout(1, len(objs), T)
scen = make_scenario(objs, T, preset.trial, 1.0, 0)
d_idx, o_idx, t_idx = layout.decode()
sim = get_simulator(layout.world_count, preset.sim)
sim.load(d_idx, o_idx, t_idx, objs, space.to_control(space.neutral[None]), scen, preset.trial)
acc = collections.defaultdict(float); cnt = collections.Counter()
orig = wp.launch
def timed(kernel, *a, **k):
    t0 = time.perf_counter(); r = orig(kernel, *a, **k); acc[getattr(kernel, "key", str(kernel))] += time.perf_counter() - t0; cnt[getattr(kernel, "key", str(kernel))] += 1
    return r
wp.launch = timed
import newton  # noqa
steps = int(round(TRIAL_DURATION / preset.sim.dt))
t0 = time.perf_counter()
for i in range(steps):
    sim._step(i % 2)
wall = time.perf_counter() - t0
tot = sum(acc.values())
print(f"{layout.world_count} worlds, {steps} steps, wall {wall:.2f} s ({layout.world_count / wall:.1f} trials/s uncaptured), launches {tot:.2f} s")
for k, v in sorted(acc.items(), key=lambda x: -x[1])[:20]:
    print(f"  {v / tot * 100:5.1f}%  {v / cnt[k] * 1e6:8.1f} us/launch  {cnt[k] // steps:2d}/step  {k}")
