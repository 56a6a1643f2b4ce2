"""The linearly implicit step of the contact: object and finger slide together, one small solve per world.

Contact springs stiff enough for rigid contact (docs/protocol.md, "Contact": at most 1 mm deep while
holding) are far beyond what explicit integration of a 50 g object or a 100 g slide can carry at a
millisecond step. So the step takes the contact forces at the end of the step, linearised in the
velocity change (backward Euler on the springs and dampers, as in Baraff & Witkin, "Large steps in cloth
simulation", 1998, Eq. (6)):

    (M + dt * A) dv = dt * f,

where the generalised velocity is (object linear [3], object angular [3], finger slide [1]), M holds the
object's mass and world-frame inertia and the slide's mass, A = sum of (implicit weight) j j^T over the
contact rows j that ``finger_contact.eval_contact`` accumulated (plus the slide drive's own gains while
it is not saturated), and f the contact wrench, the slide's contact force and its drive. The object's
share goes back into Newton's ``body_f`` as the effective wrench M dv / dt, so Newton's integrator
applies it; the slide's velocity change goes to ``hand_schedule.advance_schedule``.

The 7 x 7 system is solved in closed form by blocks (3 x 3 inverses and a Schur complement), which is
differentiable like every other kernel here.

Two things a linear step does not know, added in contact v3.2:
- each touching pair's normal force as resolved, f_n - imp_n (j . dv) summed over its samples, which the
  next step's friction is clamped with (``finger_contact.pair_force``, ``StepBuffers.cone``);
- a floor only pushes: where the resolved floor force would pull the object down (it lifts off), the
  floor's rows are taken out and the step is solved again without them.
"""

import warp as wp

from .finger_contact import NORMAL_SLOT_COUNT, PAIR_FLOOR
from .hand_schedule import slide_target


@wp.func
def solve6(a11: wp.mat33, a12: wp.mat33, a22: wp.mat33, b1: wp.vec3, b2: wp.vec3):
    """Solve [[a11, a12], [a12^T, a22]] (x1, x2) = (b1, b2) for a symmetric positive definite 6 x 6."""
    inv11 = wp.inverse(a11)
    s = a22 - wp.transpose(a12) * inv11 * a12
    x2 = wp.inverse(s) * (b2 - wp.transpose(a12) * (inv11 * b1))
    x1 = inv11 * (b1 - a12 * x2)
    return x1, x2


@wp.func
def solve7(a11: wp.mat33, a12: wp.mat33, a22: wp.mat33, c1: wp.vec3, c2: wp.vec3, alpha: float, b1: wp.vec3,
           b2: wp.vec3, beta: float):
    """(object linear, object angular, slide) velocity changes of [[K, c], [c^T, alpha]] x = (b, beta), K the
    6 x 6 object block: by the Schur complement on the slide."""
    kb1, kb2 = solve6(a11, a12, a22, b1, b2)
    kc1, kc2 = solve6(a11, a12, a22, c1, c2)
    y = (beta - wp.dot(c1, kb1) - wp.dot(c2, kb2)) / (alpha - wp.dot(c1, kc1) - wp.dot(c2, kc2))
    return kb1 - kc1 * y, kb2 - kc2 * y, y


@wp.kernel
def solve_contact_step(
    # In:
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    body_mass: wp.array[float],
    body_inertia: wp.array[wp.mat33],
    world_grip_force: wp.array[float],
    finger_force: wp.array[float],
    implicit_mat: wp.array2d[wp.mat33],
    implicit_vec: wp.array2d[wp.vec3],
    implicit_slide: wp.array[float],
    step_in: wp.array[int],
    slide_in: wp.array[float],
    slide_vel_in: wp.array[float],
    dt: float,
    max_slide: float,
    close_time: float,
    slide_mass: float,
    drive_kp: float,
    drive_kd: float,
    contact_wrench: wp.array[wp.spatial_vector],
    normal: wp.array2d[wp.vec2],
    normal_row: wp.array2d[wp.spatial_vector],
    floor_mat: wp.array2d[wp.mat33],
    floor_wrench: wp.array[wp.spatial_vector],
    # Out:
    body_f_out: wp.array[wp.spatial_vector],
    slide_dv_out: wp.array[float],
    cone_out: wp.array2d[float],
):
    """Replace each world's contact wrench by the implicit one and give the slide's velocity change.

    body_mass [kg], body_inertia (body frame) [kg m^2]: Newton's model arrays, shape [world_count].
    contact_wrench: the contact wrench at the end of the step (force, torque about the centre of mass)
        [N], [N m], shape [world_count].
    body_f_out: the effective wrench M dv / dt for Newton's integrator, shape [world_count].
    finger_force: contact force on the coupled slide [N]; slide_in [m], slide_vel_in [m/s].
    implicit_mat / implicit_vec / implicit_slide: the blocks of dt * A (see ``eval_contact``).
    slide_dv_out: the slide's velocity change over the step [m/s], shape [world_count].
    normal / normal_row: each touching pair's explicit normal force and the implicit row of its change
        (``finger_contact.add_normal``), shape [world_count, NORMAL_SLOTS].
    floor_mat / floor_wrench: the floor's share of implicit_mat and contact_wrench (``finger_contact.
        add_floor``).
    cone_out: each pair's normal force as this step resolves it [N], the next step's friction cone
        (``finger_contact.pair_force``), shape [world_count, NORMAL_SLOTS].

    A floor that the linear step would have pull the object down (its resolved normal force below zero:
    the object lifts off) is taken out and the step solved again without it. The implicit weights make
    a resting object's explicit floor force its weight plus about (2 k dt + c) g dt, some 4 N at the
    default numerics, so without this a lift had to carry that much more than the weight by friction
    (a 1.5 N pinch lifted nothing of the bench, where the reference engines lift 45-75%).
    """
    world = wp.tid()
    t = float(step_in[world] + 1) * dt
    s = slide_in[world]
    s_vel = slide_vel_in[world]
    grip = world_grip_force[world]

    # Each finger's position drive, clamped to F_grip; implicit in its own gains while not saturated.
    target = slide_target(t - dt, close_time, max_slide)
    drive = drive_kp * (target - s - dt * s_vel) - drive_kd * s_vel
    drive_imp = float(0.0)
    if drive > grip:
        drive = grip
    elif drive < -grip:
        drive = -grip
    else:
        drive_imp = 2.0 * dt * (drive_kp * dt + drive_kd)

    m = body_mass[world]
    R = wp.quat_to_matrix(wp.transform_get_rotation(body_q[world]))
    inertia = R * body_inertia[world] * wp.transpose(R)
    a11 = wp.identity(n=3, dtype=float) * m + implicit_mat[world, 0]
    a12 = implicit_mat[world, 1]
    a22 = inertia + implicit_mat[world, 2]
    c1 = implicit_vec[world, 0]
    c2 = implicit_vec[world, 1]
    alpha = slide_mass + implicit_slide[world] + drive_imp

    wrench = contact_wrench[world]
    b1 = wp.spatial_top(wrench) * dt
    b2 = wp.spatial_bottom(wrench) * dt
    beta = (2.0 * drive + finger_force[world]) * dt

    dv, dw, y = solve7(a11, a12, a22, c1, c2, alpha, b1, b2, beta)
    floor = normal[world, PAIR_FLOOR]
    floor_row = normal_row[world, PAIR_FLOOR]
    lifted = False
    if floor[0] > 0.0:
        if floor[0] - wp.dot(wp.spatial_top(floor_row), dv) - wp.dot(wp.spatial_bottom(floor_row), dw) < 0.0:
            lifted = True
            fw = floor_wrench[world]
            dv, dw, y = solve7(a11 - floor_mat[world, 0], a12 - floor_mat[world, 1], a22 - floor_mat[world, 2], c1,
                               c2, alpha, b1 - wp.spatial_top(fw) * dt, b2 - wp.spatial_bottom(fw) * dt, beta)
    # The gyroscopic torque -w x I w, implicitly: one Newton step on I (w2 - w1) + dt w2 x I w2 = 0 from
    # the contact-solved w1 (Bullet's implicit gyroscopic step). Newton's integrator adds the explicit
    # -w x I w of the start velocity, which light elongated objects (a chair gripped by a leg) turn into
    # a growing spin; the wrench below cancels it, so the body ends the step at w2.
    omega = wp.spatial_bottom(body_qd[world])
    w1 = omega + dw
    jac = inertia + dt * (wp.skew(w1) * inertia - wp.skew(inertia * w1))
    w2 = w1 - wp.inverse(jac) * (dt * wp.cross(w1, inertia * w1))
    torque = (inertia * (w2 - omega)) / dt + wp.cross(omega, inertia * omega)
    body_f_out[world] = wp.spatial_vector(dv * (m / dt), torque)
    slide_dv_out[world] = y
    for slot in range(NORMAL_SLOT_COUNT):  # a constant bound: unrolled, so the adjoint is exact
        row = normal_row[world, slot]
        f_n = normal[world, slot]
        resolved = f_n[0] - wp.dot(wp.spatial_top(row), dv) - wp.dot(wp.spatial_bottom(row), dw) - f_n[1] * y
        if lifted and slot == PAIR_FLOOR:
            resolved = 0.0
        cone_out[world, slot] = wp.max(resolved, 0.0)
