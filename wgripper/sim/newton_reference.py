"""Neutral-finger trials with Newton's own contact pipeline: the reference our custom contact is checked on.

Everything except contact is shared with ``trials``: the scenario (poses, masses, shakes), the
force-bounded coupled slide and the schedule and labels (``kernels.hand_schedule``). Contact here is
Newton's: the object is a convex-hull shape, the fingers are kinematic box bodies (2 x 4 x 6 cm), the
floor is Newton's ground plane, ``CollisionPipeline`` finds the contacts and ``SolverSemiImplicit``
turns them into forces (penalty normal force, viscous friction clamped to mu f_n; kf is kept at 20 N s/m
per contact point, since about 100 would already pass the explicit stability limit c dt / m < 2 for
0.1 kg objects). The contact reaction
on each finger box drives the slide. This path rebuilds a model per batch, which is slow by design
(it exists to check fidelity, not to run searches).
"""

from __future__ import annotations

import time

import numpy as np
import warp as wp

from ..config import Preset, get_preset
from ..gripper.design import FINGER_DROP, FINGER_HEIGHT, FINGER_THICKNESS, FINGER_WIDTH, OPEN_GAP
from ..objects.mesh import PreparedObject
from .layout import WorldLayout
from .scenario import make_scenario

BODIES_PER_WORLD = 3
"""Object, left finger box, right finger box."""


@wp.kernel
def place_finger_boxes(
    # In:
    hand_pos: wp.array[wp.vec3],
    hand_vel: wp.array[wp.vec3],
    finger_slide: wp.array[float],
    finger_slide_vel: wp.array[float],
    half_gap: float,
    half_thickness: float,
    drop: float,
    # Out:
    body_q_out: wp.array[wp.transform],
    body_qd_out: wp.array[wp.spatial_vector],
):
    """Kinematic finger boxes at the hand pose and slide; bodies 3 w + 1 (left) and 3 w + 2 (right)."""
    world = wp.tid()
    hand = hand_pos[world]
    s = finger_slide[world]
    for finger in range(2):
        sign = -1.0
        if finger == 1:
            sign = 1.0
        centre = hand + wp.vec3(sign * (half_gap - s + half_thickness), 0.0, -drop)
        vel = hand_vel[world] + wp.vec3(-sign * finger_slide_vel[world], 0.0, 0.0)
        b = world * 3 + 1 + finger
        body_q_out[b] = wp.transform(centre, wp.quat_identity())
        body_qd_out[b] = wp.spatial_vector(vel, wp.vec3(0.0))


@wp.kernel
def gather_reaction(
    # In:
    body_q: wp.array[wp.transform],
    body_f: wp.array[wp.spatial_vector],
    # Out:
    object_q_out: wp.array[wp.transform],
    finger_force_out: wp.array[float],
):
    """Object pose per world, and the contact force on the finger boxes along their slides [N]."""
    world = wp.tid()
    object_q_out[world] = body_q[world * 3]
    left = wp.spatial_top(body_f[world * 3 + 1])
    right = wp.spatial_top(body_f[world * 3 + 2])
    finger_force_out[world] = left[0] - right[0]


def run_reference_trials(
    objects: list[PreparedObject],
    trials: int,
    difficulty: float = 0.0,
    preset: str | Preset = "bench",
    *,
    seed: int = 0,
    device: str | None = None,
    contact_ke: float = 2.0e4,
    contact_kd: float = 50.0,
    contact_kf: float = 20.0,
) -> dict:
    """Neutral-finger trials with Newton's contact; returns grasp, shake [O, T] and wall seconds."""
    import newton

    from ..kernels import hand_schedule as hs

    p = get_preset(preset)
    trial, sim = p.trial, p.sim
    layout = WorldLayout(1, len(objects), int(trials))
    sc = make_scenario(objects, layout.trial_count, trial, difficulty, seed)
    _, o_idx, t_idx = layout.decode()
    W = layout.world_count
    dev = wp.get_device(device)

    cfg = newton.ModelBuilder.ShapeConfig(ke=contact_ke, kd=contact_kd, kf=contact_kf, mu=trial.mu)
    builder = newton.ModelBuilder(gravity=(0.0, 0.0, -9.81))
    builder.add_ground_plane(cfg=cfg)
    hulls = {}
    for w in range(W):
        o, t = o_idx[w], t_idx[w]
        obj = objects[o]
        if o not in hulls:
            import trimesh

            h = trimesh.Trimesh(obj.vertices, obj.faces).convex_hull
            hulls[o] = newton.Mesh(np.asarray(h.vertices, np.float32), np.asarray(h.faces, np.int32).ravel())
        builder.begin_world()
        mass = float(sc.mass[o, t])
        q0 = wp.transform(wp.vec3(*sc.position[o, t]), wp.quat(*sc.quat[o, t]))
        body = builder.add_link(xform=q0, mass=mass, inertia=wp.mat33(obj.inertia_per_mass * mass), lock_inertia=True)
        builder.add_shape_convex_hull(body, mesh=hulls[o], cfg=cfg)
        for _ in range(2):
            f = builder.add_link(xform=wp.transform(wp.vec3(0.0, 0.0, 1.0), wp.quat_identity()), is_kinematic=True)
            builder.add_shape_box(f, hx=FINGER_THICKNESS / 2, hy=FINGER_WIDTH / 2, hz=FINGER_HEIGHT / 2, cfg=cfg)
        builder.end_world()
    model = builder.finalize(device=dev)
    solver = newton.solvers.SolverSemiImplicit(model)
    pipeline = newton.CollisionPipeline(model)
    contacts = pipeline.contacts()
    states = (model.state(), model.state())
    control = model.control()
    # With joint forces present the solver accumulates contact into a clone of body_f; without, into
    # state.body_f itself, where the finger boxes' reaction can be read.
    control.joint_f = None

    per = lambda a: wp.array(a[o_idx, t_idx].astype(np.float32), dtype=float, device=dev)  # noqa: E731
    hover, grasp_z, diff = per(sc.hover_z), per(sc.grasp_z), per(sc.difficulty)
    grip = wp.full(W, trial.grip_force, dtype=float, device=dev)
    hand0 = np.zeros((W, 3), np.float32)
    hand0[:, 2] = sc.hover_z[o_idx, t_idx]
    hand_pos = wp.array(hand0, dtype=wp.vec3, device=dev)
    z = lambda dtype=float: wp.zeros(W, dtype=dtype, device=dev)  # noqa: E731
    hand_vel, slide, slide_vel, finger_force = z(wp.vec3), z(), z(), z()
    step_index, rest_z, grasp_l, shake_l, nonfinite = z(int), z(), z(int), z(int), z(int)
    object_q, dummy_f = z(wp.transform), z(wp.spatial_vector)

    steps = int(round(3.0 / sim.dt))
    t0 = time.perf_counter()
    for i in range(steps):
        s_in, s_out = states[i % 2], states[1 - i % 2]
        wp.launch(place_finger_boxes, dim=W, inputs=[hand_pos, hand_vel, slide, slide_vel, OPEN_GAP / 2,
                  FINGER_THICKNESS / 2, FINGER_DROP], outputs=[s_in.body_q, s_in.body_qd], device=dev)
        s_in.clear_forces()
        pipeline.collide(s_in, contacts)
        solver.step(s_in, s_out, control, contacts, sim.dt)
        wp.launch(gather_reaction, dim=W, inputs=[s_out.body_q, s_in.body_f], outputs=[object_q, finger_force], device=dev)
        wp.launch(hs.advance_schedule, dim=W, inputs=[
            object_q, hover, grasp_z, diff, grip, finger_force, sim.dt, trial.lift_height, trial.shake_amplitude,
            trial.max_slide, trial.close_time, 2.0 * trial.finger_mass * sim.finger_inertia_scale, sim.drive_kp,
            sim.drive_kd, trial.grasp_margin, trial.shake_radius, FINGER_DROP,
        ], outputs=[step_index, slide, slide_vel, rest_z, hand_pos, hand_vel, grasp_l, shake_l, nonfinite,
                    finger_force, dummy_f], device=dev)
    wp.synchronize_device(dev)
    wall = time.perf_counter() - t0
    return {
        "grasp": layout.unflatten(grasp_l.numpy().astype(bool))[0],
        "shake": layout.unflatten(shake_l.numpy().astype(bool))[0],
        "nonfinite": layout.unflatten(nonfinite.numpy().astype(bool))[0],
        "scenario": sc,
        "wall_time": wall,
    }
