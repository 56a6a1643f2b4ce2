"""Built-in object datasets, generated deterministically from seeds, plus user folders of meshes.

Every built-in family has ``DATASET_SIZE`` objects; object i belongs to the test split when
``i % 5 == 4`` (a fixed 80/20 split). A family can be extended up to ``MAX_COUNT`` objects with
``count``: object i depends only on (family, i, seed), so the first 100 stay the same. Prepared datasets are cached as ``.npz`` under the cache folder
(``$WGRIPPER_CACHE`` or ``~/.cache/wgripper``) keyed by generator version, protocol version, seed and
point count, so a second run loads in a fraction of a second.
"""

from __future__ import annotations

import hashlib
import logging
import os
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import trimesh
from manifold3d import CrossSection, Manifold, OpType

from ..config import PROTOCOL_VERSION
from ..util import atomic_write_bytes
from .mesh import (
    DEFAULT_SAMPLING,
    MESH_SUFFIXES,
    ContactSampling,
    ObjectError,
    PreparedObject,
    load_mesh,
    prepare,
    repair_mesh,
)

log = logging.getLogger(__name__)

GENERATOR_VERSION = 1
DATASET_SIZE = 100
MAX_COUNT = 1000
BUILTIN = ("boxes", "xboxes", "bottles", "fruits", "mugs", "chairs", "adversarial")
BENCH = "bench"


@dataclass
class ObjectSet:
    """A list of prepared objects with their split."""

    name: str
    objects: list[PreparedObject]
    split: np.ndarray
    """'train' or 'test' per object, shape [object_count], str."""

    def subset(self, split: str) -> ObjectSet:
        """Only the objects of one split ('train', 'test' or 'all')."""
        if split == "all":
            return self
        if split not in ("train", "test"):
            raise ValueError(f"split must be 'train', 'test' or 'all', got {split!r}")
        keep = [i for i, s in enumerate(self.split) if s == split]
        return ObjectSet(f"{self.name}:{split}", [self.objects[i] for i in keep], self.split[keep])

    def __len__(self) -> int:
        return len(self.objects)


def cache_dir() -> Path:
    """Where prepared datasets are cached."""
    return Path(os.environ.get("WGRIPPER_CACHE", Path.home() / ".cache" / "wgripper"))


# ----------------------------------------------------------------------------------------------------------
# Generators: each returns (trimesh mesh, pose_mode) for object i from its own RNG.


def _to_trimesh(m: Manifold) -> trimesh.Trimesh:
    mesh = m.to_mesh()
    return trimesh.Trimesh(np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts), process=True)


def _box(rng: np.random.Generator) -> tuple[trimesh.Trimesh, str]:
    # Standing upright: height is the largest extent.
    w, d = rng.uniform(0.5, 1.0, 2)
    h = rng.uniform(1.2, 2.5)
    return trimesh.creation.box((w, d, h)), "as_given"


def _xbox(rng: np.random.Generator) -> tuple[trimesh.Trimesh, str]:
    # Console-like: flat, lying on its largest face, with rounded-off (chamfered) edges.
    h = 1.0
    w = rng.uniform(2.0, 3.2)
    d = rng.uniform(1.1, 1.5)
    c = rng.uniform(0.05, 0.2)
    corners = [
        (sx * x, sy * y, sz * h / 2)
        for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)
        for x, y in ((w / 2 - c, d / 2), (w / 2, d / 2 - c))
    ]
    return _to_trimesh(Manifold.hull_points(corners)), "as_given"


def _revolve(profile: np.ndarray, sections: int = 32) -> trimesh.Trimesh:
    """Solid of revolution of a (radius, z) profile that starts and ends on the axis."""
    return trimesh.creation.revolve(profile, sections=sections)


def _bottle(rng: np.random.Generator) -> tuple[trimesh.Trimesh, str]:
    R = rng.uniform(0.3, 0.5)
    H = rng.uniform(1.6, 2.6)
    neck_r = R * rng.uniform(0.25, 0.45)
    shoulder = H * rng.uniform(0.55, 0.75)
    neck_h = H * rng.uniform(0.12, 0.22)
    prof = [(0.0, 0.0), (R * 0.92, 0.0), (R, 0.05), (R, shoulder)]
    for t in np.linspace(0, 1, 6)[1:]:
        r = R + (neck_r - R) * (0.5 - 0.5 * np.cos(np.pi * t))
        prof.append((r, shoulder + t * (H - neck_h - shoulder)))
    prof += [(neck_r, H), (neck_r * 1.15, H + 0.02), (0.0, H + 0.02)]
    return _revolve(np.array(prof)), "stable"


def _fruit(rng: np.random.Generator, kind: int) -> tuple[trimesh.Trimesh, str]:
    if kind == 0:  # apple: round with dimples at both poles
        z = np.linspace(-1, 1, 24)
        r = np.sqrt(np.clip(1 - z**2, 0, 1)) * (1 + 0.08 * z) * rng.uniform(0.95, 1.1)
        r *= 1 - 0.25 * np.exp(-((np.abs(z) - 1) ** 2) / 0.02)
        prof = np.stack([r, z * rng.uniform(0.85, 0.95)], 1)
        prof[0, 0] = prof[-1, 0] = 0.0
        prof[0, 1] += 0.12
        prof[-1, 1] -= 0.12
        return _revolve(prof), "stable"
    if kind == 1:  # orange: a slightly oblate, bumpy sphere
        m = trimesh.creation.icosphere(subdivisions=3)
        v = m.vertices * np.array([1.0, 1.0, rng.uniform(0.85, 0.97)])
        v *= 1 + 0.02 * rng.standard_normal((len(v), 1))
        return trimesh.Trimesh(v, m.faces), "stable"
    if kind == 2:  # pear: a large lower bulb and a small upper one
        z = np.linspace(0, 1, 28)
        big, small = rng.uniform(0.45, 0.55), rng.uniform(0.22, 0.3)
        r = np.maximum(big * np.sqrt(np.clip(1 - ((z - 0.3) / 0.3) ** 2, 0, 1)),
                       small * np.sqrt(np.clip(1 - ((z - 0.72) / 0.28) ** 2, 0, 1)))
        r = np.convolve(np.pad(r, 2, mode="edge"), np.ones(5) / 5, mode="valid")
        prof = np.stack([r, z * rng.uniform(1.6, 2.0)], 1)
        prof[0, 0] = prof[-1, 0] = 0.0
        return _revolve(prof), "stable"
    # banana: a tapered tube swept along an arc
    n_along, n_round = 24, 12
    arc = rng.uniform(0.9, 1.4)
    length = rng.uniform(3.5, 4.5)
    radius = length / arc
    s = np.linspace(-arc / 2, arc / 2, n_along)
    centre = np.stack([radius * np.sin(s), np.zeros_like(s), radius * (1 - np.cos(s))], 1)
    tangent = np.stack([np.cos(s), np.zeros_like(s), np.sin(s)], 1)
    normal = np.stack([-np.sin(s), np.zeros_like(s), np.cos(s)], 1)
    binormal = np.cross(tangent, normal)
    tube_r = 0.5 * (1 - (2 * s / arc) ** 4) ** 0.5 + 0.06
    a = np.linspace(0, 2 * np.pi, n_round, endpoint=False)
    ring = (np.cos(a)[None, :, None] * normal[:, None] + np.sin(a)[None, :, None] * binormal[:, None])
    verts = (centre[:, None] + tube_r[:, None, None] * ring).reshape(-1, 3)
    return _tube_mesh(verts, n_along, n_round), "stable"


def _tube_mesh(verts: np.ndarray, n_along: int, n_round: int) -> trimesh.Trimesh:
    faces = []
    for i in range(n_along - 1):
        for j in range(n_round):
            a, b = i * n_round + j, i * n_round + (j + 1) % n_round
            c, d = a + n_round, b + n_round
            faces += [(a, c, b), (b, c, d)]
    caps = [verts[:n_round].mean(0), verts[-n_round:].mean(0)]
    v = np.concatenate([verts, caps])
    s0, s1 = len(verts), len(verts) + 1
    for j in range(n_round):
        faces.append((s0, j, (j + 1) % n_round))
        last = (n_along - 1) * n_round
        faces.append((s1, last + (j + 1) % n_round, last + j))
    m = trimesh.Trimesh(v, np.array(faces), process=True)
    trimesh.repair.fix_normals(m)
    return m


def _fruits(rng: np.random.Generator, i: int) -> tuple[trimesh.Trimesh, str]:
    return _fruit(rng, i % 4)


def _mug(rng: np.random.Generator) -> tuple[trimesh.Trimesh, str]:
    R = rng.uniform(0.4, 0.55)
    H = rng.uniform(0.9, 1.4)
    wall = rng.uniform(0.05, 0.09)
    body = Manifold.cylinder(H, R, R, 48) - Manifold.cylinder(H, R - wall, R - wall, 48).translate((0, 0, wall))
    hr = rng.uniform(0.25, 0.35) * H
    handle = Manifold.revolve(_circle_section(hr, 0.05), 32).rotate((90, 0, 0)).translate((R, 0, H / 2))
    handle = handle - Manifold.cylinder(H, R - wall / 2, R - wall / 2, 48)
    return _to_trimesh(body + handle), "stable"


def _circle_section(radius: float, thickness: float) -> CrossSection:
    return CrossSection.circle(thickness, 16).translate((radius, 0))


def _chair(rng: np.random.Generator) -> tuple[trimesh.Trimesh, str]:
    s = rng.uniform(0.9, 1.1)
    leg_h = rng.uniform(0.8, 1.1)
    leg_t = rng.uniform(0.08, 0.14)
    seat_t = rng.uniform(0.08, 0.14)
    back_h = rng.uniform(0.7, 1.2)
    parts = [Manifold.cube((s, s, seat_t)).translate((0, 0, leg_h))]
    for x in (0, s - leg_t):
        for y in (0, s - leg_t):
            parts.append(Manifold.cube((leg_t, leg_t, leg_h + 0.01)).translate((x, y, 0)))
    parts.append(Manifold.cube((s, seat_t, back_h)).translate((0, s - seat_t, leg_h)))
    return _to_trimesh(Manifold.batch_boolean(parts, OpType.Add)), "stable"


def _adversarial(rng: np.random.Generator) -> tuple[trimesh.Trimesh, str]:
    # Irregular: a random polytope with spikes, minus random spheres (concavities and sharp rims).
    pts = rng.standard_normal((rng.integers(8, 16), 3)) * rng.uniform(0.6, 1.2, 3)
    spikes = rng.standard_normal((3, 3))
    spikes = spikes / np.linalg.norm(spikes, axis=1, keepdims=True) * rng.uniform(1.4, 2.0, (3, 1))
    m = Manifold.hull_points(np.concatenate([pts, spikes]).tolist())
    for _ in range(rng.integers(2, 5)):
        c = rng.standard_normal(3)
        c = c / np.linalg.norm(c) * rng.uniform(0.9, 1.4)
        m = m - Manifold.sphere(rng.uniform(0.35, 0.7), 24).translate(tuple(c))
    mesh = _to_trimesh(m)
    if mesh.is_empty or len(mesh.faces) < 4:
        mesh = _to_trimesh(Manifold.hull_points(pts.tolist()))
    parts = mesh.split(only_watertight=False)
    if len(parts) > 1:
        mesh = max(parts, key=lambda p: p.volume)
    return mesh, "stable"


_GENERATORS: dict[str, Callable[[np.random.Generator, int], tuple[trimesh.Trimesh, str]]] = {
    "boxes": lambda rng, i: _box(rng),
    "xboxes": lambda rng, i: _xbox(rng),
    "bottles": lambda rng, i: _bottle(rng),
    "fruits": _fruits,
    "mugs": lambda rng, i: _mug(rng),
    "chairs": lambda rng, i: _chair(rng),
    "adversarial": lambda rng, i: _adversarial(rng),
}


def object_seed(dataset: str, index: int, seed: int) -> int:
    """The stable seed of one object: independent of Python's hash randomisation."""
    digest = hashlib.sha256(f"{dataset}/{index}/{seed}".encode()).digest()
    return int.from_bytes(digest[:4], "little")


def generate_mesh(dataset: str, index: int, seed: int = 0) -> tuple[trimesh.Trimesh, str]:
    """The raw mesh of object ``index`` of a built-in family, and its pose mode."""
    rng = np.random.default_rng(object_seed(dataset, index, seed))
    mesh, mode = _GENERATORS[dataset](rng, index)
    return repair_mesh(mesh, f"{dataset}/{index}"), mode


# ----------------------------------------------------------------------------------------------------------
# Loading with a cache.


def load_dataset(
    name: str,
    *,
    seed: int = 0,
    count: int | None = None,
    sampling: ContactSampling = DEFAULT_SAMPLING,
    density: float = 500.0,
    mass_range: tuple[float, float] = (0.05, 0.5),
    workers: int = 1,
) -> ObjectSet:
    """A built-in dataset (``BUILTIN`` or 'bench') or a folder of meshes, prepared and cached (a folder is
    prepared anew each time, over ``workers`` processes).

    count: the first ``count`` objects (fewer for quick runs and tests, up to ``MAX_COUNT`` for more data);
        the split stays i % 5 == 4.
    """
    if name == BENCH:
        return bench_objects(sampling)
    path = Path(name)
    if name not in BUILTIN:
        if path.is_dir():
            return load_folder(path, seed=seed, sampling=sampling, density=density,
                               mass_range=mass_range, workers=workers)
        raise ValueError(
            f"unknown dataset {name!r}: expected one of {list(BUILTIN) + [BENCH]} or a folder of meshes"
        )
    n = DATASET_SIZE if count is None else int(count)
    if not 1 <= n <= MAX_COUNT:
        raise ValueError(f"count must be in [1, {MAX_COUNT}], got {count!r}")
    key = f"{name}-g{GENERATOR_VERSION}-p{PROTOCOL_VERSION}-s{seed}-{sampling.key()}-d{density:g}-m{mass_range[0]:g}_{mass_range[1]:g}"
    file = cache_dir() / "objects" / f"{key}.npz"
    objects: list[PreparedObject] = _read_cache(file) if file.is_file() else []
    if len(objects) < n:
        from tqdm import tqdm

        start = len(objects)
        for i in tqdm(range(start, n), desc=f"preparing {name}", leave=False, disable=None):
            mesh, mode = generate_mesh(name, i, seed)
            objects.append(
                prepare(
                    mesh, f"{name}/{i:03d}", object_seed(name, i, seed), pose_mode=mode,
                    sampling=sampling, density=density, mass_range=mass_range,
                )
            )
        _write_cache(file, objects)
    objects = objects[:n]
    split = np.array(["test" if i % 5 == 4 else "train" for i in range(n)])
    return ObjectSet(name, objects, split)


BENCH_HULL = "bench_hull.obj"
"""The convex hull of the `bench` preset, shipped as package data (``assets/``, installed as ``wgripper.assets``)."""


def _load_asset_mesh(name: str) -> trimesh.Trimesh:
    """A mesh shipped in ``assets/`` (``wgripper.assets``), read through importlib.resources (works from a wheel)."""
    with resources.as_file(resources.files("wgripper.assets") / name) as path:
        return load_mesh(path)


def bench_objects(sampling: ContactSampling = DEFAULT_SAMPLING) -> ObjectSet:
    """The four `bench` objects of docs/protocol.md, not rescaled: cube, upright cylinder, sphere, shipped hull."""
    meshes = [
        ("bench/cube", trimesh.creation.box((0.05, 0.05, 0.05)), "as_given"),
        ("bench/cylinder", trimesh.creation.cylinder(radius=0.025, height=0.08, sections=48), "as_given"),
        ("bench/sphere", trimesh.creation.icosphere(subdivisions=3, radius=0.03), "as_given"),
        ("bench/hull", _load_asset_mesh(BENCH_HULL), "most_stable"),
    ]
    objects = [
        prepare(m, name, 1000 + i, normalise=False, pose_mode=mode, sampling=sampling)
        for i, (name, m, mode) in enumerate(meshes)
    ]
    return ObjectSet(BENCH, objects, np.array(["train"] * 4))


PARALLEL_FROM = 32
"""Folders of at least this many mesh files are prepared over worker processes (``prepare_files``): most
of an object's preparation is trimesh's stable-pose search, about 0.05 s a mesh, so a folder of 500 took
17-20 s on one core."""


def _prepare_file(f: Path, scale: float | None, seed: int, kwargs: dict) -> PreparedObject | ObjectError:
    try:
        mesh = load_mesh(f)
        if scale is not None:
            mesh.apply_scale(scale)
        return prepare(mesh, f.stem, object_seed(f.name, 0, seed), normalise=scale is None, **kwargs)
    except ObjectError as exc:
        return exc


def prepare_files(files: list[Path], scale: float | None, seed: int, workers: int = 1,
                  **kwargs) -> list[PreparedObject | ObjectError]:
    """Each mesh file loaded and prepared (``mesh.prepare``), in order: normalised to the protocol's sizes
    (``scale`` None) or scaled by ``scale`` and kept at that size. A file that cannot be used gives its
    ObjectError in its place. With ``workers`` > 1 and at least ``PARALLEL_FROM`` files the files are
    spread over that many spawned processes; every object's seed comes from its file name, so the objects
    are the same either way."""
    from functools import partial

    from tqdm import tqdm

    work = partial(_prepare_file, scale=scale, seed=seed, kwargs=kwargs)
    bar = dict(total=len(files), desc=f"preparing {files[0].parent.name}" if files else "preparing",
               leave=False, disable=None)
    import multiprocessing as mp

    # A daemonic process (a pool's worker) may not start processes of its own: it prepares them itself.
    if workers <= 1 or len(files) < PARALLEL_FROM or mp.current_process().daemon:
        return [work(f) for f in tqdm(files, **bar)]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        return list(tqdm(pool.map(work, files, chunksize=8), **bar))


def load_folder(
    path: Path, *, seed: int = 0, sampling: ContactSampling = DEFAULT_SAMPLING, density: float = 500.0,
    mass_range: tuple[float, float] = (0.05, 0.5), workers: int = 1,
) -> ObjectSet:
    """Every mesh file in ``path`` (sorted by name); broken files are skipped with a warning. ``workers``:
    processes that prepare the meshes (``prepare_files``)."""
    files = sorted(p for p in path.iterdir() if p.suffix.lower() in MESH_SUFFIXES)
    if not files:
        raise ValueError(f"{path}: folder holds no mesh files (expected {', '.join(MESH_SUFFIXES)})")
    objects = []
    for f, obj in zip(files, prepare_files(files, None, seed, workers, sampling=sampling,
                                           density=density, mass_range=mass_range)):
        if isinstance(obj, ObjectError):
            log.warning("skipping %s", obj)
        else:
            objects.append(obj)
    if not objects:
        raise ValueError(f"{path}: none of the {len(files)} mesh files could be used")
    split = np.array(["test" if i % 5 == 4 else "train" for i in range(len(objects))])
    return ObjectSet(path.name, objects, split)


_FIELDS = ("vertices", "faces", "inertia_per_mass", "points", "point_weight", "point_normal", "poses", "pose_prob")


def _write_cache(file: Path, objects: list[PreparedObject]) -> None:
    import io

    arrays: dict[str, np.ndarray] = {
        "names": np.array([o.name for o in objects]),
        "mass": np.array([o.mass for o in objects]),
        "watertight": np.array([o.watertight for o in objects]),
    }
    for f in _FIELDS:
        parts = [getattr(o, f) for o in objects]
        arrays[f"{f}_len"] = np.array([len(p) for p in parts])
        arrays[f] = np.concatenate([np.asarray(p).reshape(len(p), -1) for p in parts])
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    atomic_write_bytes(file, buf.getvalue())


def _read_cache(file: Path) -> list[PreparedObject]:
    try:
        data = np.load(file, allow_pickle=False)
        names = data["names"]
        split: dict[str, list[np.ndarray]] = {}
        for f in _FIELDS:
            ends = np.cumsum(data[f"{f}_len"])
            split[f] = np.split(data[f], ends[:-1])
        shapes = {"inertia_per_mass": (3, 3), "poses": (-1, 3, 3), "pose_prob": (-1,), "point_weight": (-1,)}
        objects = []
        for i, name in enumerate(names):
            vals = {f: split[f][i] for f in _FIELDS}
            for f, shape in shapes.items():
                vals[f] = vals[f].reshape(shape)
            objects.append(PreparedObject(
                name=str(name), mass=float(data["mass"][i]), watertight=bool(data["watertight"][i]), **vals,
            ))
        return objects
    except Exception as exc:  # a corrupt cache is rebuilt, never trusted
        log.warning("object cache %s unreadable (%s); rebuilding", file, exc)
        return []


__all__ = ["BUILTIN", "ObjectError", "ObjectSet", "PreparedObject", "bench_objects", "load_dataset"]
