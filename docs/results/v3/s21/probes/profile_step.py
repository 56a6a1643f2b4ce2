"""Ad-hoc (session 21): what one step of the bench batch costs, kernel by kernel, at five times of the trial: 64
worlds (flat fingers, d = 1.0) simulated to each time, then each of that step's launches recorded 50 times in a
graph and replayed (no Python launch overhead, as in ``TrialSimulator.run``); ms per launch. Prints JSON.

    python docs/results/v3/s21/probes/profile_step.py [bench|DATASET]
"""
import sys, time, json
import numpy as np, warp as wp
sys.path.insert(0, str(__import__('pathlib').Path(__file__).parent))
from report_setup import step_launches  # noqa: E402
from wgripper.util import quiet_warp
quiet_warp()
from wgripper.config import get_preset
from wgripper.objects.datasets import load_dataset
from wgripper.gripper.design import DesignSpace
from wgripper.sim import trials as T
from wgripper.sim.layout import WorldLayout
from wgripper.sim.scenario import make_scenario
ds = sys.argv[1] if len(sys.argv) > 1 else "bench"
p = get_preset("bench")
objects = load_dataset(ds).objects if ds == "bench" else load_dataset(ds, count=8).objects
per = 64 // len(objects)
space = DesignSpace()
designs = np.atleast_2d(space.neutral)
layout = WorldLayout(1, len(objects), per)
sc = make_scenario(objects, per, p.trial, 1.0, 0)
d, o, t = layout.decode()
sim = T.get_simulator(64, p.sim)
sim.load(d, o, t, objects, space.to_control(designs), sc, p.trial)
orig = wp.launch
res = {}
for tt, launches in step_launches(sim, (0.4, 1.0, 1.5, 1.9, 2.5)):
    cp = int(round(tt / p.sim.dt))
    row = {}
    for kernel, a, k in launches:
        reps = 50
        with wp.ScopedCapture(device=sim.device, force_module_load=False) as cap:
            for _ in range(reps):
                orig(kernel, *a, **k)
        t0 = time.perf_counter()
        for _ in range(4):
            wp.capture_launch(cap.graph)
        row[kernel.key] = round(1000 * (time.perf_counter() - t0) / (4 * reps), 4)
    # newton solver step
    with wp.ScopedCapture(device=sim.device, force_module_load=False) as cap:
        for _ in range(50):
            sim.solver.step(sim.states[(cp + 1) % 2], sim.states[cp % 2], sim.control, None, p.sim.dt)
    t0 = time.perf_counter(); wp.capture_launch(cap.graph); row["solver.step"] = round(1000 * (time.perf_counter() - t0) / 50, 4)
    row["sum"] = round(sum(row.values()), 4)
    res[f"{cp * p.sim.dt:.2f}"] = row
print(json.dumps(res, indent=1))
