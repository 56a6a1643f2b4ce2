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
