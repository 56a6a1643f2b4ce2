"""The finger displacement field h(v, w) as a Warp function: a 5 x 5 Bernstein patch per finger.

This is the Warp twin of ``wgripper.gripper.design.field``; ``tests/kernels/test_finger_field.py`` holds
them equal. Loops have constant bounds so Warp unrolls them and the adjoint is exact.
"""

import warp as wp

from wgripper.gripper.design import BEND_TOP, FINGER_HEIGHT, FINGER_WIDTH, GRID_V, GRID_W, WARP_BEND, WARP_SIDE

FIELD_WIDTH = wp.constant(FINGER_WIDTH)
FIELD_HEIGHT = wp.constant(FINGER_HEIGHT)

assert GRID_V == 5 and GRID_W == 5, "the Warp field is written for a 5 x 5 patch"

vec5 = wp.types.vector(length=5, dtype=wp.float32)


@wp.func
def bernstein4(t: float):
    """Degree-4 Bernstein basis at t in [0, 1]."""
    s = 1.0 - t
    return vec5(s * s * s * s, 4.0 * t * s * s * s, 6.0 * t * t * s * s, 4.0 * t * t * t * s, t * t * t * t)


@wp.func
def bernstein4_dt(t: float):
    """Derivative in t of the degree-4 Bernstein basis: 4 (B3_{i-1} - B3_i)."""
    s = 1.0 - t
    l0 = s * s * s
    l1 = 3.0 * t * s * s
    l2 = 3.0 * t * t * s
    l3 = t * t * t
    return vec5(-4.0 * l0, 4.0 * (l0 - l1), 4.0 * (l1 - l2), 4.0 * (l2 - l3), 4.0 * l3)


@wp.func
def finger_height(
    design_control: wp.array4d[float],
    design: int,
    finger: int,
    v: float,
    w: float,
):
    """(h [m], dh/dv, dh/dw) of one finger of one design at finger-local (v, w) [m].

    design_control: control heights [m], shape [design_count, 2, 5, 5], float.
    """
    tv = wp.clamp(v / FIELD_WIDTH + 0.5, 0.0, 1.0)
    tw = wp.clamp(w / FIELD_HEIGHT + 0.5, 0.0, 1.0)
    bv = bernstein4(tv)
    bw = bernstein4(tw)
    dbv = bernstein4_dt(tv)
    dbw = bernstein4_dt(tw)
    h = float(0.0)
    hv = float(0.0)
    hw = float(0.0)
    for i in range(5):
        for j in range(5):
            c = design_control[design, finger, i, j]
            h += bv[i] * c * bw[j]
            hv += dbv[i] * c * bw[j]
            hw += bv[i] * c * dbw[j]
    return wp.vec3(h, hv / FIELD_WIDTH, hw / FIELD_HEIGHT)


@wp.kernel
def eval_finger_field(
    # In:
    design_control: wp.array4d[float],
    query_design: wp.array[int],
    query_finger: wp.array[int],
    query_vw: wp.array[wp.vec2],
    # Out:
    field_out: wp.array[wp.vec3],
):
    """Evaluate (h, dh/dv, dh/dw) at query points: one thread a query."""
    i = wp.tid()
    vw = query_vw[i]
    field_out[i] = finger_height(design_control, query_design[i], query_finger[i], vw[0], vw[1])


# Tabulated field: the Bernstein patch sampled once per batch on a regular pad grid, then looked up
# bilinearly by the contact kernel (4 loads instead of a 25-term sum per point and step). Both kernels
# are differentiable, so gradients reach the control heights through the table.
TABLE_SPACING = 0.001
"""Spacing of the field table [m]."""
TABLE_NV = int(round(FINGER_WIDTH / TABLE_SPACING)) + 1
TABLE_NW = int(round(FINGER_HEIGHT / TABLE_SPACING)) + 1
TABLE_DV = wp.constant(FINGER_WIDTH / (TABLE_NV - 1))
TABLE_DW = wp.constant(FINGER_HEIGHT / (TABLE_NW - 1))
TABLE_LAST_V = wp.constant(TABLE_NV - 1)
TABLE_LAST_W = wp.constant(TABLE_NW - 1)


@wp.kernel
def tabulate_finger_field(
    # In:
    design_control: wp.array4d[float],
    # Out:
    field_table_out: wp.array4d[wp.vec3],
):
    """field_table_out[design, finger, i, j] = (h, dh/dv, dh/dw) at pad node (i, j); dim [D, 2, NV, NW]."""
    design, finger, i, j = wp.tid()
    v = float(i) * TABLE_DV - 0.5 * FIELD_WIDTH
    w = float(j) * TABLE_DW - 0.5 * FIELD_HEIGHT
    field_table_out[design, finger, i, j] = finger_height(design_control, design, finger, v, w)


@wp.func
def lookup_finger_field(
    field_table: wp.array4d[wp.vec3],
    design: int,
    finger: int,
    v: float,
    w: float,
):
    """Bilinear lookup of (h, dh/dv, dh/dw) at finger-local (v, w) [m], clamped to the pad."""
    fv = wp.clamp((v + 0.5 * FIELD_WIDTH) / TABLE_DV, 0.0, float(TABLE_LAST_V))
    fw = wp.clamp((w + 0.5 * FIELD_HEIGHT) / TABLE_DW, 0.0, float(TABLE_LAST_W))
    i = wp.min(int(fv), TABLE_LAST_V - 1)
    j = wp.min(int(fw), TABLE_LAST_W - 1)
    a = fv - float(i)
    b = fw - float(j)
    f00 = field_table[design, finger, i, j]
    f10 = field_table[design, finger, i + 1, j]
    f01 = field_table[design, finger, i, j + 1]
    f11 = field_table[design, finger, i + 1, j + 1]
    return (f00 * (1.0 - a) + f10 * a) * (1.0 - b) + (f01 * (1.0 - a) + f11 * a) * b


def launch_tabulate(design_control: wp.array4d, field_table: wp.array4d) -> None:
    """Fill ``field_table`` [D, 2, TABLE_NV, TABLE_NW] vec3 from ``design_control`` [D, 2, 5, 5] [m]."""
    wp.launch(
        tabulate_finger_field,
        dim=field_table.shape,
        inputs=[design_control],
        outputs=[field_table],
        device=design_control.device,
    )


# The warp of the whole finger solid (``wgripper.gripper.design.deform``, the warped design space): per design and
# finger WARP_SIZE values [m], read by ``finger_warp``. A batch of relief designs passes an empty array
# (shape [0, 2, WARP_SIZE]), and a zero warp moves nothing: ``warp_at`` says so, its callers then skip the warp,
# and relief fingers take exactly the arithmetic they took before the warp existed.
assert (WARP_SIDE, WARP_BEND) == (3, 2), "the Warp warp is written for 3 side and 2 bend controls"
WARP_HEIGHT = wp.constant(FINGER_HEIGHT)
WARP_BEND_SPAN = wp.constant(BEND_TOP + 0.5 * FINGER_HEIGHT)


@wp.func
def bernstein3(t: float):
    """Degree-3 Bernstein basis at t in [0, 1]."""
    s = 1.0 - t
    return wp.vec4(s * s * s, 3.0 * t * s * s, 3.0 * t * t * s, t * t * t)


@wp.func
def bernstein3_dt(t: float):
    """Derivative in t of the degree-3 Bernstein basis: 3 (B2_{i-1} - B2_i)."""
    s = 1.0 - t
    return wp.vec4(-3.0 * s * s, 3.0 * (s * s - 2.0 * t * s), 3.0 * (2.0 * t * s - t * t), 3.0 * t * t)


@wp.func
def finger_warp(design_warp: wp.array3d[float], design: int, finger: int, w: float):
    """((l, r, b) [m], their slopes in w) of one finger's warp at finger-local w [m] (``design.warp_profiles``)."""
    t = wp.clamp(w / WARP_HEIGHT + 0.5, 0.0, 1.0)
    bs = bernstein3(t)
    ds = bernstein3_dt(t)
    tb_raw = (w + 0.5 * WARP_HEIGHT) / WARP_BEND_SPAN
    tb = wp.clamp(tb_raw, 0.0, 1.0)
    bb = bernstein3(tb)
    db = bernstein3_dt(tb)
    value = wp.vec3(0.0)
    slope = wp.vec3(0.0)
    for i in range(3):
        cl = design_warp[design, finger, i]
        cr = design_warp[design, finger, 3 + i]
        value += wp.vec3(bs[i] * cl, bs[i] * cr, 0.0)
        slope += wp.vec3(ds[i] * cl, ds[i] * cr, 0.0) / WARP_HEIGHT
    for i in range(2):
        cb = design_warp[design, finger, 6 + i]
        value += wp.vec3(0.0, 0.0, bb[i] * cb)
        slope += wp.vec3(0.0, 0.0, db[i] * cb) / WARP_BEND_SPAN
    if tb_raw < 0.0 or tb_raw > 1.0:
        slope = wp.vec3(slope[0], slope[1], 0.0)
    return value, slope


@wp.func
def warp_at(design_warp: wp.array3d[float], design: int, finger: int, w: float):
    """(``finger_warp`` at w, whether it moves anything): a batch of relief designs (an empty array) and a zero warp
    move nothing, and are skipped by the callers, so that they are the relief finger exactly."""
    if design_warp.shape[0] == 0:
        return wp.vec3(0.0), wp.vec3(0.0), False
    value, slope = finger_warp(design_warp, design, finger, w)
    return value, slope, wp.length_sq(value) + wp.length_sq(slope) > 0.0


@wp.func
def warp_stretch(value: wp.vec3):
    """det J = 1 + (l + r) / W: how much the warp widens the pad at the height ``value`` (``finger_warp``) was taken."""
    return 1.0 + (value[0] + value[1]) / FIELD_WIDTH


@wp.func
def warp_point(value: wp.vec3, q: wp.vec3):
    """The warp of finger-frame point q = (a, v, w) of the relief finger, given ``finger_warp`` at q's w."""
    return wp.vec3(q[0] + value[2], q[1] * warp_stretch(value) + 0.5 * (value[1] - value[0]), q[2])


@wp.func
def unwarp_point(value: wp.vec3, q: wp.vec3):
    """The relief finger's point that the warp takes to finger-frame point q (w is kept, so ``finger_warp`` at
    q's own w gives the warp)."""
    return wp.vec3(q[0] - value[2], (q[1] - 0.5 * (value[1] - value[0])) / warp_stretch(value), q[2])


@wp.func
def warp_normal(value: wp.vec3, slope: wp.vec3, v: float, n: wp.vec3):
    """J^-T n: the warped solid's (unnormalised) outward normal where the relief finger's is n at reference v;
    its length is the factor by which the warp shrinks distances along the normal."""
    m_v = n[1] / warp_stretch(value)
    m_w = n[2] - slope[2] * n[0] - (v * (slope[0] + slope[1]) / FIELD_WIDTH + 0.5 * (slope[1] - slope[0])) * m_v
    return wp.vec3(n[0], m_v, m_w)


@wp.func
def warp_tangent(value: wp.vec3, slope: wp.vec3, v: float, t: wp.vec3):
    """J t: the warp of a tangent t of the relief finger at reference v."""
    shear = v * (slope[0] + slope[1]) / FIELD_WIDTH + 0.5 * (slope[1] - slope[0])
    return wp.vec3(t[0] + slope[2] * t[2], warp_stretch(value) * t[1] + shear * t[2], t[2])
