"""An independent MuJoCo replay of wgripper's trials (docs/protocol.md v2, "Validation").

Everything that defines a trial comes from wgripper: the ``Scenario`` (initial centre-of-mass position and
orientation, mass, shake speed, hover and grasp heights of every (object, trial)), the objects' meshes and
inertia, the preset's physics and the design's control heights. Everything that simulates it is stock
MuJoCo: its collision detection, its constraint solver, its integrator.

The model, per environment (``SPACING`` apart along x, many environments in one ``MjModel``):

- **hand**: a body on three slide joints (x, y, z) with gravity compensation carrying the palm box
  (16 x 6 x 2 cm, 0.5 kg); each axis has a position actuator (kp ``HAND_KP``) and a velocity actuator
  (kv ``HAND_KV``, fed the schedule's velocity), each force-bounded at ``HAND_FORCE``. The targets follow
  ``kernels.hand_schedule.hand_state`` (copied here in NumPy by ``schedule_targets``).
- **fingers**: two bodies (0.05 kg each) on slide joints toward the centre, travel 0..max_slide, coupled
  by a joint equality as stiff as the contacts (solref ``SOLREF_TIMECONST``; MuJoCo's default 0.02 s let
  a 5 N sideways push part them by 2 mm, where the protocol's fingers close symmetrically), each with a
  position actuator (kp ``FINGER_KP``, kv ``FINGER_KV``) bounded by F_grip whose target ramps open ->
  closed over close_time from t = 0.7 s. A finger's geometry is the solid between its back face and its
  displaced inner face, as convex pieces (``finger_pieces``); flat fingers are single boxes. The fingers
  collide with each other and with the object (siblings collide by default; finger and palm share a
  parent-child pair and are excluded, as they touch by construction).
- **object**: a free body with the trial's mass, inertia = inertia_per_mass x mass and its centre of mass
  at the body origin (the ``PreparedObject`` frame); geometry its convex hull when the mesh is close to
  convex, else a coacd convex decomposition (``object_geometry``).
- **contact**: mu of the preset on every contact, torsional coefficient mu x torsion_length (condim 4),
  solref time constant ``SOLREF_TIMECONST`` (4 ms: MuJoCo's default 0.02 s lets a 15 N pinch sink about
  3 mm, PROTOCOL v2 asks at most 1 mm). dt ``DT`` = 0.25 ms (a sliding contact lifts off by an amount
  that grows with the step; at 2 ms the shake's labels were the step's), implicitfast, elliptic cone,
  impratio 10, Newton solver with 100 iterations and 50 line-search iterations (a pyramidal cone,
  impratio 1 or 10 line-search iterations broke grasps in the bench reference).
- **labels** as wgripper: rest height = COM z at t = 0.2 s; grasp at t = 2.0 s if COM z > rest +
  grasp_margin; shake at t = 3.0 s if grasp, still lifted and the object moved less than shake_radius in
  the hand since t = 2.0 s: |(COM - pinch) - (COM - pinch at t = 2.0)| < shake_radius (PROTOCOL v3), with
  pinch the actual palm position minus (0, 0, FINGER_DROP); where ``TrialConfig.shake_turn_limit`` is set, the
  object must also never have turned by more than it since t = 2.0 s.

Timing note: control targets are the schedule at the end of each MuJoCo step, t = (k + 1) dt for step k.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ..config import Preset, TrialConfig, get_preset
from ..gripper.design import (
    FINGER_DROP, FINGER_HEIGHT, FINGER_THICKNESS, FINGER_WIDTH, GRID_V, GRID_W, H_MAX, H_MIN, OPEN_GAP,
    PALM_MASS, PALM_SIZE, WARP_SIZE, deform, field as design_field, warp_profiles,
)
from ..objects.mesh import PreparedObject
from ..sim.scenario import Scenario

log = logging.getLogger(__name__)

# ---------------------------------------------------------------------------------------------- numerics
DT = 0.00025
"""MuJoCo time step [s]. MuJoCo's convex contact lifts a body that slides under friction off the surface it
slides on, by an amount that grows with the step: a box sliding on the floor at 1.5 m/s floats 11.8 mm
above it on average at 2 ms, 0.63 mm at 0.5 ms, 0.27 mm at 0.25 ms (none without friction). An object
sliding along the pads in the shake pushes the F_grip-bounded fingers apart the same way, and at the
2 ms step it was first run at, the contacts opened and closed every step and the shake labels were the
step's: 0.90 of them agreed with 0.25 ms at D = 2.0 and 0.95 at D = 1.0, against 0.97 and 0.98 for
0.5 ms (docs/benchmarks.md, "The reference's step"; ``scripts/reference_convergence.py``)."""
SOLREF_TIMECONST = 0.004
"""Contact solref time constant [s]: MuJoCo's default 0.02 s lets a 15 N pinch sink about 3 mm, PROTOCOL v2
asks at most 1 mm; 4 ms sinks it about 0.4 mm. It must be at least 2 dt (refsafe)."""
SOLVER_ITERATIONS = 100
LS_ITERATIONS = 50
IMPRATIO = 10.0
HAND_KP = 20000.0
"""Hand position gain per axis [N/m]."""
HAND_KV = 219.0
"""Hand velocity gain per axis [N s/m] (about critical for the 0.6 kg hand)."""
HAND_FORCE = 500.0
"""Force bound of each hand actuator [N] (PROTOCOL v2: a force-bounded drive)."""
FINGER_KP = 2000.0
"""Finger position gain [N/m]; the target is fully closed, so the F_grip bound saturates on contact."""
FINGER_KV = 20.0
"""Finger damping of the position actuator [N s/m]."""
FINGER_MASS = 0.05
"""Mass of one finger [kg] (docs/protocol.md, "Neutral finger")."""
SPACING = 1.0
"""Distance between environments of one model along x [m]."""
ROLLING_FRICTION = 1.0e-4
"""MuJoCo's third friction coefficient; unused at condim 4."""

# Schedule times [s], as kernels/hand_schedule.py.
SETTLE_END = 0.20
DESCEND_END = 0.70
CLOSE_START = 0.70
LIFT_START = 1.10
LIFT_END = 1.85
GRASP_TIME = 2.00
SHAKE_START = 2.00
TRIAL_END = 3.00
HOLD_START = LIFT_END
"""The hold window [HOLD_START, GRASP_TIME] over which finger-object penetration is measured [s]."""

# ---------------------------------------------------------------------------------------------- geometry
FIELD_TOLERANCE = 5.0e-4
"""Largest allowed distance between a finger piece's inner surface and the field [m]."""
CHECK_STEP = 2.5e-4
"""Spacing of the dense (v, w) grid the pieces are checked on [m]."""
CELL_SAMPLES = 5
"""Field samples per cell edge that a piece is the hull of (with the cell's four back-face corners)."""
MIN_CELL = 5.0e-4
"""Cells are not split below this size [m]; the deviation is reported either way."""
CONVEX_TOLERANCE = 0.05
"""A closed mesh whose convex hull is at most this fraction larger in volume is simulated as its hull."""
COACD_THRESHOLD = 0.05
"""coacd concavity threshold (its default)."""
COACD_MAX_PARTS = 64
"""Upper bound on the convex parts of one decomposed object."""
MIN_PART_VOLUME = 1.0e-10
"""Convex parts below this volume [m^3] (0.1 mm^3) are dropped."""


# ================================================================================================ schedule
def _smoothstep(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.clip(x, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t), 6.0 * t * (1.0 - t)


def schedule_targets(
    t: np.ndarray, hover_z: float, grasp_z: float, difficulty: float, trial: TrialConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The protocol's open-loop targets, as ``kernels.hand_schedule.hand_state`` and ``slide_update``.

    Args:
        t: times [s], shape [S].
        hover_z, grasp_z: palm-centre heights at start and at grasp [m].
        difficulty: peak shake speed d [m/s]; y = A sin((d / A)(t - 2)).
        trial: lift_height, shake_amplitude, close_time and max_slide are read from it.

    Returns:
        (palm position [m] [S, 3], palm velocity [m/s] [S, 3], finger slide target [m] [S]).
    """
    t = np.asarray(t, dtype=np.float64)
    pos = np.zeros((len(t), 3))
    vel = np.zeros((len(t), 3))
    z = np.full(len(t), float(hover_z))
    vz = np.zeros(len(t))
    descend = (t >= SETTLE_END) & (t < DESCEND_END)
    s, ds = _smoothstep((t - SETTLE_END) / (DESCEND_END - SETTLE_END))
    z = np.where(descend, hover_z + (grasp_z - hover_z) * s, z)
    vz = np.where(descend, (grasp_z - hover_z) * ds / (DESCEND_END - SETTLE_END), vz)
    z = np.where((t >= DESCEND_END) & (t < LIFT_START), grasp_z, z)
    lift = t >= LIFT_START
    s, ds = _smoothstep((t - LIFT_START) / (LIFT_END - LIFT_START))
    z = np.where(lift, grasp_z + trial.lift_height * s, z)
    vz = np.where(lift & (t < LIFT_END), trial.lift_height * ds / (LIFT_END - LIFT_START), np.where(lift, 0.0, vz))
    pos[:, 2], vel[:, 2] = z, vz
    if difficulty > 0.0:
        a = trial.shake_amplitude
        omega = difficulty / a  # f = d / (2 pi A), so 2 pi f = d / A
        shake = t >= SHAKE_START
        pos[:, 1] = np.where(shake, a * np.sin(omega * (t - SHAKE_START)), 0.0)
        vel[:, 1] = np.where(shake, difficulty * np.cos(omega * (t - SHAKE_START)), 0.0)
    slide = np.clip((t - CLOSE_START) / trial.close_time, 0.0, 1.0) * trial.max_slide
    return pos, vel, slide


# ================================================================================================ fingers
@dataclass
class FingerPieces:
    """One finger's solid as convex pieces, in the finger body frame (origin at the neutral finger's
    centre, x the closing axis, y = v along the pad's width, z = w along its height) [m]."""

    finger: int
    """0: the finger at -x, inner face toward +x; 1: the finger at +x."""
    box: tuple[float, float] | None
    """(centre x, half thickness) [m] of a single box when the field is constant, else None."""
    pieces: list[np.ndarray]
    """Vertices of each convex piece [m], shape [k_i, 3] (MuJoCo takes their hull)."""
    cells: np.ndarray
    """(v0, v1, w0, w1) of each piece's pad cell [m], shape [len(pieces), 4]."""
    max_deviation: float
    """Worst distance along x between the pieces' inner surface and the field on the check grid [m]."""

    @property
    def count(self) -> int:
        """Number of geoms this finger is built of."""
        return 1 if self.box is not None else len(self.pieces)


def _check_control(control: np.ndarray, name: str = "control") -> np.ndarray:
    c = np.asarray(control, dtype=np.float64)
    if c.shape != (2, GRID_V, GRID_W):
        raise ValueError(
            f"{name} must be the control heights of both fingers, shape (2, {GRID_V}, {GRID_W}) [m] "
            f"(DesignSpace().to_control(u)), got shape {c.shape}"
        )
    if not np.all(np.isfinite(c)):
        raise ValueError(f"{name} has non-finite entries")
    if c.min() < H_MIN - 1e-9 or c.max() > H_MAX + 1e-9:
        raise ValueError(
            f"{name} must lie in [{H_MIN}, {H_MAX}] m, got [{c.min():.6g}, {c.max():.6g}]; pass control heights "
            "in metres, not the normalised design vector"
        )
    return c


def _check_warp(warp: np.ndarray | None, name: str = "warp") -> np.ndarray | None:
    """``warp`` as float64 [2, WARP_SIZE] [m], or None; refusing another shape or non-finite values."""
    if warp is None:
        return None
    g = np.asarray(warp, dtype=np.float64)
    if g.shape != (2, WARP_SIZE) or not np.all(np.isfinite(g)):
        raise ValueError(f"{name} must be the finite warp of both fingers, shape (2, {WARP_SIZE}) [m] "
                         f"(DesignSpace(warped=True).to_warp(u)), got shape {g.shape}")
    return g


def _inner_envelope(points: np.ndarray, v: np.ndarray, w: np.ndarray, axis: int = 0, lower: bool = False
                    ) -> np.ndarray:
    """Largest (``lower``: smallest) coordinate ``axis`` inside the convex hull of ``points`` [k, 3] on the lines
    through (v, w) along that axis (v, w: the other two coordinates in order), shape of v."""
    from scipy.spatial import ConvexHull

    eq = ConvexHull(points).equations  # n . p + d <= 0 inside, n outward unit
    others = [i for i in range(3) if i != axis]
    eq = eq[eq[:, axis] < -1e-9] if lower else eq[eq[:, axis] > 1e-9]
    x = -(eq[:, 3][:, None] + eq[:, others[0]][:, None] * v.ravel()[None] + eq[:, others[1]][:, None] * w.ravel()[None])
    x = x / eq[:, axis][:, None]
    return (np.max(x, axis=0) if lower else np.min(x, axis=0)).reshape(v.shape)


def _canonical_warp(warp: np.ndarray, x: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Canonical-frame points (x = a + T/2) of the relief finger taken through one finger's warp, [..., 3]."""
    a, v2, w2 = deform(warp, x - FINGER_THICKNESS / 2, v, w)
    return np.stack([a + FINGER_THICKNESS / 2, v2, w2], -1)


def _cell_piece(control: np.ndarray, cell: tuple[float, float, float, float], samples: int,
                check_step: float, warp: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Canonical-frame piece over one cell (back face x = -T/2, inner face x = T/2 + h) and its deviation.

    A warped finger's piece (``warp`` [m], shape [WARP_SIZE]) is the hull of its cell's inner and back grids taken
    through the warp; its deviation is the worst of the inner face's and the back's along x, and (for a cell on a
    side of the pad) the side's along y, each against the warped finger on the check grid."""
    v0, v1, w0, w1 = cell
    vs, ws = np.meshgrid(np.linspace(v0, v1, samples), np.linspace(w0, w1, samples), indexing="ij")
    h = design_field(control, vs, ws)[0]
    nv = max(2, int(np.ceil((v1 - v0) / check_step)) + 1)
    nw = max(2, int(np.ceil((w1 - w0) / check_step)) + 1)
    dv, dw = np.meshgrid(np.linspace(v0, v1, nv), np.linspace(w0, w1, nw), indexing="ij")
    if warp is None or not np.any(warp):
        inner = np.stack([FINGER_THICKNESS / 2 + h.ravel(), vs.ravel(), ws.ravel()], 1)
        back = np.array([[-FINGER_THICKNESS / 2, a, b] for a in (v0, v1) for b in (w0, w1)])
        pts = np.concatenate([back, inner])
        x = _inner_envelope(pts, dv, dw)
        dev = float(np.abs(x - (FINGER_THICKNESS / 2 + design_field(control, dv, dw)[0])).max())
        return pts, dev
    inner = _canonical_warp(warp, FINGER_THICKNESS / 2 + h, vs, ws).reshape(-1, 3)
    back = _canonical_warp(warp, np.full_like(vs, -FINGER_THICKNESS / 2), vs, ws).reshape(-1, 3)
    pts = np.concatenate([back, inner])
    want_in = _canonical_warp(warp, FINGER_THICKNESS / 2 + design_field(control, dv, dw)[0], dv, dw)
    want_back = _canonical_warp(warp, np.full_like(dv, -FINGER_THICKNESS / 2), dv, dw)
    dev = max(float(np.abs(_inner_envelope(pts, want_in[..., 1], want_in[..., 2]) - want_in[..., 0]).max()),
              float(np.abs(_inner_envelope(pts, want_back[..., 1], want_back[..., 2], lower=True)
                           - want_back[..., 0]).max()))
    for edge, lower in ((v0, True), (v1, False)):
        if abs(abs(edge) - FINGER_WIDTH / 2) > 1e-12:
            continue
        ew = dw[0]
        mid = 0.5 * (want_in[0 if lower else -1, :, 0] + want_back[0 if lower else -1, :, 0])
        side = _canonical_warp(warp, mid - warp_profiles(warp, ew)[2], np.full_like(ew, edge), ew)
        y = _inner_envelope(pts, side[:, 0], side[:, 2], axis=1, lower=lower)
        dev = max(dev, float(np.abs(y - side[:, 1]).max()))
    return pts, dev


def finger_pieces(
    control: np.ndarray,
    finger: int,
    tolerance: float = FIELD_TOLERANCE,
    *,
    samples: int = CELL_SAMPLES,
    check_step: float = CHECK_STEP,
    warp: np.ndarray | None = None,
) -> FingerPieces:
    """Cut one finger into convex pieces whose inner surface is within ``tolerance`` of its field.

    The (v, w) pad starts as one cell; a piece is the hull of the cell's four back-face corners and a
    ``samples x samples`` grid of the displaced inner face over the cell, and a cell whose piece strays more
    than ``tolerance`` from the field anywhere on a ``check_step`` grid is halved along its longer side.
    Where the field is convex the hull bridges it (above), where concave its chords cut below; both count.

    Args:
        control: control heights of this finger [m], shape [GRID_V, GRID_W].
        finger: 0 (at -x, inner face looks along +x) or 1 (at +x, inner face looks along -x).
        tolerance: allowed deviation [m].
        warp: this finger's warp [m], shape [WARP_SIZE] (a warped design's ``DesignSpace.to_warp(u)[finger]``):
            each piece is then the hull of its cell's inner and back grids taken through the warp, and is cut
            until the inner face, the back and the sides all lie within ``tolerance``.
    """
    if finger not in (0, 1):
        raise ValueError(f"finger must be 0 or 1, got {finger!r}")
    c = np.asarray(control, dtype=np.float64)
    if c.shape != (GRID_V, GRID_W):
        raise ValueError(f"control must have shape ({GRID_V}, {GRID_W}) [m], got {c.shape}")
    if not tolerance > 0:
        raise ValueError(f"tolerance must be > 0 m, got {tolerance!r}")
    if not (isinstance(samples, int) and samples >= 2):
        raise ValueError(f"samples must be an integer >= 2, got {samples!r}")
    inward = 1.0 if finger == 0 else -1.0
    if warp is not None and not np.any(warp):
        warp = None
    if np.ptp(c) < 1e-12 and warp is None:
        # Bernstein weights sum to one: a constant control grid is a constant field, i.e. a box.
        h = float(c.flat[0])
        return FingerPieces(finger, (inward * h / 2, (FINGER_THICKNESS + h) / 2), [], np.zeros((0, 4)), 0.0)
    cells = [(-FINGER_WIDTH / 2, FINGER_WIDTH / 2, -FINGER_HEIGHT / 2, FINGER_HEIGHT / 2)]
    pieces, done, worst = [], [], 0.0
    while cells:
        cell = cells.pop()
        pts, dev = _cell_piece(c, cell, samples, check_step, warp)
        v0, v1, w0, w1 = cell
        if dev > tolerance and max(v1 - v0, w1 - w0) / 2 >= MIN_CELL:
            if v1 - v0 >= w1 - w0:
                m = (v0 + v1) / 2
                cells += [(v0, m, w0, w1), (m, v1, w0, w1)]
            else:
                m = (w0 + w1) / 2
                cells += [(v0, v1, w0, m), (v0, v1, m, w1)]
            continue
        pts = pts * np.array([inward, 1.0, 1.0])
        pieces.append(pts)
        done.append(cell)
        worst = max(worst, dev)
    if worst > tolerance:
        log.warning("finger %d: pieces deviate %.3g mm from the field (tolerance %.3g mm)", finger,
                    worst * 1e3, tolerance * 1e3)
    return FingerPieces(finger, None, pieces, np.array(done), worst)


# ================================================================================================ objects
@dataclass
class ObjectGeometry:
    """How one object is represented in MuJoCo: convex parts in its centre-of-mass frame [m]."""

    name: str
    representation: str
    """'hull' (the mesh's convex hull) or 'coacd' (a convex decomposition)."""
    parts: list[np.ndarray]
    """Vertices of each convex part [m], shape [k_i, 3] (MuJoCo takes their hull)."""
    hull_excess: float
    """Hull volume / mesh volume - 1 (NaN when the mesh is not closed)."""
    fill: tuple[float, float] = (float("nan"), float("nan"))
    """How far the parts fill the mesh's concavities [m]: the 99th percentile and the largest depth of points
    spread over the mesh's surface inside the union of the parts (``surface_fill``); 0 where the parts follow
    the surface. NaN when not measured."""

    def summary(self) -> dict:
        """JSON-ready description (name, representation, part count, hull excess, concavity fill in mm)."""
        out = {"name": self.name, "representation": self.representation, "parts": len(self.parts),
               "hull_excess": None if not np.isfinite(self.hull_excess) else round(self.hull_excess, 4)}
        if np.all(np.isfinite(self.fill)):
            out["fill_mm"] = {"p99": round(self.fill[0] * 1e3, 2), "max": round(self.fill[1] * 1e3, 2)}
        return out


_GEOMETRY: dict[str, ObjectGeometry] = {}


def _mesh_key(obj: PreparedObject, params: dict) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(obj.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(obj.faces, dtype=np.int64).tobytes())
    h.update(json.dumps(params, sort_keys=True).encode())
    return h.hexdigest()[:24]


def object_geometry(
    obj: PreparedObject,
    *,
    convex_tolerance: float = CONVEX_TOLERANCE,
    threshold: float = COACD_THRESHOLD,
    max_parts: int = COACD_MAX_PARTS,
    cache: bool = True,
) -> ObjectGeometry:
    """The convex hull of ``obj`` if its mesh is closed and the hull adds at most ``convex_tolerance`` of
    its volume, else a coacd decomposition. Decompositions are cached on disk under the wgripper cache
    folder (``$WGRIPPER_CACHE`` or ~/.cache/wgripper) in ``coacd/``, keyed by a hash of the mesh and the
    parameters; both are cached in memory for the process. Either way the geometry carries how far it fills
    the mesh's concavities (``ObjectGeometry.fill``, ``surface_fill``), which reports list per object.
    """
    import trimesh

    params = {"convex_tolerance": convex_tolerance, "threshold": threshold, "max_parts": max_parts, "v": 1}
    key = _mesh_key(obj, params)
    if cache and key in _GEOMETRY:
        return dataclasses.replace(_GEOMETRY[key], name=obj.name)
    mesh = trimesh.Trimesh(obj.vertices, obj.faces, process=False)
    hull = mesh.convex_hull
    closed = bool(mesh.is_watertight) and mesh.volume > 0
    excess = float(hull.volume / mesh.volume - 1.0) if closed else float("nan")
    if closed and excess <= convex_tolerance:
        kind, parts = "hull", [np.asarray(hull.vertices, dtype=np.float64)]
    else:
        kind, parts = "coacd", _coacd_parts(obj, key, threshold, max_parts, cache)
    geom = ObjectGeometry(obj.name, kind, parts, excess, surface_fill(parts, obj.vertices, obj.faces))
    log.info("%s: %s, %d convex part(s) (hull excess %s), concavities filled up to %.1f mm", obj.name, kind,
             len(parts), f"{excess:.1%}" if closed else "n/a, open mesh", geom.fill[1] * 1e3)
    if cache:
        _GEOMETRY[key] = geom
    return geom


FILL_SAMPLES = 2000
"""Points spread over a mesh's surface at which ``surface_fill`` measures how deep the parts bury it."""


def surface_depths(parts: Sequence[np.ndarray], vertices: np.ndarray, faces: np.ndarray,
                   samples: int = FILL_SAMPLES) -> np.ndarray:
    """Depth [m] of each of ``samples`` points spread evenly over the mesh's surface (vertices, faces) inside the
    union of the convex ``parts`` (vertices [k_i, 3] each): its distance to the union's surface, 0 for a point
    outside every part. A hull that bridges a notch buries the notch's floor up to the notch's depth; parts
    that follow the surface bury nothing."""
    import trimesh
    from scipy.spatial import ConvexHull

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    points, _ = trimesh.sample.sample_surface_even(mesh, samples, seed=0)
    depth = np.zeros(len(points))
    for part in parts:
        eq = ConvexHull(np.asarray(part, dtype=np.float64)).equations  # n . x + d <= 0 inside
        depth = np.maximum(depth, -(points @ eq[:, :3].T + eq[:, 3]).max(axis=1))
    return depth


def surface_fill(parts: Sequence[np.ndarray], vertices: np.ndarray, faces: np.ndarray,
                 samples: int = FILL_SAMPLES) -> tuple[float, float]:
    """How far convex ``parts`` fill the concavities of the mesh: the (99th percentile, largest) of
    ``surface_depths`` [m]."""
    depth = surface_depths(parts, vertices, faces, samples)
    return float(np.percentile(depth, 99)), float(depth.max())


def as_simulated(obj: PreparedObject, geometry: ObjectGeometry | None = None) -> PreparedObject:
    """``obj`` with its mesh and contact samples replaced by MuJoCo's geometry of it (the union of its
    convex parts), its mass, inertia and frame kept: replaying trials in wgripper on this separates what
    the reference's geometry changes from what its dynamics change (``scripts/replay_labels.py
    --mujoco-geometry``)."""
    import manifold3d
    import trimesh

    from ..objects.mesh import ContactSampling, surface_samples

    geometry = geometry or object_geometry(obj)
    hulls = [manifold3d.Manifold.hull_points(np.asarray(p, dtype=np.float64)) for p in geometry.parts]
    union = manifold3d.Manifold.batch_boolean(hulls, manifold3d.OpType.Add) if len(hulls) > 1 else hulls[0]
    m = union.to_mesh()
    mesh = trimesh.Trimesh(np.asarray(m.vert_properties)[:, :3], np.asarray(m.tri_verts), process=False)
    if not mesh.is_watertight:
        raise ValueError(f"{obj.name}: the union of its {len(hulls)} convex parts is not a closed mesh")
    faces = max(16, int(np.sum(np.linalg.norm(obj.point_normal, axis=1) > 0.5)))
    points, normals, weight = surface_samples(mesh, ContactSampling(surface_points=faces), 0)
    return dataclasses.replace(obj, vertices=np.asarray(mesh.vertices, dtype=np.float64),
                               faces=np.asarray(mesh.faces, dtype=np.int64), points=points.astype(np.float32),
                               point_normal=normals.astype(np.float32), point_weight=weight.astype(np.float32))


def _coacd_parts(obj: PreparedObject, key: str, threshold: float, max_parts: int, cache: bool) -> list[np.ndarray]:
    import io

    from ..objects.datasets import cache_dir
    from ..util import atomic_write_bytes

    file = cache_dir() / "coacd" / f"{key}.npz"
    if cache and file.is_file():
        with np.load(file) as z:
            return np.split(z["vertices"], np.cumsum(z["counts"])[:-1])
    try:
        import coacd
    except ImportError as exc:
        raise ImportError(
            f"{obj.name} is not convex and needs a convex decomposition: install coacd "
            "(pip install 'wgripper[validate]')"
        ) from exc
    from scipy.spatial import ConvexHull

    coacd.set_log_level("error")
    raw = coacd.run_coacd(coacd.Mesh(np.asarray(obj.vertices, dtype=np.float64), np.asarray(obj.faces, dtype=np.int64)),
                          threshold=threshold, max_convex_hull=max_parts, seed=0)
    parts = []
    for v, _ in raw:
        v = np.asarray(v, dtype=np.float64)
        try:
            hull = ConvexHull(v)
        except Exception:  # flat or degenerate part (qhull raises QhullError)
            continue
        if hull.volume >= MIN_PART_VOLUME:
            parts.append(v[hull.vertices])
    if not parts:
        raise ValueError(f"{obj.name}: coacd returned no usable convex part")
    if cache:
        buf = io.BytesIO()
        np.savez_compressed(buf, vertices=np.concatenate(parts), counts=np.array([len(p) for p in parts]))
        atomic_write_bytes(file, buf.getvalue())
    return parts


# ================================================================================================ scenario
def nudge_scenario(scenario: Scenario, distance: float, angle_deg: float = 0.1, seed: int = 0) -> Scenario:
    """A copy of ``scenario`` with every initial pose moved by ``distance`` [m] in a random direction and
    turned by ``angle_deg`` [deg] about a random axis through its centre of mass (seeded), to measure an
    engine's agreement with itself."""
    from scipy.spatial.transform import Rotation

    if not (np.isfinite(distance) and distance >= 0):
        raise ValueError(f"distance must be a finite number >= 0 m, got {distance!r}")
    if not (np.isfinite(angle_deg) and angle_deg >= 0):
        raise ValueError(f"angle_deg must be a finite number >= 0 degrees, got {angle_deg!r}")
    rng = np.random.default_rng(seed)
    shape = scenario.position.shape[:2]
    d = rng.standard_normal((*shape, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    axis = rng.standard_normal((*shape, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    turn = Rotation.from_rotvec((axis * np.deg2rad(angle_deg)).reshape(-1, 3))
    quat = (turn * Rotation.from_quat(scenario.quat.reshape(-1, 4))).as_quat().reshape(*shape, 4)
    return dataclasses.replace(scenario, position=scenario.position + distance * d, quat=quat)


def _check_scenario(objects: Sequence[PreparedObject], scenario: Scenario) -> None:
    O = len(objects)
    if O == 0:
        raise ValueError("objects must not be empty")
    if scenario.position.ndim != 3 or scenario.position.shape[0] != O or scenario.position.shape[2] != 3:
        raise ValueError(
            f"scenario.position must have shape ({O}, T, 3) for {O} objects, got {scenario.position.shape}"
        )
    T = scenario.position.shape[1]
    for name, tail in (("quat", (4,)), ("mass", ()), ("difficulty", ()), ("hover_z", ()), ("grasp_z", ())):
        a = getattr(scenario, name)
        if a.shape != (O, T, *tail):
            raise ValueError(f"scenario.{name} must have shape {(O, T, *tail)}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"scenario.{name} has non-finite entries")
    if np.any(scenario.mass <= 0):
        raise ValueError("scenario.mass must be > 0 kg")


# ================================================================================================ model
def _f(x: float) -> str:
    return f"{float(x):.9g}"


def _vec(a) -> str:
    return " ".join(_f(x) for x in np.ravel(a))


def _finger_geoms(fp: FingerPieces, mesh_prefix: str) -> str:
    if fp.box is not None:
        cx, hx = fp.box
        return f'<geom type="box" size="{_f(hx)} {_f(FINGER_WIDTH / 2)} {_f(FINGER_HEIGHT / 2)}" pos="{_f(cx)} 0 0"/>'
    return "".join(f'<geom type="mesh" mesh="{mesh_prefix}{i}"/>' for i in range(len(fp.pieces)))


@dataclass
class _Env:
    """Index bookkeeping of environment e of a compiled model."""

    e: int
    obj: int
    trial: int
    qpos_hand: int
    qpos_finger: tuple[int, int]
    qpos_object: int
    body_object: int
    bodies_finger: tuple[int, int]


SOLVER_VARIANT_KEYS = {"dt": float, "impratio": float, "noslip_iterations": int, "field_tolerance": float}
"""The ``run_mujoco_trials`` settings a replay may vary to check that a verdict does not hang on them
(``scripts/reference_settings.py``), with their types."""


def parse_solver_variants(text: str) -> list[dict]:
    """'dt=1e-4;impratio=100,noslip_iterations=10' -> [{'dt': 1e-4}, {'impratio': 100.0, 'noslip_iterations':
    10}]: variants separated by ';', each a comma list of KEY=VALUE of ``SOLVER_VARIANT_KEYS``."""
    out = []
    for part in filter(None, (p.strip() for p in text.split(";"))):
        v = {}
        for kv in filter(None, (x.strip() for x in part.split(","))):
            key, sep, val = kv.partition("=")
            if not sep or key not in SOLVER_VARIANT_KEYS:
                raise ValueError(f"variant {part!r}: expected KEY=VALUE with KEY one of "
                                 f"{sorted(SOLVER_VARIANT_KEYS)}, got {kv!r}")
            kind = SOLVER_VARIANT_KEYS[key]
            try:
                v[key] = kind(val)
            except ValueError:
                raise ValueError(f"variant {part!r}: {key} must be "
                                 f"{'an integer' if kind is int else 'a number'}, got {val!r}") from None
        out.append(v)
    return out


def solver_xml(mu: float, torsion_length: float, dt: float = DT, impratio: float = IMPRATIO,
               noslip_iterations: int = 0) -> str:
    """The MJCF ``<option>`` and geom ``<default>`` of every reference model: time step, integrator, cone,
    solver, and each contact's friction mu, torsion mu x torsion_length (condim 4) and solref.

    impratio and noslip_iterations are MuJoCo's (frictional over normal impedance; iterations of the
    post-solve that removes the soft constraints' slip, 0 = off): the reference runs at the defaults, and
    ``scripts/reference_settings.py`` checks that a verdict does not hang on them."""
    noslip = f' noslip_iterations="{noslip_iterations}"' if noslip_iterations else ""
    return f"""  <option timestep="{_f(dt)}" integrator="implicitfast" cone="elliptic" impratio="{_f(impratio)}"
          solver="Newton" iterations="{SOLVER_ITERATIONS}" ls_iterations="{LS_ITERATIONS}"{noslip} gravity="0 0 -9.81"/>
  <default>
    <geom friction="{_f(mu)} {_f(mu * torsion_length)} {_f(ROLLING_FRICTION)}" condim="4" solref="{_f(SOLREF_TIMECONST)} 1"/>
  </default>"""


def build_mjcf(
    objects: Sequence[PreparedObject],
    geometries: Sequence[ObjectGeometry],
    scenario: Scenario,
    pairs: Sequence[tuple[int, int]],
    fingers: tuple[FingerPieces, FingerPieces],
    trial: TrialConfig,
    dt: float = DT,
    impratio: float = IMPRATIO,
    noslip_iterations: int = 0,
) -> str:
    """MJCF text of one model: environment e replays (object, trial) ``pairs[e]`` at x = e * SPACING,
    stepped at ``dt`` [s], with ``solver_xml``'s impratio and noslip_iterations."""
    mu = trial.mu
    used = sorted({o for o, _ in pairs})
    assets = []
    for f, fp in enumerate(fingers):
        assets += [f'<mesh name="f{f}p{i}" vertex="{_vec(p)}"/>' for i, p in enumerate(fp.pieces)]
    for o in used:
        assets += [f'<mesh name="o{o}p{j}" vertex="{_vec(p)}"/>' for j, p in enumerate(geometries[o].parts)]
    finger_xml = [_finger_geoms(fp, f"f{f}p") for f, fp in enumerate(fingers)]
    fx = OPEN_GAP / 2 + FINGER_THICKNESS / 2
    t, w, hgt = FINGER_THICKNESS, FINGER_WIDTH, FINGER_HEIGHT
    finger_inertia = _vec(FINGER_MASS / 12 * np.array([w * w + hgt * hgt, t * t + hgt * hgt, t * t + w * w]))
    bodies, acts, eqs = [], [], []
    for e, (o, k) in enumerate(pairs):
        ex = e * SPACING
        m = float(scenario.mass[o, k])
        I = objects[o].inertia_per_mass * m
        full = _vec([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])
        p = scenario.position[o, k]
        qx, qy, qz, qw = scenario.quat[o, k]
        obj_geoms = "".join(f'<geom type="mesh" mesh="o{o}p{j}"/>' for j in range(len(geometries[o].parts)))
        fingers_xml = "".join(
            f'<body name="finger{f}_{e}" pos="{_f((-fx, fx)[f])} 0 {_f(-FINGER_DROP)}" gravcomp="1">'
            f'<joint name="slide{f}_{e}" type="slide" axis="{(1, -1)[f]} 0 0" range="0 {_f(trial.max_slide)}"/>'
            f'<inertial pos="0 0 0" mass="{_f(FINGER_MASS)}" diaginertia="{finger_inertia}"/>'
            f"{finger_xml[f]}</body>"
            for f in (0, 1)
        )
        bodies.append(
            f'<body name="hand{e}" pos="{_f(ex)} 0 0" gravcomp="1">'
            f'<joint name="hx{e}" type="slide" axis="1 0 0"/><joint name="hy{e}" type="slide" axis="0 1 0"/>'
            f'<joint name="hz{e}" type="slide" axis="0 0 1"/>'
            f'<geom name="palm{e}" type="box" size="{_vec(np.array(PALM_SIZE) / 2)}" mass="{_f(PALM_MASS)}"/>'
            f"{fingers_xml}</body>"
            f'<body name="obj{e}" pos="{_f(ex + p[0])} {_f(p[1])} {_f(p[2])}" quat="{_vec([qw, qx, qy, qz])}">'
            f'<freejoint name="obj{e}"/><inertial pos="0 0 0" mass="{_f(m)}" fullinertia="{full}"/>'
            f"{obj_geoms}</body>"
        )
        hf = f'forcerange="{_f(-HAND_FORCE)} {_f(HAND_FORCE)}"'
        acts += [f'<position joint="h{a}{e}" kp="{_f(HAND_KP)}" {hf}/>' for a in "xyz"]
        acts += [f'<velocity joint="h{a}{e}" kv="{_f(HAND_KV)}" {hf}/>' for a in "xyz"]
        ff = f'forcerange="{_f(-trial.grip_force)} {_f(trial.grip_force)}"'
        acts += [f'<position joint="slide{f}_{e}" kp="{_f(FINGER_KP)}" kv="{_f(FINGER_KV)}" {ff}/>' for f in (0, 1)]
        eqs.append(f'<joint joint1="slide0_{e}" joint2="slide1_{e}" polycoef="0 1 0 0 0" '
                   f'solref="{_f(SOLREF_TIMECONST)} 1"/>')
    # Arena for contacts and constraints [MB]: a 16-trial model of decomposed mugs and 64 finger pieces used
    # 8 MB with the hand crushing every mug; MuJoCo warns (and we flag the trials) when it overflows.
    memory = max(16, len(pairs) * (1 + sum(fp.count for fp in fingers) // 32))
    nl = "\n"
    return f"""<mujoco model="wgripper_reference">
  <compiler angle="radian" autolimits="true"/>
{solver_xml(mu, trial.torsion_length, dt, impratio, noslip_iterations)}
  <size memory="{memory}M"/>
  <asset>
{nl.join(assets)}
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1"/>
{nl.join(bodies)}
  </worldbody>
  <actuator>
{nl.join(acts)}
  </actuator>
  <equality>
{nl.join(eqs)}
  </equality>
</mujoco>
"""


# ================================================================================================ running
@dataclass
class MujocoTrials:
    """Outcome of replaying a scenario in MuJoCo; per-trial arrays have shape [object_count, trial_count]."""

    grasp: np.ndarray
    """Grasp held at t = 2.0 s, bool."""
    shake: np.ndarray
    """Grasp survived the shake (t = 3.0 s), bool."""
    rest_z: np.ndarray
    """Centre-of-mass height at t = 0.2 s [m]."""
    final_position: np.ndarray
    """Object centre of mass at the end, relative to its environment's hand axis [m], [O, T, 3]."""
    final_palm: np.ndarray
    """Palm centre at the end [m], [O, T, 3]."""
    final_slide: np.ndarray
    """Slide of finger 0 at the end [m] (0 open, max_slide closed)."""
    hold_penetration: np.ndarray
    """Deepest finger-object penetration during the hold, t in [1.85, 2.0] s [m] (0 without contact)."""
    unstable: np.ndarray
    """MuJoCo warned of a bad acceleration (it then resets the model's state) or a full contact or constraint
    buffer in the trial's model, bool."""
    fingers: tuple[FingerPieces, FingerPieces]
    geometries: list[ObjectGeometry]
    setup_time: float = 0.0
    """Seconds spent building and compiling models."""
    wall_time: float = 0.0
    """Seconds spent stepping."""
    info: dict = field(default_factory=dict)

    @property
    def score(self) -> np.ndarray:
        """(grasp + shake) / 2 per trial, [O, T], float."""
        return (self.grasp.astype(float) + self.shake.astype(float)) / 2.0

    @property
    def trials_per_s(self) -> float:
        """Trials per second of stepping (set-up excluded)."""
        return self.grasp.size / self.wall_time if self.wall_time > 0 else float("nan")


def run_mujoco_trials(
    objects: Sequence[PreparedObject],
    scenario: Scenario,
    control: np.ndarray,
    preset: str | Preset = "design",
    *,
    envs_per_model: int = 16,
    field_tolerance: float = FIELD_TOLERANCE,
    geometries: Sequence[ObjectGeometry] | None = None,
    progress_fn: Callable[[int, int], None] | None = None,
    record_every: int = 0,
    dt: float = DT,
    impratio: float = IMPRATIO,
    noslip_iterations: int = 0,
    warp: np.ndarray | None = None,
) -> MujocoTrials:
    """Replay every (object, trial) of ``scenario`` with one design in MuJoCo.

    Args:
        objects: the prepared objects the scenario was drawn for (meshes in their centre-of-mass frame).
        scenario: initial conditions, arrays [len(objects), T, ...] (``wgripper.sim.scenario.make_scenario``).
        control: control heights of both fingers [m], shape [2, 5, 5] (``DesignSpace().to_control(u)``).
        warp: a warped design's warp [m], shape [2, WARP_SIZE] (``DesignSpace(warped=True).to_warp(u)``); None for
            a relief design.
        preset: preset name or ``Preset``: grip_force, mu, torsion_length, shake_amplitude, lift_height,
            close_time, max_slide, grasp_margin and shake_radius are used.
        envs_per_model: trials side by side in one MjModel (one model per batch of trials).
        field_tolerance: the finger pieces' allowed deviation from the field [m].
        geometries: object representations (default ``object_geometry`` of each object).
        progress_fn: called as progress_fn(trials_done, trials_total) after each model.
        dt: MuJoCo's time step [s] (default ``DT``); the contact's solref time constant stays
            ``SOLREF_TIMECONST``, so a smaller step integrates the same contact model more finely.
        impratio, noslip_iterations: MuJoCo's solver options (``solver_xml``); the reference's are the
            defaults, others are for checking that a verdict does not hang on them.
        record_every: if > 0, ``info['trajectory']`` holds every record_every-th step's object pose and palm
            position ('time' [n], 'body_q' [n, O, T, 7]: position relative to the environment's hand axis
            and quaternion x y z w, as ``sim.trials.run_trials(record_every=...)`` records them; 'hand'
            [n, O, T, 3]), and ``info['grasp_contacts']`` the object-finger contacts at the grasp test
            (t = 2.0 s): 'count' [O, T, 2] per finger, 'extent' [O, T, 2, 2] their spread along y and z [m].
    """
    import mujoco

    _check_scenario(objects, scenario)
    control = _check_control(control)
    if not (isinstance(envs_per_model, (int, np.integer)) and envs_per_model >= 1):
        raise ValueError(f"envs_per_model must be a positive integer, got {envs_per_model!r}")
    if not (isinstance(record_every, (int, np.integer)) and record_every >= 0):
        raise ValueError(f"record_every must be a non-negative integer, got {record_every!r}")
    if not (isinstance(impratio, (float, int)) and 1.0 <= impratio <= 1e4):
        raise ValueError(f"impratio must be in [1, 1e4] (MuJoCo's frictional over normal impedance), got {impratio!r}")
    if not (isinstance(noslip_iterations, (int, np.integer)) and 0 <= noslip_iterations <= 1000):
        raise ValueError(f"noslip_iterations must be an integer in [0, 1000], got {noslip_iterations!r}")
    if not (isinstance(dt, (float, int)) and 0.0 < dt <= SOLREF_TIMECONST / 2):
        raise ValueError(f"dt must be in (0, {SOLREF_TIMECONST / 2:g}] s (MuJoCo stiffens no contact whose "
                         f"time constant {SOLREF_TIMECONST:g} s is under 2 dt), got {dt!r}")
    trial = get_preset(preset).trial
    t_setup = time.perf_counter()
    warp = _check_warp(warp)
    fingers = tuple(finger_pieces(control[f], f, field_tolerance, warp=None if warp is None else warp[f])
                    for f in range(2))
    if geometries is None:
        geometries = [object_geometry(o) for o in objects]
    elif len(geometries) != len(objects):
        raise ValueError(f"geometries must have one entry per object ({len(objects)}), got {len(geometries)}")
    setup = time.perf_counter() - t_setup
    O, T = scenario.mass.shape
    out = {k: np.zeros((O, T)) for k in ("rest_z", "final_slide", "hold_penetration")}
    grasp, shake, unstable = (np.zeros((O, T), dtype=bool) for _ in range(3))
    final_pos, final_palm = np.zeros((O, T, 3)), np.zeros((O, T, 3))
    pairs_all = [(o, k) for o in range(O) for k in range(T)]
    steps = int(round(TRIAL_END / dt))
    k_rest, k_grasp, k_hold = (int(round(x / dt)) for x in (SETTLE_END, GRASP_TIME, HOLD_START))
    times = (np.arange(steps) + 1) * dt
    wall, models = 0.0, 0
    if record_every:
        rec_steps = np.arange(record_every, steps + 1, record_every)  # 1-based step counts
        traj_q, traj_hand = np.zeros((len(rec_steps), O, T, 7)), np.zeros((len(rec_steps), O, T, 3))
        con_count, con_extent = np.zeros((O, T, 2), dtype=int), np.zeros((O, T, 2, 2))
    for start in range(0, len(pairs_all), envs_per_model):
        pairs = pairs_all[start:start + envs_per_model]
        t0 = time.perf_counter()
        m = mujoco.MjModel.from_xml_string(build_mjcf(objects, geometries, scenario, pairs, fingers, trial, dt,
                                                      impratio, noslip_iterations))
        d = mujoco.MjData(m)
        envs = [
            _Env(e, o, k, m.joint(f"hx{e}").qposadr[0],
                 (m.joint(f"slide0_{e}").qposadr[0], m.joint(f"slide1_{e}").qposadr[0]),
                 m.joint(f"obj{e}").qposadr[0], m.body(f"obj{e}").id,
                 (m.body(f"finger0_{e}").id, m.body(f"finger1_{e}").id))
            for e, (o, k) in enumerate(pairs)
        ]
        # Per body: which environment, 1 for the object and 2 for a finger, and which finger (contact
        # bookkeeping: penetration, and the recorded grasp contacts).
        body_env = np.full(m.nbody, -1)
        body_kind = np.zeros(m.nbody, dtype=int)
        body_finger = np.full(m.nbody, -1)
        for env in envs:
            body_env[[env.body_object, *env.bodies_finger]] = env.e
            body_kind[env.body_object] = 1
            body_kind[list(env.bodies_finger)] = 2
            body_finger[list(env.bodies_finger)] = (0, 1)
        geom_env, geom_kind, geom_finger = (a[m.geom_bodyid] for a in (body_env, body_kind, body_finger))
        U = np.zeros((steps, m.nu))
        for env in envs:
            o, k = env.obj, env.trial
            pos, vel, slide = schedule_targets(times, scenario.hover_z[o, k], scenario.grasp_z[o, k],
                                               float(scenario.difficulty[o, k]), trial)
            u0 = 8 * env.e  # ctrl block of env e: px py pz vx vy vz slide0 slide1
            U[:, u0:u0 + 3], U[:, u0 + 3:u0 + 6] = pos, vel
            U[:, u0 + 6] = U[:, u0 + 7] = slide
            d.qpos[env.qpos_hand:env.qpos_hand + 3] = (0.0, 0.0, scenario.hover_z[o, k])
        mujoco.mj_forward(m, d)
        setup += time.perf_counter() - t0
        t0 = time.perf_counter()
        qo = np.array([env.qpos_object for env in envs])
        qh = np.array([env.qpos_hand for env in envs])
        ex = np.arange(len(envs)) * SPACING
        pen = np.zeros(len(envs))
        ctrl = d.ctrl
        rest = qpos_grasp = None
        # The shake test's turn bound: the least |q_grasp . q| of each object from the grasp test on.
        bound_turn = trial.shake_turn_cos > 0.0
        quat_idx = qo[:, None] + np.arange(3, 7)
        turn_dot = np.ones(len(envs))
        for i in range(steps):
            ctrl[:] = U[i]
            mujoco.mj_step(m, d)
            if i + 1 == k_rest:
                rest = d.qpos[qo + 2].copy()
            elif i + 1 > k_grasp and bound_turn:
                turn_dot = np.minimum(turn_dot, np.abs(np.sum(d.qpos[quat_idx] * qpos_grasp[quat_idx], axis=1)))
            if i + 1 == k_grasp:
                qpos_grasp = d.qpos.copy()
                if record_every and d.ncon:
                    _grasp_contacts(d, geom_env, geom_kind, geom_finger, envs, con_count, con_extent)
            if record_every and (i + 1) % record_every == 0:
                r = (i + 1) // record_every - 1
                for env_i, env in enumerate(envs):
                    q = d.qpos[env.qpos_object:env.qpos_object + 7]
                    traj_q[r, env.obj, env.trial, :3] = q[:3] - (ex[env_i], 0.0, 0.0)
                    traj_q[r, env.obj, env.trial, 3:] = q[[4, 5, 6, 3]]  # w x y z -> x y z w
                    traj_hand[r, env.obj, env.trial] = d.qpos[qh[env_i]:qh[env_i] + 3]
            if k_hold < i + 1 <= k_grasp and d.ncon:
                pair, finger_geom = _object_finger_contacts(d, geom_kind)
                if pair.any():
                    np.maximum.at(pen, geom_env[finger_geom[pair]], -d.contact.dist[pair])
        wall += time.perf_counter() - t0
        models += 1
        W = mujoco.mjtWarning
        flagged = [w.name for w in (W.mjWARN_BADQACC, W.mjWARN_CONTACTFULL, W.mjWARN_CNSTRFULL)
                   if d.warning[w].number > 0]
        bad = bool(flagged)
        if bad:
            log.warning("MuJoCo warned %s in a model of %d trials; their labels are unreliable", flagged, len(envs))
        for env_i, env in enumerate(envs):
            o, k = env.obj, env.trial
            com_g = qpos_grasp[env.qpos_object:env.qpos_object + 3]
            pinch_g = qpos_grasp[qh[env_i]:qh[env_i] + 3] - (0.0, 0.0, FINGER_DROP)
            com = d.qpos[env.qpos_object:env.qpos_object + 3] - (ex[env_i], 0.0, 0.0)
            palm = d.qpos[qh[env_i]:qh[env_i] + 3].copy()
            pinch = palm - (0.0, 0.0, FINGER_DROP)
            grasp[o, k], shake[o, k] = trial_outcome(trial, rest[env_i], com_g - (ex[env_i], 0.0, 0.0), pinch_g,
                                                     com, pinch, turn_dot[env_i])
            out["rest_z"][o, k] = rest[env_i]
            out["final_slide"][o, k] = d.qpos[env.qpos_finger[0]]
            out["hold_penetration"][o, k] = max(0.0, pen[env_i])
            final_pos[o, k], final_palm[o, k] = com, palm
            unstable[o, k] = bad
        if progress_fn is not None:
            progress_fn(min(start + envs_per_model, len(pairs_all)), len(pairs_all))
    info = {"engine": "mujoco", "version": mujoco.__version__, "models": models, "envs_per_model": envs_per_model,
            "dt": dt, "solref_timeconst": SOLREF_TIMECONST,
            "solver": f"Newton it={SOLVER_ITERATIONS} ls={LS_ITERATIONS} elliptic impratio={impratio:g} implicitfast"
                      + (f" noslip={noslip_iterations}" if noslip_iterations else ""),
            "threads": 1}
    if record_every:
        info["trajectory"] = {"time": rec_steps * dt, "body_q": traj_q, "hand": traj_hand}
        info["grasp_contacts"] = {"count": con_count, "extent": con_extent}
    return MujocoTrials(
        grasp=grasp, shake=shake, rest_z=out["rest_z"], final_position=final_pos, final_palm=final_palm,
        final_slide=out["final_slide"], hold_penetration=out["hold_penetration"], unstable=unstable,
        fingers=fingers, geometries=list(geometries), setup_time=setup, wall_time=wall, info=info,
    )


def trial_outcome(trial: TrialConfig, rest_z: float, com_grasp: np.ndarray, pinch_grasp: np.ndarray,
                  com: np.ndarray, pinch: np.ndarray, turn_dot: float) -> tuple[bool, bool]:
    """(grasp, shake) of one replayed trial, as wgripper labels it (a reference engine's own state in, the
    same test out; Bullet's replay uses it too).

    rest_z: the centre of mass's height at t = 0.2 s; com_grasp, pinch_grasp: centre of mass and pinch
    centre at the grasp test (t = 2.0 s) and com, pinch at the end, in one frame [m]; turn_dot: the least
    |q(2.0) . q(t)| since the grasp test (only read under a turn bound). Grasp: lifted by grasp_margin at
    t = 2.0. Shake (PROTOCOL v3): grasp, still lifted, moved less than shake_radius in the hand since the
    grasp test, and never turned by more than shake_turn_limit since (the hand does not rotate; 180: no bound).
    """
    g = bool(com_grasp[2] > rest_z + trial.grasp_margin)
    lifted = com[2] > rest_z + trial.grasp_margin
    moved = (com - pinch) - (com_grasp - pinch_grasp)
    turned_ok = trial.shake_turn_cos <= 0.0 or turn_dot >= trial.shake_turn_cos
    return g, bool(g and lifted and np.linalg.norm(moved) < trial.shake_radius and turned_ok)


def _object_finger_contacts(d, geom_kind: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mask of d's contacts between an object and a finger, each contact's finger-side geom)."""
    g1, g2 = d.contact.geom[:, 0], d.contact.geom[:, 1]
    pair = ((geom_kind[g1] == 1) & (geom_kind[g2] == 2)) | ((geom_kind[g1] == 2) & (geom_kind[g2] == 1))
    return pair, np.where(geom_kind[g1] == 2, g1, g2)


def _grasp_contacts(d, geom_env, geom_kind, geom_finger, envs, count: np.ndarray, extent: np.ndarray) -> None:
    """Per environment and finger: how many object-finger contacts MuJoCo has now and how far apart they
    lie along y and z (``run_mujoco_trials(record_every=...)``)."""
    pair, finger_geom = _object_finger_contacts(d, geom_kind)
    env_of, finger_of = geom_env[finger_geom[pair]], geom_finger[finger_geom[pair]]
    yz = d.contact.pos[pair, 1:3]
    for e, f in set(zip(env_of.tolist(), finger_of.tolist())):
        sel = (env_of == e) & (finger_of == f)
        count[envs[e].obj, envs[e].trial, f] = int(sel.sum())
        extent[envs[e].obj, envs[e].trial, f] = np.ptp(yz[sel], axis=0)
