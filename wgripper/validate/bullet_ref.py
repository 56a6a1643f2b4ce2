"""A second reference: the same trials replayed in Bullet (pybullet), beside the MuJoCo replay.

PROTOCOL v2, "Validation", names MuJoCo as the reference and pybullet as a second opinion. Where wgripper
and MuJoCo disagree on a trial, Bullet says whether the disagreement is wgripper's or lies between
established engines: its contact is another scheme altogether (velocity-level impulses with a persistent
four-point manifold per convex pair, two friction directions each clamped to mu f_n, spinning friction
clamped on its own), so MuJoCo-vs-Bullet agreement measures how far two reference engines built to the same
text part.

Everything that defines a trial is shared with ``mujoco_ref``: the ``Scenario``, the schedule
(``schedule_targets``), the finger solids as convex pieces of the design's field (``finger_pieces``), the
objects' convex hulls or coacd decompositions (``object_geometry``) and the labels. The model, per
environment (``mujoco_ref.SPACING`` apart along x, many in one world):

- **hand**: a fixed-base multibody: two massless-in-effect links on slide joints x and y, the palm on a
  slide joint z (its box 16 x 6 x 2 cm, 0.5 kg), and the two fingers (0.05 kg each) on slide joints toward
  the centre. Each hand axis is driven like MuJoCo's position and velocity actuators, each clamped to
  ``HAND_FORCE``: f = clip(kp (x* - x)) + clip(kv (v* - v)); gravity on palm and fingers is compensated
  on the z axis (MuJoCo's gravcomp). Each finger: f = clip(kp (s* - s) - kv s', +-F_grip). The fingers are
  coupled by a gear constraint (s0 = s1), and collide with each other and with the object (the palm and
  each finger, parent and child, do not collide with each other, as in MuJoCo).
- **object**: a free body with the trial's mass, its principal inertia, and its convex parts.
- **contact**: Coulomb friction mu on every pair (each body carries sqrt(mu): Bullet multiplies the two) and
  spinning friction mu x torsion_length (Bullet's combined spinning friction is s_a f_b + f_a s_b, so each
  body carries sqrt(mu) torsion_length / 2; measured in tests). Bullet grows every convex hull by its
  collision margin: the objects' is set to ``MARGIN`` and the fingers' is Bullet's ``LINK_MARGIN``, and both
  are eroded by theirs first, so the margin rounds edges and leaves the faces where the field and the mesh
  put them (boxes keep their margin inside). dt ``DT``, ``SOLVER_ITERATIONS`` iterations of Bullet's
  multibody solver; body damping off.
- **labels**: as ``mujoco_ref`` (rest height at t = 0.2 s; grasp at t = 2.0 s; shake at t = 3.0 s, moved
  less than shake_radius in the hand since t = 2.0 s, and within the turn bound where one is set).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..config import Preset, get_preset
from ..gripper.design import FINGER_DROP, FINGER_HEIGHT, FINGER_THICKNESS, FINGER_WIDTH, OPEN_GAP, PALM_MASS, PALM_SIZE
from ..objects.mesh import PreparedObject
from ..sim.scenario import Scenario
from . import mujoco_ref as mj
from .mujoco_ref import (
    FIELD_TOLERANCE, FINGER_KP, FINGER_KV, FINGER_MASS, GRASP_TIME, HAND_FORCE, HAND_KP, HAND_KV, HOLD_START,
    SETTLE_END, SPACING, TRIAL_END, FingerPieces, MujocoTrials, ObjectGeometry,
)

DT = 0.00025
"""Bullet's step [s]: the MuJoCo reference's (``mujoco_ref.DT``); ``scripts/second_opinion.py --dt``
measures the labels' convergence in it."""
SOLVER_ITERATIONS = 100
"""Iterations of Bullet's sequential-impulse solver per step (its default is 50)."""
MARGIN = 1.0e-4
"""Collision margin of the objects' convex parts [m]; Bullet's default 1 mm grows a hull by that much all
round. Their parts are eroded by it first (``_eroded``), so the margin rounds their edges and moves no face."""
LINK_MARGIN = 1.0e-3
"""Bullet's collision margin of a multibody link's convex hulls [m] (the fingers'), which changeDynamics
cannot change (pybullet 3.2.7 drops the whole call); the finger pieces' faces that look along the closing
axis are eroded by it, so the margin moves them back to the field."""
LINK_MASS = 1.0e-3
"""Mass of each of the two links that carry the hand's x and y slides [kg] (Bullet needs a positive one)."""

# Link indices of the hand multibody.
_X, _Y, _PALM, _F0, _F1 = range(5)


def contact_coefficients(mu: float, torsion_length: float) -> tuple[float, float]:
    """(lateral, spinning) friction each body carries so that every pair gets Coulomb mu and a torque bound of
    mu x torsion_length x f_n: Bullet combines lateral friction as f_a f_b and spinning friction as
    s_a f_b + f_a s_b (tests/validate/test_bullet_ref.py measures both)."""
    lateral = float(np.sqrt(mu))
    return lateral, float(lateral * torsion_length / 2.0)


def _eroded(points: np.ndarray, margin: float, min_normal_x: float = 0.0) -> np.ndarray:
    """Vertices of the convex hull of ``points`` [k, 3] with every face whose normal has |n_x| >=
    ``min_normal_x`` moved inward by ``margin`` [m]: Bullet adds the margin back all round (a Minkowski sum
    with a ball), so those faces end where they were. The hull unchanged if it is too thin for that."""
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    hull = ConvexHull(points)
    eq = hull.equations.copy()  # n . x + d <= 0 inside
    eq[:, 3] += margin * (np.abs(eq[:, 0]) >= min_normal_x)
    inside = points[hull.vertices].mean(axis=0)
    if margin <= 0 or np.max(eq[:, :3] @ inside + eq[:, 3]) >= -1e-9:
        return points[hull.vertices]
    try:
        return HalfspaceIntersection(eq, inside).intersections
    except Exception:  # qhull: the eroded region is degenerate
        return points[hull.vertices]


def _obj_text(parts: Sequence[np.ndarray]) -> str:
    """A Wavefront OBJ of convex parts, one object each: Bullet loads such a file as a compound of hulls."""
    from scipy.spatial import ConvexHull

    lines, base = [], 1
    for i, v in enumerate(parts):
        v = np.asarray(v, dtype=np.float64)
        hull = ConvexHull(v)
        verts = v[hull.vertices]
        index = {int(j): n for n, j in enumerate(hull.vertices)}
        lines.append(f"o part{i}")
        lines += [f"v {a:.9g} {b:.9g} {c:.9g}" for a, b, c in verts]
        lines += [f"f {index[a] + base} {index[b] + base} {index[c] + base}" for a, b, c in hull.simplices]
        base += len(verts)
    return "\n".join(lines) + "\n"


def _principal(inertia_per_mass: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(principal moments per kg [3], rotation R [3, 3] whose columns are the principal axes, det +1)."""
    w, R = np.linalg.eigh(0.5 * (inertia_per_mass + inertia_per_mass.T))
    if np.linalg.det(R) < 0:
        R[:, 2] *= -1.0
    return np.maximum(w, 1e-12), R


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions x y z w."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def _matrix_quat(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_quat()  # x y z w


class _World:
    """One pybullet world replaying a batch of (object, trial) pairs side by side."""

    def __init__(self, p, client: int, folder: Path, objects, geometries, scenario, pairs, fingers, trial,
                 dt: float, iterations: int, margin: float):
        self.p, self.c = p, client
        lateral, spinning = contact_coefficients(trial.mu, trial.torsion_length)
        p.resetSimulation(physicsClientId=client)
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=client)
        p.setPhysicsEngineParameter(fixedTimeStep=dt, numSolverIterations=iterations, numSubSteps=0,
                                    physicsClientId=client)

        def dynamics(body: int, link: int, collider: bool = True) -> None:
            # Not collisionMargin here: on a multibody link pybullet ignores the whole call with it.
            p.changeDynamics(body, link, lateralFriction=lateral, spinningFriction=spinning, rollingFriction=0.0,
                             restitution=0.0, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                             physicsClientId=client)
            info = p.getDynamicsInfo(body, link, physicsClientId=client)
            if collider and (abs(info[1] - lateral) > 1e-9 or abs(info[7] - spinning) > 1e-9):
                raise RuntimeError(f"pybullet did not take the friction of body {body} link {link}")

        floor = p.createMultiBody(0.0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client),
                                  physicsClientId=client)
        dynamics(floor, -1)
        finger_shapes = []
        for f, fp in enumerate(fingers):
            if fp.box is not None:
                cx, hx = fp.box
                s = p.createCollisionShape(p.GEOM_BOX, halfExtents=[hx, FINGER_WIDTH / 2, FINGER_HEIGHT / 2],
                                           collisionFramePosition=[cx, 0.0, 0.0], physicsClientId=client)
            else:
                file = folder / f"finger{f}.obj"
                file.write_text(_obj_text([_eroded(v, LINK_MARGIN, 0.3) for v in fp.pieces]))
                s = p.createCollisionShape(p.GEOM_MESH, fileName=str(file), physicsClientId=client)
            finger_shapes.append(s)
        palm = p.createCollisionShape(p.GEOM_BOX, halfExtents=list(np.array(PALM_SIZE) / 2), physicsClientId=client)
        shapes, principal = {}, {}
        for o in sorted({o for o, _ in pairs}):
            principal[o] = _principal(objects[o].inertia_per_mass)
            R = principal[o][1]
            file = folder / f"object{o}.obj"
            file.write_text(_obj_text([_eroded(v @ R, margin) for v in geometries[o].parts]))
            shapes[o] = p.createCollisionShape(p.GEOM_MESH, fileName=str(file), physicsClientId=client)
        fx = OPEN_GAP / 2 + FINGER_THICKNESS / 2
        self.hands, self.objects, self.rot_quat = [], [], []
        flags = p.URDF_USE_SELF_COLLISION | p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
        t, w, h = FINGER_THICKNESS, FINGER_WIDTH, FINGER_HEIGHT
        finger_inertia = list(FINGER_MASS / 12 * np.array([w * w + h * h, t * t + h * h, t * t + w * w]))
        for e, (o, k) in enumerate(pairs):
            ex = e * SPACING
            hand = p.createMultiBody(
                baseMass=0.0, basePosition=[ex, 0.0, 0.0], physicsClientId=client, flags=flags,
                linkMasses=[LINK_MASS, LINK_MASS, PALM_MASS, FINGER_MASS, FINGER_MASS],
                linkCollisionShapeIndices=[-1, -1, palm, finger_shapes[0], finger_shapes[1]],
                linkVisualShapeIndices=[-1] * 5,
                linkPositions=[[0, 0, 0], [0, 0, 0], [0, 0, 0], [-fx, 0, -FINGER_DROP], [fx, 0, -FINGER_DROP]],
                linkOrientations=[[0, 0, 0, 1]] * 5,
                linkInertialFramePositions=[[0, 0, 0]] * 5, linkInertialFrameOrientations=[[0, 0, 0, 1]] * 5,
                linkParentIndices=[0, 1, 2, 3, 3],
                linkJointTypes=[p.JOINT_PRISMATIC] * 5,
                linkJointAxis=[[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0], [-1, 0, 0]],
            )
            for link in range(5):
                dynamics(hand, link, collider=link >= _PALM)
            for link in (_F0, _F1):  # MuJoCo's slide range 0..max_slide
                p.changeDynamics(hand, link, localInertiaDiagonal=finger_inertia, jointLowerLimit=0.0,
                                 jointUpperLimit=trial.max_slide, physicsClientId=client)
            # Joint motors off: the drives are torques computed each step.
            p.setJointMotorControlArray(hand, list(range(5)), p.VELOCITY_CONTROL, forces=[0.0] * 5,
                                        physicsClientId=client)
            p.resetJointState(hand, _PALM, float(scenario.hover_z[o, k]), physicsClientId=client)
            gear = p.createConstraint(hand, _F0, hand, _F1, p.JOINT_GEAR, [1, 0, 0], [0, 0, 0], [0, 0, 0],
                                      physicsClientId=client)
            p.changeConstraint(gear, gearRatio=-1.0, maxForce=1.0e4, erp=0.2, physicsClientId=client)
            moments, R = principal[o]
            m = float(scenario.mass[o, k])
            q_rot = _matrix_quat(R)
            q = _quat_mul(np.asarray(scenario.quat[o, k], dtype=np.float64), q_rot)
            pos = scenario.position[o, k]
            body = p.createMultiBody(baseMass=m, baseCollisionShapeIndex=shapes[o],
                                     basePosition=[ex + pos[0], pos[1], pos[2]], baseOrientation=list(q),
                                     physicsClientId=client)
            dynamics(body, -1)
            p.changeDynamics(body, -1, localInertiaDiagonal=list(moments * m), collisionMargin=margin,
                             physicsClientId=client)
            self.hands.append(hand)
            self.objects.append(body)
            self.rot_quat.append(q_rot * np.array([-1.0, -1.0, -1.0, 1.0]))  # conjugate: back to the object frame
        self.ex = np.arange(len(pairs)) * SPACING

    def joints(self) -> tuple[np.ndarray, np.ndarray]:
        """(positions [E, 5], velocities [E, 5]) of every hand's slides."""
        p, c = self.p, self.c
        q = np.zeros((len(self.hands), 5))
        v = np.zeros((len(self.hands), 5))
        for i, h in enumerate(self.hands):
            st = p.getJointStates(h, range(5), physicsClientId=c)
            q[i] = [s[0] for s in st]
            v[i] = [s[1] for s in st]
        return q, v

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(centre of mass relative to each environment's hand axis [E, 3], orientation x y z w of the
        object's own frame [E, 4])."""
        pos = np.zeros((len(self.objects), 3))
        quat = np.zeros((len(self.objects), 4))
        for i, b in enumerate(self.objects):
            x, q = self.p.getBasePositionAndOrientation(b, physicsClientId=self.c)
            pos[i] = (x[0] - self.ex[i], x[1], x[2])
            quat[i] = _quat_mul(np.asarray(q), self.rot_quat[i])
        return pos, quat

    def apply(self, forces: np.ndarray) -> None:
        for h, f in zip(self.hands, forces):
            self.p.setJointMotorControlArray(h, list(range(5)), self.p.TORQUE_CONTROL, forces=list(f),
                                             physicsClientId=self.c)

    def finger_penetration(self) -> np.ndarray:
        """Deepest object-finger penetration per environment now [m] (0 without contact)."""
        out = np.zeros(len(self.objects))
        for i, (b, h) in enumerate(zip(self.objects, self.hands)):
            for cp in self.p.getContactPoints(bodyA=b, bodyB=h, physicsClientId=self.c):
                if cp[4] in (_F0, _F1):
                    out[i] = max(out[i], -cp[8])
        return out


def run_bullet_trials(
    objects: Sequence[PreparedObject],
    scenario: Scenario,
    control: np.ndarray,
    preset: str | Preset = "design",
    *,
    envs_per_world: int = 16,
    field_tolerance: float = FIELD_TOLERANCE,
    geometries: Sequence[ObjectGeometry] | None = None,
    fingers: tuple[FingerPieces, FingerPieces] | None = None,
    dt: float = DT,
    solver_iterations: int = SOLVER_ITERATIONS,
    margin: float = MARGIN,
    progress_fn: Callable[[int, int], None] | None = None,
    warp: np.ndarray | None = None,
) -> MujocoTrials:
    """Replay every (object, trial) of ``scenario`` with one design in Bullet (``mujoco_ref.run_mujoco_trials``'
    arguments and result; ``info['engine']`` is 'bullet').

    Args:
        fingers: the finger pieces to use (default ``finger_pieces`` of ``control`` at ``field_tolerance``),
            so a caller that replays in both engines builds them once.
        warp: a warped design's warp [m], shape [2, WARP_SIZE] (as ``run_mujoco_trials``).
        dt: Bullet's step [s]; solver_iterations: its solver's iterations per step; margin: the convex
            shapes' collision margin [m].
    """
    try:
        import pybullet as p
    except ImportError as exc:
        raise ImportError("the Bullet replay needs pybullet: pip install 'wgripper[validate]'") from exc

    mj._check_scenario(objects, scenario)
    control = mj._check_control(control)
    if not (isinstance(envs_per_world, (int, np.integer)) and envs_per_world >= 1):
        raise ValueError(f"envs_per_world must be a positive integer, got {envs_per_world!r}")
    if not (isinstance(dt, (float, int)) and 0.0 < dt <= 0.002):
        raise ValueError(f"dt must be in (0, 0.002] s, got {dt!r}")
    if not (isinstance(solver_iterations, (int, np.integer)) and 1 <= solver_iterations <= 10000):
        raise ValueError(f"solver_iterations must be an integer in [1, 10000], got {solver_iterations!r}")
    if not (isinstance(margin, (float, int)) and 0.0 <= margin <= 0.01):
        raise ValueError(f"margin must be in [0, 0.01] m, got {margin!r}")
    trial = get_preset(preset).trial
    t_setup = time.perf_counter()
    if fingers is None:
        warp = mj._check_warp(warp)
        fingers = tuple(mj.finger_pieces(control[f], f, field_tolerance, warp=None if warp is None else warp[f])
                        for f in range(2))
    if geometries is None:
        geometries = [mj.object_geometry(o) for o in objects]
    elif len(geometries) != len(objects):
        raise ValueError(f"geometries must have one entry per object ({len(objects)}), got {len(geometries)}")
    setup = time.perf_counter() - t_setup
    O, T = scenario.mass.shape
    grasp, shake = np.zeros((O, T), dtype=bool), np.zeros((O, T), dtype=bool)
    rest_z, final_slide, hold_pen = np.zeros((O, T)), np.zeros((O, T)), np.zeros((O, T))
    final_pos, final_palm = np.zeros((O, T, 3)), np.zeros((O, T, 3))
    pairs_all = [(o, k) for o in range(O) for k in range(T)]
    steps = int(round(TRIAL_END / dt))
    k_rest, k_grasp, k_hold = (int(round(x / dt)) for x in (SETTLE_END, GRASP_TIME, HOLD_START))
    times = (np.arange(steps) + 1) * dt
    f_grip = trial.grip_force
    # Gravity on the palm and fingers, carried outside the drives' bound (MuJoCo: gravcomp="1").
    carried = (PALM_MASS + 2 * FINGER_MASS) * 9.81
    bound_turn = trial.shake_turn_cos > 0.0
    client = p.connect(p.DIRECT)
    wall = 0.0
    try:
        with tempfile.TemporaryDirectory(prefix="wgripper_bullet_") as tmp:
            for start in range(0, len(pairs_all), envs_per_world):
                pairs = pairs_all[start:start + envs_per_world]
                t0 = time.perf_counter()
                world = _World(p, client, Path(tmp), objects, geometries, scenario, pairs, fingers, trial, dt,
                               int(solver_iterations), float(margin))
                E = len(pairs)
                pos_t = np.zeros((E, steps, 3))
                vel_t = np.zeros((E, steps, 3))
                for i, (o, k) in enumerate(pairs):
                    pos_t[i], vel_t[i], slide = mj.schedule_targets(
                        times, scenario.hover_z[o, k], scenario.grasp_z[o, k], float(scenario.difficulty[o, k]), trial)
                setup += time.perf_counter() - t0
                t0 = time.perf_counter()
                forces = np.zeros((E, 5))
                pen = np.zeros(E)
                turn_dot = np.ones(E)
                rest = com_g = quat_g = pinch_g = None
                for s in range(steps):
                    q, v = world.joints()
                    fp = np.clip(HAND_KP * (pos_t[:, s] - q[:, :3]), -HAND_FORCE, HAND_FORCE)
                    fv = np.clip(HAND_KV * (vel_t[:, s] - v[:, :3]), -HAND_FORCE, HAND_FORCE)
                    forces[:, :3] = fp + fv
                    forces[:, 2] += carried
                    forces[:, 3:] = np.clip(FINGER_KP * (slide[s] - q[:, 3:]) - FINGER_KV * v[:, 3:], -f_grip, f_grip)
                    world.apply(forces)
                    p.stepSimulation(physicsClientId=client)
                    n = s + 1
                    if n == k_rest:
                        rest = world.object_pose()[0][:, 2]
                    if k_hold < n <= k_grasp:
                        pen = np.maximum(pen, world.finger_penetration())
                    if n == k_grasp:
                        com_g, quat_g = world.object_pose()
                        pinch_g = world.joints()[0][:, :3] - (0.0, 0.0, FINGER_DROP)
                    elif n > k_grasp and bound_turn:
                        turn_dot = np.minimum(turn_dot, np.abs(np.sum(world.object_pose()[1] * quat_g, axis=1)))
                wall += time.perf_counter() - t0
                com, _ = world.object_pose()
                q, _ = world.joints()
                palm = q[:, :3]
                pinch = palm - (0.0, 0.0, FINGER_DROP)
                for i, (o, k) in enumerate(pairs):
                    grasp[o, k], shake[o, k] = mj.trial_outcome(trial, rest[i], com_g[i], pinch_g[i], com[i], pinch[i],
                                                                turn_dot[i])
                    rest_z[o, k], final_slide[o, k], hold_pen[o, k] = rest[i], q[i, 3], pen[i]
                    final_pos[o, k], final_palm[o, k] = com[i], palm[i]
                if progress_fn is not None:
                    progress_fn(min(start + envs_per_world, len(pairs_all)), len(pairs_all))
    finally:
        p.disconnect(client)
    info = {"engine": "bullet", "version": str(p.getAPIVersion()), "dt": dt,
            "solver_iterations": int(solver_iterations),
            "margin": float(margin), "envs_per_world": envs_per_world, "threads": 1}
    return MujocoTrials(
        grasp=grasp, shake=shake, rest_z=rest_z, final_position=final_pos, final_palm=final_palm,
        final_slide=final_slide, hold_penetration=hold_pen, unstable=np.zeros((O, T), dtype=bool),
        fingers=fingers, geometries=list(geometries), setup_time=setup, wall_time=wall, info=info,
    )
