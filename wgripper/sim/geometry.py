"""Host-side contact geometry of a batch: object samples in chunks, object distance grids, the finger
surface template, and where the two fingers meet.

Everything here is computed once per object or per batch (never per step) and handed to the contact
kernels (``wgripper.kernels.finger_contact``) as arrays.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from ..config import SimConfig
from ..gripper.design import (FINGER_HEIGHT, FINGER_THICKNESS, FINGER_WIDTH, OPEN_GAP, WARP_SIDE, deform, field,
                              warp_profiles)
from ..objects.mesh import PreparedObject

FINGER_SAMPLE_SPACING = SimConfig.finger_sample_spacing
"""Spacing of the finger-surface samples on the inner face, tip and sides [m]."""
BACK_SAMPLE_SPACING = 0.005
"""Spacing of the samples on the finger's back [m] (it only meets objects that reach around it)."""
SDF_CELLS = SimConfig.sdf_cells
"""Cells of an object's distance grid along its largest extent (spacing clamped to SDF_SPACING). Contact v3.5:
80 cells, 0.75-1.5 mm (v3.3: 40, 1.5-3 mm, coarse against contacts 0.3-0.5 mm deep on a bottle's shoulder)."""
SDF_SPACING = SimConfig.sdf_spacing
"""Smallest and largest spacing of an object's distance grid [m]."""
SDF_EXACT_BAND = 2
"""Coarse cells (twice the grid's spacing) from the surface within which a distance grid is queried from the
mesh; farther nodes take the coarse grid's value (``kernels.object_sdf.refine_sdf``). 0: query every node."""


def morton_order(p: np.ndarray) -> np.ndarray:
    """Indices that sort points [N, 2 or 3] along a Morton (Z-order) curve, so runs are compact in space."""
    lo, hi = p.min(0), p.max(0)
    q = np.clip(((p - lo) / np.maximum(hi - lo, 1e-9) * 1023).astype(np.int64), 0, 1023)
    code = np.zeros(len(p), dtype=np.int64)
    dims = p.shape[1]
    for bit in range(10):
        for axis in range(dims):
            code |= ((q[:, axis] >> bit) & 1) << (dims * bit + axis)
    return np.argsort(code, kind="stable")


def chunk_spheres(p: np.ndarray, chunk: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounding spheres (centres [C, 3], radii [C]) of consecutive runs of ``chunk`` points [N, 3]."""
    n = len(p)
    c = (n + chunk - 1) // chunk
    pad = np.concatenate([p, np.repeat(p[-1:], c * chunk - n, axis=0)]).reshape(c, chunk, 3)
    centres = 0.5 * (pad.min(1) + pad.max(1))
    radii = np.linalg.norm(pad - centres[:, None], axis=2).max(1) + 1e-6
    return centres, radii


def chunked_samples(obj: PreparedObject, chunk: int) -> tuple[np.ndarray, ...]:
    """An object's samples in chunks with each chunk's bounding sphere, all in the object frame: (points
    [P, 3] m, weights [P], normals [P, 3], chunk centres [C, 3] m, chunk radii [C] m, chunk holds a
    feature [C] int).

    Feature samples (zero normal: only they are tested against the fingers) come first, then the face
    samples, each in Morton order, so a chunk is compact and at most one chunk mixes the two.
    """
    p = obj.points.astype(np.float64)
    feature = np.linalg.norm(obj.point_normal, axis=1) < 0.5
    order = np.concatenate([np.flatnonzero(sel)[morton_order(p[sel])] if sel.any() else np.zeros(0, int)
                            for sel in (feature, ~feature)])
    p = p[order]
    centres, radii = chunk_spheres(p, chunk)
    n = len(p)
    flags = np.concatenate([feature[order], np.zeros((-n) % chunk, bool)]).reshape(-1, chunk).any(1)
    return p, obj.point_weight[order], obj.point_normal[order], centres, radii, flags.astype(np.int32)


def _object_key(obj: PreparedObject) -> tuple:
    """The in-memory caches' key of an object (its name and a cheap fingerprint of its mesh)."""
    return obj.name, len(obj.vertices), float(np.abs(obj.vertices).sum())


SDF_BUILD = 1
"""Revision of ``_build_sdf``'s output (part of the disk cache's key): raise it when the builder changes."""
_SDF_CACHE: dict[tuple, tuple[np.ndarray, float, np.ndarray, np.ndarray]] = {}
SDF_MEMORY_CACHE_BYTES = 1 << 30
"""The in-memory grids of a process are dropped when they would exceed this (1 GiB); the disk keeps them."""


def object_sdf(obj: PreparedObject, device=None, cells: int | None = None,
               spacing: tuple[float, float] | None = None) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """The object's signed distance grid: (origin [3] m, spacing m, dims [3] int, values [nx*ny*nz] m), of
    ``cells`` cells along its largest extent (default ``SDF_CELLS``) with the spacing clamped to ``spacing``
    (smallest, largest) [m] (default ``SDF_SPACING``; ``SimConfig.sdf_cells`` and ``sdf_spacing`` set both).

    Built with Warp mesh queries (``kernels.object_sdf``), kept in memory per object and on disk under the
    object cache (``sdf/``, keyed by the mesh and the grid settings; ``WGRIPPER_CACHE``), so each object's grid
    is built once per machine. With ``SDF_EXACT_BAND`` > 0 a grid twice as coarse is built first, and only the
    nodes within that many of its cells of the surface are queried at full resolution (``refine_sdf``).
    """
    import hashlib
    import io

    from ..objects.datasets import cache_dir
    from ..util import atomic_write_bytes

    cells = SDF_CELLS if cells is None else int(cells)
    spacing = SDF_SPACING if spacing is None else tuple(float(x) for x in spacing)
    key = (*_object_key(obj), cells, spacing, SDF_EXACT_BAND)
    if key in _SDF_CACHE:
        return _SDF_CACHE[key]
    settings = repr((cells, spacing, SDF_EXACT_BAND, SDF_BUILD)).encode()
    digest = hashlib.sha1(np.ascontiguousarray(obj.vertices, np.float64).tobytes()
                          + np.ascontiguousarray(obj.faces, np.int64).tobytes() + settings).hexdigest()
    file = cache_dir() / "sdf" / f"{digest}.npz"
    out = None
    if file.is_file():
        try:
            with np.load(file) as z:
                out = (z["origin"], float(z["spacing"]), z["dims"], z["values"])
        except (OSError, ValueError, KeyError):  # a damaged cache file is rebuilt
            out = None
    if out is None:
        out = _build_sdf(obj, device, cells, spacing)
        buf = io.BytesIO()
        np.savez_compressed(buf, origin=out[0], spacing=np.float64(out[1]), dims=out[2], values=out[3])
        try:
            atomic_write_bytes(file, buf.getvalue())
        except OSError:  # a read-only or full cache costs a rebuild next time, not the run
            pass
    if sum(v[3].nbytes for v in _SDF_CACHE.values()) + out[3].nbytes > SDF_MEMORY_CACHE_BYTES:
        _SDF_CACHE.clear()
    _SDF_CACHE[key] = out
    return out


def _build_sdf(obj: PreparedObject, device, cells: int, bounds: tuple[float, float]
               ) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    from ..kernels.object_sdf import build_sdf, refine_sdf

    lo, hi = obj.vertices.min(0), obj.vertices.max(0)
    spacing = float(np.clip((hi - lo).max() / cells, *bounds))
    origin = lo - 2.0 * spacing
    dims = (np.ceil((hi - lo) / spacing).astype(np.int32) + 5)
    dev = wp.get_device(device)
    mesh = wp.Mesh(
        points=wp.array(obj.vertices.astype(np.float32), dtype=wp.vec3, device=dev),
        indices=wp.array(obj.faces.astype(np.int32).ravel(), dtype=int, device=dev),
        support_winding_number=True,
    )
    o = wp.vec3(*origin.astype(np.float32))
    values = wp.zeros(int(np.prod(dims)), dtype=float, device=dev)
    if SDF_EXACT_BAND > 0:
        # A coarse grid of the same origin whose cells contain every fine node (one node to spare).
        coarse_dims = (-(-(dims - 1) // 2) + 2).astype(np.int32)
        coarse = wp.zeros(int(np.prod(coarse_dims)), dtype=float, device=dev)
        wp.launch(build_sdf, dim=tuple(int(d) for d in coarse_dims),
                  inputs=[mesh.id, o, 2.0 * spacing, wp.vec3i(*coarse_dims)], outputs=[coarse], device=dev)
        wp.launch(refine_sdf, dim=tuple(int(d) for d in dims),
                  inputs=[mesh.id, o, spacing, wp.vec3i(*dims), coarse, 2.0 * spacing, wp.vec3i(*coarse_dims),
                          SDF_EXACT_BAND * 2.0 * spacing],
                  outputs=[values], device=dev)
    else:
        wp.launch(build_sdf, dim=tuple(int(d) for d in dims), inputs=[mesh.id, o, spacing, wp.vec3i(*dims)],
                  outputs=[values], device=dev)
    return origin.astype(np.float32), spacing, dims, values.numpy().copy()


def finger_template(tile: int, group: int, spacing: float = FINGER_SAMPLE_SPACING
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The finger-surface sample template: (face [S] int, parameters [S, 2], cell area [S] m^2), the inner
    face, fingertip and sides sampled every ``spacing`` [m] (``SimConfig.finger_sample_spacing``), the back
    every ``BACK_SAMPLE_SPACING``.

    Faces and parameters as ``kernels.finger_surface.place_finger_samples`` reads them. Each face's grid
    is cut into near-square groups of at most ``group`` tiles, and each group into near-square tiles of at
    most ``tile`` samples (both perfect squares); every tile is padded to ``tile`` samples and every group
    to ``group`` tiles with weightless repeats. So samples [k * tile, (k + 1) * tile) are a compact patch
    and tiles [g * group, (g + 1) * group) a compact group: the contact kernel culls by both.
    """
    from ..kernels import finger_surface as fs

    def grid(lo0, hi0, lo1, hi1, step0, step1):
        n0 = max(2, int(round((hi0 - lo0) / step0)) + 1)
        n1 = max(2, int(round((hi1 - lo1) / step1)) + 1)
        return np.linspace(lo0, hi0, n0), np.linspace(lo1, hi1, n1), (hi0 - lo0) / (n0 - 1) * (hi1 - lo1) / (n1 - 1)

    def split(axis, side):
        return np.array_split(axis, -(-len(axis) // side))

    hw, hh, sp = FINGER_WIDTH / 2, FINGER_HEIGHT / 2, spacing
    lam_step = sp / FINGER_THICKNESS
    faces = [
        (fs.FACE_INNER, *grid(-hw, hw, -hh, hh, sp, sp)),
        (fs.FACE_TIP, *grid(-hw, hw, 0.0, 1.0, sp, lam_step)),
        (fs.FACE_SIDE_NEG, *grid(0.0, 1.0, -hh, hh, lam_step, sp)),
        (fs.FACE_SIDE_POS, *grid(0.0, 1.0, -hh, hh, lam_step, sp)),
        (fs.FACE_BACK, *grid(-hw, hw, -hh, hh, BACK_SAMPLE_SPACING, BACK_SAMPLE_SPACING)),
    ]
    t_side, g_side = int(round(np.sqrt(tile))), int(round(np.sqrt(group)))
    kinds, params, areas = [], [], []
    for kind, axis0, axis1, cell in faces:
        # Cells in parameter units on the tip and sides: scale lambda by the neutral thickness.
        if kind in (fs.FACE_TIP, fs.FACE_SIDE_NEG, fs.FACE_SIDE_POS):
            cell = cell * FINGER_THICKNESS
        for g0 in split(axis0, t_side * g_side):
            for g1 in split(axis1, t_side * g_side):
                tiles = [(t0, t1) for t0 in split(g0, t_side) for t1 in split(g1, t_side)]
                for k in range(group):
                    t0, t1 = tiles[min(k, len(tiles) - 1)]
                    a, b = np.meshgrid(t0, t1, indexing="ij")
                    prm = np.stack([a.ravel(), b.ravel()], 1)
                    real = len(prm) if k < len(tiles) else 0
                    params.append(np.concatenate([prm, np.repeat(prm[-1:], tile - len(prm), axis=0)]))
                    areas.append(np.concatenate([np.full(real, cell), np.zeros(tile - real)]))
                    kinds.append(np.full(tile, kind))
    return np.concatenate(kinds).astype(np.int32), np.concatenate(params), np.concatenate(areas)


def finger_edge_kinds(face: np.ndarray, param: np.ndarray) -> np.ndarray:
    """Which of the finger's convex edges each template sample (``finger_template``) lies on, shape [S] int
    (``kernels.finger_surface.EDGE_*``): the row where the inner face meets the fingertip (inner-face samples at
    w = -H/2, fingertip samples at lambda = 1) and the columns where it meets a side (inner-face samples at
    |v| = W/2, side samples at lambda = 1); a corner counts as the fingertip's. Every other sample: none. The
    edge where the inner face meets the palm lies under the palm and is left out."""
    from ..kernels import finger_surface as fs

    hw, hh, tol = FINGER_WIDTH / 2, FINGER_HEIGHT / 2, 1e-7
    kind = np.full(len(face), fs.EDGE_NONE, np.int32)
    inner, tip = face == fs.FACE_INNER, face == fs.FACE_TIP
    side = (face == fs.FACE_SIDE_NEG) | (face == fs.FACE_SIDE_POS)
    kind[inner & (np.abs(np.abs(param[:, 0]) - hw) < tol)] = fs.EDGE_SIDE
    kind[side & (np.abs(param[:, 0] - 1.0) < tol)] = fs.EDGE_SIDE
    kind[inner & (np.abs(param[:, 1] + hh) < tol)] = fs.EDGE_TIP
    kind[side & (np.abs(param[:, 0] - 1.0) < tol) & (np.abs(param[:, 1] + hh) < tol)] = fs.EDGE_TIP
    kind[tip & (np.abs(param[:, 1] - 1.0) < tol)] = fs.EDGE_TIP
    return kind


_EDGE_CACHE: dict[tuple, tuple[np.ndarray, ...]] = {}


def object_edges(obj: PreparedObject) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The object's convex sharp edges (faces meeting at more than ``objects.mesh.SHARP_EDGE_ANGLE``) as
    segments in the object frame: (start [E, 3] m, end [E, 3] m, the two faces' outward normals [E, 3] each),
    in Morton order of their midpoints.
    What the edge-crossing contact meets the finger's own edges with (``kernels.finger_contact.edge_crossing``);
    a mesh trimesh cannot build adjacency for has none."""
    import trimesh

    from ..objects.mesh import SHARP_EDGE_ANGLE

    key = _object_key(obj)
    if key not in _EDGE_CACHE:
        empty = tuple(np.zeros((0, 3)) for _ in range(4))
        try:
            mesh = trimesh.Trimesh(obj.vertices, obj.faces, process=False)
            sharp = (np.asarray(mesh.face_adjacency_angles) > SHARP_EDGE_ANGLE) & np.asarray(mesh.face_adjacency_convex)
            edges = np.asarray(mesh.face_adjacency_edges)[sharp]
            pairs = np.asarray(mesh.face_adjacency)[sharp]
            normals = np.asarray(mesh.face_normals)
            out = (mesh.vertices[edges[:, 0]], mesh.vertices[edges[:, 1]], normals[pairs[:, 0]], normals[pairs[:, 1]])
            if len(edges):  # Morton order of the midpoints, so that runs of edges are compact (culling chunks)
                order = morton_order(0.5 * (out[0] + out[1]))
                out = tuple(x[order] for x in out)
        except Exception:  # noqa: BLE001  (a mesh without adjacency has no edges to cross)
            out = empty
        _EDGE_CACHE[key] = tuple(np.asarray(x, np.float64) for x in out)
    return _EDGE_CACHE[key]


def edge_chunks(edges: list[tuple[np.ndarray, ...]], chunk: int) -> tuple[np.ndarray, ...]:
    """Several objects' edges (``object_edges``) packed for the contact kernels: each object's run padded with
    zero-length edges to a multiple of ``chunk``, so that no chunk mixes two objects. Returns (start [O] int,
    count [O] int (padded), start points, end points, normals 1, normals 2 (each [E, 3]), chunk centres [C, 3]
    and radii [C] over both ends of the chunk's edges); one zero edge and chunk when there are none."""
    starts, counts, parts = [], [], [[], [], [], []]
    n = 0
    for e in edges:
        k = len(e[0])
        pad = (-k) % chunk
        starts.append(n)
        counts.append(k + pad)
        for i in range(4):
            fill = np.repeat(e[i][:1] if k else np.zeros((1, 3)), pad, axis=0)
            parts[i].append(np.concatenate([e[i], fill]).reshape(-1, 3))
        n += k + pad
    if n == 0:
        arrays = [np.zeros((chunk, 3)) for _ in range(4)]
    else:
        arrays = [np.concatenate(p) for p in parts]
    ends = np.stack([arrays[0], arrays[1]], 1).reshape(-1, chunk * 2, 3)
    centres = 0.5 * (ends.min(1) + ends.max(1))
    radii = np.linalg.norm(ends - centres[:, None], axis=2).max(1) + 1e-6
    return np.array(starts, np.int32), np.array(counts, np.int32), *arrays, centres, radii


EDGE_MASK_CELL = 0.003
"""Cell of an object's edge mask [m] (``edge_mask``)."""


def edge_mask(edges: tuple[np.ndarray, ...], reach: float, cell: float = EDGE_MASK_CELL
              ) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """Which cells of a grid over the object lie within ``reach`` [m] of one of its convex edges
    (``object_edges``): (origin [3] m, cell m, dims [3] int, mask [nx * ny * nz] int, 1 near an edge). A finger
    edge sample outside the marked cells crosses no edge, so the contact kernels search only inside them. A cell is
    marked when its centre lies within reach plus its half-diagonal of an edge, so every point of it within reach
    is. No edges: one unmarked cell."""
    a, b = edges[0], edges[1]
    if len(a) == 0:
        return np.zeros(3), cell, np.ones(3, np.int32), np.zeros(1, np.int32)
    r = reach + 0.5 * np.sqrt(3.0) * cell
    ends = np.concatenate([a, b])
    origin = ends.min(0) - r
    dims = (np.ceil((ends.max(0) + r - origin) / cell).astype(np.int32) + 1)
    mask = np.zeros(dims, bool)
    for p, q in zip(a, b):
        lo = np.maximum(((np.minimum(p, q) - r - origin) / cell).astype(int), 0)
        hi = np.minimum(((np.maximum(p, q) + r - origin) / cell).astype(int) + 1, dims)
        idx = np.stack(np.meshgrid(*[np.arange(lo[k], hi[k]) for k in range(3)], indexing="ij"), -1).reshape(-1, 3)
        centre = origin + (idx + 0.5) * cell
        d = q - p
        t = np.clip(((centre - p) @ d) / max(float(d @ d), 1e-18), 0.0, 1.0)
        near = np.linalg.norm(centre - (p + t[:, None] * d), axis=1) <= r
        mask[tuple(idx[near].T)] = True
    return origin, cell, dims, mask.ravel().astype(np.int32)


_MASK_CACHE: dict[tuple, tuple[np.ndarray, float, np.ndarray, np.ndarray]] = {}


def object_edge_mask(obj: PreparedObject, reach: float) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """``edge_mask`` of the object's ``object_edges``, kept in memory per object (a batch load reuses it)."""
    key = (*_object_key(obj), float(reach))
    if key not in _MASK_CACHE:
        _MASK_CACHE[key] = edge_mask(object_edges(obj), reach)
    return _MASK_CACHE[key]


def finger_reach(control: np.ndarray, warp: np.ndarray | None = None) -> np.ndarray:
    """The furthest either finger of each design reaches past its neutral plane toward the object [m]
    (0 for a flat or recessed finger); control [m], shape [design_count, 2, 5, 5] -> [design_count]; warp [m]
    (``DesignSpace.to_warp``), shape [design_count, 2, WARP_SIZE], or None for relief fingers.
    Bernstein weights sum to one, so the field never exceeds its largest control height, nor the bend its
    largest bend control."""
    reach = control.reshape(len(control), -1).max(1)
    if warp is not None:
        reach = reach + np.clip(warp[..., 2 * WARP_SIDE:], 0.0, None).reshape(len(warp), -1).max(1)
    return np.clip(reach, 0.0, None) + 1e-4


def finger_half_width(warp: np.ndarray | None, designs: int) -> np.ndarray:
    """How far from the hand's axis along y either finger of each design reaches [m], shape [designs]: half the
    pad's width, plus its sides' largest outward offset (Bernstein bound) for warped fingers."""
    half = np.full(designs, FINGER_WIDTH / 2)
    if warp is not None:
        half = half + np.clip(warp[..., :2 * WARP_SIDE], 0.0, None).reshape(len(warp), -1).max(1)
    return half + 1e-4


def slide_limit(control: np.ndarray, max_slide: float, warp: np.ndarray | None = None) -> np.ndarray:
    """Slide [m] at which the two inner faces of each design meet (the fingers collide), capped at
    max_slide; control [m], shape [design_count, 2, 5, 5]; returns shape [design_count].

    Relief fingers span the same (v, w) pad, so they meet where h_left + h_right is largest, on the field
    table's nodes (the samples the contact kernels interpolate). Warped fingers (``warp`` [m], shape
    [design_count, 2, WARP_SIZE]) reach h + b at the warped y of each node; the right finger's reach is
    interpolated onto the left's y along each row of w, where the two overlap.
    """
    from ..kernels.finger_field import TABLE_NV, TABLE_NW

    v, w = np.meshgrid(np.linspace(-FINGER_WIDTH / 2, FINGER_WIDTH / 2, TABLE_NV),
                       np.linspace(-FINGER_HEIGHT / 2, FINGER_HEIGHT / 2, TABLE_NW), indexing="ij")
    if warp is None:
        reach = np.array([(field(c[0], v, w)[0] + field(c[1], v, w)[0]).max() for c in control])
    else:
        reach = np.empty(len(control))
        for d, (c, g) in enumerate(zip(control, warp)):
            ys, ps = [], []
            for f in range(2):
                _, y, _ = deform(g[f], np.zeros_like(v), v, w)
                ps.append(field(c[f], v, w)[0] + warp_profiles(g[f], w)[2])
                ys.append(y)
            best = -np.inf
            for j in range(TABLE_NW):
                y0, y1 = ys[0][:, j], ys[1][:, j]
                over = (y0 >= y1[0]) & (y0 <= y1[-1])
                if over.any():
                    best = max(best, float((ps[0][over, j] + np.interp(y0[over], y1, ps[1][:, j])).max()))
            reach[d] = best
    return np.clip((OPEN_GAP - reach) / 2.0, 0.0, max_slide)
