"""Choosing a run's fingers in the reference engine on training objects (``wgripper reference``)."""

import json

import numpy as np
import pytest

from wgripper.gripper.design import DesignSpace


def _log(path, designs):
    """A trial log whose batch is ``designs`` (the incumbent last), two rows each."""
    designs = np.asarray(designs, dtype=np.float32)
    index = np.repeat(np.arange(len(designs)), 2).astype(np.int32)
    np.savez(path, design=designs[index], design_index=index)


def test_candidates_are_the_final_design_and_every_nth_incumbent_without_repeats(tmp_path):
    from wgripper.validate.select import run_candidates

    space = DesignSpace()
    rng = np.random.default_rng(0)
    inc = [np.clip(space.neutral + rng.normal(0, 0.1, space.size), 0, 1) for _ in range(5)]
    (tmp_path / "trials").mkdir()
    pop = rng.uniform(0, 1, (3, space.size))
    for g, u in zip(range(1, 6), [inc[0], space.neutral, inc[2], inc[2], inc[4]]):
        _log(tmp_path / "trials" / f"gen_{g:04d}.npz", [*pop, u])
    best = inc[4].astype(np.float32).astype(float)
    got = run_candidates(tmp_path, space, best, every=2)
    # gen 2 is flat (skipped), gen 4 repeats nothing listed yet, gen 5 (the last log) repeats the final design
    assert [label for label, _ in got] == ["final", "generation 4"]
    np.testing.assert_allclose(got[1][1], inc[2], atol=1e-6)
    every = run_candidates(tmp_path, space, best, every=1)
    assert [label for label, _ in every] == ["final", "generation 1", "generation 3"]
    # A run without trial logs (--method gen) has its final design alone.
    assert [label for label, _ in run_candidates(tmp_path / "nothing", space, best)] == ["final"]
    with pytest.raises(ValueError, match="every"):
        run_candidates(tmp_path, space, best, every=0)
    _log(tmp_path / "trials" / "gen_0006.npz", np.zeros((2, 25)))
    with pytest.raises(ValueError, match="gen_0006.npz: design of length 25, expected 50"):
        run_candidates(tmp_path, space, best, every=1)


def test_the_rule_keeps_the_largest_gain_clear_of_zero_else_flat():
    from wgripper.validate.select import choose

    def g(m, lo):
        return {"score": m, "score_ci": [lo, m + 0.05]}

    assert choose({"final": g(0.08, -0.01), "generation 10": g(0.05, 0.01), "generation 20": g(0.06, 0.02)}) \
        == "generation 20"
    assert choose({"final": g(0.10, -0.02), "generation 10": g(-0.03, -0.08)}) == "flat"
    assert choose({}) == "flat"


def test_reference_command_on_a_tiny_run_chooses_and_judges_in_both_engines(tmp_path, capsys):
    pytest.importorskip("mujoco")
    import trimesh

    from wgripper.cli import main
    from wgripper.gripper.io import load_design
    from wgripper.search.design_run import BUDGETS, DesignRunConfig, EvalConfig, run_design

    parts = tmp_path / "parts"
    parts.mkdir()
    trimesh.creation.box((40.0, 30.0, 60.0)).export(parts / "a.stl")
    trimesh.creation.box((50.0, 35.0, 45.0)).export(parts / "b.stl")
    cfg = DesignRunConfig(dataset=str(parts), units="mm", mass=0.15, seed=1, workers=1, search=BUDGETS["tiny"],
                          evaluation=EvalConfig(trials_per_object=1, robustness=False))
    run = tmp_path / "run"
    run_design(cfg, run)
    # A tiny search keeps the flat fingers as its incumbent: give its last generation another one, so that a
    # candidate goes through both engines.
    space = DesignSpace()
    last = sorted((run / "trials").glob("gen_*.npz"))[-1]
    bumped = np.clip(space.neutral + np.random.default_rng(2).normal(0.0, 0.05, space.size), 0.0, 1.0)
    _log(last, [space.neutral, bumped])
    assert main(["reference", str(run), "--trials", "2", "--every", "1", "--heldout-trials", "1",
                 "--resamples", "200"]) == 0
    rep = json.loads((run / "reference_selection.json").read_text())
    assert rep["split"] == "train" and rep["object_count"] == 2 and rep["trials_per_object"] == 2
    assert list(rep["candidates"]) == [f"generation {last.stem[-1]}"]
    np.testing.assert_allclose(rep["candidates"][f"generation {last.stem[-1]}"]["design"], bumped, atol=1e-6)
    for c in rep["candidates"].values():
        for engine in ("mujoco", "wgripper"):
            gain = c[engine]["gain"]
            assert gain["score_ci"][0] <= gain["score"] <= gain["score_ci"][1]
            assert c[engine]["success"]["trials"] == 4
    # Two boxes gripped at 15 N hold in every trial with any fingers: nothing clears zero, flat is kept.
    assert rep["flat"]["mujoco"]["score"] == 1.0 and rep["chosen"] == "flat"
    u, space = load_design(run / "reference_design.json")
    np.testing.assert_allclose(u, space.neutral)
    held = json.loads((run / "reference_heldout.json").read_text())
    assert held["design"].endswith("reference_design.json") and held["reference_choice"] == "flat"
    assert held["gain"]["mujoco"]["score"] == 0.0 and held["gain"]["wgripper"]["score"] == 0.0
    assert (run / "reference_selection.png").stat().st_size > 0
    assert rep["fingers"]["checks_pass"] and (run / "reference_fingers" / "checks.json").is_file()
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["chosen"] == "flat"


def test_reference_command_refuses_what_is_not_a_run(tmp_path, capsys):
    from wgripper.cli import main

    assert main(["reference", str(tmp_path / "nothing")]) == 2
    assert "expected a finished design-run directory" in capsys.readouterr().err
    assert main(["reference", str(tmp_path), "--trials", "0"]) == 2
    assert "--trials must be >= 1" in capsys.readouterr().err


def test_design_with_reference_refuses_before_searching_when_mujoco_is_missing(tmp_path, capsys, monkeypatch):
    import sys

    from wgripper.cli import main

    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now raises ImportError
    assert main(["design", "--budget", "tiny", "--reference", "--out", str(tmp_path / "run")]) == 2
    assert "pip install 'wgripper[validate]'" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
