"""Design-dependent contact: object surface points against both finger fields and the floor.

One thread handles a chunk of ``POINTS_PER_THREAD`` surface points of one world's object
(``dim=(world_count, ceil(point_capacity / POINTS_PER_THREAD))``): on the CPU the per-thread cost of
unpacking the kernel's arguments outweighs one point's arithmetic, and the chunk loop has a constant
bound, so Warp unrolls it and the adjoint stays exact. The
normal force is a damped penalty on the depth of the point below the finger's displaced inner face (the
field h of ``finger_field``) or below the floor; friction is a tangential stick spring per point with a
Coulomb clamp (a viscous regularisation chattered under explicit integration). Forces go into Newton's
``body_f`` (world-frame wrench about the centre of mass, linear part first) by atomic adds, and the
reaction along each finger's slide goes into a per-world generalised force.

Every operation is differentiable: the gradient of the wrench with respect to ``design_control`` flows
the bilinear field table and ``finger_height``'s Bernstein weights (checked in ``tests/kernels/test_finger_contact.py``).
"""

import warp as wp

from wgripper.gripper.design import FINGER_DROP, FINGER_HEIGHT, FINGER_THICKNESS, FINGER_WIDTH, H_MAX, OPEN_GAP

from .finger_field import lookup_finger_field

PAD_HALF_WIDTH = wp.constant(FINGER_WIDTH * 0.5)
PAD_HALF_HEIGHT = wp.constant(FINGER_HEIGHT * 0.5)
PAD_THICKNESS = wp.constant(FINGER_THICKNESS)
PAD_DROP = wp.constant(FINGER_DROP)
HALF_OPEN_GAP = wp.constant(OPEN_GAP * 0.5)
FIELD_REACH = wp.constant(H_MAX)

CONTACT_LEFT = wp.constant(0)
CONTACT_RIGHT = wp.constant(1)
CONTACT_FLOOR = wp.constant(2)
CONTACT_TWIST = wp.constant(3)
"""Stick slot holding the torsional twist [rad] of (left, right, floor) contact as a vec3."""
STICK_SLOTS = 4

POINTS_PER_THREAD = 16
"""Surface points handled by one thread of ``eval_finger_contact``."""
CHUNK = wp.constant(POINTS_PER_THREAD)


@wp.func
def penalty_contact(
    depth: float,
    normal: wp.vec3,
    v_rel: wp.vec3,
    stick_prev: wp.vec3,
    weight: float,
    mu: float,
    ke: float,
    kd: float,
    kt: float,
    kt_damp: float,
    dt: float,
):
    """Force [N] on the object at one point in contact, and the point's new stick displacement [m].

    depth: penetration along the normal [m] (> 0); normal: unit, pointing into the object's side;
    v_rel: object point velocity minus surface velocity [m/s]; stick_prev: previous stick displacement.
    """
    v_n = wp.dot(v_rel, normal)
    f_n = wp.max(weight * (ke * depth - kd * v_n), 0.0)
    v_t = v_rel - normal * v_n
    stick = stick_prev - normal * wp.dot(stick_prev, normal) + v_t * dt
    f_t = -(weight * kt) * stick - (weight * kt_damp) * v_t
    f_t_len = wp.length(f_t)
    limit = mu * f_n
    if f_t_len > limit:
        f_t = f_t * (limit / (f_t_len + 1.0e-12))
        # Slipping: the spring is reset to the length that carries the Coulomb force.
        stick = -f_t / (weight * kt + 1.0e-12)
    return normal * f_n + f_t, stick


@wp.func
def torsion_contact(
    f_n: float,
    normal: wp.vec3,
    w_rel: wp.vec3,
    twist_prev: float,
    weight: float,
    mu: float,
    torsion_length: float,
    kt: float,
    kt_damp: float,
    dt: float,
):
    """Torsional friction torque [N m] about the normal at one point, and the new twist [rad].

    A stick twist with a Coulomb clamp at mu * torsion_length * f_n (torsional friction as in MuJoCo's
    condim 4): without it a pinch that touches an object on one edge lets the object swing about the
    pinch axis freely. Stiffness and damping are the tangential ones times torsion_length^2.
    """
    w_n = wp.dot(w_rel, normal)
    twist = twist_prev + w_n * dt
    l2 = torsion_length * torsion_length
    tau = -(weight * kt * l2) * twist - (weight * kt_damp * l2) * w_n
    limit = mu * torsion_length * f_n
    if wp.abs(tau) > limit:
        tau = wp.sign(tau) * limit
        twist = -tau / (weight * kt * l2 + 1.0e-20)
    return normal * tau, twist


@wp.func
def finger_penetration(
    field_table: wp.array4d[wp.vec3],
    design: int,
    finger: int,
    p: wp.vec3,
    hand: wp.vec3,
    slide: float,
):
    """(depth [m], outward unit normal) of point p against one finger; depth <= 0 means no contact."""
    v = p[1] - hand[1]
    w = p[2] - (hand[2] - PAD_DROP)
    if wp.abs(v) > PAD_HALF_WIDTH or wp.abs(w) > PAD_HALF_HEIGHT:
        return float(0.0), wp.vec3(0.0)
    sign = 1.0
    if finger == 1:
        sign = -1.0
    # Neutral inner face of this finger, and the point's distance in front of it along the face normal.
    face_x = hand[0] - sign * (HALF_OPEN_GAP - slide)
    ahead = sign * (p[0] - face_x)
    if ahead > FIELD_REACH:
        return float(0.0), wp.vec3(0.0)
    hf = lookup_finger_field(field_table, design, finger, v, w)
    pen = hf[0] - ahead
    if pen <= 0.0 or pen > PAD_THICKNESS + hf[0]:
        return float(0.0), wp.vec3(0.0)
    n = wp.normalize(wp.vec3(sign, -hf[1], -hf[2]))
    return pen * wp.abs(n[0]), n


@wp.func
def point_contact(
    world: int,
    i: int,
    k: int,
    X: wp.transform,
    qd: wp.spatial_vector,
    design: int,
    mu: float,
    contact_scale: float,
    hand: wp.vec3,
    hand_v: wp.vec3,
    slide: float,
    slide_v: float,
    point_position: wp.array[wp.vec3],
    point_weight: wp.array[float],
    field_table: wp.array4d[wp.vec3],
    stick_in: wp.array3d[wp.vec3],
    ke: float,
    kd: float,
    kt: float,
    kt_damp: float,
    torsion_length: float,
    dt: float,
    stick_out: wp.array3d[wp.vec3],
    body_f_out: wp.array[wp.spatial_vector],
    finger_force_out: wp.array[float],
    penetration_out: wp.array[float],
):
    """Contact of surface point k (the object's i-th) against the floor and both fingers."""
    com = wp.transform_get_translation(X)
    p = wp.transform_point(X, point_position[k])
    r = p - com
    omega = wp.spatial_bottom(qd)
    v_p = wp.spatial_top(qd) + wp.cross(omega, r)
    weight = point_weight[k] * contact_scale
    twist_prev = stick_in[world, i, CONTACT_TWIST]
    twist = wp.vec3(0.0)

    force = wp.vec3(0.0)
    torque = wp.vec3(0.0)
    deepest = float(0.0)

    # Floor, z = 0.
    if p[2] < 0.0:
        up = wp.vec3(0.0, 0.0, 1.0)
        f, s = penalty_contact(
            -p[2], up, v_p, stick_in[world, i, CONTACT_FLOOR], weight, mu, ke, kd, kt, kt_damp, dt
        )
        tau, tw = torsion_contact(wp.dot(f, up), up, omega, twist_prev[2], weight, mu, torsion_length, kt, kt_damp, dt)
        force += f
        torque += tau
        twist[2] = tw
        stick_out[world, i, CONTACT_FLOOR] = s
        deepest = wp.max(deepest, -p[2])
    else:
        stick_out[world, i, CONTACT_FLOOR] = wp.vec3(0.0)

    slide_force = float(0.0)
    for finger in range(2):
        depth, n = finger_penetration(field_table, design, finger, p, hand, slide)
        if depth > 0.0:
            slide_dir = 1.0
            if finger == 1:
                slide_dir = -1.0
            v_surface = hand_v + wp.vec3(slide_dir * slide_v, 0.0, 0.0)
            f, s = penalty_contact(
                depth, n, v_p - v_surface, stick_in[world, i, finger], weight, mu, ke, kd, kt, kt_damp, dt
            )
            # The fingers translate only, so the relative spin is the object's.
            tau, tw = torsion_contact(
                wp.dot(f, n), n, omega, twist_prev[finger], weight, mu, torsion_length, kt, kt_damp, dt
            )
            force += f
            torque += tau
            twist[finger] = tw
            slide_force -= slide_dir * f[0]
            stick_out[world, i, finger] = s
            deepest = wp.max(deepest, depth)
        else:
            stick_out[world, i, finger] = wp.vec3(0.0)
    stick_out[world, i, CONTACT_TWIST] = twist

    if deepest > 0.0:
        wp.atomic_add(body_f_out, world, wp.spatial_vector(force, wp.cross(r, force) + torque))
        wp.atomic_add(finger_force_out, world, slide_force)
        wp.atomic_max(penetration_out, world, deepest)


@wp.kernel
def eval_finger_contact(
    # In:
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    world_object: wp.array[int],
    world_design: wp.array[int],
    world_mu: wp.array[float],
    world_contact_scale: wp.array[float],
    object_point_start: wp.array[int],
    object_point_count: wp.array[int],
    object_radius: wp.array[float],
    point_position: wp.array[wp.vec3],
    point_weight: wp.array[float],
    field_table: wp.array4d[wp.vec3],
    hand_pos: wp.array[wp.vec3],
    hand_vel: wp.array[wp.vec3],
    finger_slide: wp.array[float],
    finger_slide_vel: wp.array[float],
    stick_in: wp.array3d[wp.vec3],
    ke: float,
    kd: float,
    kt: float,
    kt_damp: float,
    torsion_length: float,
    dt: float,
    # Out:
    stick_out: wp.array3d[wp.vec3],
    body_f_out: wp.array[wp.spatial_vector],
    finger_force_out: wp.array[float],
    penetration_out: wp.array[float],
):
    """Accumulate finger and floor contact of every object point into body_f_out and finger_force_out.

    body_q, body_qd: object pose and twist (body index = world), shape [world_count].
    point_position: object-frame surface points about the centre of mass [m], shape [total_points].
    point_weight: area weight of each point [1], shape [total_points].
    world_contact_scale: multiplier on every point weight of a world [1], shape [world_count].
    field_table: tabulated finger fields (h [m], dh/dv, dh/dw), shape [design_count, 2, NV, NW].
    hand_pos / hand_vel: palm centre [m] and its velocity [m/s], shape [world_count].
    finger_slide / finger_slide_vel: each finger's travel toward the centre [m], [m/s], shape [world_count].
    stick_in / stick_out: stick displacement [m] per (world, point, contact) in slots 0-2 (left, right,
        floor) and the torsional twists [rad] in slot 3, shape [world_count, capacity, STICK_SLOTS].
    torsion_length: torsional friction length [m] (PROTOCOL: 5 mm).
    finger_force_out: generalised force on the (coupled) slide [N], shape [world_count].
    penetration_out: largest contact depth so far [m], shape [world_count].
    """
    world, chunk = wp.tid()
    obj = world_object[world]
    count = object_point_count[obj]
    first = chunk * CHUNK
    if first >= count:
        return
    X = body_q[world]
    com = wp.transform_get_translation(X)
    hand = hand_pos[world]
    slide = finger_slide[world]
    radius = object_radius[obj]

    # Cull a whole world whose bounding sphere touches neither the floor nor a finger's reach.
    near_floor = com[2] - radius < 0.0
    dy = wp.abs(com[1] - hand[1]) - radius
    dz = wp.abs(com[2] - (hand[2] - PAD_DROP)) - radius
    gap_reach = HALF_OPEN_GAP - slide - FIELD_REACH - radius
    near_fingers = dy < PAD_HALF_WIDTH and dz < PAD_HALF_HEIGHT and wp.abs(com[0] - hand[0]) > gap_reach
    if not near_floor and not near_fingers:
        for c in range(CHUNK):
            i = first + c
            if i < count:
                stick_out[world, i, 0] = wp.vec3(0.0)
                stick_out[world, i, 1] = wp.vec3(0.0)
                stick_out[world, i, 2] = wp.vec3(0.0)
                stick_out[world, i, 3] = wp.vec3(0.0)
        return

    qd = body_qd[world]
    design = world_design[world]
    mu = world_mu[world]
    hand_v = hand_vel[world]
    slide_v = finger_slide_vel[world]
    start = object_point_start[obj]
    for c in range(CHUNK):
        i = first + c
        if i < count:
            point_contact(
                world, i, start + i, X, qd, design, mu, world_contact_scale[world], hand, hand_v, slide, slide_v,
                point_position, point_weight, field_table, stick_in, ke, kd, kt, kt_damp, torsion_length, dt,
                stick_out, body_f_out, finger_force_out, penetration_out,
            )


def contact_launch_dim(world_count: int, point_capacity: int) -> tuple[int, int]:
    """Launch dimensions of ``eval_finger_contact``: (world_count, chunks of points)."""
    return (world_count, (point_capacity + POINTS_PER_THREAD - 1) // POINTS_PER_THREAD)
