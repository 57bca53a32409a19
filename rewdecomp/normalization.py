"""Per-component min-max normalisation of reward vectors to (0, 1). NumPy only.

The paper ("Reward normalization") maps each component r_k to (r_k - r_k^min) / (r_k^max - r_k^min)
with bounds computed from the robot's physical limits. Where a component declares no bounds,
:class:`MinMaxNormalizer` uses the running minimum and maximum of the values it has seen instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from rewdecomp.errors import DecompositionError


def check_bounds(name: str, low: float, high: float) -> None:
    """Raise a :class:`DecompositionError` unless ``low < high`` are both finite."""
    if not (math.isfinite(low) and math.isfinite(high)):
        raise DecompositionError(f"component {name!r}: bounds must be finite, got ({low}, {high})")
    if not low < high:
        raise DecompositionError(
            f"component {name!r}: bounds are inverted or empty: low={low} must be < high={high}"
        )


def minmax_normalize(r: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Paper, "Reward normalization": r_hat_k = clip((r_k - low_k) / (high_k - low_k), 0, 1).

    Args:
        r: rewards, shape (..., K).
        low, high: bounds, shape (K,), with ``low < high``.

    Returns:
        Normalised rewards, shape (..., K), in [0, 1]; values outside the bounds are clipped.
    """
    return np.clip((r - low) / (high - low), 0.0, 1.0)


class MinMaxNormalizer:
    """Normalises K-component reward vectors to [0, 1].

    Components with declared bounds (finite ``low[k] < high[k]``) use them; the others
    (``low[k]``/``high[k]`` NaN or ``None``) use the running min and max of every value passed
    to :meth:`update`. A running component whose min equals its max (a constant so far)
    normalises to 0.5.
    """

    def __init__(
        self,
        num_components: int,
        low: Sequence[float | None] | np.ndarray | None = None,
        high: Sequence[float | None] | np.ndarray | None = None,
        names: Sequence[str] | None = None,
    ) -> None:
        if num_components < 1:
            raise DecompositionError(f"num_components must be >= 1, got {num_components}")
        self.num_components = int(num_components)
        self.names = (
            tuple(names) if names is not None else tuple(f"r{k}" for k in range(num_components))
        )
        if len(self.names) != self.num_components:
            raise DecompositionError(
                f"{len(self.names)} names given for {self.num_components} components"
            )
        self.low = self._bounds_array("low", low)
        self.high = self._bounds_array("high", high)
        declared_low, declared_high = ~np.isnan(self.low), ~np.isnan(self.high)
        for k in range(self.num_components):
            if declared_low[k] != declared_high[k]:
                raise DecompositionError(
                    f"component {self.names[k]!r}: give both bounds or neither, got "
                    f"low={self.low[k]}, high={self.high[k]}"
                )
            if declared_low[k]:
                check_bounds(self.names[k], float(self.low[k]), float(self.high[k]))
        self.declared = declared_low
        self.running_min = np.full(self.num_components, np.inf)
        self.running_max = np.full(self.num_components, -np.inf)

    def _bounds_array(self, label: str, values: Any) -> np.ndarray:
        if values is None:
            return np.full(self.num_components, np.nan)
        arr = np.array([np.nan if v is None else v for v in values], dtype=np.float64)
        if arr.shape != (self.num_components,):
            raise DecompositionError(
                f"{label} bounds must have {self.num_components} entries (one per component), "
                f"got {arr.shape[0]}"
            )
        return arr

    def _check(self, r: np.ndarray) -> np.ndarray:
        r = np.asarray(r, dtype=np.float64)
        if r.ndim == 0 or r.shape[-1] != self.num_components:
            raise DecompositionError(
                f"expected reward vectors with {self.num_components} components on the last "
                f"axis {list(self.names)}, got shape {r.shape}"
            )
        return r

    def update(self, r: np.ndarray) -> None:
        """Widen the running bounds with rewards of shape (..., K)."""
        r = self._check(r).reshape(-1, self.num_components)
        if r.shape[0]:
            self.running_min = np.minimum(self.running_min, r.min(axis=0))
            self.running_max = np.maximum(self.running_max, r.max(axis=0))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The (low, high) in use now, shape (K,) each; running ones not yet seen are NaN."""
        low = np.where(self.declared, self.low, self.running_min)
        high = np.where(self.declared, self.high, self.running_max)
        unseen = ~self.declared & ~np.isfinite(self.running_min)
        return np.where(unseen, np.nan, low), np.where(unseen, np.nan, high)

    def normalize(self, r: np.ndarray) -> np.ndarray:
        """Rewards of shape (..., K) mapped to [0, 1] with the bounds in use now."""
        r = self._check(r)
        low, high = self.bounds()
        if np.isnan(low).any():
            missing = [self.names[k] for k in np.flatnonzero(np.isnan(low))]
            raise DecompositionError(
                f"components {missing} have no declared bounds and no values seen yet: call "
                "update() before normalize()"
            )
        return _scale(r, low, high)

    def observe(self, r: np.ndarray) -> np.ndarray:
        """Update with rewards of shape (N, K) row by row and return each row normalised with
        the bounds as they stood just after that row (vectorised; equal to N calls of
        ``update(row); normalize(row)``)."""
        r = self._check(r).reshape(-1, self.num_components)
        if r.shape[0] == 0:
            return r.copy()
        run_min = np.minimum(self.running_min, np.minimum.accumulate(r, axis=0))
        run_max = np.maximum(self.running_max, np.maximum.accumulate(r, axis=0))
        self.running_min, self.running_max = run_min[-1].copy(), run_max[-1].copy()
        return self._scaled(r, run_min, run_max)

    def observe_one(self, r: np.ndarray) -> np.ndarray:
        """:meth:`observe` of one reward vector (K,), returned normalised (K,)."""
        r = self._check(r)
        self.running_min = np.minimum(self.running_min, r)
        self.running_max = np.maximum(self.running_max, r)
        return self._scaled(r, self.running_min, self.running_max)

    def _scaled(self, r: np.ndarray, run_min: np.ndarray, run_max: np.ndarray) -> np.ndarray:
        """r normalised with the declared bounds, and ``run_min``/``run_max`` elsewhere."""
        low = np.where(self.declared, self.low, run_min)
        high = np.where(self.declared, self.high, run_max)
        return _scale(r, low, high)

    __call__ = normalize

    def state_dict(self) -> dict[str, Any]:
        return {
            "num_components": self.num_components,
            "low": self.low.copy(),
            "high": self.high.copy(),
            "running_min": self.running_min.copy(),
            "running_max": self.running_max.copy(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if int(state["num_components"]) != self.num_components:
            raise DecompositionError(
                f"normaliser state has {int(state['num_components'])} components, this normaliser "
                f"has {self.num_components}"
            )
        for key in ("low", "high"):
            saved = np.asarray(state[key], dtype=np.float64)
            if not np.array_equal(saved, getattr(self, key), equal_nan=True):
                raise DecompositionError(
                    f"normaliser state declares {key} bounds {saved.tolist()}, this normaliser "
                    f"declares {getattr(self, key).tolist()}"
                )
        self.running_min = np.asarray(state["running_min"], dtype=np.float64).copy()
        self.running_max = np.asarray(state["running_max"], dtype=np.float64).copy()


def _scale(r: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """:func:`minmax_normalize`, with 0.5 where a running range is still empty (low == high)."""
    flat = high <= low
    return np.where(flat, 0.5, minmax_normalize(r, low, np.where(flat, low + 1.0, high)))
