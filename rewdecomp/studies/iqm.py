"""The interquartile mean of seed scores and its bootstrap interval (rliable's IQM)."""

from __future__ import annotations

import numpy as np


def iqm(x: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50% of the sorted scores (rliable's IQM;
    with fewer than 4 scores, the fractional ends are weighted in)."""
    x = np.sort(np.asarray(x, dtype=np.float64))
    n = len(x)
    if n == 0:
        return float("nan")
    # Weight each sorted score by its overlap with the quantile range [n/4, 3n/4].
    lo, hi = n / 4, 3 * n / 4
    edges = np.arange(n + 1)
    w = np.clip(np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo), 0, None)
    return float((w * x).sum() / w.sum())


def iqm_ci(
    x: np.ndarray, reps: int = 2000, level: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """(IQM, low, high): a percentile bootstrap confidence interval, resampling seeds."""
    x = np.asarray(x, dtype=np.float64)
    if len(x) == 0:
        return (float("nan"),) * 3
    rng = np.random.default_rng(seed)
    samples = x[rng.integers(0, len(x), size=(reps, len(x)))]
    stats = np.array([iqm(s) for s in samples])
    a = (1 - level) / 2
    return iqm(x), float(np.quantile(stats, a)), float(np.quantile(stats, 1 - a))
