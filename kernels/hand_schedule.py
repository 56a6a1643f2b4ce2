"""The open-loop trial schedule on the device: hand trajectory and drive, force-bounded finger slide, labels.

One thread a world. Each call advances the world by one step: it integrates the coupled finger slide
(each finger's position drive clamped to F_grip, plus the contact reaction; the slide stops where the two
inner faces meet), drives the hand toward the protocol's schedule (docs/protocol.md, "One trial") with
a force-bounded position drive (500 N per axis, so a finger that lands on an object stops on it), and
records the rest height, grasp and shake labels at their times. No Python runs per step.
"""

import warp as wp

SETTLE_END = wp.constant(0.20)
DESCEND_END = wp.constant(0.70)
CLOSE_START = wp.constant(0.70)
LIFT_START = wp.constant(1.10)
LIFT_END = wp.constant(1.85)
GRASP_TIME = wp.constant(2.00)
SHAKE_START = wp.constant(2.00)
TRIAL_END = wp.constant(3.00)
TWO_PI = wp.constant(6.283185307179586)


@wp.func
def smoothstep(x: float):
    """(s, ds/dx) of the cubic smoothstep on [0, 1], clamped outside."""
    t = wp.clamp(x, 0.0, 1.0)
    s = t * t * (3.0 - 2.0 * t)
    ds = 6.0 * t * (1.0 - t)
    return wp.vec2(s, ds)


@wp.func
def hand_state(
    t: float,
    hover_z: float,
    grasp_z: float,
    lift: float,
    amplitude: float,
    difficulty: float,
):
    """Palm centre position [m] and velocity [m/s] at time t."""
    z = hover_z
    vz = float(0.0)
    y = float(0.0)
    vy = float(0.0)
    if t >= SETTLE_END and t < DESCEND_END:
        dur = DESCEND_END - SETTLE_END
        s = smoothstep((t - SETTLE_END) / dur)
        z = hover_z + (grasp_z - hover_z) * s[0]
        vz = (grasp_z - hover_z) * s[1] / dur
    elif t >= DESCEND_END and t < LIFT_START:
        z = grasp_z
    elif t >= LIFT_START:
        dur = LIFT_END - LIFT_START
        s = smoothstep((t - LIFT_START) / dur)
        z = grasp_z + lift * s[0]
        vz = lift * s[1] / dur
        if t >= LIFT_END:
            vz = 0.0
    if t >= SHAKE_START and difficulty > 0.0:
        omega = difficulty / amplitude  # f = d / (2 pi A), so 2 pi f = d / A
        y = amplitude * wp.sin(omega * (t - SHAKE_START))
        vy = difficulty * wp.cos(omega * (t - SHAKE_START))
    return wp.vec3(0.0, y, z), wp.vec3(0.0, vy, vz)


@wp.func
def slide_target(t: float, close_time: float, max_slide: float):
    """Target of each finger's slide [m] at time t: open until the close starts, then a ramp to max_slide."""
    return wp.clamp((t - CLOSE_START) / close_time, 0.0, 1.0) * max_slide


@wp.func
def hand_axis(target: float, target_vel: float, x: float, v: float, contact: float, contact_imp: float,
              dt: float, mass: float, kp: float, kv: float, limit: float):
    """Velocity change [m/s] of one hand axis over the step: the drive kp (target - x) + kv (target_vel - v)
    clamped to +-limit, plus the contact force; linearly implicit in the drive's gains (while it is not
    saturated) and in the contact's (``contact_imp`` = dt * d(force)/d(velocity) [kg])."""
    f = kp * (target - x - dt * v) + kv * (target_vel - v)
    imp = dt * (kp * dt + kv)
    if f > limit:
        f = limit
        imp = 0.0
    elif f < -limit:
        f = -limit
        imp = 0.0
    return dt * (f + contact) / (mass + imp + contact_imp)


@wp.func
def hand_update(
    target: wp.vec3,
    target_vel: wp.vec3,
    x: wp.vec3,
    v: wp.vec3,
    contact_force: wp.vec3,
    contact_imp: wp.vec3,
    dt: float,
    hand_mass: float,
    kp: float,
    kv: float,
    force_limit: float,
):
    """(palm position [m], velocity [m/s]) after one step of the force-bounded hand drive.

    A stiff position drive with velocity feed-forward on each axis, its force clamped to
    +-force_limit (PROTOCOL v2: 500 N), gravity compensated, plus the contact force on fingers and palm.
    """
    dv = wp.vec3(
        hand_axis(target[0], target_vel[0], x[0], v[0], contact_force[0], contact_imp[0], dt, hand_mass, kp, kv,
                  force_limit),
        hand_axis(target[1], target_vel[1], x[1], v[1], contact_force[1], contact_imp[1], dt, hand_mass, kp, kv,
                  force_limit),
        hand_axis(target[2], target_vel[2], x[2], v[2], contact_force[2], contact_imp[2], dt, hand_mass, kp, kv,
                  force_limit),
    )
    v = v + dv
    return x + v * dt, v


@wp.kernel
def advance_schedule(
    # In:
    body_q: wp.array[wp.transform],
    world_hover_z: wp.array[float],
    world_grasp_z: wp.array[float],
    world_difficulty: wp.array[float],
    world_slide_limit: wp.array[float],
    slide_dv: wp.array[float],
    hand_force: wp.array[wp.vec3],
    hand_implicit: wp.array[wp.vec3],
    step_in: wp.array[int],
    slide_in: wp.array[float],
    slide_vel_in: wp.array[float],
    hand_in: wp.array[wp.vec3],
    hand_vel_in: wp.array[wp.vec3],
    dt: float,
    lift: float,
    amplitude: float,
    hand_mass: float,
    hand_kp: float,
    hand_kv: float,
    hand_force_limit: float,
    grasp_margin: float,
    shake_radius: float,
    shake_turn_cos: float,
    finger_drop: float,
    # Out:
    step_out: wp.array[int],
    slide_out: wp.array[float],
    slide_vel_out: wp.array[float],
    hand_out: wp.array[wp.vec3],
    hand_vel_out: wp.array[wp.vec3],
    world_rest_z: wp.array[float],
    world_grip_offset: wp.array[wp.vec3],
    world_grip_quat: wp.array[wp.quat],
    world_turn_dot: wp.array[float],
    grasp_out: wp.array[int],
    shake_out: wp.array[int],
    nonfinite_out: wp.array[int],
):
    """Advance one world by one step of dt [s]; body_q is the object pose after this step's integration.

    The *_in and *_out arrays may be the same arrays (the captured forward pass updates in place) or
    one set per step (the taped path, so the adjoint sees each step's own values).
    world_hover_z / world_grasp_z: palm-centre heights at start and at grasp [m], shape [world_count].
    world_slide_limit: each world's slide at which the two inner faces meet [m], shape [world_count].
    slide_dv: the slide's velocity change from ``contact_solve`` [m/s]; hand_force: contact force on
        fingers and palm [N]; hand_implicit: its implicit weight per axis [kg] (``eval_contact``).
    step_in / step_out: steps taken, int. slide [m], slide_vel [m/s], hand [m], hand_vel [m/s].
    world_rest_z: the object's resting centre height, written at the end of the settle [m].
    world_grip_offset: the object's centre minus the pinch centre at the grasp test (t = 2.0) [m]; the
        shake test measures how far the object moved in the hand from there (PROTOCOL v3).
    shake_turn_cos: cos of half the turn bound of the shake test (``TrialConfig.shake_turn_limit``; 0 for
        180 degrees, no bound); world_grip_quat: the object's orientation at the grasp test;
        world_turn_dot: the least |q_grasp . q| since, i.e. cos of half the most it turned. The hand does
        not rotate, so the object's turn in the world is its turn in the hand.
    grasp_out, shake_out, nonfinite_out: labels 0/1, shape [world_count], int.
    """
    world = wp.tid()
    step = step_in[world] + 1
    step_out[world] = step
    t = float(step) * dt

    # The slide's velocity change comes from the implicit contact step (kernels.contact_solve); the
    # fingers stop hard where their inner faces meet.
    s_vel = slide_vel_in[world] + slide_dv[world]
    s = slide_in[world] + dt * s_vel
    if s < 0.0:
        s = 0.0
        s_vel = wp.max(s_vel, 0.0)
    limit = world_slide_limit[world]
    if s > limit:
        s = limit
        s_vel = wp.min(s_vel, 0.0)
    slide_out[world] = s
    slide_vel_out[world] = s_vel

    target, target_vel = hand_state(
        t, world_hover_z[world], world_grasp_z[world], lift, amplitude, world_difficulty[world]
    )
    hand, hand_vel = hand_update(
        target, target_vel, hand_in[world], hand_vel_in[world], hand_force[world], hand_implicit[world], dt,
        hand_mass, hand_kp, hand_kv, hand_force_limit,
    )
    hand_out[world] = hand
    hand_vel_out[world] = hand_vel

    com = wp.transform_get_translation(body_q[world])
    if not (wp.isfinite(com[0]) and wp.isfinite(com[1]) and wp.isfinite(com[2])):
        nonfinite_out[world] = 1
    half = dt * 0.5
    if wp.abs(t - SETTLE_END) < half:
        world_rest_z[world] = com[2]
    pinch = wp.vec3(hand[0], hand[1], hand[2] - finger_drop)
    if wp.abs(t - GRASP_TIME) < half:
        world_grip_offset[world] = com - pinch
        world_grip_quat[world] = wp.transform_get_rotation(body_q[world])
        world_turn_dot[world] = 1.0
        if com[2] > world_rest_z[world] + grasp_margin:
            grasp_out[world] = 1
    elif t > GRASP_TIME and shake_turn_cos > 0.0:
        turn_dot = wp.abs(wp.dot(world_grip_quat[world], wp.transform_get_rotation(body_q[world])))
        world_turn_dot[world] = wp.min(world_turn_dot[world], turn_dot)
    if wp.abs(t - TRIAL_END) < half:
        # v3: held through the shake if it is still up and moved less than shake_radius in the hand since
        # the grasp test (v2 asked |com - pinch| < shake_radius, which a tall object gripped at its top,
        # its centre 5 cm below the pinch, failed before the shake began).
        if grasp_out[world] == 1 and com[2] > world_rest_z[world] + grasp_margin:
            # and, where a turn bound is set, it never turned by more than the bound in between (the
            # rotation from q0 to q is 2 acos |q0 . q|).
            turn_ok = world_turn_dot[world] >= shake_turn_cos
            if wp.length(com - pinch - world_grip_offset[world]) < shake_radius and turn_ok:
                shake_out[world] = 1
