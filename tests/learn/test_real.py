"""Real trial logs: the format round trip, clear errors on bad rows, and node adaptation from a log."""

import numpy as np
import pytest

from wgripper.learn.real import COLUMNS, LogError, adapt, read_real_log, write_real_log


def _row(**over):
    row = {"design": "neutral", "object": "mugs/001", "x": 0.0, "y": 0.0, "z": 0.04, "qx": 0.0, "qy": 0.0,
           "qz": 0.0, "qw": 1.0, "grasp_z": 0.15, "difficulty": 0.5, "grasp": 1, "shake": 0}
    row.update(over)
    return row


def test_round_trip(tmp_path):
    log = tmp_path / "real.csv"
    write_real_log(log, [_row(), _row(object="boxes/002", grasp=0, shake=0, difficulty=1.0)])
    data = read_real_log(log)
    assert data["object_points"].shape == (2, 128, 3) and data["design"].shape == (2, 50)
    assert list(data["grasp"]) == [True, False] and list(data["difficulty"]) == [0.5, 1.0]
    # The cloud is in the pinch frame: the object centre sits below the pinch by grasp_z - 4 cm - z.
    assert data["object_points"][0, :, 2].mean() == pytest.approx(0.04 - (0.15 - 0.04), abs=0.02)


@pytest.mark.parametrize("over, match", [
    ({"grasp": "yes"}, "'grasp' must be 0 or 1"),
    ({"grasp": 0, "shake": 1}, "shake = 1 needs grasp = 1"),
    ({"qw": 2.0}, "unit quaternion"),
    ({"x": "abc"}, "'x' must be a number"),
    ({"object": "nowhere/xyz"}, "object 'nowhere/xyz'"),
    ({"design": "missing.json"}, "design 'missing.json'"),
    ({"difficulty": 50}, "difficulty must be in"),
])
def test_bad_rows_name_the_line_and_the_problem(tmp_path, over, match):
    log = tmp_path / "bad.csv"
    write_real_log(log, [_row(), _row(**over)])
    with pytest.raises(LogError, match="line 3") as err:
        read_real_log(log)
    assert match in str(err.value)


def test_missing_column_and_file(tmp_path):
    log = tmp_path / "cols.csv"
    log.write_text("design,object\nneutral,mugs/001\n")
    with pytest.raises(LogError, match="missing column"):
        read_real_log(log)
    with pytest.raises(FileNotFoundError):
        read_real_log(tmp_path / "none.csv")
    assert COLUMNS[0] == "design"


def test_adapt_moves_only_the_nodes(tmp_path, torch_device):
    import torch

    from wgripper.learn.train import TrainConfig, build_model, load_model, save_model

    cfg = TrainConfig(hidden=16, steps=1)
    model = build_model(cfg)
    save_model(model, cfg, tmp_path / "m")
    rng = np.random.default_rng(0)
    rows = [_row(object=f"mugs/{i % 5:03d}", grasp=int(g), shake=int(g and s)) for i, (g, s) in
            enumerate(zip(rng.random(24) < 0.7, rng.random(24) < 0.5))]
    write_real_log(tmp_path / "real.csv", rows)
    rep = adapt(tmp_path / "m", tmp_path / "real.csv", tmp_path / "a", steps=5, holdout=0.25, device=torch_device)
    assert rep["adapt_rows"] == 18 and rep["holdout_rows"] == 6
    before, _ = load_model(tmp_path / "m")
    after, _ = load_model(tmp_path / "a")
    assert not torch.equal(before.node_pos, after.node_pos)
    for (name, p), (_, q) in zip(before.named_parameters(), after.named_parameters()):
        if name != "node_pos":
            assert torch.equal(p, q), name
    assert {"adapt", "holdout"} <= set(rep["after"])
