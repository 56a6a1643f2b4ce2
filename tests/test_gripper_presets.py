"""Gripper presets: the user's gripper sets the trials' grip force and opening, is recorded, and is honoured."""

import json

import pytest
import trimesh

from wgripper.cli import main
from wgripper.config import get_preset
from wgripper.export.fingers import MOUNTS
from wgripper.gripper.design import FINGER_THICKNESS, OPEN_GAP
from wgripper.gripper.presets import GRIPPERS, STIFF_NUMERICS, GripperPreset, get_gripper
from wgripper.search.design_run import CONFIG, DesignRunConfig, run_objects


def test_generic_changes_nothing_and_a_vendor_preset_sets_force_and_opening():
    assert DesignRunConfig().protocol() == get_preset("design", placement="extent")
    assert DesignRunConfig(preset="bench").protocol().trial.grip_force == 30.0  # the bench preset's own
    base = get_preset("design").trial.fit_clearance
    for name, force, opening in (("franka-hand", 70.0, 0.080), ("robotiq-2f85", 20.0, 0.055)):
        trial = DesignRunConfig(gripper=name).protocol().trial
        assert trial.grip_force == force
        # Poses are drawn to fit the gripper's own opening: the simulated fingers still open to OPEN_GAP.
        assert OPEN_GAP - trial.fit_clearance == pytest.approx(opening - base)
        assert GRIPPERS[name].opening == pytest.approx(opening)
    # 70 N would sink the default contact 1.75 mm: the Franka takes the stiffer numerics, the 2F-85 not.
    assert DesignRunConfig(gripper="franka-hand").protocol().sim == get_preset("design", **STIFF_NUMERICS).sim
    assert DesignRunConfig(gripper="robotiq-2f85").protocol().sim == get_preset("design").sim


def test_every_preset_fits_the_simulation_and_names_its_sources():
    for g in GRIPPERS.values():
        assert 0 < g.opening <= OPEN_GAP and g.mount in MOUNTS
        assert {k for k, _ in g.sources} == {"stroke", "pad_offset", "grip_force"}
    # On the 2F-85 our finger stands where the 5 mm stock pad was: its 85 mm stroke leaves 55 mm.
    assert GRIPPERS["robotiq-2f85"].pad_offset == pytest.approx(FINGER_THICKNESS - 0.005)
    with pytest.raises(ValueError, match="wide: its opening .* must be in"):
        GripperPreset("wide", "", stroke=0.14, pad_offset=0.0, grip_force=100.0, mount="generic-plate", sources=())


def test_unknown_gripper_is_a_clear_error_naming_the_choices(tmp_path, capsys):
    with pytest.raises(ValueError, match="unknown gripper 'ur5'; expected one of generic, franka-hand, robotiq-2f85"):
        get_gripper("ur5")
    with pytest.raises(ValueError, match="unknown gripper"):
        DesignRunConfig(gripper="ur5")
    assert main(["design", "--gripper", "ur5", "--budget", "tiny", "--out", str(tmp_path / "run")]) == 2
    assert "expected one of generic, franka-hand, robotiq-2f85" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
    assert main(["evaluate", "--dataset", "bench", "--gripper", "nope", "--out", str(tmp_path / "e.json")]) == 2
    assert "unknown gripper 'nope'" in capsys.readouterr().err


def test_the_run_records_its_gripper_and_old_runs_are_generic(tmp_path):
    from wgripper.cli import _parser
    from wgripper.search.cli import build_config

    cfg = build_config(_parser().parse_args(["design", "--gripper", "franka-hand", "--out", str(tmp_path / "r")]))
    assert cfg.gripper == "franka-hand"
    (tmp_path / "c.toml").write_text(cfg.to_toml())
    assert 'gripper = "franka-hand"' in (tmp_path / "c.toml").read_text()
    assert DesignRunConfig.from_toml(tmp_path / "c.toml") == cfg
    old = "\n".join(ln for ln in DesignRunConfig().to_toml().splitlines() if not ln.startswith("gripper"))
    (tmp_path / "old.toml").write_text(old)
    assert DesignRunConfig.from_toml(tmp_path / "old.toml").gripper == "generic"


def _run(path, gripper):
    """A design-run folder as evaluate and export read it: config.toml and best_design.json, no search."""
    import dataclasses

    from wgripper.gripper.design import DesignSpace
    from wgripper.gripper.io import save_design
    from wgripper.search.design_run import BUDGETS

    cfg = DesignRunConfig(dataset="boxes", dataset_count=5, workers=1, gripper=gripper,
                          search=dataclasses.replace(BUDGETS["tiny"]))
    path.mkdir(parents=True)
    (path / CONFIG).write_text(cfg.to_toml())
    save_design(path / "best_design.json", DesignSpace().neutral, DesignSpace())
    return path


def test_evaluate_and_export_honour_the_runs_gripper(tmp_path):
    run = _run(tmp_path / "run", "franka-hand")
    out = tmp_path / "e.json"
    argv = ["evaluate", "--design", str(run), "--dataset", "bench", "--split", "train", "--trials", "1", "--out", str(out)]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    assert data["grip_force"] == 70.0 and data["gripper"]["name"] == "franka-hand"
    assert data["gripper"]["opening_mm"] == pytest.approx(80.0)
    assert main([*argv, "--gripper", "generic"]) == 0  # a flag wins over the run's, its force included
    data = json.loads(out.read_text())
    assert data["grip_force"] == 15.0 and data["gripper"]["name"] == "generic"
    assert main(["export", str(run), "--out", str(tmp_path / "f")]) == 0
    assert json.loads((tmp_path / "f" / "checks.json").read_text())["mount"] == "franka-hand"


def test_objects_too_wide_for_the_grippers_opening_are_refused_naming_it(tmp_path, caplog):
    folder = tmp_path / "parts"
    folder.mkdir()
    trimesh.creation.box((70.0, 65.0, 80.0)).export(folder / "crate.stl")  # 65 mm across at its narrowest
    assert len(run_objects(DesignRunConfig(dataset=str(folder), units="mm", gripper="franka-hand"))[0]) == 1
    with pytest.raises(ValueError, match=r"do not fit the robotiq-2f85 gripper.*50 mm that its 55 mm opening"
                                         r".*crate \(65 mm\).*--gripper generic or franka-hand"):
        run_objects(DesignRunConfig(dataset=str(folder), units="mm", gripper="robotiq-2f85"))
    # Normalised objects are scaled for the generic 100 mm opening: the ones that do not fit are named.
    with caplog.at_level("WARNING"):
        train, _ = run_objects(DesignRunConfig(dataset="boxes", dataset_count=10, gripper="robotiq-2f85"))
    assert "do not fit the robotiq-2f85 gripper" in caplog.text and len(train) > 0


def test_a_design_run_records_its_gripper_and_exports_with_its_mount(tmp_path):
    import dataclasses

    from wgripper.search.design_run import BUDGETS, reevaluate, run_design

    cfg = DesignRunConfig(dataset="boxes", dataset_count=5, seed=3, workers=1, gripper="franka-hand",
                          search=dataclasses.replace(BUDGETS["tiny"], generations=1))
    summary = run_design(cfg, tmp_path / "run")
    assert summary["gripper"]["name"] == "franka-hand" and summary["gripper"]["grip_force_n"] == 70.0
    assert summary["fingers"]["mount"] == "franka-hand"
    assert json.loads((tmp_path / "run" / "fingers" / "checks.json").read_text())["mount"] == "franka-hand"
    assert DesignRunConfig.from_toml(tmp_path / "run" / CONFIG).gripper == "franka-hand"
    again = reevaluate(tmp_path / "run", 1)
    assert again["gripper"]["name"] == "franka-hand"
