"""The robustness block: designed and flat fingers at other friction and grip force, on the same trials."""

import numpy as np
import pytest

from wgripper.config import get_preset
from wgripper.gripper.design import DesignSpace
from wgripper.objects.datasets import load_dataset
from wgripper.search.robustness import CONDITIONS, Condition, format_robustness, robustness

SPACE = DesignSpace()


def test_conditions_change_only_friction_and_grip_force():
    base = get_preset("design")
    assert [c.name for c in CONDITIONS] == ["mu 0.3", "mu 0.8", "grip force x0.7", "grip force x1.3"]
    low = CONDITIONS[0].preset(base)
    assert low.trial.mu == 0.3 and low.trial.grip_force == base.trial.grip_force
    strong = CONDITIONS[3].preset(base)
    assert strong.trial.grip_force == pytest.approx(1.3 * base.trial.grip_force) and strong.trial.mu == base.trial.mu
    assert Condition("x", grip_scale=1.0).preset(base) == base


def test_robustness_of_a_tiny_batch_pairs_the_same_trials():
    objs = load_dataset("boxes", count=2)
    u = np.random.default_rng(0).uniform(0.3, 0.7, SPACE.size)
    seen = []
    block = robustness(u, objs, get_preset("design"), SPACE, 1, 1.0, 11, method="es",
                       progress=lambda done, total: seen.append((done, total)))
    assert [r["name"] for r in block["conditions"]] == [c.name for c in CONDITIONS]
    assert seen[0] == (0, 16) and seen[-1] == (16, 16)
    for row in block["conditions"]:
        assert row["neutral"]["trials"] == row["es"]["trials"] == 2
        assert row["gain"]["score"] == pytest.approx(row["es"]["score"] - row["neutral"]["score"])
    assert block["conditions"][1]["mu"] == 0.8 and block["conditions"][2]["grip_force"] == pytest.approx(10.5)
    assert len(format_robustness(block, "es")) == 4


def test_a_tiny_run_of_two_true_scale_parts_reports_robustness_and_what_was_held_out(tmp_path):
    import json

    import trimesh

    from wgripper.objects.parts import HELD_OUT_SAME_PARTS
    from wgripper.search.design_run import BUDGETS, DesignRunConfig, EvalConfig, run_design

    parts = tmp_path / "parts"
    parts.mkdir()
    trimesh.creation.box((40.0, 30.0, 60.0)).export(parts / "a.stl")
    trimesh.creation.box((50.0, 35.0, 45.0)).export(parts / "b.stl")
    cfg = DesignRunConfig(dataset=str(parts), units="mm", mass=0.15, mu=0.6, seed=3, workers=1,
                          search=BUDGETS["tiny"], evaluation=EvalConfig(trials_per_object=1))
    stages = []
    summary = run_design(cfg, tmp_path / "run", finish_fn=lambda stage, done, total: stages.append(stage))
    assert summary["held_out"] == HELD_OUT_SAME_PARTS and summary["test_objects"] == 2
    block = summary["robustness"]
    assert block["nominal"]["mu"] == 0.6 and block["seed"] == summary["seed"]
    assert [r["name"] for r in block["conditions"]] == [c.name for c in CONDITIONS]
    for row in block["conditions"]:
        assert row["neutral"]["trials"] == row["cl"]["trials"] == 2
        assert row["gain"]["score"] == pytest.approx(row["cl"]["score"] - row["neutral"]["score"])
    assert "robustness" in stages
    saved = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert saved["robustness"]["conditions"][0]["mu"] == 0.3 and saved["held_out"] == HELD_OUT_SAME_PARTS
    assert (tmp_path / "run" / "fingers" / "solids.png").stat().st_size > 0
    assert DesignRunConfig.from_toml(tmp_path / "run" / "config.toml") == cfg
    # evaluate of the run on its own folder: the run's scale, mass and friction; the two parts, new poses.
    from wgripper.cli import main

    assert main(["evaluate", "--design", str(tmp_path / "run"), "--dataset", str(parts), "--trials", "1",
                 "--out", str(tmp_path / "e.json")]) == 0
    evaluated = json.loads((tmp_path / "e.json").read_text())
    assert evaluated["mu"] == 0.6 and evaluated["datasets"][str(parts)]["trials"] == 2
