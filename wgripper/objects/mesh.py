"""Loading, repairing, normalising and preparing one object for simulation (PROTOCOL.md, "Objects").

A prepared object is centred on its centre of mass and holds what the trials need: surface samples with
area weights (finger and floor contact), mass and inertia per unit mass, its resting poses with their
probabilities, and the mesh itself (rendering, learned model, checks).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from ..config import SimConfig, _check_int, _check_range

log = logging.getLogger(__name__)


def _drop_short_sample_notice(record: logging.LogRecord) -> bool:
    # trimesh warns once a mesh when even sampling returns fewer points than asked; surface_samples
    # expects that (it weighs the samples it got), and on a folder of 500 meshes the notices bury the
    # warnings that matter.
    return not record.getMessage().startswith("only got ")


logging.getLogger("trimesh.sample").addFilter(_drop_short_sample_notice)

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")
MAX_POSES = 8
"""Resting poses kept per object (the most probable ones, renormalised)."""


SHARP_EDGE_ANGLE = np.radians(30.0)
"""Edges whose faces meet at more than this angle are sharp features: sampled along their length."""
EDGE_SAMPLE_SPACING = SimConfig.edge_sample_spacing
"""Spacing of samples along sharp edges [m] (``SimConfig``'s default)."""
MAX_FEATURE_POINTS = SimConfig.edge_sample_cap
"""Cap on sharp-edge samples per object (their spacing widens to fit; ``SimConfig``'s default)."""
MAX_HULL_POINTS = SimConfig.hull_sample_cap
"""Cap on hull-vertex samples per object (``SimConfig``'s default)."""


@dataclass(frozen=True)
class ContactSampling:
    """How densely an object is sampled for contact (``SimConfig``'s fields of the same names set it for a run).

    Labels depend on it: refining the edge samples from the default (at most 96, about 11 mm apart on boxes and
    adversarial objects) to 2 mm moved 11% of the shake labels of session 18's cross-check rows, and to 1 mm
    another 11%, against 5.6% for a 0.1 mm nudge of every pose (docs/benchmarks.md, "Session 22"); these fields
    exist so that such convergence checks need no patch.
    """

    surface_points: int = SimConfig.surface_points
    """Even samples over the faces (they meet the floor and the palm; the fingers meet faces through their
    own surface samples)."""
    edge_spacing: float = EDGE_SAMPLE_SPACING
    """Spacing of the samples along sharp edges [m] (widened to fit ``edge_cap``)."""
    edge_cap: int = MAX_FEATURE_POINTS
    """Most sharp-edge samples an object carries."""
    hull_cap: int = MAX_HULL_POINTS
    """Most hull-vertex samples an object carries (a random subset past it)."""

    def __post_init__(self) -> None:  # the bounds of SimConfig's fields of the same meaning
        _check_int("surface_points", self.surface_points, 16, 4096)
        _check_range("edge_spacing", self.edge_spacing, 2.0e-4, 0.05)
        _check_int("edge_cap", self.edge_cap, 0, 16384)
        _check_int("hull_cap", self.hull_cap, 0, 16384)

    def key(self) -> str:
        """This sampling in a prepared-object cache key: 'n<surface_points>' alone for the default edges and
        hull (the key prepared datasets have always had), more where they differ."""
        key = f"n{self.surface_points}"
        if (self.edge_spacing, self.edge_cap, self.hull_cap) != (EDGE_SAMPLE_SPACING, MAX_FEATURE_POINTS,
                                                                 MAX_HULL_POINTS):
            key += f"-e{self.edge_spacing * 1e3:g}mm{self.edge_cap}-h{self.hull_cap}"
        return key


DEFAULT_SAMPLING = ContactSampling()


class ObjectError(ValueError):
    """An object file or mesh that cannot be used; the message names it and the reason."""


@dataclass
class PreparedObject:
    """One object ready for trials. Frame: origin at the centre of mass, metres."""

    name: str
    vertices: np.ndarray
    """Mesh vertices [m], shape [V, 3], float64."""
    faces: np.ndarray
    """Triangles, shape [F, 3], int64."""
    mass: float
    """Mass in 'density' mode [kg]."""
    inertia_per_mass: np.ndarray
    """Inertia about the centre of mass divided by mass [m^2], shape [3, 3], float64."""
    points: np.ndarray
    """Surface samples for contact [m], shape [P, 3], float32."""
    point_weight: np.ndarray
    """Area of surface per sample divided by 1 cm^2 [1], shape [P], float32."""
    point_normal: np.ndarray
    """Outward unit normal of the face each sample lies on, shape [P, 3], float32; zero for samples on a
    sharp feature (hull vertices, sharp edges), whose contact normal is the finger's (docs/protocol.md,
    "Contact": a flat object face is pushed along its own normal, an edge or corner along the finger's)."""
    poses: np.ndarray
    """Resting rotations (object frame to world), shape [K, 3, 3], float64."""
    pose_prob: np.ndarray
    """Probability of each resting pose, shape [K], sums to 1."""
    watertight: bool
    """Whether the mesh is closed (mass properties of the hull are used otherwise)."""

    @property
    def radius(self) -> float:
        """Bounding-sphere radius about the centre of mass [m]."""
        return float(np.linalg.norm(self.vertices, axis=1).max())


def load_mesh(path: str | Path) -> trimesh.Trimesh:
    """Load a triangle mesh and repair what can be repaired; ObjectError names the file otherwise."""
    path = Path(path)
    if not path.is_file():
        raise ObjectError(f"{path}: file does not exist")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ObjectError(f"{path}: unsupported mesh format {path.suffix!r}; expected one of {MESH_SUFFIXES}")
    try:
        loaded = trimesh.load(path, force="mesh", process=True)
    except Exception as exc:  # trimesh raises many types for broken files
        raise ObjectError(f"{path}: could not be read as a mesh ({type(exc).__name__}: {exc})") from exc
    return repair_mesh(loaded, str(path))


def repair_mesh(mesh: trimesh.Trimesh, name: str) -> trimesh.Trimesh:
    """Merge vertices, drop degenerate and duplicate faces, fix normals; refuse meshes with no volume."""
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ObjectError(f"{name}: mesh has no faces")
    if not np.all(np.isfinite(mesh.vertices)):
        raise ObjectError(f"{name}: mesh has non-finite (NaN or inf) vertices")
    mesh = mesh.copy()
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) < 4:
        raise ObjectError(f"{name}: fewer than 4 usable faces after repair")
    if not mesh.is_watertight:
        trimesh.repair.fill_holes(mesh)
    trimesh.repair.fix_normals(mesh)
    try:
        hull_volume = mesh.convex_hull.volume
    except Exception as exc:
        raise ObjectError(f"{name}: mesh is degenerate (flat or a line): {exc}") from exc
    if not hull_volume > 1e-12 * max(mesh.extents.max(), 1e-12) ** 3 or hull_volume <= 0:
        raise ObjectError(f"{name}: mesh has no volume (it is flat)")
    return mesh


def normalise_scale(mesh: trimesh.Trimesh, rng: np.random.Generator) -> float:
    """Scale factor per PROTOCOL: smallest oriented-box extent = r x 10 cm, r ~ U(0.4, 0.8); largest <= 15 cm."""
    extents = np.sort(mesh.bounding_box_oriented.primitive.extents)
    r = rng.uniform(0.4, 0.8)
    scale = r * 0.10 / extents[0]
    if extents[-1] * scale > 0.15:
        scale = 0.15 / extents[-1]
    return float(scale)


def prepare(
    mesh: trimesh.Trimesh,
    name: str,
    seed: int,
    *,
    normalise: bool = True,
    density: float = 500.0,
    mass_range: tuple[float, float] = (0.05, 0.5),
    pose_mode: str = "stable",
    sampling: ContactSampling = DEFAULT_SAMPLING,
) -> PreparedObject:
    """Normalise ``mesh`` and precompute everything a trial needs.

    pose_mode: 'stable' (trimesh's resting poses with probabilities), 'most_stable' (the single most
    probable one) or 'as_given' (the mesh rests as it is, z up).
    """
    rng = np.random.default_rng(seed)
    mesh = mesh.copy()
    if normalise:
        mesh.apply_scale(normalise_scale(mesh, rng))
    solid = mesh if mesh.is_watertight and mesh.is_volume else mesh.convex_hull
    if solid is not mesh:
        log.warning("%s: mesh is not a closed volume; mass properties use its convex hull", name)
    volume = float(solid.volume)
    if not volume > 0:
        raise ObjectError(f"{name}: mesh has no positive volume after repair")
    com = np.asarray(solid.center_mass, dtype=np.float64)
    mesh.apply_translation(-com)
    solid_c = solid.copy()
    solid_c.apply_translation(-com)
    inertia_per_mass = np.asarray(solid_c.moment_inertia, dtype=np.float64) / solid_c.mass
    mass = float(np.clip(density * volume, *mass_range))

    points, normals, weight = surface_samples(mesh, sampling, seed)
    if pose_mode == "as_given":
        poses, probs = np.eye(3)[None], np.ones(1)
    elif pose_mode in ("stable", "most_stable"):
        poses, probs = _stable_poses(mesh, name)
        if pose_mode == "most_stable":
            poses, probs = poses[:1], np.ones(1)
    else:
        raise ValueError(f"pose_mode must be 'stable', 'most_stable' or 'as_given', got {pose_mode!r}")

    return PreparedObject(
        name=name,
        vertices=np.asarray(mesh.vertices, dtype=np.float64),
        faces=np.asarray(mesh.faces, dtype=np.int64),
        mass=mass,
        inertia_per_mass=inertia_per_mass,
        points=points.astype(np.float32),
        point_weight=weight.astype(np.float32),
        point_normal=normals.astype(np.float32),
        poses=poses,
        pose_prob=probs,
        watertight=bool(mesh.is_watertight),
    )


def surface_samples(mesh: trimesh.Trimesh, sampling: ContactSampling, seed: int
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contact samples of a mesh: (points [P, 3] m, normals [P, 3], area weights [P] per cm^2).

    ``sampling.surface_points`` even samples on the faces carry their face's outward normal; samples along
    sharp edges (dihedral angle over 30 degrees, every ``edge_spacing`` up to ``edge_cap`` of them) and the
    hull's vertices (up to ``hull_cap``) carry a zero normal, marking a feature whose contact normal is the
    touching finger's. Face samples share the mesh area; a feature sample weighs as much as a face sample.
    """
    count = sampling.surface_points
    points, faces = trimesh.sample.sample_surface_even(mesh, count, seed=seed)
    if len(points) < count // 2:
        points, faces = trimesh.sample.sample_surface(mesh, count, seed=seed)
    normals = np.asarray(mesh.face_normals)[faces]
    features = [_sharp_edge_samples(mesh, sampling.edge_spacing, sampling.edge_cap)]
    hull_v = np.asarray(mesh.convex_hull.vertices)
    if len(hull_v) > sampling.hull_cap:
        hull_v = hull_v[np.random.default_rng(seed + 1).choice(len(hull_v), sampling.hull_cap, replace=False)]
    features.append(hull_v)
    feature = np.concatenate(features)
    weight = np.full(len(points) + len(feature), mesh.area / max(1, len(points)) / 1e-4)
    return (
        np.concatenate([points, feature]),
        np.concatenate([normals, np.zeros_like(feature)]),
        weight,
    )


def _sharp_edge_samples(mesh: trimesh.Trimesh, spacing: float = EDGE_SAMPLE_SPACING,
                        cap: int = MAX_FEATURE_POINTS) -> np.ndarray:
    """Points along the mesh's sharp edges [m], shape [E, 3]: every ``spacing`` [m] evenly over their total
    length, at most ``cap`` of them (none for cap 0)."""
    if cap <= 0:
        return np.zeros((0, 3))
    try:
        angles = np.asarray(mesh.face_adjacency_angles)
        edges = np.asarray(mesh.face_adjacency_edges)[angles > SHARP_EDGE_ANGLE]
    except Exception:  # meshes trimesh cannot build adjacency for have no edge features
        return np.zeros((0, 3))
    if len(edges) == 0:
        return np.zeros((0, 3))
    a, b = mesh.vertices[edges[:, 0]], mesh.vertices[edges[:, 1]]
    length = np.linalg.norm(b - a, axis=1)
    total = float(length.sum())
    n = int(min(cap, max(1, total // spacing)))
    # n points at equal arc length over the concatenated edges, each at the middle of its interval.
    s = (np.arange(n) + 0.5) * total / n
    ends = np.cumsum(length)
    k = np.minimum(np.searchsorted(ends, s), len(edges) - 1)
    t = np.clip((s - (ends[k] - length[k])) / np.maximum(length[k], 1e-12), 0.0, 1.0)
    return a[k] + (b[k] - a[k]) * t[:, None]


def _stable_poses(mesh: trimesh.Trimesh, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Most probable resting rotations (about the centre of mass) and their renormalised probabilities."""
    try:
        transforms, probs = trimesh.poses.compute_stable_poses(mesh, center_mass=np.zeros(3))
    except Exception as exc:
        log.warning("%s: stable poses failed (%s); resting as given", name, exc)
        return np.eye(3)[None], np.ones(1)
    if len(transforms) == 0:
        return np.eye(3)[None], np.ones(1)
    order = np.argsort(-np.asarray(probs))[:MAX_POSES]
    rots = np.stack([transforms[i][:3, :3] for i in order])
    p = np.asarray(probs, dtype=np.float64)[order]
    p = p / p.sum() if p.sum() > 0 else np.full(len(p), 1.0 / len(p))
    return rots, p
