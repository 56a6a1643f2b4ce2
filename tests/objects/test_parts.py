"""A user's parts at true scale: units, mass or density, the fit check, and the small-folder split."""

import numpy as np
import pytest
import trimesh

from wgripper.objects.datasets import load_folder
from wgripper.objects.parts import (
    HELD_OUT_SAME_PARTS, HELD_OUT_TEST_OBJECTS, TRUE_SCALE_MASS_RANGE, check_part_options, held_out_kind,
    load_objects, load_parts, mass_bounds, narrowest_width,
)


def _write_box(folder, name, extents):
    folder.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents).export(folder / name)
    return folder / name


def test_parts_keep_their_size_in_mm_and_in_m(tmp_path):
    _write_box(tmp_path / "mm", "bracket.stl", (40.0, 30.0, 60.0))
    _write_box(tmp_path / "m", "bracket.stl", (0.040, 0.030, 0.060))
    a = load_parts(tmp_path / "mm", units="mm", mass=0.2).objects[0]
    b = load_parts(tmp_path / "m", units="m", mass=0.2).objects[0]
    for obj in (a, b):
        ext = np.sort(obj.vertices.max(0) - obj.vertices.min(0))
        np.testing.assert_allclose(ext, [0.030, 0.040, 0.060], atol=1e-9)
        assert obj.mass == pytest.approx(0.2)
    np.testing.assert_allclose(a.vertices, b.vertices, atol=1e-9)
    # From a density, unclamped: 1000 kg/m^3 x 72 cm^3 = 72 g; 8000 kg/m^3 (steel) = 576 g, over the
    # protocol's 0.5 kg clamp.
    assert load_parts(tmp_path / "mm", units="mm", density=1000.0).objects[0].mass == pytest.approx(0.072)
    assert load_parts(tmp_path / "mm", units="mm", density=8000.0).objects[0].mass == pytest.approx(0.576)


def test_a_part_that_does_not_fit_is_refused_naming_file_and_size(tmp_path):
    _write_box(tmp_path / "big", "crate.stl", (150.0, 120.0, 110.0))
    with pytest.raises(ValueError, match=r"crate\.stl: the part does not fit.*110\.0 mm.*150\.0 x 120\.0 x 110\.0 mm"):
        load_parts(tmp_path / "big", units="mm")
    # A part drawn in mm but read as metres is 1000 times too large: refused, and the message says why.
    _write_box(tmp_path / "mm", "bracket.stl", (40.0, 30.0, 60.0))
    with pytest.raises(ValueError, match="--units"):
        load_parts(tmp_path / "mm", units="m", mass=0.2)


def test_a_long_part_fits_across_its_narrow_side():
    from wgripper.objects.mesh import prepare

    rod = prepare(trimesh.creation.box((0.20, 0.03, 0.03)), "rod", 0, normalise=False)
    assert narrowest_width(rod) == pytest.approx(0.03, abs=2e-3)


def test_small_folders_are_judged_on_new_poses_of_the_same_parts(tmp_path):
    for i in range(3):
        _write_box(tmp_path / "few", f"p{i}.stl", (30.0 + 5 * i, 30.0, 50.0))
    few = load_parts(tmp_path / "few", units="mm")
    assert list(few.split) == ["train"] * 3 and len(few.subset("test")) == 0
    assert held_out_kind(few.subset("train"), few.subset("train")) == HELD_OUT_SAME_PARTS
    for i in range(3, 6):
        _write_box(tmp_path / "few", f"p{i}.stl", (30.0, 30.0 + 5 * i, 50.0))
    six = load_parts(tmp_path / "few", units="mm")
    assert list(six.split).count("test") == 1
    assert held_out_kind(six.subset("train"), six.subset("test")) == HELD_OUT_TEST_OBJECTS


def test_normalised_is_the_default_and_mass_reaches_it(tmp_path):
    _write_box(tmp_path / "f", "a.stl", (40.0, 30.0, 60.0))
    plain = load_objects(str(tmp_path / "f"))
    ref = load_folder(tmp_path / "f")
    np.testing.assert_array_equal(plain.objects[0].vertices, ref.objects[0].vertices)
    assert np.ptp(plain.objects[0].vertices, axis=0).max() < 0.2  # rescaled from 60 "m" to the protocol size
    assert load_objects(str(tmp_path / "f"), mass=0.3).objects[0].mass == pytest.approx(0.3)
    assert mass_bounds("normalised", None) == (0.05, 0.5)
    assert mass_bounds("mm", None) == mass_bounds("normalised", 0.3) == TRUE_SCALE_MASS_RANGE


@pytest.mark.parametrize("kw, match", [
    ({"units": "inch"}, "units must be one of"),
    ({"units": "mm", "dataset": "boxes"}, "built-in datasets are always normalised"),
    ({"mass": 0.1, "density": 500.0}, "mass or their density, not both"),
    ({"mass": 0.0}, "mass must be"),
    ({"mass": float("nan")}, "mass must be"),
    ({"density": -3.0}, "density must be"),
])
def test_bad_part_options_are_refused_naming_the_field(kw, match):
    args = {"units": "normalised", "mass": None, "density": None, **kw}
    with pytest.raises(ValueError, match=match):
        check_part_options(args["units"], args["mass"], args["density"], kw.get("dataset"))
