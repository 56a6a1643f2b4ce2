"""Confidence intervals for success metrics."""

from __future__ import annotations

import numpy as np

Z95 = 1.959963984540054


def wilson(successes: float, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial rate."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (float(centre - half), float(centre + half))


def normal_ci(x: np.ndarray, z: float = Z95) -> tuple[float, float, float]:
    """(mean, mean - z se, mean + z se) of the values x, unclipped (for differences and slopes)."""
    x = np.asarray(x, dtype=np.float64).ravel()
    if x.size == 0:
        return (float("nan"),) * 3
    m = float(x.mean())
    if x.size == 1:
        return (m, m, m)
    half = z * float(x.std(ddof=1)) / np.sqrt(x.size)
    return (m, m - half, m + half)


def mean_ci(x: np.ndarray, z: float = Z95) -> tuple[float, float, float]:
    """(mean, low, high): normal-approximation 95% interval of the mean of per-trial values in [0, 1]."""
    m, lo, hi = normal_ci(x, z)
    if np.isnan(m):
        return (m, lo, hi)
    return (m, max(0.0, lo), min(1.0, hi))


OBJECT_INTERVAL = "95% bootstrap over objects, trials nested"
"""What the intervals of ``success_table`` and ``paired_gain`` are, for trials given per object."""


def success_table(score: np.ndarray, grasp: np.ndarray, shake: np.ndarray) -> dict:
    """Score, grasp and shake with 95% intervals.

    Trials given per object, shape [objects, trials], get intervals that resample objects (a two-stage
    bootstrap, ``bootstrap_over_objects``): a set's objects are the sample, its trials of one object are
    not independent. Trials given flat (1-D) get per-trial intervals (normal for the score, Wilson for
    the rates).
    """
    score, grasp, shake = (np.asarray(a, dtype=np.float64) for a in (score, grasp, shake))
    n = int(score.size)
    if score.ndim >= 2 and n:
        stacked = np.stack([a.reshape(-1, a.shape[-1]) for a in (score, grasp, shake)])
        m, lo, hi = bootstrap_over_objects(stacked)
        return {
            "score": float(m[0]), "score_ci": [float(lo[0]), float(hi[0])],
            "grasp": float(m[1]), "grasp_ci": [float(lo[1]), float(hi[1])],
            "shake": float(m[2]), "shake_ci": [float(lo[2]), float(hi[2])],
            "trials": n, "objects": int(stacked.shape[1]), "interval": OBJECT_INTERVAL,
        }
    s, lo, hi = mean_ci(score)
    g, k = float(np.sum(grasp)), float(np.sum(shake))
    return {
        "score": s, "score_ci": [lo, hi],
        "grasp": g / n if n else float("nan"), "grasp_ci": list(wilson(g, n)),
        "shake": k / n if n else float("nan"), "shake_ci": list(wilson(k, n)),
        "trials": n, "interval": "95% over trials",
    }


def paired_gain(designed: np.ndarray, neutral: np.ndarray) -> dict:
    """The paired difference designed - neutral of per-trial values on the same trials, shape [objects,
    trials]: mean and a 95% interval that resamples objects (``bootstrap_over_objects``)."""
    diff = np.asarray(designed, dtype=np.float64) - np.asarray(neutral, dtype=np.float64)
    if diff.ndim < 2:
        raise ValueError(f"paired_gain needs per-object trials, shape [objects, trials], got {diff.shape}")
    m, lo, hi = bootstrap_over_objects(diff.reshape(-1, diff.shape[-1]))
    return {"score": m, "score_ci": [lo, hi], "interval": OBJECT_INTERVAL}


def paired_gains(designed: dict, neutral: dict, keys: tuple[str, ...] = ("score", "grasp", "shake"),
                 resamples: int = 2000, seed: int = 0) -> dict:
    """``paired_gain`` of several per-trial values at once (e.g. score, grasp and shake, each [objects,
    trials] under its key), resampled with the same objects and trials so the intervals are paired:
    {key: mean, key_ci: [low, high]} for every key."""
    diff = np.stack([np.asarray(designed[k], dtype=np.float64) - np.asarray(neutral[k], dtype=np.float64)
                     for k in keys])
    if diff.ndim != 3:
        raise ValueError(f"paired_gains needs per-object trials, shape [objects, trials], got {diff.shape[1:]}")
    m, lo, hi = bootstrap_over_objects(diff, resamples, seed)
    out = {}
    for i, k in enumerate(keys):
        out[k] = float(m[i])
        out[f"{k}_ci"] = [float(lo[i]), float(hi[i])]
    return out


def bootstrap_over_objects(
    values: np.ndarray,
    resamples: int = 2000,
    seed: int = 0,
    level: float = 0.95,
    nested: bool = True,
) -> tuple:
    """(mean, low, high): percentile bootstrap interval of the mean over objects and trials.

    Objects are the unit of resampling (drawn with replacement), and with ``nested`` each drawn object's
    trials are drawn again with replacement inside it (a two-stage bootstrap): trials of one object are
    not independent, so an interval over pooled trials is too narrow.

    Args:
        values: per-trial values, shape [..., object_count, trial_count]; the leading axes (e.g. several
            statistics or engines) are resampled with the same indices, so their intervals are paired.
        resamples: bootstrap resamples (at least 2000 for a 95% interval is usual).
        seed: seed of the resampling.
        level: coverage of the interval, in (0, 1).

    Returns:
        (mean over all trials, low, high), floats for 2-D input, else arrays of shape values.shape[:-2].
    """
    x = np.asarray(values, dtype=np.float64)
    if x.ndim < 2 or x.shape[-1] < 1 or x.shape[-2] < 1:
        raise ValueError(f"values must have shape [..., objects, trials] with both >= 1, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("values must be finite")
    if not (isinstance(resamples, (int, np.integer)) and resamples >= 1):
        raise ValueError(f"resamples must be a positive integer, got {resamples!r}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    O, T = x.shape[-2:]
    rng = np.random.default_rng(seed)
    means = np.empty((resamples, *x.shape[:-2]))
    chunk = max(1, 2_000_000 // (O * T))  # bounds the [chunk, ..., O, T] gather
    for start in range(0, resamples, chunk):
        n = min(chunk, resamples - start)
        obj = rng.integers(0, O, size=(n, O))
        trial = rng.integers(0, T, size=(n, O, T)) if nested else np.broadcast_to(np.arange(T), (n, O, T))
        means[start:start + n] = np.moveaxis(x[..., obj[..., None], trial], -3, 0).mean(axis=(-2, -1))
    alpha = (1.0 - level) / 2.0
    lo, hi = np.quantile(means, [alpha, 1.0 - alpha], axis=0)
    m = x.mean(axis=(-2, -1))
    if x.ndim == 2:
        return float(m), float(lo), float(hi)
    return m, lo, hi
