"""Static load capacity: an object's 8 trials at D = 0 (no shake) with its mass scaled, both engines, designed and
flat fingers.  python capacity.py 024 1,4,6,8"""
import dataclasses, sys
import numpy as np
from pathlib import Path
import wgripper.validate.mujoco_ref as mr
from wgripper.validate.crosscheck import run_replay
from wgripper.sim.scenario import make_scenario
from wgripper.sim.trials import run_trials
from wgripper.util import quiet_warp
quiet_warp()
run = Path(__file__).resolve().parents[5] / "docs/results/v3/refstep/runs/xboxes-es-s0"
cfg, u, space, objs, seed, D = run_replay(run, 8)
objs = [o for o in objs if o.name.split("/")[-1] in sys.argv[1].split(",")]
preset = cfg.protocol()
scales = [float(x) for x in sys.argv[2].split(",")]
for fingers in ("designed", "flat"):
    uu = u if fingers == "designed" else space.neutral
    base = make_scenario(objs, 8, preset.trial, 0.0, seed)   # same poses as the D = 2 trials (drawn per object)
    for k in scales:
        sc = dataclasses.replace(base, mass=base.mass * k)
        wg = run_trials(uu[None], objs, 8, 0.0, preset, seed=seed, design_space=space, scenario=sc)
        mj = mr.run_mujoco_trials(objs, sc, space.to_control(uu[None])[0], preset)
        print(f"{fingers:8s} mass x{k:4.1f} ({base.mass.mean()*k:.2f} kg): grasp wg {wg.grasp.mean():.3f} mj {mj.grasp.mean():.3f} | held to the end wg {wg.shake.mean():.3f} mj {mj.shake.mean():.3f}", flush=True)
