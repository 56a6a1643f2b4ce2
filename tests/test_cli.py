import json

import pytest

from wgripper.cli import main


def test_evaluate_writes_a_table(tmp_path, capsys):
    out = tmp_path / "e.json"
    assert main(["evaluate", "--dataset", "bench", "--split", "train", "--trials", "1", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    row = data["datasets"]["bench"]
    assert row["trials"] == 4 and 0.0 <= row["score"] <= 1.0 and len(row["score_ci"]) == 2
    assert "bench" in capsys.readouterr().out


def test_export_neutral_from_the_cli(tmp_path, capsys):
    assert main(["export", "--design", "neutral", "--out", str(tmp_path), "--format", "stl,glb"]) == 0
    assert (tmp_path / "design_left.stl").is_file() and (tmp_path / "design_right.glb").is_file()
    assert "all checks passed" in capsys.readouterr().out


@pytest.mark.parametrize("argv, msg", [
    (["design", "--dataset", "nope", "--out", "RUN"], "unknown dataset"),
    (["evaluate", "--dataset", "bench", "--trials", "0"], "--trials"),
    (["export", "--design", "missing.json", "--out", "X"], "design missing.json"),
    (["gen", "dataset", "--out", "X", "--physics", "grip_force"], "NAME=VALUE"),
    (["gen", "dataset", "--out", "X", "--physics", "gripforce=3"], "unknown config field"),
    (["refine", "RUN", "--model", "X"], "not a design run"),
    (["refine", "RUN", "--physics", "mu"], "NAME=VALUE"),
    (["refine", "RUN", "--trust-radius", "0"], "trust_radius"),
    (["gen", "adapt", "--model", "X", "--real", "X.csv", "--out", "X2"], "no model.pt"),
])
def test_bad_input_is_a_clear_error(tmp_path, capsys, argv, msg):
    argv = [a.replace("RUN", str(tmp_path / "run")).replace("X", str(tmp_path / "x")) for a in argv]
    assert main(argv) == 2
    assert msg in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_gen_adapt_names_the_bad_line(tmp_path, capsys):
    from wgripper.learn.real import write_real_log
    from wgripper.learn.train import TrainConfig, build_model, save_model

    cfg = TrainConfig(hidden=8, steps=1)
    save_model(build_model(cfg), cfg, tmp_path / "m")
    row = {"design": "neutral", "object": "mugs/000", "x": 0, "y": 0, "z": 0.04, "qx": 0, "qy": 0, "qz": 0,
           "qw": 1, "grasp_z": 0.15, "difficulty": 0.5, "grasp": 1, "shake": 1}
    write_real_log(tmp_path / "real.csv", [row, {**row, "grasp": 2}])
    argv = ["gen", "adapt", "--model", str(tmp_path / "m"), "--real", str(tmp_path / "real.csv"), "--out", str(tmp_path / "a")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "real.csv line 3" in err and "'grasp' must be 0 or 1" in err


def _parsers(parser, path=()):
    """Every parser of the command line with its subcommand path: ('gen', 'train'), ..."""
    import argparse

    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, (*path, name))


def test_every_option_has_help_and_shows_its_default_once():
    import argparse

    from wgripper.cli import _parser

    seen = 0
    for path, parser in _parsers(_parser()):
        formatter = parser._get_formatter()
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, argparse._VersionAction, argparse._SubParsersAction)):
                continue
            where = f"wgripper {' '.join(path)} {'/'.join(action.option_strings) or action.dest}"
            assert action.help, f"{where}: no help text"
            text = formatter._expand_help(action)
            assert "(default: None)" not in text and "(default: True)" not in text, f"{where}: {text!r}"
            if action.option_strings and not action.required:
                assert text.count("(default") == 1, f"{where}: default shown {text.count('(default')} times: {text!r}"
            else:
                assert text.count("(default") <= 1, f"{where}: {text!r}"
            seen += 1
        assert "(default: None)" not in parser.format_help()
    assert seen > 60  # every subcommand was walked (gen's included)


def test_version_names_the_package_and_the_protocol(capsys):
    from wgripper.config import PROTOCOL_VERSION

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("wgripper ") and f"PROTOCOL v{PROTOCOL_VERSION}" in out


def _hand_made_run(path, *, mirrored=False, placement="com", target=0.5, version=True):
    """A design-run folder as evaluate and refine read it: config.toml and best_design.json, no search."""
    import dataclasses

    from wgripper.gripper.design import DesignSpace
    from wgripper.gripper.io import save_design
    from wgripper.search.curriculum import CurriculumConfig
    from wgripper.search.design_run import BUDGETS, CONFIG, DesignRunConfig

    cfg = DesignRunConfig(dataset="boxes", dataset_count=5, workers=1, placement=placement,
                          search=dataclasses.replace(BUDGETS["tiny"], mirrored=mirrored),
                          curriculum=CurriculumConfig(target=target))
    path.mkdir(parents=True)
    text = cfg.to_toml()
    if not version:  # as runs were written before versions were recorded
        text = "\n".join(ln for ln in text.splitlines() if not ln.startswith("protocol_version"))
    (path / CONFIG).write_text(text)
    space = DesignSpace(mirrored=mirrored)
    save_design(path / "best_design.json", space.neutral, space)
    return path


def test_evaluate_of_a_run_uses_its_placement_difficulty_and_design_space(tmp_path, capsys):
    run = _hand_made_run(tmp_path / "run", mirrored=True, placement="com", target=0.5)
    out = tmp_path / "e.json"
    argv = ["evaluate", "--design", str(run), "--dataset", "bench", "--split", "train", "--trials", "1",
            "--out", str(out)]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    assert data["placement"] == "com" and data["difficulty"] == 0.5
    assert data["design_space"]["mirrored"] is True and data["datasets"]["bench"]["trials"] == 4
    # Flags given on the command line win over the run's.
    assert data["shake_turn_limit"] == 180.0
    assert main([*argv, "--difficulty", "0.25", "--placement", "extent", "--shake-turn-limit", "30"]) == 0
    data = json.loads(out.read_text())
    assert data["placement"] == "extent" and data["difficulty"] == 0.25 and data["shake_turn_limit"] == 30.0
    assert "trial" in capsys.readouterr().err  # the progress bar


def test_evaluate_refuses_a_run_of_another_protocol_version(tmp_path, capsys):
    from wgripper.config import PROTOCOL_VERSION

    run = _hand_made_run(tmp_path / "run", version=False)
    (run / "best_design.json").write_text(json.dumps({"design": [0.3] * 50}))
    assert main(["evaluate", "--design", str(run), "--dataset", "bench", "--out", str(tmp_path / "e.json")]) == 2
    err = capsys.readouterr().err
    assert "PROTOCOL v1" in err and f"v{PROTOCOL_VERSION}" in err
    # A bare design file (no protocol_version) counts as v1 too.
    assert main(["evaluate", "--design", str(run / "best_design.json"), "--dataset", "bench"]) == 2
    assert "PROTOCOL v1" in capsys.readouterr().err
    assert not (tmp_path / "e.json").exists()


def test_device_is_validated_before_any_simulation(tmp_path, capsys):
    assert main(["evaluate", "--dataset", "bench", "--device", "gpu0", "--out", str(tmp_path / "e.json")]) == 2
    assert "'cpu', 'cuda' or 'cuda:N'" in capsys.readouterr().err
    assert not (tmp_path / "e.json").exists()
