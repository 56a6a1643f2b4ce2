"""Ad-hoc probe (session 18): the bench cube held by flat fingers at D = 0 with its mass scaled, in Bullet and
MuJoCo (2 mu F_grip / (g + lift acceleration) = 1.32 kg at the design preset).

    python docs/results/v3/s18/probes/bullet_capacity.py
"""
import numpy as np, dataclasses
from wgripper.config import get_preset
from wgripper.gripper.design import DesignSpace
from wgripper.objects.datasets import load_dataset
from wgripper.sim.scenario import make_scenario
from wgripper.validate import bullet_ref as br, mujoco_ref as mr
S = DesignSpace(); cube = load_dataset("bench").objects[:1]; pre = get_preset("design")
print("mu", pre.trial.mu, "F", pre.trial.grip_force, "limit kg", 2*pre.trial.mu*pre.trial.grip_force/9.81)
masses = np.array([1.2, 1.4, 1.5, 1.6, 1.7, 1.9])
sc = make_scenario(cube, len(masses), pre.trial, 0.0, seed=0)
sc = dataclasses.replace(sc, mass=masses[None, :].copy())
b = br.run_bullet_trials(cube, sc, S.to_control(S.neutral), pre)
m = mr.run_mujoco_trials(cube, sc, S.to_control(S.neutral), pre)
print("bullet grasp", b.grasp.astype(int), "mujoco grasp", m.grasp.astype(int))
