"""How large a difference between two learners a seed comparison can see.

The reports compare learners over seeds with a two-sided permutation test of equal means
(:func:`rewdecomp.studies.mujoco_table.report.permutation_p`). A p above 5% says little on its
own: it may mean no effect, or too few seeds to see one. These functions simulate that test on
normal scores with a given spread to give its power, the smallest difference it detects with
80% power, and the seeds per learner it would need to detect a given difference.
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np

#: Splits of the pooled scores the simulated test draws when there are more than this many.
MAX_SPLITS = 2_000
#: The most seeds per learner :func:`seeds_to_detect` looks at.
MOST_SEEDS = 50


def split_matrix(n: int, n_a: int, max_exact: int, reps: int, seed: int = 0) -> np.ndarray:
    """The splits of ``n`` pooled scores into groups of ``n_a`` and ``n − n_a`` that a
    permutation test compares with the observed one, as a boolean mask of group A, shape
    (splits, n): every split when there are at most ``max_exact`` (C(n, n_a) rows), else
    ``reps`` seeded random ones."""
    total = math.comb(n, n_a)
    if total <= max_exact:
        in_a = np.zeros((total, n), dtype=bool)
        for row, idx in enumerate(itertools.combinations(range(n), n_a)):
            in_a[row, list(idx)] = True
        return in_a
    order = np.argsort(np.random.default_rng(seed).random((reps, n)), axis=1)[:, :n_a]
    in_a = np.zeros((reps, n), dtype=bool)
    np.put_along_axis(in_a, order, True, axis=1)
    return in_a


def permutation_power(
    shift: float,
    n_a: int,
    n_b: int,
    alpha: float = 0.05,
    reps: int = 1_000,
    seed: int = 0,
) -> float:
    """The share of ``reps`` simulated comparisons in which the two-sided permutation test
    gives p <= ``alpha``, when group A's ``n_a`` scores are standard normal and group B's
    ``n_b`` the same shifted by ``shift`` (a difference in units of the scores' sd).
    Seeded: the same arguments give the same power."""
    n = n_a + n_b
    in_a = split_matrix(n, n_a, MAX_SPLITS, MAX_SPLITS, seed).astype(np.float64)  # (S, n)
    scores = np.random.default_rng(seed + 1).standard_normal((reps, n))
    scores[:, n_a:] += shift
    sums_a = scores @ in_a.T  # (reps, S)
    totals = scores.sum(axis=1, keepdims=True)
    diffs = np.abs((totals - sums_a) / n_b - sums_a / n_a)
    observed = np.abs(scores[:, n_a:].mean(axis=1) - scores[:, :n_a].mean(axis=1))
    p = (diffs >= observed[:, None] - 1e-9).mean(axis=1)
    return float((p <= alpha).mean())


def smallest_p(n_a: int, n_b: int) -> float:
    """The smallest two-sided permutation p that groups of ``n_a`` and ``n_b`` allow."""
    return (2 if n_a == n_b else 1) / math.comb(n_a + n_b, n_a)


def detectable_difference(
    sd: float, n_a: int, n_b: int, alpha: float = 0.05, power: float = 0.8
) -> float:
    """The smallest difference of means the permutation test detects (p <= ``alpha``) in a
    share ``power`` of comparisons of ``n_a`` against ``n_b`` seeds whose scores spread with
    sample sd ``sd`` (normal scores): ``inf`` when these seed counts cannot reach ``alpha``.
    The difference scales with ``sd``: :func:`detectable_shift` times ``sd``."""
    shift = detectable_shift(n_a, n_b, alpha, power)
    return math.inf if math.isinf(shift) else shift * sd


@functools.cache
def detectable_shift(n_a: int, n_b: int, alpha: float = 0.05, power: float = 0.8) -> float:
    """:func:`detectable_difference` in units of the scores' sd, found by bisection on the
    shift to 0.01 sd; cached, as it depends on the seed counts alone (the reports ask it
    for every pair of the same counts)."""
    if smallest_p(n_a, n_b) > alpha:
        return math.inf
    low, high = 0.0, 1.0
    while permutation_power(high, n_a, n_b, alpha) < power:
        low, high = high, 2 * high
        if high > 64:
            return math.inf
    while high - low > 0.01:
        mid = (low + high) / 2
        if permutation_power(mid, n_a, n_b, alpha) >= power:
            high = mid
        else:
            low = mid
    return high


def seeds_to_detect(
    difference: float,
    sd: float,
    alpha: float = 0.05,
    power: float = 0.8,
    most: int = MOST_SEEDS,
) -> int | None:
    """The fewest seeds per learner (the same on both sides) with which the permutation test
    detects a true difference of means ``difference`` in a share ``power`` of comparisons,
    the scores spreading with sd ``sd``; ``None`` when ``most`` are not enough or there is no
    difference to detect."""
    if difference == 0 or sd <= 0:
        return None
    shift = abs(difference) / sd

    def enough(n: int) -> bool:
        return smallest_p(n, n) <= alpha and permutation_power(shift, n, n, alpha) >= power

    if not enough(most):
        return None
    low, high = 1, most  # not enough(low) (one seed each has no test), enough(high)
    while high - low > 1:
        mid = (low + high) // 2
        if enough(mid):
            high = mid
        else:
            low = mid
    return high


def seeds_cell(difference: float, sd: float, dash: str = "—") -> str:
    """A table cell of :func:`seeds_to_detect`: the count, "> MOST_SEEDS" when that many are
    not enough, ``dash`` when there is no difference or no spread to read it against."""
    if difference == 0 or sd <= 0:
        return dash
    needed = seeds_to_detect(difference, sd)
    return f"> {MOST_SEEDS}" if needed is None else str(needed)


def pooled_sd(a: list[float], b: list[float]) -> float:
    """The pooled sample sd of two groups: sqrt(((n_a − 1) s_a² + (n_b − 1) s_b²) /
    (n_a + n_b − 2))."""

    def squares(x: list[float]) -> float:
        mean = sum(x) / len(x)
        return sum((v - mean) ** 2 for v in x)

    return math.sqrt((squares(a) + squares(b)) / (len(a) + len(b) - 2))
