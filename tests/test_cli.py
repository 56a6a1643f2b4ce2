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
])
def test_bad_input_is_a_clear_error(tmp_path, capsys, argv, msg):
    argv = [a.replace("RUN", str(tmp_path / "run")).replace("X", str(tmp_path / "x")) for a in argv]
    assert main(argv) == 2
    assert msg in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
