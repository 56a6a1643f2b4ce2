"""solids.png: the exported fingers read back from their files and rendered, beside fingers.png."""

import numpy as np
import pytest
import trimesh

from wgripper.export.solids import finger_files, place_on_gripper, render_solids


def test_export_of_the_neutral_design_writes_solids_png(tmp_path):
    from wgripper.cli import main

    out = tmp_path / "neutral"
    assert main(["export", "--design", "neutral", "--out", str(out)]) == 0
    assert (out / "fingers.png").stat().st_size > 0
    assert (out / "solids.png").is_file() and (out / "solids.png").stat().st_size > 10_000


def test_fingers_sit_on_the_open_gripper_and_missing_files_are_named(tmp_path):
    from wgripper.export.export import export_design
    from wgripper.gripper.design import DesignSpace

    space = DesignSpace()
    export_design(space.neutral, space, tmp_path, formats=("3mf",))
    left, right = finger_files(tmp_path)
    assert left.suffix == ".3mf"
    # Neutral inner faces: 100 mm apart about x = 0; the right finger is the left one turned about z.
    a = place_on_gripper(trimesh.load(left, force="mesh"), "left")
    b = place_on_gripper(trimesh.load(right, force="mesh"), "right")
    assert a.bounds[1][0] == pytest.approx(-50.0, abs=1e-6) and b.bounds[0][0] == pytest.approx(50.0, abs=1e-6)
    np.testing.assert_allclose(a.bounds[:, 2], b.bounds[:, 2])
    assert render_solids(tmp_path, tmp_path / "x.png").stat().st_size > 0
    with pytest.raises(FileNotFoundError, match="no exported fingers"):
        finger_files(tmp_path / "empty")
