import dataclasses
import json

import numpy as np
import pytest

from wgripper.search.design_run import BUDGETS, DesignRunConfig, generation_seed, reevaluate, run_design, run_objects
from wgripper.search.reports import curriculum_summary
from wgripper.sim.trials import run_trials

CFG = DesignRunConfig(dataset="boxes", dataset_count=5, seed=3, workers=1, search=BUDGETS["tiny"])

KEYS = ("generation", "d", "p", "next_d", "next_p", "best", "mean", "cma_mean", "incumbent", "sigma", "trials")


def _records(run):
    return [{k: r[k] for k in KEYS} for r in map(json.loads, (run / "generations.jsonl").read_text().splitlines())]


def test_resumed_run_continues_exactly(tmp_path):
    straight = tmp_path / "straight"
    summary = run_design(CFG, straight)
    assert (straight / "summary.json").is_file() and (straight / "fitness.png").is_file()
    assert (straight / "curriculum.png").is_file() and (straight / "config.toml").is_file()
    assert summary["neutral"]["trials"] == summary["cl"]["trials"] > 0
    assert (straight / "fingers" / "design_left.stl").is_file() and summary["fingers"]["checks_pass"]

    broken = tmp_path / "broken"
    part = run_design(CFG, broken, stop_after=1)
    assert part == {"generations_done": 1, "finished": False}
    # how a run executes may change on resume (here the executor); what it computes may not
    run_design(dataclasses.replace(CFG, executor="inprocess"), broken, resume=True)
    assert _records(broken) == _records(straight)
    assert 'executor = "inprocess"' in (broken / "config.toml").read_text()
    a = json.loads((straight / "best_design.json").read_text())["design"]
    b = json.loads((broken / "best_design.json").read_text())["design"]
    np.testing.assert_array_equal(a, b)

    # The recorded score is the design's own at D on every training object (the final selection's
    # trials), never a curriculum generation's score at d < D.
    best = json.loads((straight / "best_design.json").read_text())
    assert best["score_at"] == {"difficulty": CFG.curriculum.target, "objects": "every training object"}
    train, _ = run_objects(CFG)
    res = run_trials(np.array(best["design"]), train.objects, CFG.search.trials_per_object,
                     CFG.curriculum.target, CFG.protocol(), seed=generation_seed(CFG.seed, 10**6))
    assert best["score"] == pytest.approx(res.score.mean(), abs=1e-9)

    # Below D the population is shaken at d, and the CMA mean challenges the incumbent at D.
    D = CFG.curriculum.target
    records = [json.loads(line) for line in (straight / "generations.jsonl").read_text().splitlines()]
    below = [r for r in records if r["d"] < D - 1e-9]
    assert below and all(r["incumbent_at"] == D for r in below)
    for r in below:
        with np.load(straight / "trials" / f"gen_{r['generation']:04d}.npz") as z:
            index, shaken = z["design_index"], z["difficulty"]
        last = index.max()
        np.testing.assert_allclose(shaken[index >= last - 1], D)
        np.testing.assert_allclose(shaken[index < last - 1], r["d"], atol=1e-6)
        assert r["trials"] == len(index)
    cur = curriculum_summary(straight)
    assert cur["method"] == "cl" and cur["generations"] == len(records) and cur["p_patience"] == CFG.curriculum.p_patience
    assert cur["at_D"] + cur["below_D"] == len(records) and cur["incumbent_at"] == {"d": 0, "D": len(records)}
    assert cur["simulated_trials"] == summary["simulated_trials"] and cur["heldout"]["gain"] == summary["gain"]["score"]

    # The paired gain is the per-trial difference of the two designs on the same trials.
    g = summary["gain"]
    assert g["score_ci"][0] <= g["score"] <= g["score_ci"][1]
    assert g["score"] == pytest.approx(summary["cl"]["score"] - summary["neutral"]["score"])
    # Re-evaluation with more trials: new trials, written beside the run, summary untouched.
    again = reevaluate(straight, 3)
    assert again["trials_per_object"] == 3 and again["cl"]["trials"] == 3 * summary["test_objects"]
    assert again["seed"] != summary["seed"]
    assert json.loads((straight / "heldout_t3.json").read_text()) == json.loads(json.dumps(again))
    assert json.loads((straight / "summary.json").read_text())["trials_per_object"] == summary["trials_per_object"]
    with pytest.raises(FileNotFoundError, match="not a finished design run"):
        reevaluate(broken.parent / "nothing", 3)


def test_refuses_to_overwrite_and_bad_resume(tmp_path):
    run_design(CFG, tmp_path / "r", stop_after=1)
    with pytest.raises(ValueError, match="already holds a run"):
        run_design(CFG, tmp_path / "r")
    other = DesignRunConfig(dataset="boxes", dataset_count=5, seed=4, workers=1, search=BUDGETS["tiny"])
    with pytest.raises(ValueError, match="config differs .* in seed;"):
        run_design(other, tmp_path / "r", resume=True)
    with pytest.raises(FileNotFoundError, match="checkpoint"):
        run_design(CFG, tmp_path / "nothing", resume=True)


def test_resume_refuses_a_run_of_another_protocol_version(tmp_path):
    from wgripper.config import PROTOCOL_VERSION

    run = tmp_path / "r"
    run_design(CFG, run, stop_after=1)
    config = (run / "config.toml").read_text()
    assert f"protocol_version = {PROTOCOL_VERSION}" in config and "[design_space]" in config
    for text in (config.replace(f"protocol_version = {PROTOCOL_VERSION}", "protocol_version = 1"),
                 config.replace(f"protocol_version = {PROTOCOL_VERSION}\n", "")):  # unrecorded counts as v1
        (run / "config.toml").write_text(text)
        with pytest.raises(ValueError, match=f"PROTOCOL v1, but this wgripper implements PROTOCOL v{PROTOCOL_VERSION}"):
            run_design(CFG, run, resume=True)
    assert _records(run)[-1]["generation"] == 1  # nothing was simulated or lost


def test_mirrored_design_run_end_to_end(tmp_path, capsys):
    import dataclasses

    from wgripper.cli import main
    from wgripper.config import CONTACT_REVISION, PROTOCOL_VERSION

    cfg = dataclasses.replace(CFG, search=dataclasses.replace(BUDGETS["tiny"], generations=1, mirrored=True))
    stages = []
    summary = run_design(cfg, tmp_path / "m", finish_fn=lambda stage, done, total: stages.append(stage))
    assert {"final selection", "held-out evaluation", "export"} <= set(stages)
    best = json.loads((tmp_path / "m" / "best_design.json").read_text())
    assert len(best["design"]) == 25 and best["design_space"]["mirrored"] is True
    assert summary["protocol_version"] == PROTOCOL_VERSION and summary["design_space"]["mirrored"] is True
    # The contact revision is recorded in each of the run's files, and its config.toml still loads.
    assert summary["contact_revision"] == best["contact_revision"] == CONTACT_REVISION
    assert "contact_revision" in (tmp_path / "m" / "config.toml").read_text()
    assert DesignRunConfig.from_toml(tmp_path / "m" / "config.toml") == cfg
    assert summary["neutral"]["trials"] == summary["cl"]["trials"] > 0 and summary["fingers"]["checks_pass"]
    # The CLI's reevaluate wraps design_run.reevaluate.
    assert main(["reevaluate", str(tmp_path / "m"), "--trials", "1"]) == 0
    again = json.loads((tmp_path / "m" / "heldout_t1.json").read_text())
    assert again["design_space"]["mirrored"] is True and again["cl"]["trials"] == summary["test_objects"]
    assert "paired" in capsys.readouterr().out
    # A GEN dataset takes the mirrored run's best design and logged trials as two-finger designs.
    from wgripper.learn.data import DatasetConfig, generate_dataset, load_columns

    generate_dataset(DatasetConfig(families=("boxes",), designs=2, objects_per_family=5, workers=1, logs_per_run=8),
                     tmp_path / "d", runs=[tmp_path / "m"])
    data = load_columns(tmp_path / "d")
    assert data["design"].shape[1] == 50 and (data["design_id"] == -1).sum() == 8
    logged = data["design"][data["design_id"] == -1]
    np.testing.assert_array_equal(logged[:, :25], logged[:, 25:])


def test_warped_design_run_end_to_end_and_what_refuses_it(tmp_path):
    from wgripper.gripper.design import WARP_SIZE
    from wgripper.learn.data import DatasetConfig, generate_dataset

    cfg = dataclasses.replace(CFG, search=dataclasses.replace(BUDGETS["tiny"], generations=1, warped=True))
    summary = run_design(cfg, tmp_path / "w")
    best = json.loads((tmp_path / "w" / "best_design.json").read_text())
    assert len(best["design"]) == 2 * (25 + WARP_SIZE) and best["design_space"]["kind"] == "warped-heightfield"
    assert summary["design_space"]["kind"] == "warped-heightfield" and summary["fingers"]["checks_pass"]
    assert DesignRunConfig.from_toml(tmp_path / "w" / "config.toml") == cfg
    # A relief config does not take the warped run's record, the learned model's methods refuse the space, and a
    # GEN dataset (relief designs) refuses the run.
    text = (tmp_path / "w" / "config.toml").read_text().replace("warped = true", "warped = false")
    (tmp_path / "relief.toml").write_text(text)
    with pytest.raises(ValueError, match="contradicts"):
        DesignRunConfig.from_toml(tmp_path / "relief.toml")
    with pytest.raises(ValueError, match="relief space"):
        dataclasses.replace(cfg, method="gen", curriculum=dataclasses.replace(cfg.curriculum, enabled=False))
    with pytest.raises(ValueError, match="warped"):
        generate_dataset(DatasetConfig(families=("boxes",), designs=2, objects_per_family=5, workers=1),
                         tmp_path / "d", runs=[tmp_path / "w"])


def test_bad_input_fails_before_simulation(tmp_path):
    with pytest.raises(ValueError, match="unknown dataset"):
        run_design(DesignRunConfig(dataset="nope", workers=1), tmp_path / "x")
    assert not (tmp_path / "x").exists()
    with pytest.raises(ValueError, match="workers"):
        DesignRunConfig(workers=0)


def test_run_on_ray_resumes_and_matches_the_local_run(tmp_path):
    pytest.importorskip("ray")
    import dataclasses

    local = tmp_path / "local"
    run_design(CFG, local, evaluate=False)
    on_ray = dataclasses.replace(CFG, executor="ray", workers=2)
    ray_dir = tmp_path / "ray"
    run_design(on_ray, ray_dir, stop_after=1, evaluate=False)
    run_design(on_ray, ray_dir, resume=True, evaluate=False)
    assert _records(ray_dir) == _records(local)


def test_a_runs_shake_turn_limit_reaches_its_protocol_and_its_config_file(tmp_path):
    from wgripper.cli import _parser
    from wgripper.search.cli import build_config

    cfg = build_config(_parser().parse_args(["design", "--dataset", "boxes", "--shake-turn-limit", "30",
                                             "--out", str(tmp_path / "r")]))
    assert cfg.shake_turn_limit == 30.0 and cfg.protocol().trial.shake_turn_limit == 30.0
    (tmp_path / "c.toml").write_text(cfg.to_toml())
    assert DesignRunConfig.from_toml(tmp_path / "c.toml") == cfg
    # The default is PROTOCOL v3's test, with no bound.
    assert DesignRunConfig().protocol().trial.shake_turn_limit == 180.0
    with pytest.raises(ValueError, match="shake_turn_limit"):
        DesignRunConfig(shake_turn_limit=200.0)


def test_a_run_recorded_before_the_curriculum_fields_reads_as_it_ran(tmp_path):
    text = CFG.to_toml()
    assert "p_patience = 5" in text and "judge_at_target = true" in text
    old = "\n".join(line for line in text.splitlines() if not line.startswith(("p_patience", "judge_at_target")))
    (tmp_path / "old.toml").write_text(old)
    cur = DesignRunConfig.from_toml(tmp_path / "old.toml").curriculum
    assert (cur.p_patience, cur.judge_at_target) == (0, False)
    # a hand-written file (no recorded protocol version) gets today's defaults
    hand = "\n".join(line for line in old.splitlines() if not line.startswith(("protocol_version", "contact_revision")))
    (tmp_path / "hand.toml").write_text(hand)
    cur = DesignRunConfig.from_toml(tmp_path / "hand.toml").curriculum
    assert (cur.p_patience, cur.judge_at_target) == (5, True)
