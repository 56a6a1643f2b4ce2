"""Intervals of success figures: objects are the sample, not their trials."""

import numpy as np
import pytest

from wgripper.stats import (OBJECT_INTERVAL, cosine_interval, directional_cosine, estimate_reliability, paired_gain,
                            paired_gains, success_table)


def test_object_intervals_see_spread_between_objects_that_per_trial_intervals_miss():
    # 20 objects, 64 trials each: half the objects always succeed, half never. Per trial that looks like
    # 1,280 coin flips (interval +-0.03); over objects it is 20 draws of 0 or 1 (about +-0.2).
    score = np.repeat(np.array([1.0, 0.0] * 10)[:, None], 64, axis=1)
    per_object = success_table(score, score > 0.5, score > 0.5)
    pooled = success_table(score.ravel(), score.ravel() > 0.5, score.ravel() > 0.5)
    assert per_object["interval"] == OBJECT_INTERVAL and per_object["objects"] == 20
    assert per_object["score"] == pooled["score"] == 0.5
    width = per_object["score_ci"][1] - per_object["score_ci"][0]
    assert width > 0.3 and pooled["score_ci"][1] - pooled["score_ci"][0] < 0.1
    for key in ("grasp", "shake"):
        lo, hi = per_object[f"{key}_ci"]
        assert lo < 0.5 < hi and hi - lo > 0.3


def test_paired_gain_resamples_objects_and_refuses_flat_trials():
    rng = np.random.default_rng(0)
    neutral = (rng.random((20, 8)) < 0.5).astype(float)
    designed = neutral.copy()
    designed[:5] = 1.0  # the design helps on 5 objects only
    g = paired_gain(designed, neutral)
    assert g["score"] == pytest.approx((designed - neutral).mean())
    assert g["score_ci"][0] <= g["score"] <= g["score_ci"][1] and g["interval"] == OBJECT_INTERVAL
    assert paired_gain(neutral, neutral)["score_ci"] == [0.0, 0.0]
    with pytest.raises(ValueError, match="per-object trials"):
        paired_gain(designed.ravel(), neutral.ravel())


def test_paired_gains_are_paired_across_keys_and_match_the_single_gain():
    rng = np.random.default_rng(1)
    neutral = {k: (rng.random((12, 6)) < 0.6).astype(float) for k in ("grasp", "shake")}
    designed = {k: v.copy() for k, v in neutral.items()}
    designed["shake"][:4] = 1.0
    designed["grasp"] = designed["shake"].copy()  # grasp gain = shake gain trial for trial
    g = paired_gains(designed, neutral, keys=("grasp", "shake"), resamples=500, seed=3)
    assert g["shake"] == pytest.approx((designed["shake"] - neutral["shake"]).mean())
    assert g["shake_ci"][0] <= g["shake"] <= g["shake_ci"][1]
    # the same resampled objects for both keys: equal differences give equal intervals only if paired
    same = paired_gains({"a": designed["shake"], "b": designed["shake"]}, {"a": neutral["shake"], "b": neutral["shake"]},
                        keys=("a", "b"), resamples=500, seed=3)
    assert same["a_ci"] == same["b_ci"]
    single = paired_gain(designed["shake"], neutral["shake"])
    assert single["score"] == pytest.approx(g["shake"])
    with pytest.raises(ValueError, match="per-object trials"):
        paired_gains({"score": np.zeros(4)}, {"score": np.zeros(4)}, keys=("score",))


def test_estimate_reliability_tells_signal_from_noise():
    rng = np.random.default_rng(0)
    truth = rng.normal(size=50)
    noise_only = rng.normal(size=(50, 80))  # 80 objects, no signal: reliability near 0 (or below)
    se, rel = estimate_reliability(noise_only)
    assert se.shape == (50,) and np.allclose(se, 1 / np.sqrt(80), rtol=0.3)
    assert rel < 0.2
    strong = truth[:, None] + 0.1 * rng.normal(size=(50, 80))
    assert estimate_reliability(strong)[1] > 0.99
    # Half signal, half noise in the estimate's squared norm: its reliability is the squared cosine the
    # estimate has with the truth.
    half = truth[:, None] + np.sqrt(80) * rng.normal(size=(50, 80))
    est = half.mean(axis=1)
    cos = est @ truth / (np.linalg.norm(est) * np.linalg.norm(truth))
    assert abs(estimate_reliability(half)[1] - cos**2) < 0.2
    with pytest.raises(ValueError, match="at least 2 objects"):
        estimate_reliability(np.zeros((3, 1)))


def test_cosine_interval_excludes_zero_only_for_an_estimate_with_signal():
    rng = np.random.default_rng(1)
    g = rng.normal(size=50)
    noise = rng.normal(size=(50, 80))
    c, lo, hi = cosine_interval(g, noise)
    assert lo < 0 < hi and abs(c) < 0.4  # an estimate that is noise alone says nothing about g
    aligned = g[:, None] + 2.0 * rng.normal(size=(50, 80))
    c, lo, hi = cosine_interval(g, aligned)
    assert lo > 0.5 and lo < hi and c > 0.5
    with pytest.raises(ValueError, match="shape"):
        cosine_interval(g[:3], noise)


def test_directional_cosine_recovers_a_known_cosine():
    rng = np.random.default_rng(2)
    n, O = 50, 400
    grad = rng.normal(size=n)
    grad *= 0.2 / np.linalg.norm(grad)
    # A unit direction at 60 degrees to the gradient: cosine 0.5.
    ortho = rng.normal(size=n)
    ortho -= (ortho @ grad) / (grad @ grad) * grad
    v = 0.5 * grad / np.linalg.norm(grad) + np.sqrt(0.75) * ortho / np.linalg.norm(ortho)
    halves = [grad[:, None] + 0.6 * rng.normal(size=(n, O)) for _ in range(2)]  # each half half noise
    slope = grad @ v + 0.1 * rng.normal(size=O)
    c, lo, hi = directional_cosine(slope, *halves)
    assert lo < 0.5 < hi and abs(c - 0.5) < 0.2
    # The naive cosine with one noisy half is pulled far below the truth.
    assert cosine_interval(v, halves[0])[0] < 0.35
    with pytest.raises(ValueError, match="slope"):
        directional_cosine(slope[:3], *halves)
