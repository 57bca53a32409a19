"""Small summaries over seeds that the AIDA reports share."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any


def mean_sd(values: Sequence[float], digits: int) -> str:
    """The mean ± the sample sd (ddof 1) to ``digits`` decimals; the mean alone for one value."""
    mean = sum(values) / len(values)
    if len(values) == 1:
        return f"{mean:.{digits}f}"
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1))
    return f"{mean:.{digits}f} ± {sd:.{digits}f}"


def comparable_pairs(
    pairs: Sequence[tuple[str, str]], by_algo: Mapping[str, Sequence[Any]]
) -> list[tuple[str, str]]:
    """The pairs of ``pairs`` with two seeds or more on both sides in ``by_algo``."""
    return [
        (a, b) for a, b in pairs if len(by_algo.get(a, [])) >= 2 and len(by_algo.get(b, [])) >= 2
    ]


def difference_cells(
    a: Sequence[float], b: Sequence[float], digits: int, interval: bool = False
) -> list[str]:
    """Table cells comparing two learners' per-seed figures: mean(b) − mean(a), with
    ``interval`` its 95% bootstrap interval over seeds, and the two-sided permutation p with
    the smallest p the seed counts allow, "p (smallest)"."""
    from rewdecomp.studies.mujoco_table.report import mean_difference_ci, permutation_p

    p, smallest = permutation_p(a, b)
    cells = [f"{sum(b) / len(b) - sum(a) / len(a):+.{digits}f}"]
    if interval:
        low, high = mean_difference_ci(a, b)
        cells.append(f"[{low:+.{digits}f}, {high:+.{digits}f}]")
    return [*cells, f"{p:.2f} ({smallest:.2f})"]
