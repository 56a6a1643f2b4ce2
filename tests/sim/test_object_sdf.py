"""Each object's distance grid (``wgripper.sim.geometry.object_sdf``): its values against a box's exact signed
distance, the banded fine build against querying every node, and the disk cache."""

import numpy as np
import pytest
import trimesh

import wgripper.sim.geometry as geometry
from wgripper.objects.mesh import prepare

SIZE = np.array([0.06, 0.04, 0.10])


def _box(name="sdf-box"):
    return prepare(trimesh.creation.box(SIZE), name, 0, normalise=False, pose_mode="as_given")


def _box_distance(p: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """The exact signed distance [m] of points [N, 3] to the box of SIZE centred at ``centre``."""
    q = np.abs(p - centre) - SIZE / 2
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    return outside + np.minimum(q.max(1), 0.0)


def _nodes(origin, spacing, dims):
    i, j, k = np.meshgrid(*(np.arange(d) for d in dims), indexing="ij")
    return origin + spacing * np.stack([i, j, k], -1).reshape(-1, 3)


@pytest.fixture
def grid_settings(monkeypatch, tmp_path):
    """A fresh disk and memory cache; the test sets the grid constants through ``monkeypatch``."""
    monkeypatch.setenv("WGRIPPER_CACHE", str(tmp_path))
    monkeypatch.setattr(geometry, "_SDF_CACHE", {})
    return monkeypatch


@pytest.mark.parametrize("cells, spacing, band", [(40, (0.0015, 0.003), 0), (80, (0.00075, 0.0015), 2)])
def test_grid_is_the_signed_distance_near_the_surface(grid_settings, cells, spacing, band):
    """Within 5 mm of the surface (where contacts are resolved) every node holds the box's signed distance to
    0.01 mm, negative inside; farther out it stays within one coarse cell of it, clamped at the 2 cm band."""
    for name, value in (("SDF_CELLS", cells), ("SDF_SPACING", spacing), ("SDF_EXACT_BAND", band)):
        grid_settings.setattr(geometry, name, value)
    obj = _box()
    origin, h, dims, values = geometry.object_sdf(obj)
    assert h == pytest.approx(float(np.clip(SIZE.max() / cells, *spacing)))
    centre = (obj.vertices.min(0) + obj.vertices.max(0)) / 2
    exact = np.clip(_box_distance(_nodes(origin, h, dims), centre), -0.02, 0.02)
    near = np.abs(exact) < 0.005
    assert near.sum() > 1000
    np.testing.assert_allclose(values[near], exact[near], atol=1e-5)
    assert np.abs(values - exact).max() <= 2 * h * np.sqrt(3) + 1e-6


def test_banded_build_equals_querying_every_node_within_the_band(grid_settings):
    """The fine grid built from its coarse half (``SDF_EXACT_BAND`` 2) is the fully queried grid, node for
    node, wherever the surface is nearer than a coarse cell inside the band, and keeps every sign."""
    grid_settings.setattr(geometry, "SDF_CELLS", 80)
    grid_settings.setattr(geometry, "SDF_SPACING", (0.00075, 0.0015))
    obj = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    obj.vertices[:, 2] *= 1.6  # an ellipsoid: curved everywhere, no face aligned with the grid
    obj = prepare(obj, "sdf-ellipsoid", 0, normalise=False, pose_mode="as_given")
    grid_settings.setattr(geometry, "SDF_EXACT_BAND", 0)
    full = geometry.object_sdf(obj)
    grid_settings.setattr(geometry, "SDF_EXACT_BAND", 2)
    banded = geometry.object_sdf(obj)
    assert banded[1] == full[1] and np.array_equal(banded[2], full[2])
    h = full[1]
    inside_band = np.abs(full[3]) < (2 - 1) * 2 * h
    assert inside_band.sum() > 1000
    np.testing.assert_array_equal(banded[3][inside_band], full[3][inside_band])
    assert (np.sign(banded[3]) == np.sign(full[3])).all()
    assert not np.array_equal(banded[3], full[3])  # the far field did come from the coarse grid


def test_grid_is_cached_on_disk(grid_settings, tmp_path):
    """A second process (an empty memory cache) reads the grid back from disk, equal to the last bit; a
    damaged cache file is rebuilt, not trusted."""
    obj = _box("sdf-cached")
    first = geometry.object_sdf(obj)
    files = list((tmp_path / "sdf").glob("*.npz"))
    assert len(files) == 1
    grid_settings.setattr(geometry, "_SDF_CACHE", {})
    again = geometry.object_sdf(obj)
    np.testing.assert_array_equal(again[3], first[3])
    assert again[1] == first[1] and np.array_equal(again[0], first[0]) and np.array_equal(again[2], first[2])
    files[0].write_bytes(b"not an npz")
    grid_settings.setattr(geometry, "_SDF_CACHE", {})
    rebuilt = geometry.object_sdf(obj)
    np.testing.assert_array_equal(rebuilt[3], first[3])
    # Other grid settings are another grid, in another file.
    grid_settings.setattr(geometry, "SDF_CELLS", 60)
    geometry.object_sdf(obj)
    assert len(list((tmp_path / "sdf").glob("*.npz"))) == 2


def test_the_grid_follows_the_sim_settings(grid_settings):
    """``SimConfig.sdf_cells`` / ``sdf_spacing`` set the grid (no constant patched), each cached apart, and a
    wrong value is refused naming the field."""
    from wgripper.config import SimConfig

    obj = _box("sdf-settings-box")
    default = geometry.object_sdf(obj)
    fine = SimConfig(sdf_cells=160, sdf_spacing=(0.000375, 0.00075))
    origin, h, dims, values = geometry.object_sdf(obj, cells=fine.sdf_cells, spacing=fine.sdf_spacing)
    assert default[1] == pytest.approx(0.00125) and h == pytest.approx(0.000625)  # 0.10 m over 80 and 160 cells
    near = np.abs(values) < 0.002  # inside the band queried from the mesh (two coarse cells, 2.5 mm)
    np.testing.assert_allclose(values[near], _box_distance(_nodes(origin, h, dims), np.zeros(3))[near], atol=1e-5)
    from wgripper.objects.datasets import cache_dir

    assert len(list((cache_dir() / "sdf").glob("*.npz"))) == 2
    for bad in ({"sdf_cells": 4}, {"sdf_spacing": (0.002, 0.001)}, {"sdf_spacing": (0.0, 0.001)}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            SimConfig(**bad)
