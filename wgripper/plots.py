"""Grouped bar charts of success with 95% intervals, for the run directories and the report scripts."""

from __future__ import annotations

from pathlib import Path


def score_bars(path: str | Path, groups: list[str], series: list[tuple[str, list[dict]]], *,
               ylabel: str = "held-out score (95% CI)", ylim: tuple[float, float] = (0.0, 1.05),
               colours: list[str] | None = None, title: str | None = None) -> None:
    """One bar per (group, series) at its ``score``, with error bars from its ``score_ci``; saved as PNG.

    series: (legend label, one success table per group); a table is a dict with ``score`` and
    ``score_ci`` (as ``wgripper.stats.success_table`` writes them).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    x = np.arange(len(groups))
    width = 0.8 / len(series)
    fig, ax = plt.subplots(figsize=(max(4.8, 1.8 + 1.3 * len(groups)), 3.4), dpi=120)
    for k, (label, tables) in enumerate(series):
        s = np.array([t["score"] for t in tables])
        lo = s - np.array([t["score_ci"][0] for t in tables])
        hi = np.array([t["score_ci"][1] for t in tables]) - s
        ax.bar(x + (k - (len(series) - 1) / 2) * width, s, width, yerr=[lo, hi], capsize=3, label=label,
               color=colours[k] if colours else None)
    ax.set_xticks(x, groups, fontsize=8)
    ax.set_ylabel(ylabel)
    ax.set_ylim(*ylim)
    if len(series) > 1:
        ax.legend(fontsize=7, ncol=min(3, len(series)), loc="lower right")
    if title:
        ax.set_title(title, fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
