"""Reports on design methods (wgripper.search.reports, behind scripts/gen_calibration.py and
scripts/compare_methods.py): predicted against simulated gains of a gen run's checked proposals, two
methods on the same replayed trials; and compare.run_row reading a run under its summary's key (es-6 is a
plain-ES run)."""

import json
from pathlib import Path

import pytest

from wgripper.search import reports
from wgripper.search.compare import run_row


def _gen_run(path: Path) -> Path:
    path.mkdir()
    (path / "config.toml").write_text('dataset = "runs/parts"\n')
    checked = [{"design": "neutral", "round": 1, "predicted": 0.8, "predicted_mean": 0.8, "simulated": 0.7}]
    checked += [{"design": f"round 1 start {k}", "round": 1, "predicted": 0.0, "predicted_mean": 0.9 + 0.01 * k,
                 "simulated": 0.7 - 0.01 * k} for k in range(3)]
    checked += [{"design": f"round 2 start {k}", "round": 2, "predicted": 0.0, "predicted_mean": 0.6 + 0.01 * k,
                 "simulated": 0.7 + 0.01 * k} for k in range(3)]
    rounds = [{"neutral_mean_prediction": 0.8}, {"neutral_mean_prediction": 0.65}]
    (path / "gen_search.json").write_text(json.dumps({"checked": checked, "rounds": rounds, "chosen": "x"}))
    return path


def test_gains_optimism_and_ranking(tmp_path):
    r = reports.gen_calibration(_gen_run(tmp_path / "run"))
    one, two = r["rounds"]
    # Round 1: predicted +0.10..+0.12 over neutral, simulated 0..-0.02, and in the opposite order.
    assert one["predicted_gain"] == pytest.approx(0.11) and one["simulated_gain"] == pytest.approx(-0.01)
    assert one["optimism"] == pytest.approx(0.12) and one["rank_correlation"] == pytest.approx(-1.0)
    # Round 2 is judged against that round's own neutral prediction: -0.05..-0.03 against 0..+0.02.
    assert two["predicted_gain"] == pytest.approx(-0.04) and two["optimism"] == pytest.approx(-0.05)
    assert two["rank_correlation"] == pytest.approx(1.0) and two["best_simulated_gain"] == pytest.approx(0.02)
    assert reports.spearman([1, 1, 1], [1, 2, 3]) is None and reports.spearman([1, 2], [2, 1]) is None
    pooled = reports.pooled_calibration([r, r])
    assert pooled[0]["proposals"] == 6 and pooled[0]["optimism"] == pytest.approx(0.12)


def test_runs_without_neutral_predictions_are_refused(tmp_path):
    run = _gen_run(tmp_path / "run")
    rec = json.loads((run / "gen_search.json").read_text())
    rec["rounds"] = [{}, {}]
    (run / "gen_search.json").write_text(json.dumps(rec))
    with pytest.raises(ValueError, match="per-round neutral prediction"):
        reports.gen_calibration(run)


def test_control_runs_read_their_plain_es_summary(tmp_path):
    (tmp_path / "best_design.json").write_text(json.dumps({"score": 0.9}))
    summary = {"neutral": {"score": 0.7}, "es": {"score": 0.8}, "gain": {"score": 0.1, "score_ci": [0.0, 0.2]},
               "wall_s": 1.0, "simulated_trials": 10, "trials_per_object": 2}
    row = run_row(tmp_path, summary, "es-6", mujoco=False)
    assert row["designed"] == {"score": 0.8} and row["train_score"] == 0.9


def test_a_bullet_row_replays_a_cross_check_that_has_no_bullet_replay(tmp_path, monkeypatch):
    """run_row(bullet=True): a RUN/crosscheck.json without Bullet's gain is made again with Bullet (the
    replay stubbed here); one with it is read as it is."""
    import wgripper.validate.crosscheck as cc

    g = {"score": 0.1, "score_ci": [0.0, 0.2]}
    agreement = {d: {"grasp": 1.0, "shake": 1.0} for d in ("flat", "designed")}
    (tmp_path / "best_design.json").write_text(json.dumps({"score": 0.9}))
    report = {"gain": {"wgripper": g, "mujoco": g}, "agreement": agreement}
    (tmp_path / "crosscheck.json").write_text(json.dumps(report))
    calls = []

    def replay(run, trials, **kw):
        calls.append(kw.get("bullet"))
        return {"gain": {"wgripper": g, "mujoco": g, "bullet": g}, "agreement": agreement}

    monkeypatch.setattr(cc, "crosscheck_run", replay)
    summary = {"neutral": {"score": 0.7}, "es": {"score": 0.8}, "gain": g, "wall_s": 1.0, "simulated_trials": 10,
               "trials_per_object": 2}
    assert "bullet_gain" not in run_row(tmp_path, summary, "es", mujoco=True) and calls == []
    assert run_row(tmp_path, summary, "es", mujoco=True, bullet=True)["bullet_gain"] == g and calls == [True]
    # written back, so the next call reads it
    assert run_row(tmp_path, summary, "es", mujoco=True, bullet=True)["bullet_gain"] == g and calls == [True]


def _crosscheck(designed: dict, seed: int = 5) -> dict:
    """A cross-check report of two objects x 2 trials whose designed labels are ``designed[engine]``
    ([objects, trials] of (grasp, shake))."""
    trials = [{"object": name, "trial": k,
               "designed": {e: {"grasp": designed[e][o][k][0], "shake": designed[e][o][k][1]} for e in designed}}
              for o, name in enumerate(("a", "b")) for k in range(2)]
    return {"objects": [{"name": "a"}, {"name": "b"}], "trials": trials, "trials_per_object": 2, "seed": seed}


def test_methods_compared_trial_for_trial():
    yes, half, no = (True, True), (True, False), (False, False)
    a = _crosscheck({"wgripper": [[yes, yes], [yes, half]], "mujoco": [[half, half], [no, no]]})
    b = _crosscheck({"wgripper": [[half, half], [yes, half]], "mujoco": [[half, half], [half, no]]})
    rep = reports.compare_designs({0: (a, b)})
    s0 = rep["per_seed"][0]
    assert s0["wgripper"]["a"] == pytest.approx(0.875) and s0["wgripper"]["difference"] == pytest.approx(0.25)
    assert s0["mujoco"]["difference"] == pytest.approx(-0.125)
    assert rep["all_seeds"]["wgripper"]["difference"] == pytest.approx(0.25) and rep["objects"] == 2
    held = {"wgripper": [[yes, yes], [yes, yes]], "mujoco": [[yes, yes], [yes, yes]]}
    with pytest.raises(ValueError, match="different trials"):  # seed 1's runs replayed on other trials
        reports.compare_designs({0: (a, b), 1: (_crosscheck(held), _crosscheck(held, seed=6))})
    broken = json.loads(json.dumps(a))
    broken["trials"] = broken["trials"][:-1]
    with pytest.raises(ValueError, match="trials missing"):
        reports.designed_scores(broken)
