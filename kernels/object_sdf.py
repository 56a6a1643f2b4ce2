"""Each object's signed distance on a regular grid, built once per object with Warp mesh queries.

The finger-surface samples of ``finger_surface`` are tested against it: a finger point inside the
object is pushed out along the object's own normal (the gradient of its distance), so a flat object
face pressed on a finger's ridge moves along the face's normal (docs/protocol.md, "Contact").

Grid values are the signed distance [m] (negative inside) at the nodes origin + spacing * (i, j, k),
clamped to +-``SDF_BAND``; the grid is padded so every object point lies two cells inside it. Signs use
the winding number, which is robust for meshes that are not quite closed.
"""

import warp as wp

SDF_BAND = 0.02
"""Distances are clamped to +-2 cm: only the band near the surface is ever looked up."""
BAND = wp.constant(SDF_BAND)


@wp.func
def mesh_distance(mesh: wp.uint64, p: wp.vec3):
    """The signed distance [m] of point p to the mesh, clamped to +-``SDF_BAND`` (winding-number sign)."""
    q = wp.mesh_query_point_sign_winding_number(mesh, p, BAND * 2.0)
    d = BAND
    if q.result:
        closest = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
        d = wp.min(wp.length(p - closest), BAND)
        if q.sign < 0.0:
            d = -d
    elif q.sign < 0.0:
        d = -BAND
    return d


@wp.kernel
def build_sdf(
    # In:
    mesh: wp.uint64,
    origin: wp.vec3,
    spacing: float,
    dims: wp.vec3i,
    # Out:
    sdf_out: wp.array[float],
):
    """sdf_out[(i * ny + j) * nz + k] = signed distance [m] of node (i, j, k); dim (nx, ny, nz)."""
    i, j, k = wp.tid()
    p = origin + spacing * wp.vec3(float(i), float(j), float(k))
    sdf_out[(i * dims[1] + j) * dims[2] + k] = mesh_distance(mesh, p)


@wp.kernel
def refine_sdf(
    # In:
    mesh: wp.uint64,
    origin: wp.vec3,
    spacing: float,
    dims: wp.vec3i,
    coarse: wp.array[float],
    coarse_spacing: float,
    coarse_dims: wp.vec3i,
    band: float,
    # Out:
    sdf_out: wp.array[float],
):
    """``build_sdf`` on a fine grid, querying the mesh only near the surface.

    ``coarse`` is ``build_sdf``'s grid of the same origin at ``coarse_spacing``. A fine node whose coarse
    (trilinear) distance is at least ``band`` [m] from the surface keeps that coarse value, sign and all
    (far from the surface the two grids agree to within a coarse cell, and only the band near the surface
    sets a contact's depth and normal); every other node is queried as ``build_sdf`` queries it, so within
    the band the grid is exactly the fine grid."""
    i, j, k = wp.tid()
    p = origin + spacing * wp.vec3(float(i), float(j), float(k))
    d = sdf_value(coarse, 0, origin, coarse_spacing, coarse_dims, p)
    if wp.abs(d) < band:
        d = mesh_distance(mesh, p)
    sdf_out[(i * dims[1] + j) * dims[2] + k] = d


@wp.func
def sdf_cell(start: int, origin: wp.vec3, spacing: float, dims: wp.vec3i, p: wp.vec3):
    """(index of the grid node below object-frame point p in ``sdf``, or -1 off the grid; p's fraction
    of the way across its cell along x, y, z)."""
    g = (p - origin) / spacing
    if g[0] < 0.0 or g[1] < 0.0 or g[2] < 0.0:
        return -1, wp.vec3(0.0)
    i = int(g[0])
    j = int(g[1])
    k = int(g[2])
    if i >= dims[0] - 1 or j >= dims[1] - 1 or k >= dims[2] - 1:
        return -1, wp.vec3(0.0)
    return start + (i * dims[1] + j) * dims[2] + k, wp.vec3(g[0] - float(i), g[1] - float(j), g[2] - float(k))


@wp.func
def sdf_covers(origin: wp.vec3, spacing: float, dims: wp.vec3i, p: wp.vec3):
    """Whether object-frame point p lies inside the grid (outside it ``sdf_lookup`` knows nothing)."""
    b, f = sdf_cell(0, origin, spacing, dims, p)
    return b >= 0


@wp.func
def sdf_value(
    sdf: wp.array[float],
    start: int,
    origin: wp.vec3,
    spacing: float,
    dims: wp.vec3i,
    p: wp.vec3,
):
    """The signed distance [m] of ``sdf_lookup`` alone (no gradient), for culling and depth tests."""
    b, f = sdf_cell(start, origin, spacing, dims, p)
    if b < 0:
        return BAND
    sy = dims[2]
    sx = dims[1] * dims[2]
    c00 = sdf[b] * (1.0 - f[2]) + sdf[b + 1] * f[2]
    c01 = sdf[b + sy] * (1.0 - f[2]) + sdf[b + sy + 1] * f[2]
    c10 = sdf[b + sx] * (1.0 - f[2]) + sdf[b + sx + 1] * f[2]
    c11 = sdf[b + sx + sy] * (1.0 - f[2]) + sdf[b + sx + sy + 1] * f[2]
    return (c00 * (1.0 - f[1]) + c01 * f[1]) * (1.0 - f[0]) + (c10 * (1.0 - f[1]) + c11 * f[1]) * f[0]


@wp.func
def sdf_lookup(
    sdf: wp.array[float],
    start: int,
    origin: wp.vec3,
    spacing: float,
    dims: wp.vec3i,
    p: wp.vec3,
):
    """(signed distance [m], its gradient) at object-frame point p, trilinear; BAND outside the grid."""
    b, f = sdf_cell(start, origin, spacing, dims, p)
    if b < 0:
        return BAND, wp.vec3(0.0)
    fx = f[0]
    fy = f[1]
    fz = f[2]
    sy = dims[2]
    sx = dims[1] * dims[2]
    c000 = sdf[b]
    c001 = sdf[b + 1]
    c010 = sdf[b + sy]
    c011 = sdf[b + sy + 1]
    c100 = sdf[b + sx]
    c101 = sdf[b + sx + 1]
    c110 = sdf[b + sx + sy]
    c111 = sdf[b + sx + sy + 1]
    c00 = c000 * (1.0 - fz) + c001 * fz
    c01 = c010 * (1.0 - fz) + c011 * fz
    c10 = c100 * (1.0 - fz) + c101 * fz
    c11 = c110 * (1.0 - fz) + c111 * fz
    c0 = c00 * (1.0 - fy) + c01 * fy
    c1 = c10 * (1.0 - fy) + c11 * fy
    d = c0 * (1.0 - fx) + c1 * fx
    gx = c1 - c0
    gy = (c01 - c00) * (1.0 - fx) + (c11 - c10) * fx
    gz = ((c001 - c000) * (1.0 - fy) + (c011 - c010) * fy) * (1.0 - fx) + (
        (c101 - c100) * (1.0 - fy) + (c111 - c110) * fy
    ) * fx
    return d, wp.vec3(gx, gy, gz) / spacing
