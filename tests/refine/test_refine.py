"""Refinement: trust region, simulator checks, held-out judgement, and the CLI's errors."""

import json

import numpy as np
import pytest

from wgripper.gripper.design import DesignSpace
from wgripper.gripper.io import save_design
from wgripper.refine.refine import RefineConfig, RunInfo, project, refine
from wgripper.search.design_run import BUDGETS, CONFIG, DesignRunConfig
from wgripper.stats import OBJECT_INTERVAL


@pytest.fixture
def run_dir(tmp_path):
    """A design-run folder as refinement reads it: config.toml and best_design.json."""
    cfg = DesignRunConfig(dataset="boxes", dataset_count=5, seed=2, workers=1, search=BUDGETS["tiny"])
    run = tmp_path / "run"
    run.mkdir()
    (run / CONFIG).write_text(cfg.to_toml())
    space = DesignSpace()
    save_design(run / "best_design.json", space.neutral, space)
    return run


class TowardsOnes:
    """A fake objective whose gradient always points to u = 1 (far outside any trust region)."""

    name = "fake"

    def __init__(self):
        self.calls = 0

    def value_and_grad(self, u):
        self.calls += 1
        return float(-np.sum((1 - u) ** 2)), 2 * (1 - u), 3


def test_project_keeps_the_trust_region_and_bounds():
    start = np.array([0.0, 0.5, 0.95])
    u = project(np.array([-1.0, 2.0, 1.5]), start, 0.1)
    assert np.allclose(u, [0.0, 0.6, 1.0])


def test_refine_stays_in_the_trust_region_and_counts_the_budget(run_dir, tmp_path):
    info = RunInfo.from_run(run_dir)
    cfg = RefineConfig(steps=6, lr=0.05, trust_radius=0.05, check_every=2, check_objects=2, check_trials=1,
                       patience=10, eval_trials=1, workers=1)
    obj = TowardsOnes()
    rep = refine(info, obj, cfg, tmp_path / "out", progress=False)
    assert rep["steps"] == 6 and obj.calls == 6
    assert rep["distance"] <= 0.05 + 1e-9
    assert all(h["distance"] <= 0.05 + 1e-9 for h in rep["history"])
    # Checks: the start and steps 2, 4, 6, each 2 objects x 1 trial; plus 3 trials per gradient call.
    assert rep["sim_trials"] == 2 * 4 + 3 * 6
    held = rep["held_out"]
    assert held["start"]["trials"] == held["refined"]["trials"] == 1  # 1 test object x 1 trial
    # The paired differences are those of the same trials, with intervals over test objects.
    assert held["interval"] == OBJECT_INTERVAL
    assert held["paired_difference"] == pytest.approx(held["refined"]["score"] - held["start"]["score"])
    assert held["last_iterate_difference"] == pytest.approx(held["last_iterate"]["score"] - held["start"]["score"])
    lo, hi = held["last_iterate_difference_ci"]
    assert lo <= held["last_iterate_difference"] <= hi
    saved = json.loads((tmp_path / "out" / "refined_design.json").read_text())
    assert len(saved["design"]) == info.space.size and (tmp_path / "out" / "refine.png").is_file()


def test_refine_stops_at_the_budget(run_dir, tmp_path):
    info = RunInfo.from_run(run_dir)
    cfg = RefineConfig(steps=50, check_every=1, check_objects=2, check_trials=1, patience=100, eval_trials=1,
                       budget=20, workers=1)
    rep = refine(info, TowardsOnes(), cfg, tmp_path / "out", progress=False)
    assert rep["stopped"] == "budget" and rep["sim_trials"] <= 20


def test_bad_config_and_missing_run(tmp_path):
    with pytest.raises(ValueError, match="trust_radius"):
        RefineConfig(trust_radius=0.0)
    with pytest.raises(ValueError, match="steps"):
        RefineConfig(steps=0)
    with pytest.raises(FileNotFoundError, match="not a design run"):
        RunInfo.from_run(tmp_path)


def test_refine_cli_through_a_gen(run_dir, tmp_path, capsys):
    from wgripper.cli import main
    from wgripper.learn.train import TrainConfig, build_model, save_model

    cfg = TrainConfig(hidden=8, steps=1)
    save_model(build_model(cfg), cfg, tmp_path / "m")
    out = tmp_path / "r"
    argv = ["refine", str(run_dir), "--model", str(tmp_path / "m"), "--steps", "2", "--check-every", "1",
            "--eval-trials", "1", "--workers", "1", "--samples", "1", "--out", str(out)]
    assert main(argv) == 0
    rep = json.loads((out / "refine.json").read_text())
    assert rep["objective"] == "gen" and rep["steps"] == 2 and len(rep["history"]) == 2
    assert all(np.isfinite(h["grad_norm"]) and h["grad_norm"] > 0 for h in rep["history"])
    assert "held-out trials" in capsys.readouterr().out


def test_refine_refuses_a_run_or_model_of_another_protocol_version(run_dir, tmp_path, capsys):
    from wgripper.cli import main
    from wgripper.config import PROTOCOL_VERSION
    from wgripper.learn.train import TrainConfig, build_model, save_model

    cfg = TrainConfig(hidden=8, steps=1)
    save_model(build_model(cfg), cfg, tmp_path / "m", protocol_version=1)
    argv = ["refine", str(run_dir), "--model", str(tmp_path / "m"), "--out", str(tmp_path / "r")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "GEN model" in err and f"PROTOCOL v1, but this wgripper implements PROTOCOL v{PROTOCOL_VERSION}" in err
    config = (run_dir / CONFIG).read_text()
    (run_dir / CONFIG).write_text(config.replace(f"protocol_version = {PROTOCOL_VERSION}", "protocol_version = 1"))
    with pytest.raises(ValueError, match=f"PROTOCOL v1, but this wgripper implements PROTOCOL v{PROTOCOL_VERSION}"):
        RunInfo.from_run(run_dir)
    assert not (tmp_path / "r").exists()


def test_refine_through_the_shipped_gen_by_default_and_names_a_missing_model(run_dir, tmp_path, capsys):
    from wgripper.cli import main

    out = tmp_path / "r"
    argv = ["refine", str(run_dir), "--steps", "1", "--check-every", "1", "--eval-trials", "1", "--workers", "1",
            "--samples", "1", "--out", str(out)]
    assert main(argv) == 0
    rep = json.loads((out / "refine.json").read_text())
    assert rep["objective"] == "gen" and len(rep["history"]) == 1
    assert main(["refine", str(run_dir), "--model", str(tmp_path / "nothing"), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "nothing" in err and "model.pt" in err
