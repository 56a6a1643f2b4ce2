"""Samples of each finger solid's whole surface, in the finger's own frame, from the design's field.

Every face of a finger solid is sampled (docs/protocol.md, "Solid fingers"): the displaced inner face,
the fingertip, both sides and the back. A template fixes each sample's face and its parameters once;
``place_finger_samples`` turns the template into finger-frame points for every design through the
field table, so the points (and the contact forces at them) are differentiable in the design.

The finger frame: ``a`` [m] along the closing axis measured from the neutral inner face toward the
object (the inner face is at a = h(v, w), the back at a = -thickness), ``v`` along y and ``w`` along z
from the finger centre. A sample is stored as (a, v, w).
"""

import warp as wp

from wgripper.gripper.design import FINGER_HEIGHT, FINGER_THICKNESS, FINGER_WIDTH

from .finger_field import lookup_finger_field, unwarp_point, warp_at, warp_normal, warp_point, warp_stretch, warp_tangent

FACE_INNER = 0
FACE_TIP = 1
FACE_SIDE_NEG = 2
FACE_SIDE_POS = 3
FACE_BACK = 4

HALF_W = wp.constant(FINGER_WIDTH * 0.5)
HALF_H = wp.constant(FINGER_HEIGHT * 0.5)
THICKNESS = wp.constant(FINGER_THICKNESS)


@wp.kernel
def place_finger_samples(
    # In:
    field_table: wp.array4d[wp.vec3],
    design_warp: wp.array3d[float],
    template_face: wp.array[int],
    template_param: wp.array[wp.vec2],
    template_area: wp.array[float],
    # Out:
    sample_out: wp.array3d[wp.vec3],
    normal_out: wp.array3d[wp.vec3],
    weight_out: wp.array3d[float],
):
    """Finger-frame sample points of every design and finger; dim (design_count, 2, sample_count).

    template_face: the face of each sample (FACE_*), shape [S]; template_param: its two parameters
        ((v, w) [m] on the inner face and back, (v, lambda) on the tip, (lambda, w) on the sides, lambda in
        [0, 1] from back to inner face), shape [S]; template_area: the parameter cell's area [m^2] at
        neutral thickness, shape [S].
    design_warp: each design's warp [m], shape [design_count, 2, WARP_SIZE], or empty for relief fingers: a
        warped finger's samples are the relief finger's taken through the warp (``warp_point``), with the normal
        J^-T n and the area scaled by det J |J^-T n| (Nanson's formula).
    sample_out: (a, v, w) [m], shape [design_count, 2, S]; normal_out: outward unit normal in the same
        frame; weight_out: area weight [cm^2].
    """
    design, finger, i = wp.tid()
    face = template_face[i]
    prm = template_param[i]
    area = template_area[i]
    a = float(0.0)
    v = float(0.0)
    w = float(0.0)
    n = wp.vec3(0.0)
    if face == FACE_INNER:
        v = prm[0]
        w = prm[1]
        hf = lookup_finger_field(field_table, design, finger, v, w)
        a = hf[0]
        n = wp.normalize(wp.vec3(1.0, -hf[1], -hf[2]))
    elif face == FACE_TIP:
        v = prm[0]
        w = -HALF_H
        hf = lookup_finger_field(field_table, design, finger, v, w)
        a = -THICKNESS + prm[1] * (THICKNESS + hf[0])
        area = area * (THICKNESS + hf[0]) / THICKNESS
        n = wp.vec3(0.0, 0.0, -1.0)
    elif face == FACE_BACK:
        v = prm[0]
        w = prm[1]
        a = -THICKNESS
        n = wp.vec3(-1.0, 0.0, 0.0)
    else:
        side = -1.0
        if face == FACE_SIDE_POS:
            side = 1.0
        v = side * HALF_W
        w = prm[1]
        hf = lookup_finger_field(field_table, design, finger, v, w)
        a = -THICKNESS + prm[0] * (THICKNESS + hf[0])
        area = area * (THICKNESS + hf[0]) / THICKNESS
        n = wp.vec3(0.0, side, 0.0)
    q = wp.vec3(a, v, w)
    value, slope, warped = warp_at(design_warp, design, finger, w)
    if warped:
        m = warp_normal(value, slope, v, n)
        scale = wp.length(m)
        area = area * warp_stretch(value) * scale
        n = m / scale
        q = warp_point(value, q)
    sample_out[design, finger, i] = q
    normal_out[design, finger, i] = n
    weight_out[design, finger, i] = area * 1.0e4


EDGE_NONE = 0
EDGE_TIP = 1
EDGE_SIDE = 2
"""Edge kinds of a finger-surface sample (``geometry.finger_edge_kinds``): on none of the finger's convex edges
that meet objects, on the edge where the inner face meets the fingertip, or where it meets a side."""


@wp.kernel
def place_finger_edges(
    # In:
    field_table: wp.array4d[wp.vec3],
    design_warp: wp.array3d[float],
    template_edge: wp.array[int],
    sample: wp.array3d[wp.vec3],
    reach: float,
    # Out:
    tangent_out: wp.array3d[wp.vec3],
    normal_in_out: wp.array3d[wp.vec3],
    normal_edge_out: wp.array3d[wp.vec3],
    range_out: wp.array3d[wp.vec2],
):
    """The finger edge through each edge sample (``place_finger_samples``' output ``sample``), in the finger
    frame; dim (design_count, 2, sample_count).

    tangent_out: the edge's unit tangent at the sample (zero for a sample on no edge: then nothing else is
        written); normal_in_out / normal_edge_out: the outward unit normals of the two faces that meet there
        (the inner face, and the fingertip or the side); range_out: the stretch (s_lo, s_hi) [m] of the edge line
        q + s t the sample stands for, within ``reach`` [m] (half the sample spacing) and the finger's extent.
    A warped finger's edge is the relief finger's taken through the warp (``design_warp``, as
    ``place_finger_samples``): tangent J t, normals J^-T n, the range scaled by |J t|.
    """
    design, finger, i = wp.tid()
    kind = template_edge[i]
    if kind == EDGE_NONE:
        return
    q = sample[design, finger, i]
    value, slope, warped = warp_at(design_warp, design, finger, q[2])
    if warped:
        q = unwarp_point(value, q)
    hf = lookup_finger_field(field_table, design, finger, q[1], q[2])
    n_in = wp.normalize(wp.vec3(1.0, -hf[1], -hf[2]))
    if kind == EDGE_TIP:
        t = wp.normalize(wp.vec3(hf[1], 1.0, 0.0))
        n_edge = wp.vec3(0.0, 0.0, -1.0)
        lo = wp.max(-reach, (-HALF_W - q[1]) / t[1])
        hi = wp.min(reach, (HALF_W - q[1]) / t[1])
    else:
        t = wp.normalize(wp.vec3(hf[2], 0.0, 1.0))
        n_edge = wp.vec3(0.0, wp.sign(q[1]), 0.0)
        lo = wp.max(-reach, (-HALF_H - q[2]) / t[2])
        hi = wp.min(reach, (HALF_H - q[2]) / t[2])
    if warped:
        jt = warp_tangent(value, slope, q[1], t)
        stretch = wp.length(jt)
        t = jt / stretch
        lo = lo * stretch
        hi = hi * stretch
        n_in = wp.normalize(warp_normal(value, slope, q[1], n_in))
        n_edge = wp.normalize(warp_normal(value, slope, q[1], n_edge))
    tangent_out[design, finger, i] = t
    normal_in_out[design, finger, i] = n_in
    normal_edge_out[design, finger, i] = n_edge
    range_out[design, finger, i] = wp.vec2(lo, hi)
