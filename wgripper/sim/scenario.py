"""Per-trial randomness: resting pose, yaw, offset, mass and difficulty of each (object, trial).

Everything here depends on (seed, object, trial) and never on the design, so every design of a batch
sees the same objects, poses and shakes (common random numbers).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..config import TrialConfig
from ..gripper.design import FINGER_DROP, FINGER_HEIGHT, OPEN_GAP
from ..objects.mesh import PreparedObject

HOVER_CLEARANCE = 0.03
"""The hand starts with the fingertips this far above the object's top [m]."""
TIP_MIN_Z = 0.01
"""Lowest fingertip height at grasp [m]."""
TIP_BELOW_TOP = 0.05
"""tip_z = top + 1 cm - 6 cm: the fingertips end this far below the object's top [m]."""
MAX_REDRAWS = 64


@dataclass
class Scenario:
    """Initial conditions of ``object_count x trial_count`` trials; arrays of shape [O, T, ...]."""

    position: np.ndarray
    """Initial centre-of-mass position [m], [O, T, 3]."""
    quat: np.ndarray
    """Initial orientation, quaternion (x, y, z, w), [O, T, 4]."""
    mass: np.ndarray
    """Object mass [kg], [O, T]."""
    difficulty: np.ndarray
    """Peak shake speed [m/s], [O, T]."""
    hover_z: np.ndarray
    """Palm-centre height at start [m], [O, T]."""
    grasp_z: np.ndarray
    """Palm-centre height at grasp [m], [O, T]."""
    width: np.ndarray
    """Object width along x inside the finger band at grasp height [m], [O, T]."""
    fits: np.ndarray
    """Whether a pose that fits the gap was found, [O, T], bool."""


def trial_rng(seed: int, obj_name: str, trial: int) -> np.random.Generator:
    """The trial's own random stream, stable across processes and Python versions."""
    digest = hashlib.sha256(f"trial/{seed}/{obj_name}/{trial}".encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


def make_scenario(
    objects: list[PreparedObject],
    trial_count: int,
    trial_cfg: TrialConfig,
    difficulty: float,
    seed: int,
) -> Scenario:
    """Draw the initial conditions of every (object, trial) per docs/protocol.md, "One trial"."""
    O, T = len(objects), trial_count
    pos = np.zeros((O, T, 3))
    quat = np.zeros((O, T, 4))
    mass = np.zeros((O, T))
    diff = np.zeros((O, T))
    hover = np.zeros((O, T))
    grasp = np.zeros((O, T))
    width = np.zeros((O, T))
    fits = np.zeros((O, T), dtype=bool)
    limit = OPEN_GAP - trial_cfg.fit_clearance
    for o, obj in enumerate(objects):
        cloud = _fit_cloud(obj)
        for t in range(T):
            rng = trial_rng(seed, obj.name, t)
            best = None
            for _ in range(MAX_REDRAWS):
                k = rng.choice(len(obj.poses), p=obj.pose_prob)
                yaw = rng.uniform(0.0, 2.0 * np.pi)
                R = Rotation.from_euler("z", yaw).as_matrix() @ obj.poses[k]
                cand = _pose_geometry(cloud, R)
                if best is None or cand[2] < best[3]:  # the narrowest so far
                    best = (R, *cand)
                if cand[2] <= limit:
                    best = (R, *cand)
                    break
            R, rest_z, top, w, mid = best
            fits[o, t] = w <= limit
            offset = rng.uniform(-trial_cfg.pose_offset, trial_cfg.pose_offset, 2)
            if trial_cfg.placement == "extent":
                # Same draws as 'com'; the x offset is narrowed so the placed extent keeps within the limit.
                offset[0] *= min(1.0, max(0.0, (limit - w) / 2) / trial_cfg.pose_offset) if trial_cfg.pose_offset else 0.0
                offset -= mid
            pos[o, t] = (offset[0], offset[1], rest_z)
            quat[o, t] = Rotation.from_matrix(R).as_quat()  # scalar-last, as Warp
            if trial_cfg.mass_mode == "uniform":
                mass[o, t] = rng.uniform(trial_cfg.mass_min, trial_cfg.mass_max)
            else:
                mass[o, t] = np.clip(obj.mass, trial_cfg.mass_min, trial_cfg.mass_max)
            if trial_cfg.difficulties:
                # bench: global trial i = 4 t + o over its 4 objects uses difficulties[(i // 4) % 4], which
                # is difficulties[t % 4]: written per trial so a batch split by objects keeps it.
                diff[o, t] = trial_cfg.difficulties[t % len(trial_cfg.difficulties)]
            else:
                diff[o, t] = difficulty
            tip_grasp = max(TIP_MIN_Z, top - TIP_BELOW_TOP)
            tip_start = top + HOVER_CLEARANCE
            palm_above_tip = FINGER_DROP + FINGER_HEIGHT / 2
            hover[o, t] = tip_start + palm_above_tip
            grasp[o, t] = tip_grasp + palm_above_tip
            width[o, t] = w
    return Scenario(pos, quat, mass, diff, hover, grasp, width, fits)


def reach_past_fingers(objects: list[PreparedObject], scenario: Scenario) -> np.ndarray:
    """How far each placed object reaches past a neutral finger's inner face (x = +-OPEN_GAP / 2) at
    grasp height [m], shape [O, T]; positive where the descending finger would come down on it."""
    out = np.zeros(scenario.position.shape[:2])
    for o, obj in enumerate(objects):
        cloud = _fit_cloud(obj)
        for t in range(out.shape[1]):
            p = cloud @ Rotation.from_quat(scenario.quat[o, t]).as_matrix().T + scenario.position[o, t]
            x = p[_finger_band(p[:, 2]), 0]
            out[o, t] = max(x.max(), -x.min()) - OPEN_GAP / 2
    return out


def _fit_cloud(obj: PreparedObject) -> np.ndarray:
    """The points the fit is judged on: mesh vertices and contact samples [m], float64."""
    return np.concatenate([obj.vertices, obj.points.astype(np.float64)])


def _finger_band(z: np.ndarray) -> np.ndarray:
    """Mask of the heights z [m] (floor at 0) the fingers span at grasp: from the tip up one finger height."""
    tip = max(TIP_MIN_Z, z.max() - TIP_BELOW_TOP)
    band = (z >= tip) & (z <= tip + FINGER_HEIGHT)
    if band.any():
        return band
    # An object lower than the lowest fingertip height (under 1 cm in this pose) lies wholly below the
    # band: judge it on all its points rather than on none.
    above = z >= tip
    return above if above.any() else np.ones_like(z, dtype=bool)


def _pose_geometry(cloud: np.ndarray, R: np.ndarray) -> tuple[float, float, float, np.ndarray]:
    """(centre-of-mass height at rest, top height, width along x in the finger band, middle of the x and y
    extent in the band relative to the centre of mass [2]) for rotation R."""
    p = cloud @ R.T
    rest_z = -p[:, 2].min()
    z = p[:, 2] + rest_z
    top = z.max()
    xy = p[_finger_band(z), :2]
    lo, hi = xy.min(0), xy.max(0)
    return float(rest_z), float(top), float(hi[0] - lo[0]), (lo + hi) / 2
