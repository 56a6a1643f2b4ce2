"""A user's own parts: a folder of meshes at true scale, with the part's mass or density.

The research protocol (docs/protocol.md, "Objects") rescales every mesh so that it fits the gripper and
gives it a density mass clamped to [0.05, 0.5] kg. For a real part that is wrong: a user who brings a
60 mm bracket wants fingers for a 60 mm bracket. With ``units`` 'mm' or 'm' the mesh coordinates are
taken in those units and nothing is rescaled; the mass is the one given, or the density's, unclamped.
A part that cannot fit between the open fingers in any resting pose is refused before any simulation.

A folder of fewer than ``SMALL_FOLDER`` parts has no held-out part under the every-fifth split
(``i % 5 == 4``); a design run then trains and judges on the same parts, with new poses (new seeds).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..config import TrialConfig
from ..gripper.design import OPEN_GAP
from .datasets import BENCH, BUILTIN, ObjectSet, load_dataset, prepare_files
from .mesh import DEFAULT_SAMPLING, MESH_SUFFIXES, ContactSampling, ObjectError, PreparedObject

log = logging.getLogger(__name__)

NORMALISED = "normalised"
"""The research normalisation of docs/protocol.md (each mesh rescaled to fit the gripper)."""
UNITS: dict[str, float] = {"mm": 1e-3, "m": 1.0}
"""Metres per mesh unit at true scale."""
UNIT_CHOICES = (NORMALISED, *UNITS)

TRUE_SCALE_MASS_RANGE = (1e-4, 100.0)
"""Mass bounds [kg] of a part given at true scale or with its own mass: the bounds ``TrialConfig`` accepts,
so that a real part keeps its real mass instead of the protocol's [0.05, 0.5] kg clamp."""
PROTOCOL_DENSITY = 500.0
"""Density [kg/m^3] of docs/protocol.md, used where the user gives neither a mass nor a density."""
PROTOCOL_MASS_RANGE = (0.05, 0.5)
"""The protocol's clamp on density masses [kg] of normalised objects."""

SMALL_FOLDER = 5
"""A folder of fewer parts than this has no held-out part under the every-fifth split."""
HELD_OUT_TEST_OBJECTS = "test objects (every fifth object), new poses"
HELD_OUT_SAME_PARTS = "new poses of the same parts"
"""What a design run's held-out trials are (``summary.json`` "held_out")."""

FIT_YAWS = 72
"""Yaw angles (every 5 degrees) over which a resting pose's narrowest width is sought."""


def check_part_options(units: str, mass: float | None, density: float | None, dataset: str | None = None) -> None:
    """Refuse bad values of the part options (``units``, ``mass`` [kg], ``density`` [kg/m^3]), naming the field."""
    if units not in UNIT_CHOICES:
        raise ValueError(f"units must be one of {list(UNIT_CHOICES)}, got {units!r}")
    if units != NORMALISED and dataset is not None and not Path(dataset).is_dir():
        what = "a built-in dataset" if dataset in BUILTIN or dataset == BENCH else "not a folder"
        raise ValueError(f"units = {units!r} applies to a folder of meshes (--objects DIR), but {dataset!r} is "
                         f"{what}; built-in datasets are always normalised")
    if mass is not None and density is not None:
        raise ValueError(f"give the parts' mass or their density, not both (mass = {mass!r}, density = {density!r})")
    lo, hi = TRUE_SCALE_MASS_RANGE
    if mass is not None and not (_finite(mass) and lo <= mass <= hi):
        raise ValueError(f"mass must be a part mass in [{lo}, {hi}] kg, got {mass!r}")
    if density is not None and not (_finite(density) and 1.0 <= density <= 20000.0):
        raise ValueError(f"density must be in [1, 20000] kg/m^3, got {density!r}")


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def mass_bounds(units: str, mass: float | None) -> tuple[float, float]:
    """The (mass_min, mass_max) [kg] a run's trials clamp object masses to: the protocol's for normalised
    objects with a density mass, none to speak of for true-scale parts or a given mass."""
    if units != NORMALISED or mass is not None:
        return TRUE_SCALE_MASS_RANGE
    return PROTOCOL_MASS_RANGE


def load_objects(
    dataset: str,
    *,
    units: str = NORMALISED,
    mass: float | None = None,
    density: float | None = None,
    count: int | None = None,
    seed: int = 0,
    sampling: ContactSampling = DEFAULT_SAMPLING,
    workers: int = 1,
) -> ObjectSet:
    """A run's objects: a built-in dataset or a folder, normalised (the protocol) or at true scale.

    units: 'normalised', or 'mm' / 'm' for a folder whose mesh coordinates are in those units.
    mass: every part's mass [kg] (None: from ``density``). density: [kg/m^3] (None: 500).
    count: only the first ``count`` objects (built-in datasets). workers: processes that prepare a
    folder's meshes.
    """
    check_part_options(units, mass, density, dataset)
    rho = PROTOCOL_DENSITY if density is None else float(density)
    if units == NORMALISED:
        mass_range = (float(mass), float(mass)) if mass is not None else PROTOCOL_MASS_RANGE
        return load_dataset(dataset, seed=seed, count=count, sampling=sampling, density=rho,
                            mass_range=mass_range, workers=workers)
    return load_parts(Path(dataset), units=units, mass=mass, density=rho, seed=seed,
                      sampling=sampling, workers=workers)


def load_parts(
    path: Path, *, units: str, mass: float | None = None, density: float = PROTOCOL_DENSITY, seed: int = 0,
    sampling: ContactSampling = DEFAULT_SAMPLING, fit_clearance: float = TrialConfig.fit_clearance, workers: int = 1,
) -> ObjectSet:
    """Every mesh file in folder ``path`` at true scale (sorted by name; broken files skipped with a warning).

    Mesh coordinates are in ``units`` ('mm' or 'm'). Each part's mass is ``mass`` [kg] or ``density``
    [kg/m^3] times its volume, unclamped. A part that fits between the open fingers in none of its
    resting poses raises ValueError naming the file and its size. Fewer than ``SMALL_FOLDER`` parts are
    all training parts (``split_for``). ``workers``: processes that prepare the meshes (``prepare_files``).
    """
    if units not in UNITS:
        raise ValueError(f"units must be one of {list(UNITS)} for true-scale parts, got {units!r}")
    path = Path(path)
    files = sorted(p for p in path.iterdir() if p.suffix.lower() in MESH_SUFFIXES)
    if not files:
        raise ValueError(f"{path}: folder holds no mesh files (expected {', '.join(MESH_SUFFIXES)})")
    # Unclamped here: a density mass outside what the trials accept is refused below, not silently clipped.
    mass_range = (float(mass), float(mass)) if mass is not None else (0.0, math.inf)
    lo, hi = TRUE_SCALE_MASS_RANGE
    objects = []
    for f, obj in zip(files, prepare_files(files, UNITS[units], seed, workers, density=density,
                                           mass_range=mass_range, sampling=sampling)):
        if isinstance(obj, ObjectError):
            log.warning("skipping %s", obj)
            continue
        check_fits(obj, f, units, fit_clearance)
        if not lo <= obj.mass <= hi:
            raise ValueError(f"{f}: at density {density:g} kg/m^3 the part weighs {obj.mass:.4g} kg, outside "
                             f"[{lo}, {hi}] kg; check --units and --density, or give the part's --mass")
        objects.append(obj)
    if not objects:
        raise ValueError(f"{path}: none of the {len(files)} mesh files could be used")
    return ObjectSet(path.name, objects, split_for(len(objects)))


def split_for(count: int) -> np.ndarray:
    """The split of ``count`` objects: every fifth object is a test object (``i % 5 == 4``), so fewer
    than ``SMALL_FOLDER`` are all 'train' and a run judges them on new poses."""
    return np.array(["test" if i % 5 == 4 else "train" for i in range(count)])


def held_out_kind(train: ObjectSet, test: ObjectSet) -> str:
    """What a run's held-out trials are: other objects, or (a small folder) new poses of the same ones."""
    same = [o.name for o in test.objects] == [o.name for o in train.objects]
    return HELD_OUT_SAME_PARTS if same else HELD_OUT_TEST_OBJECTS


def narrowest_width(obj: PreparedObject) -> float:
    """The narrowest width [m] of ``obj`` along the closing axis in the finger band, over its resting
    poses and yaw: the width the trial placement judges the fit by (``sim.scenario``)."""
    from ..sim.scenario import _fit_cloud, _pose_geometry  # the placement's own geometry, not a copy

    cloud = _fit_cloud(obj)
    best = math.inf
    for pose in obj.poses:
        for yaw in np.linspace(0.0, np.pi, FIT_YAWS // 2, endpoint=False):  # width(yaw + pi) = width(yaw)
            R = Rotation.from_euler("z", yaw).as_matrix() @ pose
            best = min(best, _pose_geometry(cloud, R)[2])
    return best


def check_fits(obj: PreparedObject, source: str | Path, units: str = "m",
               fit_clearance: float = TrialConfig.fit_clearance) -> float:
    """Refuse a part whose narrowest resting-pose width exceeds the open gap minus ``fit_clearance`` [m];
    returns that width [m]."""
    width = narrowest_width(obj)
    limit = OPEN_GAP - fit_clearance
    if width > limit:
        ext = np.sort(obj.vertices.max(0) - obj.vertices.min(0))[::-1] * 1000.0
        raise ValueError(
            f"{source}: the part does not fit the gripper: its narrowest width across the fingers in any "
            f"resting pose is {width * 1000:.1f} mm (size {ext[0]:.1f} x {ext[1]:.1f} x {ext[2]:.1f} mm, read "
            f"in {units}), more than the {limit * 1000:.0f} mm that the {OPEN_GAP * 1000:.0f} mm opening leaves "
            f"after {fit_clearance * 1000:.0f} mm clearance. Check --units (a part drawn in mm read as m is "
            f"1000 times too large), or leave the part out."
        )
    return width


__all__ = ["HELD_OUT_SAME_PARTS", "NORMALISED", "UNITS", "UNIT_CHOICES", "check_fits", "check_part_options",
           "held_out_kind", "load_objects", "load_parts", "mass_bounds", "narrowest_width", "split_for"]
