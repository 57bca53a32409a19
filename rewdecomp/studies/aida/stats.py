"""Small summaries over seeds that the AIDA reports share."""

from __future__ import annotations

import math
from collections.abc import Sequence


def mean_sd(values: Sequence[float], digits: int) -> str:
    """ "mean ± sd" (sample sd, ddof 1) to ``digits`` decimals; the mean alone for one value."""
    mean = sum(values) / len(values)
    if len(values) == 1:
        return f"{mean:.{digits}f}"
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1))
    return f"{mean:.{digits}f} ± {sd:.{digits}f}"
