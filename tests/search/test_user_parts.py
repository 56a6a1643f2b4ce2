"""Design-run options for a user's part: units, mass or density, friction; validated, saved, passed on."""

import pytest
import trimesh

from wgripper.search.design_run import DesignRunConfig, run_objects


@pytest.fixture
def parts(tmp_path):
    folder = tmp_path / "parts"
    folder.mkdir()
    trimesh.creation.box((40.0, 30.0, 60.0)).export(folder / "bracket.stl")
    return folder


def test_part_options_reach_the_objects_and_the_preset_and_round_trip(parts, tmp_path):
    cfg = DesignRunConfig(dataset=str(parts), units="mm", density=2700.0, mu=0.35)
    train, test = run_objects(cfg)
    assert len(train) == len(test) == 1
    obj = train.objects[0]
    assert obj.mass == pytest.approx(2700.0 * 72e-6)  # aluminium, 72 cm^3, at true scale
    assert (obj.vertices.max(0) - obj.vertices.min(0)).max() == pytest.approx(0.060)
    preset = cfg.protocol()
    assert preset.trial.mu == 0.35 and preset.trial.mass_max >= 100.0 and preset.trial.placement == "extent"
    (tmp_path / "c.toml").write_text(cfg.to_toml())
    assert DesignRunConfig.from_toml(tmp_path / "c.toml") == cfg
    # The defaults leave the protocol as it was: normalised objects, the preset's friction and mass clamp.
    plain = DesignRunConfig()
    assert plain.protocol() == DesignRunConfig(dataset="boxes").protocol()
    assert plain.protocol().trial.mu == 0.5 and plain.protocol().trial.mass_max == 0.5
    assert "units" in plain.to_toml() and "mass =" not in plain.to_toml()


@pytest.mark.parametrize("kw, match", [
    ({"units": "mm", "dataset": "boxes"}, "built-in datasets are always normalised"),
    ({"units": "cm"}, "units must be one of"),
    ({"mass": 0.2, "density": 800.0}, "not both"),
    ({"mass": -1.0}, "mass must be"),
    ({"mu": 7.0}, "mu must be"),
    ({"mass": 0.2, "preset": "bench"}, "apply to the 'design' preset"),
])
def test_bad_part_options_are_refused_naming_the_field(kw, match):
    with pytest.raises(ValueError, match=match):
        DesignRunConfig(**kw)


def test_design_flags_map_to_the_config_and_a_part_too_large_is_refused(parts, tmp_path, capsys):
    from wgripper.cli import _parser, main
    from wgripper.search.cli import build_config

    args = _parser().parse_args(["design", "--objects", str(parts), "--units", "mm", "--mass", "0.2", "--mu", "0.6",
                                 "--no-robustness", "--out", str(tmp_path / "r")])
    cfg = build_config(args)
    assert (cfg.units, cfg.mass, cfg.density, cfg.mu) == ("mm", 0.2, None, 0.6)
    assert cfg.evaluation.robustness is False
    with pytest.raises(SystemExit):
        _parser().parse_args(["design", "--objects", str(parts), "--mass", "1", "--density", "2", "--out", "x"])
    # Read as metres, the 60 mm bracket is 60 m: refused before any simulation, naming the file and its size.
    code = main(["design", "--objects", str(parts), "--units", "m", "--budget", "tiny", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2 and "bracket.stl: the part does not fit" in err and "60000.0 x 40000.0 x 30000.0 mm" in err
    assert not (tmp_path / "r" / "checkpoint.pkl").exists()


def test_objects_lists_a_folder_at_true_scale(parts, tmp_path, capsys):
    from wgripper.cli import main

    assert main(["objects", "--dataset", str(parts), "--units", "mm", "--out", str(tmp_path / "p.png")]) == 0
    out = capsys.readouterr().out
    assert "extent   4.0 x   3.0 x   6.0 cm" in out and (tmp_path / "p.png").is_file()
