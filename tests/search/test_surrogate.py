"""The learned model as a designer: batched writes, multi-start ascent, --method gen and --method es-gen."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from wgripper.config import CONTACT_REVISION, PROTOCOL_VERSION
from wgripper.gripper.design import DesignSpace
from wgripper.learn.gen import GEN, DeepSets, combine
from wgripper.learn.train import TrainConfig, build_model, save_model
from wgripper.search.design_run import BUDGETS, DesignRunConfig, EvalConfig, SurrogateConfig, run_design
from wgripper.search.surrogate import SHIPPED_MODEL, Surrogate, load_ensemble, member_dirs, starts_around

SMALL = SurrogateConfig(objects=2, poses=1, starts=4, steps=3, check=2, check_trials=40, keep=2, adapt_every=1,
                        adapt_steps=2)
CFG = DesignRunConfig(dataset="boxes", dataset_count=5, seed=3, workers=1, search=BUDGETS["tiny"],
                      evaluation=EvalConfig(trials_per_object=1, robustness=False), surrogate=SMALL)


@pytest.fixture(scope="module")
def tiny_ensemble(tmp_path_factory):
    """Two small untrained members (a GEN and DeepSets), saved as 'wgripper gen train' saves models."""
    root = tmp_path_factory.mktemp("ensemble")
    for name in ("gen", "deepsets"):
        cfg = TrainConfig(model=name, hidden=8, steps=1)
        torch.manual_seed(0)
        (root / name).mkdir()
        save_model(build_model(cfg), cfg, root / name)
    return root


@pytest.mark.parametrize("cls", [GEN, DeepSets])
def test_writes_of_disjoint_point_sets_combine_to_the_whole(cls):
    torch.manual_seed(0)
    model = cls(hidden=16) if cls is DeepSets else cls(hidden=16, steps=2)
    pts, flags, d = torch.randn(3, 40, 3) * 0.03, torch.randint(0, 3, (3, 40)), torch.rand(3)
    whole = model(pts, flags, d)
    parts = combine(model.scatter(pts[:, :15], flags[:, :15]), model.scatter(pts[:, 15:], flags[:, 15:]))
    torch.testing.assert_close(model.finish(parts, d), whole, rtol=1e-5, atol=1e-6)


def test_batched_ascent_is_each_start_on_its_own(tiny_ensemble):
    models, names = load_ensemble(tiny_ensemble)
    assert names == ["deepsets", "gen"]
    space = DesignSpace()
    clouds = np.random.default_rng(0).normal(0, 0.02, (3, 128, 3)).astype(np.float32)
    sur = Surrogate(models, clouds, 1.0, space, penalty=0.5)
    starts = starts_around(space.neutral, 3, 0.1, seed=0)
    # Paired batched prediction equals the model on the concatenated point clouds.
    from wgripper.learn.points import FLAG_OBJECT, finger_cloud, finger_flags

    u = torch.tensor(starts, dtype=torch.float32)
    fingers = finger_cloud(u, space, sur.pad)
    pts = torch.cat([fingers[1:2].expand(3, -1, -1), torch.tensor(clouds)], 1)
    flags = torch.tensor(np.concatenate([finger_flags(sur.pad.shape[0]), np.full(128, FLAG_OBJECT)])).expand(3, -1)
    direct = torch.sigmoid(models[1](pts, flags, torch.ones(3))).mean(-1).mean()
    with torch.no_grad():
        assert float(sur.predict(u)[1, 1]) == pytest.approx(float(direct), rel=1e-5)
    # One backward over the batch gives each start the gradient it has alone.
    ub = u.clone().requires_grad_(True)
    sur.objective(sur.predict(ub)).sum().backward()
    alone = u[2:3].clone().requires_grad_(True)
    sur.objective(sur.predict(alone)).sum().backward()
    torch.testing.assert_close(ub.grad[2], alone.grad[0], rtol=1e-4, atol=1e-7)
    # The ascent climbs and keeps to its trust region and the bounds.
    before, _ = sur.score(starts)
    final, curve = sur.ascend(starts, steps=5, lr=0.05, radius=0.1)
    after, _ = sur.score(final)
    assert len(curve) == 5 and after.mean() > before.mean()
    assert np.all(np.abs(final - starts) <= 0.1 + 1e-6) and final.min() >= 0 and final.max() <= 1


def test_model_folders_and_the_shipped_ensemble(tmp_path, tiny_ensemble):
    assert member_dirs(tiny_ensemble / "gen") == [tiny_ensemble / "gen"]
    with pytest.raises(FileNotFoundError, match="not a folder"):
        member_dirs(tmp_path / "missing")
    with pytest.raises(FileNotFoundError, match="holds no model.pt"):
        member_dirs(tmp_path)
    # The shipped ensemble: package data, trained on labels of this protocol version and this contact revision
    # (a contact change that moves labels must ship a model retrained on them), predicting probabilities.
    members = member_dirs("")
    assert members[0].parent == SHIPPED_MODEL and len(members) >= 2
    for d in members:
        made = json.loads((d / "model.json").read_text())
        assert made["protocol_version"] == PROTOCOL_VERSION and made.get("contact_revision") == CONTACT_REVISION
    models, _ = load_ensemble("")
    clouds = np.random.default_rng(1).normal(0, 0.02, (2, 128, 3)).astype(np.float32)
    score, mean = Surrogate(models, clouds, 1.0, DesignSpace()).score(DesignSpace().neutral[None])
    assert np.all((mean > 0) & (mean < 1)) and np.isfinite(score).all()


def test_bad_method_settings(capsys):
    with pytest.raises(ValueError, match="method must be one of"):
        DesignRunConfig(method="random")
    with pytest.raises(ValueError, match="plain ES"):
        DesignRunConfig(method="es-gen")  # the curriculum is on by default
    with pytest.raises(ValueError, match="surrogate.radius"):
        SurrogateConfig(radius=0.0)
    from wgripper.cli import main

    assert main(["design", "--out", "x", "--model", "m"]) == 2
    assert "--model is for --method gen or es-gen" in capsys.readouterr().err


def test_gen_method_proposes_checks_and_judges(tmp_path, tiny_ensemble):
    cfg = dataclasses.replace(CFG, method="gen", surrogate=dataclasses.replace(SMALL, model=str(tiny_ensemble)))
    stages = []
    summary = run_design(cfg, tmp_path / "g", finish_fn=lambda stage, done, total: stages.append(stage))
    assert summary["method"] == "gen" and summary["simulated_trials"] <= SMALL.check_trials
    assert {"gen proposals, round 2", "simulated check, round 1", "held-out evaluation", "export"} <= set(stages)
    search = json.loads((tmp_path / "g" / "gen_search.json").read_text())
    assert len(search["checked"]) == 1 + SMALL.rounds * SMALL.check and search["checked"][0]["design"] == "neutral"
    assert [c["round"] for c in search["checked"]] == [1] * (1 + SMALL.check) + [2] * SMALL.check
    assert "adapt" in search["rounds"][0] and "adapt" not in search["rounds"][-1]
    sims = [c["simulated"] for c in search["checked"]]
    chosen = search["checked"][int(np.argmax(sims))]["design"]
    assert search["chosen"] == chosen == summary["gen_chosen"]
    assert (tmp_path / "g" / "gen_search.png").is_file() and summary["fingers"]["checks_pass"]
    assert summary["neutral"]["trials"] == summary["gen"]["trials"] > 0
    # Finished: a resume returns the summary, a fresh start refuses the folder.
    assert run_design(cfg, tmp_path / "g", resume=True) == json.loads((tmp_path / "g" / "summary.json").read_text())
    with pytest.raises(ValueError, match="finished run"):
        run_design(cfg, tmp_path / "g")


def test_es_gen_simulates_only_what_the_model_keeps_and_resumes_exactly(tmp_path, tiny_ensemble):
    cfg = dataclasses.replace(CFG, method="es-gen", curriculum=dataclasses.replace(CFG.curriculum, enabled=False),
                              surrogate=dataclasses.replace(SMALL, model=str(tiny_ensemble)))
    straight = run_design(cfg, tmp_path / "a")
    rows = [json.loads(x) for x in (tmp_path / "a" / "generations.jsonl").read_text().splitlines()]
    s = cfg.search
    for r in rows:  # keep members + the CMA mean + the incumbent, on every generation's objects and trials
        assert r["screened_out"] == s.popsize - SMALL.keep
        assert r["trials"] == (SMALL.keep + 2) * min(s.objects_per_generation, 4) * s.trials_per_object
        assert "adapt" in r and r["adapt"]["rows"] > 0  # adapted every generation here
    assert straight["method"] == "es-gen" and straight["screened_out"] == s.generations * (s.popsize - SMALL.keep)
    run_design(cfg, tmp_path / "b", stop_after=1)
    resumed = run_design(cfg, tmp_path / "b", resume=True)
    again = [json.loads(x) for x in (tmp_path / "b" / "generations.jsonl").read_text().splitlines()]
    assert [r["cma_mean"] for r in again] == [r["cma_mean"] for r in rows]  # the adapted model came back too
    assert resumed["gain"] == straight["gain"]
