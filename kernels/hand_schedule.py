"""The open-loop trial schedule on the device: hand trajectory, force-bounded finger slide, and labels.

One thread a world. Each call advances the world by one step: it integrates the coupled finger slide
(each finger's position drive clamped to F_grip, plus the contact reaction), moves the hand along the
protocol's schedule (PROTOCOL.md, "One trial"), records the rest height, grasp and shake labels at their
times, and zeroes the force accumulators for the next step. No Python runs per step.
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
def slide_update(
    t: float,
    s: float,
    s_vel: float,
    grip: float,
    contact_force: float,
    dt: float,
    max_slide: float,
    close_time: float,
    slide_mass: float,
    drive_kp: float,
    drive_kd: float,
):
    """(slide [m], slide velocity [m/s]) after the step ending at t.

    Coupled slide: both fingers move by the same s, each driven by a position servo bounded by F_grip,
    plus the contact reaction along the slide.
    """
    t_prev = t - dt
    target = wp.clamp((t_prev - CLOSE_START) / close_time, 0.0, 1.0) * max_slide
    drive = wp.clamp(drive_kp * (target - s) - drive_kd * s_vel, -grip, grip)
    s_vel = s_vel + dt * (2.0 * drive + contact_force) / slide_mass
    s = s + dt * s_vel
    if s < 0.0:
        s = 0.0
        s_vel = wp.max(s_vel, 0.0)
    if s > max_slide:
        s = max_slide
        s_vel = wp.min(s_vel, 0.0)
    return wp.vec2(s, s_vel)


@wp.kernel
def advance_schedule(
    # In:
    body_q: wp.array[wp.transform],
    world_hover_z: wp.array[float],
    world_grasp_z: wp.array[float],
    world_difficulty: wp.array[float],
    world_grip_force: wp.array[float],
    finger_force: wp.array[float],
    dt: float,
    lift: float,
    amplitude: float,
    max_slide: float,
    close_time: float,
    slide_mass: float,
    drive_kp: float,
    drive_kd: float,
    grasp_margin: float,
    shake_radius: float,
    finger_drop: float,
    # In/Out:
    world_step: wp.array[int],
    finger_slide: wp.array[float],
    finger_slide_vel: wp.array[float],
    world_rest_z: wp.array[float],
    # Out:
    hand_pos_out: wp.array[wp.vec3],
    hand_vel_out: wp.array[wp.vec3],
    grasp_out: wp.array[int],
    shake_out: wp.array[int],
    nonfinite_out: wp.array[int],
    finger_force_next: wp.array[float],
    body_f_next: wp.array[wp.spatial_vector],
):
    """Advance one world by one step of dt [s]; body_q is the object pose after this step's integration.

    world_hover_z / world_grasp_z: palm-centre heights at start and at grasp [m], shape [world_count].
    world_step: steps taken so far, shape [world_count], int. finger_slide [m], finger_slide_vel [m/s].
    grasp_out, shake_out, nonfinite_out: labels 0/1, shape [world_count], int.
    """
    world = wp.tid()
    step = world_step[world] + 1
    world_step[world] = step
    t = float(step) * dt

    sv = slide_update(
        t, finger_slide[world], finger_slide_vel[world], world_grip_force[world], finger_force[world], dt,
        max_slide, close_time, slide_mass, drive_kp, drive_kd,
    )
    finger_slide[world] = sv[0]
    finger_slide_vel[world] = sv[1]

    hand, hand_vel = hand_state(
        t, world_hover_z[world], world_grasp_z[world], lift, amplitude, world_difficulty[world]
    )
    hand_pos_out[world] = hand
    hand_vel_out[world] = hand_vel

    com = wp.transform_get_translation(body_q[world])
    if not (wp.isfinite(com[0]) and wp.isfinite(com[1]) and wp.isfinite(com[2])):
        nonfinite_out[world] = 1
    half = dt * 0.5
    if wp.abs(t - SETTLE_END) < half:
        world_rest_z[world] = com[2]
    if wp.abs(t - GRASP_TIME) < half:
        if com[2] > world_rest_z[world] + grasp_margin:
            grasp_out[world] = 1
    if wp.abs(t - TRIAL_END) < half:
        pinch = wp.vec3(hand[0], hand[1], hand[2] - finger_drop)
        if grasp_out[world] == 1 and com[2] > world_rest_z[world] + grasp_margin:
            if wp.length(com - pinch) < shake_radius:
                shake_out[world] = 1

    finger_force_next[world] = 0.0
    body_f_next[world] = wp.spatial_vector()


@wp.kernel
def advance_slide_and_hand(
    # In:
    step: int,
    world_hover_z: wp.array[float],
    world_grasp_z: wp.array[float],
    world_difficulty: wp.array[float],
    world_grip_force: wp.array[float],
    finger_force: wp.array[float],
    finger_slide: wp.array[float],
    finger_slide_vel: wp.array[float],
    dt: float,
    lift: float,
    amplitude: float,
    max_slide: float,
    close_time: float,
    slide_mass: float,
    drive_kp: float,
    drive_kd: float,
    # Out:
    finger_slide_out: wp.array[float],
    finger_slide_vel_out: wp.array[float],
    hand_pos_out: wp.array[wp.vec3],
    hand_vel_out: wp.array[wp.vec3],
):
    """The slide and hand part of ``advance_schedule`` for step number ``step`` (ending at t = step dt),
    writing new arrays instead of updating in place, so a ``wp.Tape`` can run its adjoint: the
    differentiable short-horizon simulation (``wgripper.refine.diffsim``) allocates one set per step.
    """
    world = wp.tid()
    t = float(step) * dt
    sv = slide_update(
        t, finger_slide[world], finger_slide_vel[world], world_grip_force[world], finger_force[world], dt,
        max_slide, close_time, slide_mass, drive_kp, drive_kd,
    )
    finger_slide_out[world] = sv[0]
    finger_slide_vel_out[world] = sv[1]
    hand, hand_vel = hand_state(
        t, world_hover_z[world], world_grasp_z[world], lift, amplitude, world_difficulty[world]
    )
    hand_pos_out[world] = hand
    hand_vel_out[world] = hand_vel
