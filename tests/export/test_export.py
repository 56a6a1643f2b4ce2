import json

import numpy as np
import pytest
import trimesh

from wgripper.export.checks import inner_surface_deviation, run_checks
from wgripper.export.export import ExportCheckError, export_design
from wgripper.export.fingers import MOUNTS, build_fingers
from wgripper.gripper.design import DesignSpace

SPACE = DesignSpace()


def _designed(seed=0):
    return np.random.default_rng(seed).uniform(0.1, 0.9, SPACE.size)


def test_export_round_trip_is_watertight_and_volume_matches(tmp_path):
    u = _designed()
    report = export_design(u, SPACE, tmp_path, formats=("stl", "3mf", "glb"))
    assert report["pass"], report
    for side in ("left", "right"):
        mesh = trimesh.load(tmp_path / f"design_{side}.stl", force="mesh")
        assert mesh.is_watertight and mesh.volume > 0
        assert mesh.volume == pytest.approx(report[side]["volume_mm3"]["value"], rel=1e-4)
        assert (tmp_path / f"design_{side}.3mf").stat().st_size > 0
        assert (tmp_path / f"design_{side}.glb").stat().st_size > 0
    assert (tmp_path / "fingers.png").stat().st_size > 10_000
    saved = json.loads((tmp_path / "checks.json").read_text())
    assert saved["pass"] and saved["units"] == "mm"


def test_neutral_finger_has_the_protocol_volume(tmp_path):
    report = export_design(SPACE.neutral, SPACE, tmp_path, mount="generic-plate")
    plate = MOUNTS["generic-plate"]
    (x0, x1), (y0, y1) = plate.outline
    holes = sum(np.pi * (d / 2) ** 2 * plate.thickness for d in plate.hole_diameters)
    expected = 20 * 40 * 60 + (x1 - x0) * (y1 - y0) * plate.thickness - holes
    assert report["left"]["volume_mm3"]["value"] == pytest.approx(expected, rel=5e-3)


def test_deviation_check_catches_a_wrong_mesh():
    u = _designed(1)
    left, right, control = build_fingers(u, SPACE, MOUNTS["generic-plate"])
    assert inner_surface_deviation(left, control, 0)[0] < 0.05
    wrong = left.copy()
    front = wrong.vertices[:, 0] > 10.0 - 10.5
    wrong.vertices[front, 0] += 0.8  # an inner face 0.8 mm off what was simulated
    dev, where = inner_surface_deviation(wrong, control, 0)
    assert dev > 0.5
    report = run_checks(wrong, right, control, MOUNTS["generic-plate"])
    assert not report["pass"] and not report["left"]["inner_surface_deviation_mm"]["pass"]
    # A right finger exported as the left one (mirror confusion) is caught too.
    other = build_fingers(_designed(2), SPACE, MOUNTS["generic-plate"])[0]
    assert inner_surface_deviation(other, control, 0)[0] > 0.5


def test_failed_check_is_an_error_naming_it_unless_forced(tmp_path, monkeypatch):
    import wgripper.export.checks as checks

    monkeypatch.setattr(checks, "MIN_WALL_MM", 50.0)  # no finger is 50 mm thick anywhere
    with pytest.raises(ExportCheckError, match="min_wall_mm"):
        export_design(SPACE.neutral, SPACE, tmp_path / "a")
    assert (tmp_path / "a" / "checks.json").is_file()
    report = export_design(SPACE.neutral, SPACE, tmp_path / "b", force=True)
    assert not report["pass"] and (tmp_path / "b" / "design_left.stl").is_file()


@pytest.mark.parametrize("bad, msg", [(np.full(50, np.nan), "non-finite"), (np.full(50, 2.0), r"\[0, 1\]"),
                                      (np.zeros(7), "length")])
def test_bad_design_vectors_are_refused(tmp_path, bad, msg):
    with pytest.raises(ValueError, match=msg):
        export_design(bad, SPACE, tmp_path)


def test_unknown_mount_and_format(tmp_path):
    with pytest.raises(ValueError, match="mount"):
        export_design(SPACE.neutral, SPACE, tmp_path, mount="nope")
    with pytest.raises(ValueError, match="format"):
        export_design(SPACE.neutral, SPACE, tmp_path, formats=("step",))


def test_warped_fingers_export_watertight_with_their_warp(tmp_path):
    """A warped design's solids pass every check with every mount; its widened sides add the volume the warp says;
    the relief mesh of the same design fails the deviation check against the warp."""
    from wgripper.export.checks import run_checks
    from wgripper.gripper.design import WARP_SIDE, DesignSpace as Space

    warped = Space(warped=True)
    u = warped.neutral.copy()
    u[:50] = _designed(2)
    u[50 + WARP_SIDE:50 + 2 * WARP_SIDE] = 0.75  # the left finger's +v side 10 mm out (below its top)
    u[50 + 6] = 1.0  # its tip curls 15 mm in
    for mount in MOUNTS:
        report = export_design(u, warped, tmp_path / mount, mount=mount)
        assert report["pass"], (mount, report)
        assert report["design_space"]["kind"] == "warped-heightfield"
    relief = export_design(u[:50], SPACE, tmp_path / "relief")
    mesh = trimesh.load(tmp_path / "generic-plate" / "design_left.stl", force="mesh")
    assert mesh.is_watertight
    # The warp stretches each cross-section by det J = 1 + sigma(w): the body grows by the integral of sigma(w)
    # times the cross-section's area (thickness 20 mm + h over the pad's width), over the height.
    from wgripper.gripper.design import FINGER_THICKNESS, FINGER_WIDTH, field, pad_grid, warp_profiles

    V, W = pad_grid(0.0005)
    sigma = sum(warp_profiles(warped.to_warp(u)[0], W)[:2]) / FINGER_WIDTH
    thick = FINGER_THICKNESS + field(warped.to_control(u)[0], V, W)[0]
    expected = float((sigma * thick).sum() * 0.0005 ** 2 * 1e9)
    grown = mesh.volume - relief["left"]["volume_mm3"]["value"]
    assert grown == pytest.approx(expected, rel=0.02)
    left_relief = build_fingers(u[:50], SPACE, MOUNTS["generic-plate"])
    bad = run_checks(left_relief[0], left_relief[1], warped.to_control(u), MOUNTS["generic-plate"], warped.to_warp(u))
    assert not bad["left"]["inner_surface_deviation_mm"]["pass"]
