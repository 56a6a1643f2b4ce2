"""Ad-hoc (session 19): the diff-sim gradient check of tests/refine/test_diffsim.py at several grip forces (1e5 N/m,
2 ms): the slip surrogate's value, and the taped gradient's cosine and relative error against central differences
in all 50 coefficients. Which grips slip smoothly in the window moves with each contact revision.

    python docs/results/v3/s19/probes/grad_window.py 8.5 9.5 10.5 ...
"""
import json
import sys

import numpy as np
import warp as wp

from wgripper.config import get_preset
from wgripper.gripper.design import DesignSpace
from wgripper.objects.datasets import load_dataset
from wgripper.refine.diffsim import DiffSimObjective, ShortHorizonSim
from wgripper.util import quiet_warp

quiet_warp()
bench = load_dataset("bench")
for grip in map(float, sys.argv[1:]):
    preset = get_preset("design", contact_stiffness=1.0e5, grip_force=grip)
    sim = ShortHorizonSim(bench.objects[:2], 1, 0.0, preset, seed=5, window="shake", horizon=2)
    space = DesignSpace()
    u = np.clip(space.neutral + np.random.default_rng(1).normal(0, 0.05, space.size), 0.05, 0.95)
    value, grad, used = DiffSimObjective(sim, space).value_and_grad(u)
    c0 = space.to_control(u[None]).astype(np.float32)
    h = 3e-4
    fd = np.zeros(space.size)
    for i in range(space.size):
        f = []
        for s in (1, -1):
            e = u.copy()
            e[i] += s * h
            f.append(sim.run(wp.array(space.to_control(e[None]).astype(np.float32), dtype=float), with_grad=False,
                             prefix=c0)[0])
        fd[i] = -(f[0] - f[1]) / (2 * h)
    cos = float(grad @ fd / (np.linalg.norm(grad) * np.linalg.norm(fd) + 1e-30))
    rel = float(np.linalg.norm(grad - fd) / (np.linalg.norm(fd) + 1e-30))
    print(json.dumps({"grip_N": grip, "surrogate": float(-value), "cosine": round(cos, 4), "rel_error": round(rel, 4)}),
          flush=True)
