"""Rigid contact of each world's object against the solid gripper (both fingers, the palm) and the floor.

The object is represented by surface samples (``PreparedObject.points``). Each sample is tested against
the finger *solids* (docs/protocol.md, "Solid fingers"): a finger is the closed solid bounded by its
displaced inner face (the field h of ``finger_field``), its fingertip, its sides and its back; its top
lies under the palm, which is a solid box of its own. A sample inside a solid is pushed out through the
nearest face, so nothing passes through a finger at any depth.

**Normals** (docs/protocol.md, "Contact"). A sample on a face of the object carries that face's outward
normal n_o; a sample on a sharp feature (a hull vertex, a sharp edge) carries none. A face sample is
pushed along -n_o (a flat object face pressed on a finger's ridge moves along its own normal, whatever
the ridge's slope), a feature sample along the gripper face's normal (an edge or corner on a finger face
moves along the finger's normal). A face sample whose normal disagrees with the gripper face by more than
45 degrees (a top-face sample next to an edge that is pressed into a finger's side) is treated as a
feature.

**Contacts keep where they came in.** A feature sample inside a finger solid is pushed out through the
face it entered by (``finger_solid_depth``, the face kept in ``StepBuffers.face``), not the nearest one;
a finger sample that entered an object face to face keeps that face's plane once the object's distance
gradient turns past 45 degrees from it (``finger_push``). Both are what a rigid body resting on a face
does; with the nearest face, a fingertip that lands on a box's edge a few mm past its side sank under
the hand's 500 N, met a nearer sideways face and slid down past the box, where MuJoCo stops on the edge
(designed fingers grew such proud tips and won in wgripper alone). Past ``SimConfig.hardening_depth`` a
sample's spring stiffens (``hardening_ratio``), so such a landing holds within a few mm.

**Crossing edges** (``SimConfig.edge_crossings``, session 24's candidate). Where one of the finger's convex
edges (the fingertip's or a side's, along the inner face) crosses one of the object's convex sharp edges, the
surface samples see at most the two faces on either side of the object's edge, each pushed along its own normal,
and between two samples nothing (an adversarial part pinched at the fingertip was held with no wedge at all,
where MuJoCo's rigid edge-edge contact squeezes it out of the hand). With the option on, the finger's edge
sample nearest the crossing is pushed along the two edges' common normal, their cross product, at the crossing,
by the two lines' separation (``edge_crossing``), wherever the crossing lies between the samples.

**Torsion at the patch's radius.** A pair's torsional lever is torsion_length plus the rms radius of its
contact patch about the patch's centre (``patch_lever``, ``SimConfig.patch_torsion``), measured in the
first pass from the pair's moments: rigid engines resolve a face-on-face patch into its corners, whose
friction resists a spin about the normal at the corner radius, about twice the samples' mean radius.

**Stiffness per touching pair, not per sample.** The normal force of a sample i in contact with pair p
(left finger, right finger, floor, palm) is w_i (k d_i - c v_n,i) with w_i = a_i d_i / S_p, where d_i is
its depth, a_i its area weight and S_p = sum_j a_j d_j over the pair's samples in contact. The pair's
total force is k sum a d^2 / sum a d, a depth between the mean and the deepest, so a pair is as stiff
with one corner touching as with a whole face: a corner pressed with 15 N sinks as little as a face.
It takes two passes in each kernel: the first lists the samples in contact and sums S_p (and the
patch moments), the second applies the forces. The stiffness (``SimConfig.contact_stiffness``) is far
beyond what explicit integration of a light object carries, so ``contact_solve`` takes the springs
implicitly.

Friction is a tangential stick spring per sample with a Coulomb limit at mu times the sample's share
w_i of its pair's normal force, and torsional friction a stick twist with a limit of mu x lever x the
same share (MuJoCo's condim 4; the lever is torsion_length plus the patch's radius, above). **The two
share one elliptic limit** (contact v3.3), (|f_t| / limit)^2 + (tau / tau_limit)^2 <= 1, as in MuJoCo's
elliptic cone: a contact sliding at its full friction has no torsion left. Clamped apart, a crowned pad
sliding along a console in the shake still held it against swinging with its full torsion, and
designed fingers held consoles MuJoCo swings out of the hand. **The normal force
of the clamp is the resolved one** (contact v3.2): the pair's force as the implicit step resolved it at
the previous step (``StepBuffers.cone``, written by ``contact_solve``), not the explicit spring force
before the step. The two agree where a patch rests steadily; where a few samples of a crowned pad touch
a flat face the explicit force chatters from step to step (15% above the resolved force on average, 3x in
single steps), and a clamp at mu times it let designed fingers hold consoles through the shake with up
to 3.4 x the friction the normal force carries (``scripts/friction_cone.py``; MuJoCo drops them). The forces sum to a wrench on the object (world frame, about the centre of mass, linear part first),
their reactions to a generalised force on the coupled finger slide and a force on the hand; with them
go the implicit weights that ``contact_solve`` uses to take the stiff springs implicitly.

One thread handles a chunk of ``POINTS_PER_THREAD`` samples (points are sorted so a chunk is spatially
compact, and a chunk whose bounding sphere is far from every solid is skipped with one test); the chunk
loop has a constant bound, so Warp unrolls it and the adjoint is exact. Every operation is
differentiable in the design through the field table (checked in ``tests/refine/test_diffsim.py``).
"""

import warp as wp

from wgripper.gripper.design import (
    FINGER_DROP,
    FINGER_HEIGHT,
    FINGER_THICKNESS,
    FINGER_WIDTH,
    H_MAX,
    OPEN_GAP,
    PALM_SIZE,
)

from .finger_field import lookup_finger_field, unwarp_point, warp_at, warp_normal
from .object_sdf import BAND, sdf_covers, sdf_lookup, sdf_value

PAD_HALF_WIDTH = wp.constant(FINGER_WIDTH * 0.5)
PAD_HALF_HEIGHT = wp.constant(FINGER_HEIGHT * 0.5)
PAD_THICKNESS = wp.constant(FINGER_THICKNESS)
PAD_DROP = wp.constant(FINGER_DROP)
HALF_OPEN_GAP = wp.constant(OPEN_GAP * 0.5)
FIELD_REACH = wp.constant(H_MAX)
PALM_HALF = wp.constant(wp.vec3(PALM_SIZE[0] * 0.5, PALM_SIZE[1] * 0.5, PALM_SIZE[2] * 0.5))

PAIR_LEFT = wp.constant(0)
PAIR_RIGHT = wp.constant(1)
PAIR_FLOOR = wp.constant(2)
PAIR_PALM = wp.constant(3)
PAIRS = 4
"""Touching pairs per world: left finger, right finger, floor, palm (the slots of stick and twist)."""
PAIR_COUNT = wp.constant(PAIRS)
NORMAL_SLOTS = 6
"""Pairs with a normal force of their own, each normalised by its own S_p: the object samples' four pairs,
then the two fingers' surface samples (``StepBuffers.cone``, ``ContactSums.normal``)."""
NORMAL_SLOT_COUNT = wp.constant(NORMAL_SLOTS)
SLOT_FINGER = wp.constant(4)
"""Slot of the left finger's surface samples; the right finger's is the next."""

POINTS_PER_THREAD = 16
"""Object surface samples handled by one thread."""
CHUNK = wp.constant(POINTS_PER_THREAD)

FINGER_TILE = 4
"""Finger-surface samples in one tile (a 2 x 2 patch, ``geometry.finger_template``)."""
FINGER_GROUP = 4
"""Tiles in one group (a 4 x 4 patch of samples): groups are culled first, then their tiles."""
TILE = wp.constant(FINGER_TILE)
GROUP = wp.constant(FINGER_GROUP)

FACE_NONE = wp.constant(-1)
FACE_INNER = wp.constant(0)
FACE_BACK = wp.constant(1)
FACE_SIDE = wp.constant(2)
FACE_TIP = wp.constant(3)
"""Faces of a finger solid that an object sample can be inside of (``finger_solid_depth``)."""
FACE_AGREEMENT = wp.constant(0.7071)
"""cos 45 deg: a finger-surface sample inside the object is pushed along the object's normal while that
stays within 45 degrees of the normal it met on entering, else out of its entry plane (``finger_push``)."""

HOLD_START = wp.constant(1.85)
HOLD_END = wp.constant(2.00)


@wp.func
def finger_solid_depth(
    field_table: wp.array4d[wp.vec3],
    design_warp: wp.array3d[float],
    design: int,
    finger: int,
    p: wp.vec3,
    hand: wp.vec3,
    slide: float,
    face_prev: int,
):
    """(depth [m], outward unit normal, face) of world point p inside one finger's solid.

    depth <= 0 means outside (face FACE_NONE). Faces: the displaced inner face (depth measured along its
    normal), the back, the two sides and the fingertip; the top is covered by the palm. A point newly
    inside is pushed out through its nearest face; one already inside at the previous step
    (``face_prev`` >= 0) keeps the face it came in through. A fingertip that lands on a box's edge 1 mm
    past the box's side is then held up by its tip face however deep the hand's 500 N press it, where
    the nearest face would soon be the inner face and the finger would slide down past the box (in
    MuJoCo it stops on the edge; docs/protocol.md, "Contact").

    A warped finger (``design_warp`` not empty) is tested in the relief finger's frame: p is taken back through
    the warp (``unwarp_point``), and the face's normal and depth forward (``warp_normal``: the normal J^-T n,
    the depth over its length).
    """
    v = p[1] - hand[1]
    w = p[2] - (hand[2] - PAD_DROP)
    if wp.abs(w) >= PAD_HALF_HEIGHT:  # the warp keeps w
        return float(0.0), wp.vec3(0.0), FACE_NONE
    sign = 1.0
    if finger == 1:
        sign = -1.0
    # a: the point's distance in front of the neutral inner face, toward the object.
    face_x = hand[0] - sign * (HALF_OPEN_GAP - slide)
    a = sign * (p[0] - face_x)
    value, slope, warped = warp_at(design_warp, design, finger, w)
    if warped:
        r = unwarp_point(value, wp.vec3(a, v, w))
        a = r[0]
        v = r[1]
    if wp.abs(v) >= PAD_HALF_WIDTH:
        return float(0.0), wp.vec3(0.0), FACE_NONE
    if a <= -PAD_THICKNESS or a >= FIELD_REACH:
        return float(0.0), wp.vec3(0.0), FACE_NONE
    hf = lookup_finger_field(field_table, design, finger, v, w)
    if a >= hf[0]:
        return float(0.0), wp.vec3(0.0), FACE_NONE
    n_inner = wp.normalize(wp.vec3(sign, -hf[1], -hf[2]))
    d_inner = (hf[0] - a) * wp.abs(n_inner[0])
    d_back = a + PAD_THICKNESS
    d_side = PAD_HALF_WIDTH - wp.abs(v)
    d_tip = w + PAD_HALF_HEIGHT
    face = face_prev
    if face == FACE_NONE:
        face = FACE_INNER
        depth = d_inner
        if d_back < depth:
            face = FACE_BACK
            depth = d_back
        if d_side < depth:
            face = FACE_SIDE
            depth = d_side
        if d_tip < depth:
            face = FACE_TIP
    d = d_inner
    n = n_inner
    if face == FACE_BACK:
        d = d_back
        n = wp.vec3(-sign, 0.0, 0.0)
    elif face == FACE_SIDE:
        d = d_side
        n = wp.vec3(0.0, wp.sign(v), 0.0)
    elif face == FACE_TIP:
        d = d_tip
        n = wp.vec3(0.0, 0.0, -1.0)
    else:
        face = FACE_INNER
    if warped:
        # The warp acts in the finger frame (a toward the object): flip a's sign in and out for the right finger.
        m = warp_normal(value, slope, v, wp.vec3(sign * n[0], n[1], n[2]))
        scale = wp.length(m)
        d = d / scale
        n = wp.vec3(sign * m[0], m[1], m[2]) / scale
    return d, n, face


@wp.func
def palm_depth(p: wp.vec3, hand: wp.vec3):
    """(depth [m], outward unit normal of the nearest face) of world point p inside the palm box."""
    q = p - hand
    dx = PALM_HALF[0] - wp.abs(q[0])
    dy = PALM_HALF[1] - wp.abs(q[1])
    dz = PALM_HALF[2] - wp.abs(q[2])
    if dx <= 0.0 or dy <= 0.0 or dz <= 0.0:
        return float(0.0), wp.vec3(0.0)
    if dz <= dx and dz <= dy:
        return dz, wp.vec3(0.0, 0.0, wp.sign(q[2]))
    if dy <= dx:
        return dy, wp.vec3(0.0, wp.sign(q[1]), 0.0)
    return dx, wp.vec3(wp.sign(q[0]), 0.0, 0.0)


@wp.func
def pair_depths(
    field_table: wp.array4d[wp.vec3],
    design_warp: wp.array3d[float],
    design: int,
    p: wp.vec3,
    feature: bool,
    hand: wp.vec3,
    slide: float,
    face_l: int,
    face_r: int,
):
    """Depths [m] of world point p in (left finger, right finger, floor, palm) as a vec4, the outward
    normals of the left and right finger faces it is pushed out through (``finger_solid_depth``, given
    the faces it was inside of at the previous step, FACE_NONE if none) and of the palm face it is
    nearest to, and the two finger faces.

    Only feature samples (``feature``: a sharp edge or corner) are tested against the fingers; an object's
    faces meet the fingers through the finger-surface samples (``eval_finger_samples``)."""
    dl = float(0.0)
    dr = float(0.0)
    nl = wp.vec3(0.0)
    nr = wp.vec3(0.0)
    fl = FACE_NONE
    fr = FACE_NONE
    if feature:
        dl, nl, fl = finger_solid_depth(field_table, design_warp, design, 0, p, hand, slide, face_l)
        dr, nr, fr = finger_solid_depth(field_table, design_warp, design, 1, p, hand, slide, face_r)
    dp, np_ = palm_depth(p, hand)
    return wp.vec4(dl, dr, -p[2], dp), nl, nr, np_, fl, fr


@wp.func
def pair_surface(pair: int, nl: wp.vec3, nr: wp.vec3, npalm: wp.vec3, hand_v: wp.vec3, slide_v: float):
    """(outward normal of the touched surface, its velocity [m/s], slide sign) of an object sample's pair:
    the fingers move with the hand and their slide (+1 left, -1 right), the palm with the hand, the floor
    not at all (normal +z)."""
    if pair == PAIR_LEFT:
        return nl, hand_v + wp.vec3(slide_v, 0.0, 0.0), 1.0
    if pair == PAIR_RIGHT:
        return nr, hand_v - wp.vec3(slide_v, 0.0, 0.0), -1.0
    if pair == PAIR_PALM:
        return npalm, hand_v, 0.0
    return wp.vec3(0.0, 0.0, 1.0), wp.vec3(0.0), 0.0


@wp.func
def box_gap(q: wp.vec3, lo: wp.vec3, hi: wp.vec3):
    """Distance [m] from q to the axis-aligned box [lo, hi] (0 inside)."""
    d = wp.vec3(
        wp.max(wp.max(lo[0] - q[0], q[0] - hi[0]), 0.0),
        wp.max(wp.max(lo[1] - q[1], q[1] - hi[1]), 0.0),
        wp.max(wp.max(lo[2] - q[2], q[2] - hi[2]), 0.0),
    )
    return wp.length(d)


@wp.func
def chunk_is_near(center: wp.vec3, radius: float, hand: wp.vec3, slide: float, reach: float, half_width: float,
                  fingers: bool):
    """Whether a sphere (world centre [m], radius [m]) may touch the floor, the palm or (if ``fingers``:
    the chunk holds feature samples, the only ones tested against the fingers) a finger whose inner face
    reaches at most ``reach`` [m] past its neutral plane and whose sides lie within ``half_width`` [m] of the
    hand's axis."""
    if center[2] - radius < 0.0:
        return True
    q = center - hand
    if box_gap(q, -PALM_HALF, PALM_HALF) < radius:
        return True
    if not fingers:
        return False
    # Both fingers as one mirrored slab: |x| between the furthest protrusion and the back face.
    inner = HALF_OPEN_GAP - slide - reach
    outer = HALF_OPEN_GAP - slide + PAD_THICKNESS
    qm = wp.vec3(wp.abs(q[0]), q[1], q[2] + PAD_DROP)
    lo = wp.vec3(inner, -half_width, -PAD_HALF_HEIGHT)
    hi = wp.vec3(outer, half_width, PAD_HALF_HEIGHT)
    return box_gap(qm, lo, hi) < radius


@wp.func
def patch_moment(weight: float, r: wp.vec3):
    """One sample's share of its pair's patch moments: (w r, w |r|^2), r from the centre of mass [m]."""
    return wp.vec4(weight * r[0], weight * r[1], weight * r[2], weight * wp.dot(r, r))


@wp.func
def patch_lever(s_pair: float, moment: wp.vec4, torsion_length: float, patch_scale: float):
    """Torsional lever of a touching pair [m]: torsion_length plus patch_scale times the rms radius of
    its contact patch about the patch's centre (weights a_i d_i, the pair's S_p = s_pair).

    A rigid engine resolves a face-on-face patch into its polygon's corners, each with its own friction
    and torsion (MuJoCo: up to 4 per pair); the torque that stops a spin about the normal then acts at
    the corner radius R. The samples here carry friction where they touch, at a mean radius of about
    0.54 R over a rectangle; the rms radius (0.58 R) makes up the rest (docs/protocol.md, "Contact").
    The small constant keeps the derivative finite where one sample touches."""
    inv = 1.0 / (s_pair + 1.0e-12)
    centre = wp.vec3(moment[0], moment[1], moment[2]) * inv
    spread = wp.max(moment[3] * inv - wp.dot(centre, centre), 0.0)
    return torsion_length + patch_scale * (wp.sqrt(spread + 1.0e-10) - 1.0e-5)


@wp.func
def pair_force(
    depth: float,
    normal: wp.vec3,
    v_rel: wp.vec3,
    w_rel: wp.vec3,
    stick_prev: wp.vec3,
    twist_prev: float,
    weight: float,
    mu: float,
    k: float,
    c: float,
    kt: float,
    ct: float,
    torsion_length: float,
    hard_depth: float,
    hard_ratio: float,
    dt: float,
    cone: float,
):
    """Force [N] and torque about the normal [N m] of one sample, its new stick [m] and twist [rad], and
    the implicit weights (normal, tangential, torsional) [N s/m, N s/m, N m s] of ``contact_solve``.

    depth > 0 along ``normal`` (unit, the direction the object is pushed); torsion_length: the pair's
    torsional lever (``patch_lever``) [m]; past hard_depth [m] the normal spring stiffens hard_ratio times
    (``SimConfig.hardening_depth``); v_rel / w_rel: the object's
    point velocity / spin minus the surface's [m/s], [rad/s]; weight: the sample's share w_i of its pair.
    The spring forces are taken at the end of the step (depth - v_n dt, stick + v_t dt), so that with
    the implicit weights (the force's derivative in the relative velocity: w (k dt + c)) a linearly
    implicit step resolves them; an implicit weight is zero where its force is clamped (separating,
    slipping).

    ``cone`` [N] bounds the normal force that friction and torsion are clamped with: the sample's share
    w_i of its pair's normal force as the implicit step resolved it at the previous step
    (``StepBuffers.cone``). The spring force here is the explicit one, before that step: where a pair's
    contact chatters (a few samples of a crowned pad on a flat face) it ran 15% above the resolved force
    on average and up to 3x in single steps, and a Coulomb clamp at mu times it held objects by friction
    the normal force never carried (docs/protocol.md, "Contact").
    """
    v_n = wp.dot(v_rel, normal)
    k_local = k
    spring = k * depth
    if depth > hard_depth:
        k_local = k * hard_ratio
        spring = k * hard_depth + k_local * (depth - hard_depth)
    kn = weight * (k_local * dt + c)
    f_n = weight * spring - kn * v_n
    # A sample's force k a d^2 / S grows up to twice as fast with its own depth as w k d: the implicit
    # weight takes the larger slope, which only ever adds damping.
    imp_n = weight * (2.0 * k_local * dt + c)
    if f_n <= 0.0:
        f_n = 0.0
        imp_n = 0.0
    v_t = v_rel - normal * v_n
    stick = stick_prev - normal * wp.dot(stick_prev, normal) + v_t * dt
    kt_w = weight * kt + 1.0e-9
    f_t = -kt_w * stick - (weight * ct) * v_t
    imp_t = weight * (kt * dt + ct)
    f_cone = wp.where(f_n > 0.0, cone, 0.0)
    limit = mu * f_cone
    # Torsional friction about the normal: stiffness and damping are the tangential ones times l^2.
    w_n = wp.dot(w_rel, normal)
    twist = twist_prev + w_n * dt
    l2 = torsion_length * torsion_length
    tau = -(kt_w * l2) * twist - (weight * ct * l2) * w_n
    imp_r = imp_t * l2
    tau_limit = mu * torsion_length * f_cone
    # Friction and torsion share one elliptic limit, (|f_t| / limit)^2 + (tau / tau_limit)^2 <= 1, as in
    # MuJoCo's elliptic cone at condim 4 (a contact that slides at its full friction has no torsion left).
    # With the twist's stiffness kt l^2, scaling both back along the ray is the closest point in the
    # springs' energy, and both springs are reset to the lengths that carry what is left.
    if limit > 0.0:
        q2 = wp.dot(f_t, f_t) / (limit * limit) + tau * tau / (tau_limit * tau_limit + 1.0e-30)
        if q2 > 1.0:
            scale = 1.0 / wp.sqrt(q2)
            f_t = f_t * scale
            tau = tau * scale
            stick = -f_t / kt_w
            twist = -tau / wp.max(kt_w * l2, 1.0e-20)
            imp_t = 0.0
            imp_r = 0.0
    else:
        f_t = wp.vec3(0.0)
        tau = 0.0
        stick = wp.vec3(0.0)
        twist = 0.0
        imp_t = 0.0
        imp_r = 0.0
    return normal * f_n + f_t, normal * tau, stick, twist, wp.vec3(imp_n, imp_t, imp_r)


@wp.func
def implicit_rows(
    imp: wp.vec3,
    n: wp.vec3,
    r: wp.vec3,
    slide_sign: float,
    a_ll: wp.mat33,
    a_la: wp.mat33,
    a_aa: wp.mat33,
    a_ls: wp.vec3,
    a_as: wp.vec3,
    a_ss: float,
):
    """Add one contact's implicit weights (normal, tangential, torsional: ``pair_force``) to the blocks.

    The rows: the normal (n, r x n, -sign n_x); the tangential rows (e_a, r x e_a, -sign delta_ax) summed
    over the axes a in closed form, minus the normal; the spin about the normal (0, n, 0). slide_sign is
    +1 on the left finger, -1 on the right, 0 on the floor and palm (the finger moves with its slide).
    """
    s_x = -slide_sign
    eye = wp.identity(n=3, dtype=float)
    ex = wp.vec3(1.0, 0.0, 0.0)
    w = imp[0] - imp[1]
    u = wp.cross(r, n)
    wn = w * n
    a_ll += wp.outer(wn, n) + imp[1] * eye
    a_la += wp.outer(wn, u) + imp[1] * wp.transpose(wp.skew(r))
    # skew(r) skew(r)^T = |r|^2 I - r r^T.
    a_aa += wp.outer(w * u, u) + wp.outer(imp[2] * n, n) + imp[1] * (wp.dot(r, r) * eye - wp.outer(r, r))
    w_s = w * s_x * n[0]
    a_ls += w_s * n + (imp[1] * s_x) * ex
    a_as += w_s * u + (imp[1] * s_x) * wp.cross(r, ex)
    a_ss += w_s * s_x * n[0] + imp[1] * s_x * s_x
    return a_ll, a_la, a_aa, a_ls, a_as, a_ss


@wp.func
def normal_share(f: wp.vec3, imp: wp.vec3, n: wp.vec3, r: wp.vec3, slide_sign: float):
    """One contact's normal force and the implicit row of its change: the implicit step resolves the force
    as f_n - imp_n (j . dv) with the contact's normal row j = (n, r x n, -sign n_x) (``implicit_rows``), and
    ``contact_solve`` evaluates a pair's sum of it for the next step's friction cone (``pair_force``).
    Returns ((f_n [N], imp_n j_slide [N s/m]), imp_n (n, r x n))."""
    return (wp.vec2(wp.dot(f, n), -slide_sign * n[0] * imp[0]),
            wp.spatial_vector(imp[0] * n, imp[0] * wp.cross(r, n)))


@wp.func
def add_normal(world: int, slot: int, f: wp.vec3, imp: wp.vec3, n: wp.vec3, r: wp.vec3, slide_sign: float,
               normal_out: wp.array2d[wp.vec2], normal_row_out: wp.array2d[wp.spatial_vector]):
    """Atomically add one contact's ``normal_share`` to its slot's."""
    force_n, row = normal_share(f, imp, n, r, slide_sign)
    wp.atomic_add(normal_out, world, slot, force_n)
    wp.atomic_add(normal_row_out, world, slot, row)


@wp.func
def add_floor(world: int, f: wp.vec3, tau: wp.vec3, imp: wp.vec3, n: wp.vec3, r: wp.vec3, dt: float,
              floor_mat_out: wp.array2d[wp.mat33], floor_wrench_out: wp.array[wp.spatial_vector]):
    """Atomically add one floor contact's wrench and implicit blocks (the share of ``implicit_mat`` and
    ``wrench`` that is the floor's) to its world's: ``contact_solve`` takes them out again where the
    floor would pull the object down. The taped kernel's, one contact a thread; ``eval_object_samples``
    sums its floor contacts itself."""
    a_ll, a_la, a_aa, a_ls, a_as, a_ss = implicit_rows(
        imp, n, r, 0.0, wp.mat33(), wp.mat33(), wp.mat33(), wp.vec3(0.0), wp.vec3(0.0), 0.0)
    wp.atomic_add(floor_mat_out, world, 0, a_ll * dt)
    wp.atomic_add(floor_mat_out, world, 1, a_la * dt)
    wp.atomic_add(floor_mat_out, world, 2, a_aa * dt)
    wp.atomic_add(floor_wrench_out, world, wp.spatial_vector(f, wp.cross(r, f) + tau))


@wp.func
def previous_faces(face_in: wp.array3d[int], stamp_in: wp.array2d[int], world: int, i: int, step: int):
    """The finger faces (left, right) object sample i was inside of at the previous step, else FACE_NONE."""
    if stamp_in[world, i] == step - 1:
        return face_in[world, i, 0], face_in[world, i, 1]
    return FACE_NONE, FACE_NONE


@wp.kernel
def eval_object_samples(
    # In:
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    world_object: wp.array[int],
    world_design: wp.array[int],
    world_mu: wp.array[float],
    world_stiffness: wp.array[float],
    world_damping: wp.array[float],
    world_finger_reach: wp.array[float],
    world_finger_half_width: wp.array[float],
    world_step: wp.array[int],
    object_point_start: wp.array[int],
    object_point_count: wp.array[int],
    object_chunk_start: wp.array[int],
    chunk_center: wp.array[wp.vec3],
    chunk_radius: wp.array[float],
    chunk_feature: wp.array[int],
    point_position: wp.array[wp.vec3],
    point_weight: wp.array[float],
    point_normal: wp.array[wp.vec3],
    field_table: wp.array4d[wp.vec3],
    design_warp: wp.array3d[float],
    hand_pos: wp.array[wp.vec3],
    hand_vel: wp.array[wp.vec3],
    finger_slide: wp.array[float],
    finger_slide_vel: wp.array[float],
    stick_in: wp.array3d[wp.vec3],
    twist_in: wp.array3d[float],
    stamp_in: wp.array2d[int],
    face_in: wp.array3d[int],
    cone_in: wp.array2d[float],
    friction_ratio: float,
    torsion_length: float,
    patch_scale: float,
    hard_depth: float,
    hard_ratio: float,
    dt: float,
    # Scratch:
    contact_index: wp.array2d[int],
    # Out:
    stick_out: wp.array3d[wp.vec3],
    twist_out: wp.array3d[float],
    stamp_out: wp.array2d[int],
    face_out: wp.array3d[int],
    wrench_out: wp.array[wp.spatial_vector],
    finger_force_out: wp.array[float],
    hand_force_out: wp.array[wp.vec3],
    implicit_mat_out: wp.array2d[wp.mat33],
    implicit_vec_out: wp.array2d[wp.vec3],
    implicit_slide_out: wp.array[float],
    hand_implicit_out: wp.array[wp.vec3],
    normal_out: wp.array2d[wp.vec2],
    normal_row_out: wp.array2d[wp.spatial_vector],
    floor_mat_out: wp.array2d[wp.mat33],
    floor_wrench_out: wp.array[wp.spatial_vector],
    penetration_out: wp.array[float],
    hold_penetration_out: wp.array[float],
):
    """Contact of the object's samples against the floor, the palm and (sharp features only) the
    fingers; one thread a world.

    A first loop finds the samples in contact (chunks whose bounding sphere is far from every solid are
    skipped) and sums S_p per pair; a second applies the forces with the weights w_i = a_i d_i / S_p.

    body_q, body_qd: object pose and twist (body index = world), shape [world_count].
    world_stiffness / world_damping: pair stiffness k [N/m] and damping c [N s/m], shape [world_count].
    world_finger_reach: the furthest either finger of the world's design reaches toward the object [m].
    world_finger_half_width: how far from the hand's axis either finger's sides reach along y [m].
    design_warp: each design's warp [m], shape [design_count, 2, WARP_SIZE], or empty for relief fingers.
    world_step: steps taken so far (t = step dt at the start of this step), shape [world_count], int.
    object_chunk_start: first chunk of each object, shape [object_count]; chunk_center [m] (object
        frame) and chunk_radius [m] bound each chunk's samples, shape [total_chunks]; chunk_feature: 1
        where the chunk holds a feature sample (``geometry.chunked_samples`` puts features first).
    point_position [m], point_weight [1], point_normal (zero on features): shape [total_points].
    field_table: tabulated finger fields (h [m], dh/dv, dh/dw), shape [design_count, 2, NV, NW].
    hand_pos / hand_vel: palm centre [m] and its velocity [m/s], shape [world_count].
    finger_slide / finger_slide_vel: each finger's travel toward the centre [m], [m/s], shape [world_count].
    stick_in / stick_out: stick displacement [m] per (world, sample, pair), shape [world_count, capacity, 4];
    twist_in / twist_out: torsional twist [rad] per (world, sample), one per pair; stamp_in / stamp_out:
        the step at which a sample's stick was last written (older ones count as zero), int;
        face_in / face_out: the finger face (FACE_*) a sample is inside of, per (world, sample, finger),
        shape [world_count, capacity, 2], int (read only where the stamp is the previous step's).
    contact_index: scratch list of the samples in contact, shape [world_count, capacity], int.
    wrench_out: contact wrench on the object (force, torque about the centre of mass) [N], [N m];
        ``contact_solve`` turns it into Newton's body_f. finger_force_out: generalised force on the
        coupled slide [N]; hand_force_out: force on fingers and palm [N].
    implicit_mat_out / implicit_vec_out / implicit_slide_out: dt * sum of (implicit weight) j j^T over
        the contact rows j of the relative velocity in the generalised velocity (object linear, angular,
        slide): blocks (linear-linear, linear-angular, angular-angular) [world_count, 3] mat33,
        (linear-slide, angular-slide) [world_count, 2] vec3 and slide-slide [world_count].
    hand_implicit_out: the same per hand axis, diagonal [kg], shape [world_count], vec3.
    penetration_out / hold_penetration_out: deepest finger or palm contact over the trial / during the
        hold (1.85-2.0 s) [m], shape [world_count].
    """
    world = wp.tid()
    obj = world_object[world]
    count = object_point_count[obj]
    X = body_q[world]
    hand = hand_pos[world]
    slide = finger_slide[world]
    reach = world_finger_reach[world]
    half_width = world_finger_half_width[world]
    design = world_design[world]
    start = object_point_start[obj]
    step = world_step[world]

    # Loop 1: which samples touch, and each pair's S_p and patch moments.
    com = wp.transform_get_translation(X)
    s_pair = wp.vec4(0.0)
    patch = wp.mat44()
    m = int(0)
    for chunk in range((count + CHUNK - 1) / CHUNK):
        k_chunk = object_chunk_start[obj] + chunk
        if chunk_is_near(wp.transform_point(X, chunk_center[k_chunk]), chunk_radius[k_chunk], hand, slide, reach,
                         half_width, chunk_feature[k_chunk] != 0):
            for i in range(chunk * CHUNK, wp.min(chunk * CHUNK + CHUNK, count)):
                p = wp.transform_point(X, point_position[start + i])
                feature = wp.length_sq(point_normal[start + i]) < 0.5
                fl_prev, fr_prev = previous_faces(face_in, stamp_in, world, i, step)
                d, nl, nr, npalm, fl, fr = pair_depths(field_table, design_warp, design, p, feature, hand, slide, fl_prev, fr_prev)
                dp = wp.vec4(wp.max(d[0], 0.0), wp.max(d[1], 0.0), wp.max(d[2], 0.0), wp.max(d[3], 0.0))
                if dp[0] + dp[1] + dp[2] + dp[3] > 0.0:
                    a_p = dp * point_weight[start + i]
                    s_pair += a_p
                    patch += wp.outer(a_p, patch_moment(1.0, p - com))
                    contact_index[world, m] = i
                    m += 1
    if m == 0:
        return
    lever = wp.vec4(0.0)
    for pair in range(PAIR_COUNT):
        lever[pair] = patch_lever(s_pair[pair], patch[pair], torsion_length, patch_scale)

    # Loop 2: the forces of the samples in contact.
    qd = body_qd[world]
    omega = wp.spatial_bottom(qd)
    v_com = wp.spatial_top(qd)
    mu = world_mu[world]
    k = world_stiffness[world]
    cd = world_damping[world]
    kt = k * friction_ratio
    ct = cd * friction_ratio
    hand_v = hand_vel[world]
    slide_v = finger_slide_vel[world]
    t = float(step) * dt
    in_hold = t >= HOLD_START and t <= HOLD_END
    force = wp.vec3(0.0)
    torque = wp.vec3(0.0)
    hand_force = wp.vec3(0.0)
    slide_force = float(0.0)
    deepest = float(0.0)
    a_ll = wp.mat33()
    a_la = wp.mat33()
    a_aa = wp.mat33()
    a_ls = wp.vec3(0.0)
    a_as = wp.vec3(0.0)
    a_ss = float(0.0)
    hand_imp = wp.vec3(0.0)
    # The floor's share of the implicit blocks (times dt, as ``implicit_mat``) and of the wrench, kept apart
    # for ``contact_solve`` to take out.
    floor_ll = wp.mat33()
    floor_la = wp.mat33()
    floor_aa = wp.mat33()
    floor_wrench = wp.spatial_vector()
    for c in range(m):
        i = contact_index[world, c]
        j = start + i
        p = wp.transform_point(X, point_position[j])
        feature = wp.length_sq(point_normal[j]) < 0.5
        r = p - com
        v_p = v_com + wp.cross(omega, r)
        a = point_weight[j]
        fl_prev, fr_prev = previous_faces(face_in, stamp_in, world, i, step)
        d, nl, nr, npalm, fl, fr = pair_depths(field_table, design_warp, design, p, feature, hand, slide, fl_prev, fr_prev)
        fresh = stamp_in[world, i] == step - 1
        for pair in range(PAIR_COUNT):
            depth = d[pair]
            s_new = wp.vec3(0.0)
            tw_new = float(0.0)
            if depth > 0.0:
                n, v_surface, slide_sign = pair_surface(pair, nl, nr, npalm, hand_v, slide_v)
                weight = a * depth / (s_pair[pair] + 1.0e-12)
                stick_prev = wp.vec3(0.0)
                tw_prev = float(0.0)
                if fresh:
                    stick_prev = stick_in[world, i, pair]
                    tw_prev = twist_in[world, i, pair]
                # The gripper and floor do not spin, so the relative spin is the object's.
                f, tau, s_f, tw_f, imp = pair_force(
                    depth, n, v_p - v_surface, omega, stick_prev, tw_prev, weight, mu, k, cd, kt, ct,
                    lever[pair], hard_depth, hard_ratio, dt, weight * cone_in[world, pair],
                )
                s_new = s_f
                tw_new = tw_f
                force += f
                torque += wp.cross(r, f) + tau
                add_normal(world, pair, f, imp, n, r, slide_sign, normal_out, normal_row_out)
                if pair == PAIR_FLOOR:
                    # The floor's rows once, into the world's blocks and into the floor's own share (the
                    # floor has no slide coupling: slide_sign 0 leaves its slide rows zero).
                    t_ll, t_la, t_aa, t_ls, t_as, t_ss = implicit_rows(
                        imp, n, r, slide_sign, wp.mat33(), wp.mat33(), wp.mat33(), wp.vec3(0.0), wp.vec3(0.0), 0.0)
                    a_ll += t_ll
                    a_la += t_la
                    a_aa += t_aa
                    floor_ll += t_ll * dt
                    floor_la += t_la * dt
                    floor_aa += t_aa * dt
                    floor_wrench += wp.spatial_vector(f, wp.cross(r, f) + tau)
                else:
                    a_ll, a_la, a_aa, a_ls, a_as, a_ss = implicit_rows(
                        imp, n, r, slide_sign, a_ll, a_la, a_aa, a_ls, a_as, a_ss)
                if pair != PAIR_FLOOR:
                    hand_force -= f
                    hand_imp += imp[1] * wp.vec3(1.0) + (imp[0] - imp[1]) * wp.cw_mul(n, n)
                    deepest = wp.max(deepest, depth)
                if pair == PAIR_LEFT:
                    slide_force -= f[0]
                elif pair == PAIR_RIGHT:
                    slide_force += f[0]
            stick_out[world, i, pair] = s_new
            twist_out[world, i, pair] = tw_new
        face_out[world, i, 0] = fl
        face_out[world, i, 1] = fr
        stamp_out[world, i] = step

    wp.atomic_add(wrench_out, world, wp.spatial_vector(force, torque))
    wp.atomic_add(finger_force_out, world, slide_force)
    wp.atomic_add(hand_force_out, world, hand_force)
    add_implicit(world, a_ll * dt, a_la * dt, a_aa * dt, a_ls * dt, a_as * dt, a_ss * dt, hand_imp * dt,
                 implicit_mat_out, implicit_vec_out, implicit_slide_out, hand_implicit_out)
    wp.atomic_add(floor_mat_out, world, 0, floor_ll)
    wp.atomic_add(floor_mat_out, world, 1, floor_la)
    wp.atomic_add(floor_mat_out, world, 2, floor_aa)
    wp.atomic_add(floor_wrench_out, world, floor_wrench)
    if deepest > 0.0:
        wp.atomic_max(penetration_out, world, deepest)
        if in_hold:
            wp.atomic_max(hold_penetration_out, world, deepest)


@wp.func
def add_implicit(
    world: int,
    a_ll: wp.mat33,
    a_la: wp.mat33,
    a_aa: wp.mat33,
    a_ls: wp.vec3,
    a_as: wp.vec3,
    a_ss: float,
    hand_imp: wp.vec3,
    implicit_mat_out: wp.array2d[wp.mat33],
    implicit_vec_out: wp.array2d[wp.vec3],
    implicit_slide_out: wp.array[float],
    hand_implicit_out: wp.array[wp.vec3],
):
    """Atomically add one thread's implicit blocks to its world's."""
    wp.atomic_add(implicit_mat_out, world, 0, a_ll)
    wp.atomic_add(implicit_mat_out, world, 1, a_la)
    wp.atomic_add(implicit_mat_out, world, 2, a_aa)
    wp.atomic_add(implicit_vec_out, world, 0, a_ls)
    wp.atomic_add(implicit_vec_out, world, 1, a_as)
    wp.atomic_add(implicit_slide_out, world, a_ss)
    wp.atomic_add(hand_implicit_out, world, hand_imp)


@wp.func
def finger_sample_world(q: wp.vec3, finger: int, hand: wp.vec3, slide: float):
    """World position [m] of finger-frame point q = (a, v, w) of the left (0) or right (1) finger."""
    sign = 1.0
    if finger == 1:
        sign = -1.0
    face_x = hand[0] - sign * (HALF_OPEN_GAP - slide)
    return wp.vec3(face_x + sign * q[0], hand[1] + q[1], hand[2] - PAD_DROP + q[2])


@wp.func
def finger_push(X: wp.transform, q: wp.vec3, d: float, grad: wp.vec3, entry_n: wp.vec3, entry_p: wp.vec3,
                fresh: bool, face_normal: wp.vec3, finger: int):
    """(depth [m], push direction (world), entry normal, entry point) of a finger sample at world point q
    inside the object by d [m], with the object's distance gradient ``grad`` there (object frame).

    A sample new inside records where it entered: the object's outward normal and the surface point
    (object frame). While the object's normal at the sample stays within 45 degrees of the entry normal
    the sample is pushed out along the object's own normal by d. Past that (past the medial plane of an
    object's edge, where the distance gradient turns: a fingertip sunk into a box's top next to its
    edge) a sample that entered face to face (the entry normal within 45 degrees of its own finger face's,
    ``face_normal``, finger frame) is pushed out of the entry face's plane instead, as a rigid body
    resting on that face would be, where the nearest surface would push it sideways and let it slide
    down past the box (MuJoCo stops on the edge). One that entered at an edge (a pad closing on a
    yawed box's vertical edge) keeps the nearest surface: its entry face was not the one it presses.
    ``fresh``: the sample was inside at the previous step."""
    g = wp.normalize(grad)
    q_obj = wp.transform_point(wp.transform_inverse(X), q)
    n0 = g
    p0 = q_obj + g * d
    if fresh and wp.length_sq(entry_n) > 0.5:
        n0 = entry_n
        p0 = entry_p
    sign = 1.0
    if finger == 1:
        sign = -1.0
    n_face = wp.vec3(sign * face_normal[0], face_normal[1], face_normal[2])
    face_to_face = -wp.dot(wp.transform_vector(X, n0), n_face) >= FACE_AGREEMENT
    depth = d
    n = g
    if wp.dot(g, n0) < FACE_AGREEMENT and face_to_face:
        depth = wp.dot(p0 - q_obj, n0)
        n = n0
    return depth, -wp.transform_vector(X, n), n0, p0


@wp.func
def finger_sample_depth(
    X_inv: wp.transform,
    q: wp.vec3,
    sdf: wp.array[float],
    start: int,
    origin: wp.vec3,
    spacing: float,
    dims: wp.vec3i,
):
    """(depth [m] inside the object, 0 outside; its object-frame distance gradient; the signed distance [m],
    ``BAND`` off the grid) of world point q."""
    phi, grad = sdf_lookup(sdf, start, origin, spacing, dims, wp.transform_point(X_inv, q))
    depth = float(0.0)
    if phi < 0.0 and wp.length_sq(grad) > 1.0e-12:
        depth = -phi
    return depth, grad, phi


EDGE_CROSS_SIN = wp.constant(0.2588)
"""sin 15 deg: a finger edge and an object edge closer to parallel than this meet along a line, which the
surface samples carry; only edges that cross are met as a crossing (``edge_crossing``)."""
EDGE_CROSS_DEPTH = wp.constant(3.0e-3)
"""Deepest crossing [m] taken as one: deeper, an object edge has sunk into a finger face, which its feature
samples and the finger's face samples carry."""
EDGE_REACH = 5.5e-3
"""Farthest [m] an object edge can lie from a finger edge sample it crosses: the stretch of finger edge the sample
stands for (at most EDGE_CULL) plus the deepest crossing (EDGE_CROSS_DEPTH); ``geometry.edge_mask`` marks the
cells within it of a convex edge."""
EDGE_CHUNK = 8
"""Object edges in one culling chunk (``geometry.object_edges`` sorts them so a chunk is compact)."""
EDGE_CHUNK_SIZE = wp.constant(EDGE_CHUNK)
EDGE_CULL = wp.constant(2.5e-3)
"""Farthest [m] an edge sample stands from the crossing it carries (half the sample spacing, capped at this by
``TrialSimulator.place_finger_samples``), and so from the object: the culling margin of edge samples."""


@wp.func
def within_cone(n: wp.vec3, m1: wp.vec3, m2: wp.vec3, axis: wp.vec3):
    """Whether unit n lies in the wedge of outward normals between unit m1 and m2 (all three normal to axis, the
    edge's direction), with a slack of about 1 degree."""
    s12 = wp.dot(wp.cross(m1, m2), axis)
    s1 = wp.dot(wp.cross(m1, n), axis)
    s2 = wp.dot(wp.cross(n, m2), axis)
    if s12 < 0.0:
        s1 = -s1
        s2 = -s2
    return s1 >= -0.02 and s2 >= -0.02 and wp.dot(n, m1 + m2) > 0.0


@wp.func
def crossing_depth(q: wp.vec3, t: wp.vec3, m1: wp.vec3, m2: wp.vec3, s_lo: float, s_hi: float, a: wp.vec3,
                   b: wp.vec3, n1: wp.vec3, n2: wp.vec3):
    """(depth [m], s [m], the object's outward normal) where the finger edge line q + s t (s in [s_lo, s_hi];
    its faces' outward normals m1, m2) crosses the object edge a-b (its faces' normals n1, n2), all in the
    object frame; depth <= 0: they do not cross into each other.

    The normal of two crossing edges is along their cross product (closest points of the two lines), as
    rigid engines find it: an object edge on a finger's edge is pushed along neither face's normal. It is a
    crossing only where that normal lies in both edges' wedges of face normals (else one edge meets the
    other's face, which the samples carry) and the two are at most ``EDGE_CROSS_DEPTH`` into each other."""
    e = b - a
    length = wp.length(e)
    no = float(0.0)
    if length < 1.0e-6:
        return no, no, wp.vec3(0.0)
    eh = e / length
    c = wp.cross(t, eh)
    sc = wp.length(c)
    if sc < EDGE_CROSS_SIN:
        return no, no, wp.vec3(0.0)
    w0 = q - a
    bb = wp.dot(t, eh)
    dd = wp.dot(t, w0)
    ee = wp.dot(eh, w0)
    den = 1.0 - bb * bb
    s = (bb * ee - dd) / den
    u = (ee - bb * dd) / den
    if s < s_lo or s > s_hi or u < 0.0 or u > length:
        return no, no, wp.vec3(0.0)
    n = c / sc
    if wp.dot(n, n1 + n2) < 0.0:
        n = -n
    depth = wp.dot(a + u * eh - (q + s * t), n)
    if depth <= 0.0 or depth > EDGE_CROSS_DEPTH:
        return no, no, wp.vec3(0.0)
    if not within_cone(n, n1, n2, eh) or not within_cone(-n, m1, m2, t):
        return no, no, wp.vec3(0.0)
    return depth, s, n


@wp.func
def finger_edge_frame(X: wp.transform, finger: int, t_f: wp.vec3, m1_f: wp.vec3, m2_f: wp.vec3):
    """A finger edge's tangent and its two faces' outward normals, from the finger frame
    (``finger_surface.place_finger_edges``) to the object frame of pose X."""
    sign = 1.0
    if finger == 1:
        sign = -1.0
    X_inv = wp.transform_inverse(X)
    t = wp.transform_vector(X_inv, wp.vec3(sign * t_f[0], t_f[1], t_f[2]))
    m1 = wp.transform_vector(X_inv, wp.vec3(sign * m1_f[0], m1_f[1], m1_f[2]))
    m2 = wp.transform_vector(X_inv, wp.vec3(sign * m2_f[0], m2_f[1], m2_f[2]))
    return t, m1, m2


@wp.func
def edge_crossing(
    X: wp.transform,
    q: wp.vec3,
    finger: int,
    design: int,
    i: int,
    j: int,
    finger_edge_t: wp.array3d[wp.vec3],
    finger_edge_m1: wp.array3d[wp.vec3],
    finger_edge_m2: wp.array3d[wp.vec3],
    finger_edge_range: wp.array3d[wp.vec2],
    edge_a: wp.array[wp.vec3],
    edge_b: wp.array[wp.vec3],
    edge_n1: wp.array[wp.vec3],
    edge_n2: wp.array[wp.vec3],
):
    """(depth [m], push direction (world), contact point (world)) of finger edge sample i at world point q
    crossing the object's edge j (``find_edge_crossings``' pick, -1: none, then depth 0 and the point q).
    Differentiable in q, and so in the design."""
    if j < 0:
        return float(0.0), wp.vec3(0.0), q
    t, m1, m2 = finger_edge_frame(X, finger, finger_edge_t[design, finger, i], finger_edge_m1[design, finger, i],
                                  finger_edge_m2[design, finger, i])
    s_range = finger_edge_range[design, finger, i]
    q_o = wp.transform_point(wp.transform_inverse(X), q)
    d, s, n = crossing_depth(q_o, t, m1, m2, s_range[0], s_range[1], edge_a[j], edge_b[j], edge_n1[j], edge_n2[j])
    if d <= 0.0:
        return float(0.0), wp.vec3(0.0), q
    return d, -wp.transform_vector(X, n), wp.transform_point(X, q_o + s * t)


@wp.func
def object_distance_bound(
    c_obj: wp.vec3,
    sdf: wp.array[float],
    start: int,
    origin: wp.vec3,
    spacing: float,
    dims: wp.vec3i,
    box_lo: wp.vec3,
    box_hi: wp.vec3,
):
    """(whether the grid covers object-frame point c_obj; a lower bound [m] on its distance to the object:
    the grid's distance where it covers the point, else the distance to the object's box [box_lo, box_hi])."""
    if sdf_covers(origin, spacing, dims, c_obj):
        return True, sdf_value(sdf, start, origin, spacing, dims, c_obj)
    return False, box_gap(c_obj, box_lo, box_hi)


@wp.func
def grid_box(origin: wp.vec3, spacing: float, dims: wp.vec3i):
    """(lower, upper corner) [m] of the box the object lies in inside its distance grid: the grid less its
    two-cell pad (``geometry.object_sdf``)."""
    return origin + wp.vec3(2.0 * spacing), origin + spacing * wp.vec3(float(dims[0] - 3), float(dims[1] - 3),
                                                                       float(dims[2] - 3))


@wp.func
def crossing_candidate(q_o: wp.vec3, phi: float, box_lo: wp.vec3, box_hi: wp.vec3, mask_origin: wp.vec4,
                       mask_dims: wp.vec3i, mask_start: int, edge_mask: wp.array[int]):
    """Whether a finger edge sample at object-frame point q_o may carry a crossing: near the object (within
    EDGE_CULL by its grid's distance phi [m]; ``BAND`` off the grid, where the distance to the object's box
    [box_lo, box_hi] (``grid_box``) stands in) and in a cell of the object's edge mask (``geometry.edge_mask``:
    within reach of a convex edge)."""
    g = (q_o - wp.vec3(mask_origin[0], mask_origin[1], mask_origin[2])) / mask_origin[3]
    if g[0] < 0.0 or g[1] < 0.0 or g[2] < 0.0:
        return False
    i = int(g[0])
    j = int(g[1])
    k = int(g[2])
    if i >= mask_dims[0] or j >= mask_dims[1] or k >= mask_dims[2]:
        return False
    if edge_mask[mask_start + (i * mask_dims[1] + j) * mask_dims[2] + k] == 0:
        return False
    if phi < BAND:
        return phi < EDGE_CULL
    return box_gap(q_o, box_lo, box_hi) < EDGE_CULL


@wp.func
def find_crossing(
    X: wp.transform,
    q: wp.vec3,
    finger: int,
    t_f: wp.vec3,
    m1_f: wp.vec3,
    m2_f: wp.vec3,
    s_range: wp.vec2,
    start: int,
    count: int,
    edge_a: wp.array[wp.vec3],
    edge_b: wp.array[wp.vec3],
    edge_n1: wp.array[wp.vec3],
    edge_n2: wp.array[wp.vec3],
    edge_chunk_center: wp.array[wp.vec3],
    edge_chunk_radius: wp.array[float],
):
    """The search of the edge-crossing contact: which of the object's convex edges (start, count) the finger
    edge sample at world point q crosses deepest (``crossing_depth``), -1 none. It only picks an index; the
    contact kernels then evaluate that edge differentiably (``edge_crossing``): the loop, which carries its best
    candidate, has no exact adjoint in Warp, so the taped path runs it in a kernel of its own
    (``find_edge_crossings``) and the fast path inline."""
    best = int(-1)
    if count == 0 or wp.length_sq(t_f) < 0.5:
        return best
    t, m1, m2 = finger_edge_frame(X, finger, t_f, m1_f, m2_f)
    q_o = wp.transform_point(wp.transform_inverse(X), q)
    reach = wp.max(-s_range[0], s_range[1]) + EDGE_CROSS_DEPTH
    best_depth = float(0.0)
    # The edges come in spatially compact chunks of EDGE_CHUNK (``geometry.object_edges``), each culled by its
    # bounding sphere first.
    for c in range(start / EDGE_CHUNK_SIZE, (start + count + EDGE_CHUNK_SIZE - 1) / EDGE_CHUNK_SIZE):
        if wp.length(q_o - edge_chunk_center[c]) <= edge_chunk_radius[c] + reach:
            for j in range(c * EDGE_CHUNK_SIZE, wp.min(c * EDGE_CHUNK_SIZE + EDGE_CHUNK_SIZE, start + count)):
                a = edge_a[j]
                b = edge_b[j]
                d, s, n = crossing_depth(q_o, t, m1, m2, s_range[0], s_range[1], a, b, edge_n1[j], edge_n2[j])
                if d > best_depth:
                    best_depth = d
                    best = j
    return best


@wp.kernel
def find_edge_crossings(
    # In:
    body_q: wp.array[wp.transform],
    world_object: wp.array[int],
    world_design: wp.array[int],
    object_sdf_start: wp.array[int],
    object_sdf_origin: wp.array[wp.vec3],
    object_sdf_spacing: wp.array[float],
    object_sdf_dims: wp.array[wp.vec3i],
    sdf: wp.array[float],
    finger_sample: wp.array3d[wp.vec3],
    finger_edge_t: wp.array3d[wp.vec3],
    finger_edge_m1: wp.array3d[wp.vec3],
    finger_edge_m2: wp.array3d[wp.vec3],
    finger_edge_range: wp.array3d[wp.vec2],
    edge_a: wp.array[wp.vec3],
    edge_b: wp.array[wp.vec3],
    edge_n1: wp.array[wp.vec3],
    edge_n2: wp.array[wp.vec3],
    object_edge_start: wp.array[int],
    object_edge_count: wp.array[int],
    edge_chunk_center: wp.array[wp.vec3],
    edge_chunk_radius: wp.array[float],
    edge_mask_origin: wp.array[wp.vec4],
    edge_mask_dims: wp.array[wp.vec3i],
    edge_mask_start: wp.array[int],
    edge_mask: wp.array[int],
    finger_edge_kind: wp.array[int],
    hand_pos: wp.array[wp.vec3],
    finger_slide: wp.array[float],
    edge_samples: wp.array[int],
    # Out:
    crossing_out: wp.array3d[int],
):
    """``find_crossing`` of every finger edge sample, for the taped contact kernels; dim (world_count, 2,
    len(edge_samples)), edge_samples: the finger samples on an edge (the others stay -1). The fast kernel
    ``eval_finger_samples`` searches inline, over the samples its culling keeps: the same picks."""
    world, finger, k = wp.tid()
    i = edge_samples[k]
    crossing_out[world, finger, i] = -1
    obj = world_object[world]
    design = world_design[world]
    X = body_q[world]
    q = finger_sample_world(finger_sample[design, finger, i], finger, hand_pos[world], finger_slide[world])
    q_o = wp.transform_point(wp.transform_inverse(X), q)
    origin = object_sdf_origin[obj]
    spacing = object_sdf_spacing[obj]
    dims = object_sdf_dims[obj]
    box_lo, box_hi = grid_box(origin, spacing, dims)
    if object_edge_count[obj] > 0 and crossing_candidate(
            q_o, sdf_value(sdf, object_sdf_start[obj], origin, spacing, dims, q_o), box_lo, box_hi,
            edge_mask_origin[obj], edge_mask_dims[obj], edge_mask_start[obj], edge_mask):
        crossing_out[world, finger, i] = find_crossing(
            X, q, finger, finger_edge_t[design, finger, i], finger_edge_m1[design, finger, i],
            finger_edge_m2[design, finger, i], finger_edge_range[design, finger, i], object_edge_start[obj],
            object_edge_count[obj], edge_a, edge_b, edge_n1, edge_n2, edge_chunk_center, edge_chunk_radius)


@wp.kernel
def eval_finger_samples(
    # In:
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    world_object: wp.array[int],
    world_design: wp.array[int],
    world_mu: wp.array[float],
    world_stiffness: wp.array[float],
    world_damping: wp.array[float],
    world_step: wp.array[int],
    object_radius: wp.array[float],
    object_sdf_start: wp.array[int],
    object_sdf_origin: wp.array[wp.vec3],
    object_sdf_spacing: wp.array[float],
    object_sdf_dims: wp.array[wp.vec3i],
    sdf: wp.array[float],
    finger_sample: wp.array3d[wp.vec3],
    finger_weight: wp.array3d[float],
    finger_normal: wp.array3d[wp.vec3],
    finger_edge_t: wp.array3d[wp.vec3],
    finger_edge_m1: wp.array3d[wp.vec3],
    finger_edge_m2: wp.array3d[wp.vec3],
    finger_edge_range: wp.array3d[wp.vec2],
    edge_a: wp.array[wp.vec3],
    edge_b: wp.array[wp.vec3],
    edge_n1: wp.array[wp.vec3],
    edge_n2: wp.array[wp.vec3],
    object_edge_start: wp.array[int],
    object_edge_count: wp.array[int],
    edge_chunk_center: wp.array[wp.vec3],
    edge_chunk_radius: wp.array[float],
    edge_mask_origin: wp.array[wp.vec4],
    edge_mask_dims: wp.array[wp.vec3i],
    edge_mask_start: wp.array[int],
    edge_mask: wp.array[int],
    finger_edge_kind: wp.array[int],
    finger_chunk_center: wp.array3d[wp.vec3],
    finger_chunk_radius: wp.array3d[float],
    finger_group_center: wp.array3d[wp.vec3],
    finger_group_radius: wp.array3d[float],
    tile_edge: wp.array[int],
    group_edge: wp.array[int],
    hand_pos: wp.array[wp.vec3],
    hand_vel: wp.array[wp.vec3],
    finger_slide: wp.array[float],
    finger_slide_vel: wp.array[float],
    stick_in: wp.array3d[wp.vec3],
    twist_in: wp.array3d[float],
    stamp_in: wp.array3d[int],
    entry_n_in: wp.array3d[wp.vec3],
    entry_p_in: wp.array3d[wp.vec3],
    cone_in: wp.array2d[float],
    friction_ratio: float,
    torsion_length: float,
    patch_scale: float,
    hard_depth: float,
    hard_ratio: float,
    dt: float,
    # Scratch:
    contact_index: wp.array3d[int],
    contact_depth: wp.array3d[float],
    contact_normal: wp.array3d[wp.vec3],
    contact_point: wp.array3d[wp.vec3],
    # Out:
    stick_out: wp.array3d[wp.vec3],
    twist_out: wp.array3d[float],
    stamp_out: wp.array3d[int],
    entry_n_out: wp.array3d[wp.vec3],
    entry_p_out: wp.array3d[wp.vec3],
    wrench_out: wp.array[wp.spatial_vector],
    finger_force_out: wp.array[float],
    hand_force_out: wp.array[wp.vec3],
    implicit_mat_out: wp.array2d[wp.mat33],
    implicit_vec_out: wp.array2d[wp.vec3],
    implicit_slide_out: wp.array[float],
    hand_implicit_out: wp.array[wp.vec3],
    normal_out: wp.array2d[wp.vec2],
    normal_row_out: wp.array2d[wp.spatial_vector],
    floor_mat_out: wp.array2d[wp.mat33],
    floor_wrench_out: wp.array[wp.spatial_vector],
    penetration_out: wp.array[float],
    hold_penetration_out: wp.array[float],
):
    """Contact of each finger's surface samples inside the object; one thread a (world, finger).

    A finger sample inside the object is pushed out along the object's own normal (the gradient of its
    distance grid), so a flat object face pressed on a finger's ridge moves along the face's normal.
    The finger's samples form one touching pair with its own S_p, as in ``eval_object_samples``.

    object_radius: bounding-sphere radius [m]; sdf: every object's distance grid (``object_sdf``),
        indexed from object_sdf_start, with its origin [m], spacing [m] and dims.
    finger_sample: finger-frame (a, v, w) [m], shape [design_count, 2, S] (``finger_surface``);
        finger_weight [cm^2] the same shape; finger_chunk_center / radius: bounding sphere [m] of each
        tile (``FINGER_TILE`` samples) in the finger frame, shape [design_count, 2, tiles];
        finger_group_center / radius: the same for each group of ``FINGER_GROUP`` tiles.
    finger_normal: each sample's outward face normal in the finger frame, the same shape.
    finger_edge_t / m1 / m2 / range: the finger edge through each edge sample (``finger_surface.
        place_finger_edges``); object_edge_start / count, edge_a / b / n1 / n2, edge_chunk_center / radius and
        edge_mask_*: every object's convex edges in chunks and the cells near them (``geometry.edge_chunks``,
        ``geometry.edge_mask``; counts zero with ``SimConfig.edge_crossings`` off); finger_edge_kind: each
        template sample's edge (``finger_surface.EDGE_*``); tile_edge / group_edge: whether a tile / group holds
        an edge sample (only they are culled with the crossings' margin).
    stick, twist, stamp: per (world, finger, sample), shape [world_count, 2, S]; entry_n / entry_p: where
        a sample inside the object entered it (``finger_push``), the same shape; contact_index,
        contact_depth, contact_normal and contact_point (scratch, the same shape): loop 1's list of samples
        in contact with the depth [m], the (world) direction they push the object along (``finger_push``, or a
        crossing's common normal, ``edge_crossing``) and the (world) point where they push it.
    Other arrays as in ``eval_object_samples``.
    """
    world, finger = wp.tid()
    design = world_design[world]
    count = finger_sample.shape[2]
    obj = world_object[world]
    X = body_q[world]
    hand = hand_pos[world]
    slide = finger_slide[world]
    start = object_sdf_start[obj]
    origin = object_sdf_origin[obj]
    spacing = object_sdf_spacing[obj]
    dims = object_sdf_dims[obj]
    step = world_step[world]
    com = wp.transform_get_translation(X)
    X_inv = wp.transform_inverse(X)
    # An edge sample crosses an object edge within EDGE_CULL of where it stands: its tiles are kept that
    # much farther out.
    margin = float(0.0)
    if object_edge_count[obj] > 0:
        margin = EDGE_CULL

    # The object lies inside the grid less its two-cell pad (``geometry.object_sdf``): a chunk whose
    # centre is off the grid is culled by its distance to that box.
    box_lo, box_hi = grid_box(origin, spacing, dims)

    # Loop 1: which samples are inside the object, and the pair's S_p. A group (then a tile) is skipped
    # when its bounding sphere is clear of the object's bounding sphere, or of the object itself by the
    # distance grid at its centre (a sample lies within the radius of the centre, and |grad phi| <= 1).
    s_pair = float(0.0)
    patch = wp.vec4(0.0)
    deepest = float(0.0)
    m = int(0)
    r_obj = object_radius[obj]
    for group in range(count / (TILE * GROUP)):
        g_world = finger_sample_world(finger_group_center[design, finger, group], finger, hand, slide)
        g_radius = finger_group_radius[design, finger, group]
        g_margin = margin * float(group_edge[group])  # only groups and tiles with edge samples get the margin
        if wp.length(g_world - com) < r_obj + g_radius + g_margin:
            g_covered, d_g = object_distance_bound(wp.transform_point(X_inv, g_world), sdf, start, origin,
                                                   spacing, dims, box_lo, box_hi)
            if d_g < g_radius + g_margin:
                for tile in range(group * GROUP, group * GROUP + GROUP):
                    first = tile * TILE
                    if finger_weight[design, finger, first] > 0.0:
                        t_world = finger_sample_world(finger_chunk_center[design, finger, tile], finger, hand, slide)
                        t_radius = finger_chunk_radius[design, finger, tile]
                        t_margin = margin * float(tile_edge[tile])
                        # The group's grid distance bounds the tile's before its own lookup.
                        if not g_covered or d_g - wp.length(t_world - g_world) < t_radius + t_margin:
                            t_covered, d_t = object_distance_bound(wp.transform_point(X_inv, t_world), sdf, start,
                                                                   origin, spacing, dims, box_lo, box_hi)
                            # Kept for the margin alone, the tile is clear of the object: only its edge samples
                            # can touch it (by a crossing).
                            edges_only = d_t >= t_radius
                            if d_t < t_radius + t_margin:
                                for i in range(first, first + TILE):
                                    a_i = finger_weight[design, finger, i]
                                    if a_i > 0.0 and (not edges_only or finger_edge_kind[i] != 0):
                                        q = finger_sample_world(finger_sample[design, finger, i], finger, hand, slide)
                                        d, grad, phi = finger_sample_depth(X_inv, q, sdf, start, origin, spacing,
                                                                           dims)
                                        j_e = int(-1)
                                        if margin > 0.0 and finger_edge_kind[i] != 0 and crossing_candidate(
                                                wp.transform_point(X_inv, q), phi, box_lo, box_hi,
                                                edge_mask_origin[obj], edge_mask_dims[obj], edge_mask_start[obj],
                                                edge_mask):
                                            j_e = find_crossing(
                                                X, q, finger, finger_edge_t[design, finger, i],
                                                finger_edge_m1[design, finger, i], finger_edge_m2[design, finger, i],
                                                finger_edge_range[design, finger, i], object_edge_start[obj],
                                                object_edge_count[obj], edge_a, edge_b, edge_n1, edge_n2,
                                                edge_chunk_center, edge_chunk_radius)
                                        d_e, n_e, p_e = edge_crossing(
                                            X, q, finger, design, i, j_e, finger_edge_t, finger_edge_m1,
                                            finger_edge_m2, finger_edge_range, edge_a, edge_b, edge_n1, edge_n2)
                                        if d_e > 0.0:
                                            # Two crossing edges: pushed along their common normal, at the
                                            # crossing (``edge_crossing``); no entry kept.
                                            entry_n_out[world, finger, i] = wp.vec3(0.0)
                                            entry_p_out[world, finger, i] = wp.vec3(0.0)
                                            deepest = wp.max(deepest, d_e)
                                            s_pair += d_e * a_i
                                            patch += patch_moment(d_e * a_i, p_e - com)
                                            contact_index[world, finger, m] = i
                                            contact_depth[world, finger, m] = d_e
                                            contact_normal[world, finger, m] = n_e
                                            contact_point[world, finger, m] = p_e
                                            m += 1
                                        elif d > 0.0:
                                            depth, n, n0, p0 = finger_push(
                                                X, q, d, grad, entry_n_in[world, finger, i],
                                                entry_p_in[world, finger, i], stamp_in[world, finger, i] == step - 1,
                                                finger_normal[design, finger, i], finger)
                                            entry_n_out[world, finger, i] = n0
                                            entry_p_out[world, finger, i] = p0
                                            deepest = wp.max(deepest, d)  # the interpenetration, however pushed
                                            # A sample inside but above its entry plane stays listed (it
                                            # keeps its entry) with no force.
                                            if depth > 0.0:
                                                s_pair += depth * a_i
                                                patch += patch_moment(depth * a_i, q - com)
                                            contact_index[world, finger, m] = i
                                            contact_depth[world, finger, m] = depth
                                            contact_normal[world, finger, m] = n
                                            contact_point[world, finger, m] = q
                                            m += 1
    if m == 0:
        return

    # Loop 2: the forces.
    lever = patch_lever(s_pair, patch, torsion_length, patch_scale)
    qd = body_qd[world]
    omega = wp.spatial_bottom(qd)
    v_com = wp.spatial_top(qd)
    mu = world_mu[world]
    k = world_stiffness[world]
    cd = world_damping[world]
    kt = k * friction_ratio
    ct = cd * friction_ratio
    slide_sign = 1.0
    if finger == 1:
        slide_sign = -1.0
    v_finger = hand_vel[world] + wp.vec3(slide_sign * finger_slide_vel[world], 0.0, 0.0)
    t = float(step) * dt
    in_hold = t >= HOLD_START and t <= HOLD_END
    force = wp.vec3(0.0)
    torque = wp.vec3(0.0)
    a_ll = wp.mat33()
    a_la = wp.mat33()
    a_aa = wp.mat33()
    a_ls = wp.vec3(0.0)
    a_as = wp.vec3(0.0)
    a_ss = float(0.0)
    hand_imp = wp.vec3(0.0)
    normal_sum = wp.vec2(0.0)
    normal_row = wp.spatial_vector()
    for c in range(m):
        i = contact_index[world, finger, c]
        q = contact_point[world, finger, c]
        depth = contact_depth[world, finger, c]
        n = contact_normal[world, finger, c]
        s_new = wp.vec3(0.0)
        tw_new = float(0.0)
        if depth > 0.0:
            r = q - com
            v_rel = v_com + wp.cross(omega, r) - v_finger
            weight = finger_weight[design, finger, i] * depth / (s_pair + 1.0e-12)
            stick_prev = wp.vec3(0.0)
            twist_prev = float(0.0)
            if stamp_in[world, finger, i] == step - 1:
                stick_prev = stick_in[world, finger, i]
                twist_prev = twist_in[world, finger, i]
            f, tau, s_f, tw_f, imp = pair_force(
                depth, n, v_rel, omega, stick_prev, twist_prev, weight, mu, k, cd, kt, ct, lever, hard_depth,
                hard_ratio, dt, weight * cone_in[world, SLOT_FINGER + finger],
            )
            s_new = s_f
            tw_new = tw_f
            force += f
            torque += wp.cross(r, f) + tau
            force_n, row = normal_share(f, imp, n, r, slide_sign)
            normal_sum += force_n
            normal_row += row
            a_ll, a_la, a_aa, a_ls, a_as, a_ss = implicit_rows(
                imp, n, r, slide_sign, a_ll, a_la, a_aa, a_ls, a_as, a_ss)
            hand_imp += imp[1] * wp.vec3(1.0) + (imp[0] - imp[1]) * wp.cw_mul(n, n)
        stick_out[world, finger, i] = s_new
        twist_out[world, finger, i] = tw_new
        stamp_out[world, finger, i] = step

    wp.atomic_add(wrench_out, world, wp.spatial_vector(force, torque))
    wp.atomic_add(finger_force_out, world, -slide_sign * force[0])
    wp.atomic_add(hand_force_out, world, -force)
    wp.atomic_add(normal_out, world, SLOT_FINGER + finger, normal_sum)
    wp.atomic_add(normal_row_out, world, SLOT_FINGER + finger, normal_row)
    add_implicit(world, a_ll * dt, a_la * dt, a_aa * dt, a_ls * dt, a_as * dt, a_ss * dt, hand_imp * dt,
                 implicit_mat_out, implicit_vec_out, implicit_slide_out, hand_implicit_out)
    if deepest > 0.0:
        wp.atomic_max(penetration_out, world, deepest)
        if in_hold:
            wp.atomic_max(hold_penetration_out, world, deepest)


# ---------------------------------------------------------------------------------------------------------
# The taped variants: one thread a sample (and pair), no loops, so Warp's adjoint is exact. Warp does not
# differentiate through the loop-carried values of the fast kernels above (the contact list and S_p of
# their first loop), so the differentiable short-horizon path launches these; they call the same
# geometry and force functions, and ``tests/kernels/test_finger_contact.py`` holds the two variants equal.


@wp.func
def commit_contact(
    world: int,
    f: wp.vec3,
    tau: wp.vec3,
    imp: wp.vec3,
    n: wp.vec3,
    r: wp.vec3,
    slide_sign: float,
    gripper: bool,
    dt: float,
    wrench_out: wp.array[wp.spatial_vector],
    finger_force_out: wp.array[float],
    hand_force_out: wp.array[wp.vec3],
    implicit_mat_out: wp.array2d[wp.mat33],
    implicit_vec_out: wp.array2d[wp.vec3],
    implicit_slide_out: wp.array[float],
    hand_implicit_out: wp.array[wp.vec3],
):
    """Atomically add one contact (force f at lever r, torque tau, implicit weights imp along n) to its
    world's accumulators; a ``gripper`` contact also reacts on the hand and (slide_sign) the slide."""
    wp.atomic_add(wrench_out, world, wp.spatial_vector(f, wp.cross(r, f) + tau))
    a_ll, a_la, a_aa, a_ls, a_as, a_ss = implicit_rows(
        imp, n, r, slide_sign, wp.mat33(), wp.mat33(), wp.mat33(), wp.vec3(0.0), wp.vec3(0.0), 0.0)
    add_implicit(world, a_ll * dt, a_la * dt, a_aa * dt, a_ls * dt, a_as * dt, a_ss * dt, wp.vec3(0.0),
                 implicit_mat_out, implicit_vec_out, implicit_slide_out, hand_implicit_out)
    if gripper:
        wp.atomic_add(finger_force_out, world, -slide_sign * f[0])
        wp.atomic_add(hand_force_out, world, -f)
        wp.atomic_add(hand_implicit_out, world, (imp[1] * wp.vec3(1.0) + (imp[0] - imp[1]) * wp.cw_mul(n, n)) * dt)


@wp.func
def record_penetration(world: int, depth: float, t: float, penetration_out: wp.array[float],
                       hold_penetration_out: wp.array[float]):
    """Atomically keep a gripper contact's interpenetration depth [m] at time t [s] in its world's maxima
    (over the trial, and over the hold)."""
    wp.atomic_max(penetration_out, world, depth)
    if t >= HOLD_START and t <= HOLD_END:
        wp.atomic_max(hold_penetration_out, world, depth)


@wp.kernel
def tape_object_depth(
    # In:
    body_q: wp.array[wp.transform],
    world_object: wp.array[int],
    world_design: wp.array[int],
    object_point_start: wp.array[int],
    object_point_count: wp.array[int],
    point_position: wp.array[wp.vec3],
    point_weight: wp.array[float],
    point_normal: wp.array[wp.vec3],
    field_table: wp.array4d[wp.vec3],
    design_warp: wp.array3d[float],
    hand_pos: wp.array[wp.vec3],
    finger_slide: wp.array[float],
    world_step: wp.array[int],
    stamp_in: wp.array2d[int],
    face_in: wp.array3d[int],
    # Out:
    pair_sum_out: wp.array[wp.vec4],
    pair_patch_out: wp.array2d[wp.vec4],
):
    """pair_sum_out[world] += a_i d_i per pair of object sample i, pair_patch_out[world, pair] += its
    patch moments (``patch_moment``); dim (world_count, capacity)."""
    world, i = wp.tid()
    obj = world_object[world]
    if i < object_point_count[obj]:
        j = object_point_start[obj] + i
        p = wp.transform_point(body_q[world], point_position[j])
        feature = wp.length_sq(point_normal[j]) < 0.5
        fl_prev, fr_prev = previous_faces(face_in, stamp_in, world, i, world_step[world])
        d, nl, nr, npalm, fl, fr = pair_depths(field_table, design_warp, world_design[world], p, feature, hand_pos[world],
                                               finger_slide[world], fl_prev, fr_prev)
        dp = wp.vec4(wp.max(d[0], 0.0), wp.max(d[1], 0.0), wp.max(d[2], 0.0), wp.max(d[3], 0.0))
        a_p = dp * point_weight[j]
        wp.atomic_add(pair_sum_out, world, a_p)
        r = p - wp.transform_get_translation(body_q[world])
        for pair in range(PAIR_COUNT):
            if dp[pair] > 0.0:
                wp.atomic_add(pair_patch_out, world, pair, patch_moment(a_p[pair], r))


@wp.kernel
def tape_object_forces(
    # In:
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    world_object: wp.array[int],
    world_design: wp.array[int],
    world_mu: wp.array[float],
    world_stiffness: wp.array[float],
    world_damping: wp.array[float],
    world_step: wp.array[int],
    object_point_start: wp.array[int],
    object_point_count: wp.array[int],
    point_position: wp.array[wp.vec3],
    point_weight: wp.array[float],
    point_normal: wp.array[wp.vec3],
    field_table: wp.array4d[wp.vec3],
    design_warp: wp.array3d[float],
    hand_pos: wp.array[wp.vec3],
    hand_vel: wp.array[wp.vec3],
    finger_slide: wp.array[float],
    finger_slide_vel: wp.array[float],
    pair_sum: wp.array[wp.vec4],
    pair_patch: wp.array2d[wp.vec4],
    stick_in: wp.array3d[wp.vec3],
    twist_in: wp.array3d[float],
    stamp_in: wp.array2d[int],
    face_in: wp.array3d[int],
    cone_in: wp.array2d[float],
    friction_ratio: float,
    torsion_length: float,
    patch_scale: float,
    hard_depth: float,
    hard_ratio: float,
    dt: float,
    # Out:
    stick_out: wp.array3d[wp.vec3],
    twist_out: wp.array3d[float],
    stamp_out: wp.array2d[int],
    face_out: wp.array3d[int],
    wrench_out: wp.array[wp.spatial_vector],
    finger_force_out: wp.array[float],
    hand_force_out: wp.array[wp.vec3],
    implicit_mat_out: wp.array2d[wp.mat33],
    implicit_vec_out: wp.array2d[wp.vec3],
    implicit_slide_out: wp.array[float],
    hand_implicit_out: wp.array[wp.vec3],
    normal_out: wp.array2d[wp.vec2],
    normal_row_out: wp.array2d[wp.spatial_vector],
    floor_mat_out: wp.array2d[wp.mat33],
    floor_wrench_out: wp.array[wp.spatial_vector],
    penetration_out: wp.array[float],
    hold_penetration_out: wp.array[float],
):
    """``eval_object_samples`` for one (world, sample, pair) a thread; dim (world_count, capacity, 4)."""
    world, i, pair = wp.tid()
    obj = world_object[world]
    step = world_step[world]
    if i < object_point_count[obj]:
        j = object_point_start[obj] + i
        X = body_q[world]
        hand = hand_pos[world]
        slide = finger_slide[world]
        p = wp.transform_point(X, point_position[j])
        feature = wp.length_sq(point_normal[j]) < 0.5
        fl_prev, fr_prev = previous_faces(face_in, stamp_in, world, i, step)
        d, nl, nr, npalm, fl, fr = pair_depths(field_table, design_warp, world_design[world], p, feature, hand, slide,
                                               fl_prev, fr_prev)
        depth = d[pair]
        s_new = wp.vec3(0.0)
        tw_new = float(0.0)
        if depth > 0.0:
            com = wp.transform_get_translation(X)
            qd = body_qd[world]
            omega = wp.spatial_bottom(qd)
            r = p - com
            v_p = wp.spatial_top(qd) + wp.cross(omega, r)
            hand_v = hand_vel[world]
            slide_v = finger_slide_vel[world]
            n, v_surface, slide_sign = pair_surface(pair, nl, nr, npalm, hand_v, slide_v)
            weight = point_weight[j] * depth / (pair_sum[world][pair] + 1.0e-12)
            stick_prev = wp.vec3(0.0)
            tw_prev = float(0.0)
            if stamp_in[world, i] == step - 1:
                stick_prev = stick_in[world, i, pair]
                tw_prev = twist_in[world, i, pair]
            k = world_stiffness[world]
            cd = world_damping[world]
            f, tau, s_f, tw_f, imp = pair_force(
                depth, n, v_p - v_surface, omega, stick_prev, tw_prev, weight, world_mu[world], k, cd,
                k * friction_ratio, cd * friction_ratio,
                patch_lever(pair_sum[world][pair], pair_patch[world, pair], torsion_length, patch_scale),
                hard_depth, hard_ratio, dt, weight * cone_in[world, pair],
            )
            s_new = s_f
            tw_new = tw_f
            commit_contact(world, f, tau, imp, n, r, slide_sign, pair != PAIR_FLOOR, dt, wrench_out,
                           finger_force_out, hand_force_out, implicit_mat_out, implicit_vec_out,
                           implicit_slide_out, hand_implicit_out)
            add_normal(world, pair, f, imp, n, r, slide_sign, normal_out, normal_row_out)
            if pair == PAIR_FLOOR:
                add_floor(world, f, tau, imp, n, r, dt, floor_mat_out, floor_wrench_out)
            if pair != PAIR_FLOOR:
                record_penetration(world, depth, float(step) * dt, penetration_out, hold_penetration_out)
        stick_out[world, i, pair] = s_new
        twist_out[world, i, pair] = tw_new
        if pair == PAIR_LEFT:
            face_out[world, i, 0] = fl
        elif pair == PAIR_RIGHT:
            face_out[world, i, 1] = fr
        stamp_out[world, i] = step


@wp.kernel
def tape_finger_depth(
    # In:
    body_q: wp.array[wp.transform],
    world_object: wp.array[int],
    world_design: wp.array[int],
    object_sdf_start: wp.array[int],
    object_sdf_origin: wp.array[wp.vec3],
    object_sdf_spacing: wp.array[float],
    object_sdf_dims: wp.array[wp.vec3i],
    sdf: wp.array[float],
    finger_sample: wp.array3d[wp.vec3],
    finger_weight: wp.array3d[float],
    finger_normal: wp.array3d[wp.vec3],
    finger_edge_t: wp.array3d[wp.vec3],
    finger_edge_m1: wp.array3d[wp.vec3],
    finger_edge_m2: wp.array3d[wp.vec3],
    finger_edge_range: wp.array3d[wp.vec2],
    edge_a: wp.array[wp.vec3],
    edge_b: wp.array[wp.vec3],
    edge_n1: wp.array[wp.vec3],
    edge_n2: wp.array[wp.vec3],
    crossing: wp.array3d[int],
    hand_pos: wp.array[wp.vec3],
    finger_slide: wp.array[float],
    world_step: wp.array[int],
    stamp_in: wp.array3d[int],
    entry_n_in: wp.array3d[wp.vec3],
    entry_p_in: wp.array3d[wp.vec3],
    # Out:
    finger_sum_out: wp.array2d[float],
    finger_patch_out: wp.array2d[wp.vec4],
):
    """finger_sum_out[world, finger] += a_i d_i of finger sample i, finger_patch_out[world, finger] += its
    patch moments (``patch_moment``); dim (world_count, 2, S)."""
    world, finger, i = wp.tid()
    obj = world_object[world]
    design = world_design[world]
    X = body_q[world]
    q = finger_sample_world(finger_sample[design, finger, i], finger, hand_pos[world], finger_slide[world])
    depth, grad, phi = finger_sample_depth(wp.transform_inverse(X), q, sdf, object_sdf_start[obj],
                                           object_sdf_origin[obj], object_sdf_spacing[obj], object_sdf_dims[obj])
    d_e, n_e, p = edge_crossing(X, q, finger, design, i, crossing[world, finger, i], finger_edge_t, finger_edge_m1,
                                finger_edge_m2, finger_edge_range, edge_a, edge_b, edge_n1, edge_n2)
    if d_e > 0.0:
        depth = d_e
    elif depth > 0.0:
        depth, n, n0, p0 = finger_push(X, q, depth, grad, entry_n_in[world, finger, i], entry_p_in[world, finger, i],
                                       stamp_in[world, finger, i] == world_step[world] - 1,
                                       finger_normal[design, finger, i], finger)
    if depth > 0.0:
        a_d = depth * finger_weight[design, finger, i]
        wp.atomic_add(finger_sum_out, world, finger, a_d)
        wp.atomic_add(finger_patch_out, world, finger, patch_moment(a_d, p - wp.transform_get_translation(X)))


@wp.kernel
def tape_finger_forces(
    # In:
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    world_object: wp.array[int],
    world_design: wp.array[int],
    world_mu: wp.array[float],
    world_stiffness: wp.array[float],
    world_damping: wp.array[float],
    world_step: wp.array[int],
    object_sdf_start: wp.array[int],
    object_sdf_origin: wp.array[wp.vec3],
    object_sdf_spacing: wp.array[float],
    object_sdf_dims: wp.array[wp.vec3i],
    sdf: wp.array[float],
    finger_sample: wp.array3d[wp.vec3],
    finger_weight: wp.array3d[float],
    finger_normal: wp.array3d[wp.vec3],
    finger_edge_t: wp.array3d[wp.vec3],
    finger_edge_m1: wp.array3d[wp.vec3],
    finger_edge_m2: wp.array3d[wp.vec3],
    finger_edge_range: wp.array3d[wp.vec2],
    edge_a: wp.array[wp.vec3],
    edge_b: wp.array[wp.vec3],
    edge_n1: wp.array[wp.vec3],
    edge_n2: wp.array[wp.vec3],
    crossing: wp.array3d[int],
    hand_pos: wp.array[wp.vec3],
    hand_vel: wp.array[wp.vec3],
    finger_slide: wp.array[float],
    finger_slide_vel: wp.array[float],
    finger_sum: wp.array2d[float],
    finger_patch: wp.array2d[wp.vec4],
    stick_in: wp.array3d[wp.vec3],
    twist_in: wp.array3d[float],
    stamp_in: wp.array3d[int],
    entry_n_in: wp.array3d[wp.vec3],
    entry_p_in: wp.array3d[wp.vec3],
    cone_in: wp.array2d[float],
    friction_ratio: float,
    torsion_length: float,
    patch_scale: float,
    hard_depth: float,
    hard_ratio: float,
    dt: float,
    # Out:
    stick_out: wp.array3d[wp.vec3],
    twist_out: wp.array3d[float],
    stamp_out: wp.array3d[int],
    entry_n_out: wp.array3d[wp.vec3],
    entry_p_out: wp.array3d[wp.vec3],
    wrench_out: wp.array[wp.spatial_vector],
    finger_force_out: wp.array[float],
    hand_force_out: wp.array[wp.vec3],
    implicit_mat_out: wp.array2d[wp.mat33],
    implicit_vec_out: wp.array2d[wp.vec3],
    implicit_slide_out: wp.array[float],
    hand_implicit_out: wp.array[wp.vec3],
    normal_out: wp.array2d[wp.vec2],
    normal_row_out: wp.array2d[wp.spatial_vector],
    floor_mat_out: wp.array2d[wp.mat33],
    floor_wrench_out: wp.array[wp.spatial_vector],
    penetration_out: wp.array[float],
    hold_penetration_out: wp.array[float],
):
    """``eval_finger_samples`` for one (world, finger, sample) a thread; dim (world_count, 2, S)."""
    world, finger, i = wp.tid()
    obj = world_object[world]
    design = world_design[world]
    step = world_step[world]
    X = body_q[world]
    hand = hand_pos[world]
    slide = finger_slide[world]
    q = finger_sample_world(finger_sample[design, finger, i], finger, hand, slide)
    depth, grad, phi = finger_sample_depth(wp.transform_inverse(X), q, sdf, object_sdf_start[obj],
                                           object_sdf_origin[obj], object_sdf_spacing[obj], object_sdf_dims[obj])
    s_new = wp.vec3(0.0)
    tw_new = float(0.0)
    n0 = wp.vec3(0.0)
    p0 = wp.vec3(0.0)
    d = depth
    n = wp.vec3(0.0)
    d_e, n_e, p = edge_crossing(X, q, finger, design, i, crossing[world, finger, i], finger_edge_t, finger_edge_m1,
                                finger_edge_m2, finger_edge_range, edge_a, edge_b, edge_n1, edge_n2)
    if d_e > 0.0:
        d = d_e
        depth = d_e
        n = n_e
        record_penetration(world, d, float(step) * dt, penetration_out, hold_penetration_out)
    elif d > 0.0:
        depth, n, n0, p0 = finger_push(X, q, d, grad, entry_n_in[world, finger, i], entry_p_in[world, finger, i],
                                       stamp_in[world, finger, i] == step - 1, finger_normal[design, finger, i], finger)
        # The interpenetration, whichever way the sample is pushed.
        record_penetration(world, d, float(step) * dt, penetration_out, hold_penetration_out)
    if d > 0.0 and depth > 0.0:
        slide_sign = 1.0
        if finger == 1:
            slide_sign = -1.0
        com = wp.transform_get_translation(X)
        qd = body_qd[world]
        omega = wp.spatial_bottom(qd)
        r = p - com
        v_finger = hand_vel[world] + wp.vec3(slide_sign * finger_slide_vel[world], 0.0, 0.0)
        v_rel = wp.spatial_top(qd) + wp.cross(omega, r) - v_finger
        weight = finger_weight[design, finger, i] * depth / (finger_sum[world, finger] + 1.0e-12)
        stick_prev = wp.vec3(0.0)
        twist_prev = float(0.0)
        if stamp_in[world, finger, i] == step - 1:
            stick_prev = stick_in[world, finger, i]
            twist_prev = twist_in[world, finger, i]
        k = world_stiffness[world]
        cd = world_damping[world]
        f, tau, s_f, tw_f, imp = pair_force(
            depth, n, v_rel, omega, stick_prev, twist_prev, weight, world_mu[world], k, cd, k * friction_ratio,
            cd * friction_ratio,
            patch_lever(finger_sum[world, finger], finger_patch[world, finger], torsion_length, patch_scale),
            hard_depth, hard_ratio, dt, weight * cone_in[world, SLOT_FINGER + finger],
        )
        s_new = s_f
        tw_new = tw_f
        commit_contact(world, f, tau, imp, n, r, slide_sign, True, dt, wrench_out, finger_force_out,
                       hand_force_out, implicit_mat_out, implicit_vec_out, implicit_slide_out, hand_implicit_out)
        add_normal(world, SLOT_FINGER + finger, f, imp, n, r, slide_sign, normal_out, normal_row_out)
    stick_out[world, finger, i] = s_new
    twist_out[world, finger, i] = tw_new
    stamp_out[world, finger, i] = step
    entry_n_out[world, finger, i] = n0
    entry_p_out[world, finger, i] = p0


@wp.kernel
def clear_accumulators(
    # Out:
    wrench_out: wp.array[wp.spatial_vector],
    finger_force_out: wp.array[float],
    hand_force_out: wp.array[wp.vec3],
    implicit_mat_out: wp.array2d[wp.mat33],
    implicit_vec_out: wp.array2d[wp.vec3],
    implicit_slide_out: wp.array[float],
    hand_implicit_out: wp.array[wp.vec3],
    normal_out: wp.array2d[wp.vec2],
    normal_row_out: wp.array2d[wp.spatial_vector],
    floor_mat_out: wp.array2d[wp.mat33],
    floor_wrench_out: wp.array[wp.spatial_vector],
):
    """Zero the per-step force accumulators of every world; dim world_count."""
    world = wp.tid()
    wrench_out[world] = wp.spatial_vector()
    finger_force_out[world] = 0.0
    hand_force_out[world] = wp.vec3(0.0)
    for b in range(3):
        implicit_mat_out[world, b] = wp.mat33()
    implicit_vec_out[world, 0] = wp.vec3(0.0)
    implicit_vec_out[world, 1] = wp.vec3(0.0)
    implicit_slide_out[world] = 0.0
    hand_implicit_out[world] = wp.vec3(0.0)
    for slot in range(NORMAL_SLOT_COUNT):
        normal_out[world, slot] = wp.vec2(0.0)
        normal_row_out[world, slot] = wp.spatial_vector()
    for b in range(3):
        floor_mat_out[world, b] = wp.mat33()
    floor_wrench_out[world] = wp.spatial_vector()


