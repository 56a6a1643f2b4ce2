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


def estimate_reliability(per_object: np.ndarray) -> tuple[np.ndarray, float]:
    """How much of a vector estimate is signal, from its per-object values.

    Args:
        per_object: shape [n, objects]: each object's value of every coordinate (e.g. a finite-difference
            gradient's per-object differences); the estimate is their mean over objects.

    Returns:
        (se [n], reliability): each coordinate's standard error over objects, and 1 - sum se^2 / |mean|^2,
        the share of the estimate's squared norm that is not noise. Its square root is the cosine the
        estimate can be expected to have with the true vector; at or below 0 the estimate is all noise.
    """
    x = np.asarray(per_object, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] < 2:
        raise ValueError(f"per_object must have shape [n, objects] with at least 2 objects, got {x.shape}")
    est = x.mean(axis=1)
    se = x.std(axis=1, ddof=1) / np.sqrt(x.shape[1])
    return se, float(1.0 - (se**2).sum() / max(float(est @ est), 1e-300))


def cosine_interval(g: np.ndarray, per_object: np.ndarray, resamples: int = 2000, seed: int = 0,
                    level: float = 0.95) -> tuple[float, float, float]:
    """(cos, low, high): the cosine between a vector ``g`` and an estimate given per object, shape
    [n, objects] (the estimate is the mean over objects), with a bootstrap interval that resamples
    objects. Noise in the estimate pulls the cosine toward 0 (by about the square root of its
    ``estimate_reliability``). The interval is the basic bootstrap, which corrects that pull to first
    order, so it can lie above the measured cosine: it is for the cosine with the noise-free mean, and
    says whether the measured cosine is above its noise."""
    g, x = np.asarray(g, dtype=np.float64), np.asarray(per_object, dtype=np.float64)
    if x.ndim != 2 or g.shape != (x.shape[0],) or x.shape[1] < 2:
        raise ValueError(f"g must have shape [n] and per_object [n, objects >= 2], got {g.shape} and {x.shape}")
    if not np.any(g):
        raise ValueError("g must not be zero")
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.shape[1], size=(resamples, x.shape[1]))
    est = x[:, idx].mean(axis=2).T  # [resamples, n]
    cos = est @ g / (np.maximum(np.linalg.norm(est, axis=1), 1e-300) * np.linalg.norm(g))
    m = x.mean(axis=1)
    point = float(m @ g / (max(np.linalg.norm(m), 1e-300) * np.linalg.norm(g)))
    alpha = (1.0 - level) / 2.0
    q_lo, q_hi = np.quantile(cos, [alpha, 1.0 - alpha])
    # The basic bootstrap interval: resampling adds noise, which pulls resampled cosines toward 0 beyond the
    # point estimate; reflecting the quantiles about the point estimate corrects that bias to first order.
    return point, float(max(-1.0, 2 * point - q_hi)), float(min(1.0, 2 * point - q_lo))


def directional_cosine(slope: np.ndarray, half_a: np.ndarray, half_b: np.ndarray, resamples: int = 2000,
                       seed: int = 0, level: float = 0.95) -> tuple[float, float, float]:
    """(cos, low, high): the cosine between a direction and the true gradient, as the measured slope along
    the direction over the gradient's norm, both from the same objects.

    Args:
        slope: per-object slope of the score along the unit direction, shape [objects].
        half_a, half_b: two estimates of the gradient on independent trials of those objects, per
            object, shape [n, objects]. Their noise is independent, so mean(a) . mean(b) estimates
            |gradient|^2 without the noise that inflates |mean(a)|^2.

    The interval resamples objects jointly in all three. The cosine is nan where the resampled norm
    estimate is not positive (the gradient is not resolved); such resamples count as unresolved, and
    the interval is then nan too if they are more than (1 - level) / 2 of them.
    """
    s = np.asarray(slope, dtype=np.float64)
    a, b = np.asarray(half_a, dtype=np.float64), np.asarray(half_b, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 2 or s.shape != (a.shape[1],) or s.size < 2:
        raise ValueError(f"slope must have shape [objects >= 2] and both halves [n, objects], got {s.shape}, "
                         f"{a.shape} and {b.shape}")

    def cos(idx):
        sq = np.einsum("...i,...i->...", a[:, idx].mean(axis=-1).T, b[:, idx].mean(axis=-1).T)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(sq > 0, s[idx].mean(axis=-1) / np.sqrt(np.abs(sq)), np.nan)

    rng = np.random.default_rng(seed)
    boot = cos(rng.integers(0, s.size, size=(resamples, s.size)))
    point = float(cos(np.arange(s.size)))
    alpha = (1.0 - level) / 2.0
    if np.mean(np.isnan(boot)) > alpha:
        return point, float("nan"), float("nan")
    # An unresolved resample counts as far as it can be from the point estimate (a conservative interval).
    boot = np.where(np.isnan(boot), -np.inf if point >= 0 else np.inf, boot)
    lo, hi = np.quantile(boot, [alpha, 1.0 - alpha])
    return point, float(lo), float(hi)
