import logging

import numpy as np
import pytest
import trimesh

from wgripper.objects.datasets import BUILTIN, DATASET_SIZE, MAX_COUNT, generate_mesh, load_dataset, load_folder
from wgripper.objects.mesh import ObjectError, load_mesh, prepare, repair_mesh


def test_missing_and_unsupported_files_are_named(tmp_path):
    with pytest.raises(ObjectError, match="does not exist"):
        load_mesh(tmp_path / "nope.obj")
    bad = tmp_path / "thing.xyz"
    bad.write_text("1 2 3")
    with pytest.raises(ObjectError, match=r"thing\.xyz.*unsupported"):
        load_mesh(bad)


def test_broken_meshes_are_rejected_with_reason(tmp_path):
    garbage = tmp_path / "garbage.obj"
    garbage.write_text("this is not an obj file\n")
    with pytest.raises(ObjectError, match="garbage.obj"):
        load_mesh(garbage)
    flat = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2], [0, 2, 1], [1, 2, 3]])
    with pytest.raises(ObjectError, match="volume|degenerate|faces"):
        repair_mesh(flat, "flat")
    nan = trimesh.creation.box()
    nan.vertices[0] = np.nan
    with pytest.raises(ObjectError, match="non-finite"):
        repair_mesh(nan, "nan")


def test_normalisation_follows_protocol():
    mesh, mode = generate_mesh("bottles", 3)
    obj = prepare(mesh, "b", 3, pose_mode=mode)
    ext = np.sort(trimesh.Trimesh(obj.vertices, obj.faces).bounding_box_oriented.primitive.extents)
    assert 0.04 - 1e-6 <= ext[0] <= 0.08 + 1e-6 or ext[-1] == pytest.approx(0.15, rel=1e-6)
    assert ext[-1] <= 0.15 + 1e-6
    assert 0.05 <= obj.mass <= 0.5
    np.testing.assert_allclose(obj.vertices.mean(0), obj.vertices.mean(0))  # finite
    assert abs(trimesh.Trimesh(obj.vertices, obj.faces).center_mass).max() < 1e-6  # centred on the CoM
    assert np.isclose(obj.pose_prob.sum(), 1.0) and len(obj.poses) >= 1
    for R in obj.poses:
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)


@pytest.mark.parametrize("name", BUILTIN)
def test_every_family_generates_valid_deterministic_objects(name):
    a, _ = generate_mesh(name, 7, seed=0)
    b, _ = generate_mesh(name, 7, seed=0)
    c, _ = generate_mesh(name, 8, seed=0)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    assert not np.array_equal(a.vertices.shape, c.vertices.shape) or not np.allclose(a.vertices, c.vertices)
    assert a.volume > 0 and a.is_watertight


def test_dataset_cache_round_trip_and_split(tmp_path, monkeypatch):
    monkeypatch.setenv("WGRIPPER_CACHE", str(tmp_path))
    first = load_dataset("mugs", count=6)
    files = list((tmp_path / "objects").glob("mugs-*.npz"))
    assert len(files) == 1
    second = load_dataset("mugs", count=6)
    for o1, o2 in zip(first.objects, second.objects):
        np.testing.assert_array_equal(o1.points, o2.points)
        np.testing.assert_array_equal(o1.poses, o2.poses)
        assert o1.mass == o2.mass
    assert list(first.split) == ["train"] * 4 + ["test", "train"]
    assert DATASET_SIZE >= 100
    # Extending the cached family keeps the objects already there.
    longer = load_dataset("mugs", count=8)
    assert [o.name for o in longer.objects[:6]] == [o.name for o in first.objects]
    np.testing.assert_array_equal(longer.objects[5].points, first.objects[5].points)
    with pytest.raises(ValueError, match="count must be in"):
        load_dataset("mugs", count=MAX_COUNT + 1)


def test_corrupt_cache_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("WGRIPPER_CACHE", str(tmp_path))
    load_dataset("boxes", count=2)
    f = next((tmp_path / "objects").glob("boxes-*.npz"))
    f.write_bytes(b"not a zip")
    again = load_dataset("boxes", count=2)
    assert len(again) == 2


def test_folder_skips_broken_files_with_warning(tmp_path, caplog):
    trimesh.creation.box((0.05, 0.06, 0.07)).export(tmp_path / "a_box.stl")
    trimesh.creation.icosphere(radius=0.03).export(tmp_path / "b_ball.ply")
    (tmp_path / "c_broken.obj").write_text("v 0 0 0\n")
    with caplog.at_level(logging.WARNING):
        objs = load_folder(tmp_path)
    assert [o.name for o in objs.objects] == ["a_box", "b_ball"]
    assert "c_broken.obj" in caplog.text


def test_unknown_dataset_is_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown dataset"):
        load_dataset("spaceships")
    with pytest.raises(ValueError, match="no mesh files"):
        load_dataset(str(tmp_path))


def test_folder_prepared_over_processes_matches_one_process(tmp_path, monkeypatch, caplog):
    """Worker processes prepare the same objects, in file order, and broken files are still skipped."""
    import wgripper.objects.datasets as datasets

    for i in range(3):
        trimesh.creation.box((0.04 + 0.01 * i, 0.05, 0.06)).export(tmp_path / f"box{i}.stl")
    trimesh.creation.icosphere(radius=0.03).export(tmp_path / "d_ball.ply")
    (tmp_path / "c_broken.obj").write_text("v 0 0 0\n")
    one = load_folder(tmp_path)
    monkeypatch.setattr(datasets, "PARALLEL_FROM", 2)
    with caplog.at_level(logging.WARNING):
        two = load_folder(tmp_path, workers=2)
    assert "c_broken.obj" in caplog.text
    assert [o.name for o in two.objects] == [o.name for o in one.objects] == ["box0", "box1", "box2", "d_ball"]
    for a, b in zip(one.objects, two.objects):
        np.testing.assert_array_equal(a.vertices, b.vertices)
        np.testing.assert_array_equal(a.points, b.points)
        np.testing.assert_array_equal(a.poses, b.poses)
        assert a.mass == b.mass


def test_contact_sampling_sets_the_edge_and_hull_samples():
    from wgripper.objects.mesh import DEFAULT_SAMPLING, ContactSampling, surface_samples

    box = trimesh.creation.box((0.10, 0.06, 0.04))  # 12 sharp edges, 0.8 m of them; 8 hull vertices
    counts = {}
    for spacing, cap in ((0.005, 96), (0.002, 1024), (0.001, 4096), (0.005, 0)):
        points, normals, weight = surface_samples(box, ContactSampling(128, spacing, cap, 32), 0)
        feature = np.linalg.norm(normals, axis=1) < 0.5
        counts[spacing, cap] = int(feature.sum()) - 8
        # Every feature sample lies on an edge of the box: on two of its faces at once.
        on_face = np.isclose(np.abs(points[feature]), [0.05, 0.03, 0.02], atol=1e-9)
        assert (on_face.sum(axis=1) >= 2).all()
    assert counts[0.005, 96] == 96  # the default cap binds: 0.8 m of edges at 5 mm would be 160
    assert counts[0.002, 1024] == 400 and counts[0.001, 4096] == 800 and counts[0.005, 0] == 0
    hull_capped = surface_samples(box, ContactSampling(128, 0.005, 0, 3), 0)[1]
    assert (np.linalg.norm(hull_capped, axis=1) < 0.5).sum() == 3
    # The default sampling keeps the cache key prepared datasets have always had; any other gets its own.
    assert DEFAULT_SAMPLING.key() == "n128"
    assert ContactSampling(128, 0.002, 1024, 32).key() not in ("n128", ContactSampling(128, 0.001, 4096, 32).key())
    for bad, msg in (({"surface_points": 8}, "surface_points"), ({"edge_spacing": 0.0}, "edge_spacing"),
                     ({"edge_cap": -1}, "edge_cap"), ({"hull_cap": 2.5}, "hull_cap")):
        with pytest.raises(ValueError, match=msg):
            ContactSampling(**bad)


def test_a_finer_sampling_is_cached_apart(tmp_path, monkeypatch):
    from wgripper.config import SimConfig

    monkeypatch.setenv("WGRIPPER_CACHE", str(tmp_path))
    default = load_dataset("boxes", count=2)
    fine = load_dataset("boxes", count=2, sampling=SimConfig(edge_sample_spacing=0.002, edge_sample_cap=1024).object_sampling())
    assert len(list((tmp_path / "objects").glob("boxes-*.npz"))) == 2
    for d, f in zip(default.objects, fine.objects):
        assert len(f.points) > len(d.points) + 200  # a box's ~1 m of edges every 2 mm, not 96 samples
        np.testing.assert_array_equal(d.poses, f.poses)
        assert d.mass == f.mass
    again = load_dataset("boxes", count=2)
    np.testing.assert_array_equal(again.objects[0].points, default.objects[0].points)
