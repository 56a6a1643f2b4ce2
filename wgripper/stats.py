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


def success_table(score: np.ndarray, grasp: np.ndarray, shake: np.ndarray) -> dict:
    """Score, grasp and shake with 95% intervals over all given trials (any shape)."""
    s, lo, hi = mean_ci(score)
    g, n = float(np.sum(grasp)), int(np.size(grasp))
    k = float(np.sum(shake))
    return {
        "score": s, "score_ci": [lo, hi],
        "grasp": g / n if n else float("nan"), "grasp_ci": list(wilson(g, n)),
        "shake": k / n if n else float("nan"), "shake_ci": list(wilson(k, n)),
        "trials": n,
    }
