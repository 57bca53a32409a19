"""Policy-gradient weights m_k over reward components. NumPy only (no torch, no gymnasium).

The hybrid policy gradient is grad J = sum_k m_k grad J_k. :class:`StaticWeights` keeps m fixed
(m_k = 1 gives MHDDPG); :class:`DynamicWeights` recomputes the paper's priority weights from the
normalised component rewards the current policy collects, every T episodes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from rewdecomp.errors import DecompositionError
from rewdecomp.normalization import MinMaxNormalizer

SigmaReading = Literal["std", "variance"]


def priority_weights(
    mean: np.ndarray, spread: np.ndarray, sigma: SigmaReading = "std", sharpness: float = 1.0
) -> np.ndarray:
    """Paper, Eq. (J_dynamic_weight), the priority weights:

        m_k = K (mu_k + exp(sigma_k^2)) / sum_j (mu_j + exp(sigma_j^2))

    Beyond the paper, ``sharpness`` beta raises each score to a power before normalising,
    m_k = K s_k^beta / sum_j s_j^beta with s_k = mu_k + exp(sigma_k^2): beta = 1 (default) is
    the paper's form; with components normalised to [0, 1], s_k lies in [1, 1 + e^0.25], so the
    paper's m_k cannot leave about [0.48, 1.88] for K = 6 (docs/equations.md), and beta > 1
    widens that band.

    The paper calls sigma "the variance" of the normalised rewards yet squares it in the
    formula. ``sigma`` chooses the reading:

    - ``"std"`` (default): sigma_k is the standard deviation, so the exponent is the variance,
      exp(Var[r_k]).
    - ``"variance"``: sigma_k is the variance, as the text says, so the exponent is Var[r_k]^2.

    Args:
        mean: mu, the mean of each normalised component, shape (K,).
        spread: the variance of each normalised component, shape (K,). (Always the variance;
            ``sigma`` says how it enters the formula.)
        sigma: which reading of sigma to use.
        sharpness: beta, the power of the scores (1: the paper's).

    Returns:
        m, shape (K,), positive, summing to K.
    """
    if not (np.isfinite(sharpness) and sharpness > 0):
        raise ValueError(f"sharpness must be a positive number, got {sharpness!r}")
    mean = np.asarray(mean, dtype=np.float64)
    var = np.asarray(spread, dtype=np.float64)
    if sigma == "std":
        exponent = var
    elif sigma == "variance":
        exponent = var**2
    else:
        raise ValueError(f"sigma must be 'std' or 'variance', got {sigma!r}")
    score = mean + np.exp(exponent)
    if sharpness != 1.0:
        score = score**sharpness
    return mean.shape[-1] * score / score.sum(axis=-1, keepdims=True)


def weight_bounds(num_components: int, sharpness: float = 1.0) -> tuple[float, float]:
    """The band :func:`priority_weights` ("std" reading) cannot leave when the components are
    normalised to [0, 1]: then mu_k <= 1 and Var <= 1/4, so s_k = mu_k + exp(Var) lies in
    [1, S] with S = 1 + e^(1/4), and with s_k^beta in [1, S^beta]

        K / (1 + (K - 1) S^beta)  <=  m_k  <=  K S^beta / (S^beta + K - 1)

    (the lowest when s_k is at its bottom and every other score at its top, the highest the
    other way round). For K = 6 and beta = 1: [0.48, 1.88]."""
    if num_components < 1:
        raise ValueError(f"num_components must be at least 1, got {num_components}")
    top = (1.0 + np.exp(0.25)) ** sharpness
    k = num_components
    return float(k / (1.0 + (k - 1) * top)), float(k * top / (top + k - 1))


class StaticWeights:
    """Constant weights m, shape (K,). ``StaticWeights(K)`` is m_k = 1 (MHDDPG)."""

    def __init__(self, num_components: int, weights: Sequence[float] | None = None) -> None:
        self.num_components = int(num_components)
        m = np.ones(self.num_components) if weights is None else np.asarray(weights, np.float64)
        if m.shape != (self.num_components,):
            raise DecompositionError(
                f"expected {self.num_components} weights (one per component), got shape {m.shape}"
            )
        if not np.isfinite(m).all():
            raise DecompositionError(f"weights must be finite, got {m.tolist()}")
        self._weights = m

    @property
    def weights(self) -> np.ndarray:
        return self._weights.copy()

    def observe(self, rewards: np.ndarray, dones: np.ndarray | bool | None = None) -> bool:
        """Checks input as :meth:`DynamicWeights.observe` does; never changes. Returns False."""
        _check_rewards(rewards, self.num_components)
        return False

    def state_dict(self) -> dict[str, Any]:
        return {"num_components": self.num_components, "weights": self._weights.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        _check_count(state, self.num_components)
        self._weights = np.asarray(state["weights"], dtype=np.float64).copy()


class DynamicWeights:
    """The paper's priority weights m_k, recomputed every ``period`` (T) episodes.

    Feed it each step's raw component rewards and done flags with :meth:`observe`, for one env
    (rewards (K,), done scalar) or a batch of envs (rewards (n_envs, K), dones (n_envs,)). Each
    reward vector is first normalised to [0, 1] (by ``normalizer``: declared bounds or running
    min/max), then accumulated into the running mean and variance of the current window. When T
    episodes have ended since the last recomputation, the weights become
    :func:`priority_weights` of that window's N steps and a new window starts. A batch is
    processed in row order, exactly as if its rows were fed one at a time.

    Until the first recomputation the weights are all 1. They always sum to K.

    Args:
        num_components: K.
        period: T, the number of episodes between recomputations (paper: 20).
        normalizer: maps rewards to [0, 1]; default a running min/max
            :class:`~rewdecomp.normalization.MinMaxNormalizer` (pass ``decomposition.normalizer()``
            to use declared bounds).
        sigma: ``"std"`` or ``"variance"``, see :func:`priority_weights`.
        names: component names, for error messages.
        sharpness: beta of :func:`priority_weights` (1: the paper's form).
    """

    def __init__(
        self,
        num_components: int,
        period: int = 20,
        normalizer: MinMaxNormalizer | None = None,
        sigma: SigmaReading = "std",
        names: Sequence[str] | None = None,
        sharpness: float = 1.0,
    ) -> None:
        if not (np.isfinite(sharpness) and sharpness > 0):
            raise ValueError(f"sharpness must be a positive number, got {sharpness!r}")
        if period < 1:
            raise ValueError(f"period (T, episodes between updates) must be >= 1, got {period}")
        if sigma not in ("std", "variance"):
            raise ValueError(f"sigma must be 'std' or 'variance', got {sigma!r}")
        self.num_components = int(num_components)
        self.period = int(period)
        self.sigma: SigmaReading = sigma
        self.sharpness = float(sharpness)
        self.normalizer = normalizer or MinMaxNormalizer(self.num_components, names=names)
        if self.normalizer.num_components != self.num_components:
            raise DecompositionError(
                f"normaliser has {self.normalizer.num_components} components, expected "
                f"{self.num_components}"
            )
        self.names = tuple(names) if names is not None else self.normalizer.names
        self._weights = np.ones(self.num_components)
        self.num_updates = 0
        self._reset_window()

    def _reset_window(self) -> None:
        self.window_steps = 0
        self.window_episodes = 0
        self._mean = np.zeros(self.num_components)
        self._m2 = np.zeros(self.num_components)

    @property
    def weights(self) -> np.ndarray:
        """The current m, shape (K,), summing to K (a copy)."""
        return self._weights.copy()

    @property
    def window_mean(self) -> np.ndarray:
        """mu of the normalised rewards in the current (unfinished) window, shape (K,)."""
        return self._mean.copy()

    @property
    def window_var(self) -> np.ndarray:
        """Population variance of the normalised rewards in the current window, shape (K,)."""
        return self._m2 / max(self.window_steps, 1)

    def observe(self, rewards: np.ndarray, dones: np.ndarray | bool | None = None) -> bool:
        """Add one step of one env or a batch of envs. Returns True if the weights changed.

        Args:
            rewards: raw component rewards, shape (K,) or (n_envs, K).
            dones: episode ended (terminated or truncated) after this step, shape () or
                (n_envs,); None means no episode ended.
        """
        r = _check_rewards(rewards, self.num_components, self.names)
        if r.ndim == 1 and np.ndim(dones) == 0:
            return self._observe_one(r, bool(dones))
        r = r.reshape(-1, self.num_components)
        d = np.zeros(r.shape[0], bool) if dones is None else np.asarray(dones, bool).reshape(-1)
        if d.shape[0] != r.shape[0]:
            raise DecompositionError(
                f"got {r.shape[0]} reward rows but {d.shape[0]} done flags; give one per env"
            )
        changed = False
        start = 0
        while start < r.shape[0]:
            ends = np.flatnonzero(d[start:])
            needed = self.period - self.window_episodes
            if len(ends) >= needed:
                stop = start + ends[needed - 1] + 1
                self._accumulate(r[start:stop], needed)
                self._recompute()
                changed = True
            else:
                stop = r.shape[0]
                self._accumulate(r[start:stop], len(ends))
            start = stop
        return changed

    def _observe_one(self, r: np.ndarray, done: bool) -> bool:
        """:meth:`observe` of one env's step, the same numbers in fewer operations: a one-row
        segment's mean is the row and its M2 is 0, so the merge's terms in them drop out
        exactly (x / 1 = x, m2 + 0 = m2)."""
        x = self.normalizer.observe_one(r)
        n_a = self.window_steps
        n = n_a + 1
        delta = x - self._mean
        self._mean = self._mean + delta / n
        self._m2 = self._m2 + delta**2 * n_a / n
        self.window_steps = n
        if not done:
            return False
        self.window_episodes += 1
        if self.window_episodes < self.period:
            return False
        self._recompute()
        return True

    def _accumulate(self, r: np.ndarray, episodes: int) -> None:
        # Each row is normalised with the normaliser's bounds as of that row; the segment's mean
        # and M2 are then merged into the window's (Chan et al.'s parallel variance update).
        x = self.normalizer.observe(r)
        n_a, n_b = self.window_steps, x.shape[0]
        mean_b = x.mean(axis=0)
        m2_b = ((x - mean_b) ** 2).sum(axis=0)
        n = n_a + n_b
        delta = mean_b - self._mean
        self._mean = self._mean + delta * n_b / n
        self._m2 = self._m2 + m2_b + delta**2 * n_a * n_b / n
        self.window_steps = n
        self.window_episodes += episodes

    def _recompute(self) -> None:
        self._weights = priority_weights(self._mean, self.window_var, self.sigma, self.sharpness)
        self.num_updates += 1
        self._reset_window()

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue: plain numbers and NumPy arrays (no pickled objects)."""
        return {
            "num_components": self.num_components,
            "period": self.period,
            "sigma": self.sigma,
            "sharpness": self.sharpness,
            "weights": self._weights.copy(),
            "num_updates": self.num_updates,
            "window_steps": self.window_steps,
            "window_episodes": self.window_episodes,
            "window_mean": self._mean.copy(),
            "window_m2": self._m2.copy(),
            "normalizer": self.normalizer.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        _check_count(state, self.num_components)
        self.normalizer.load_state_dict(state["normalizer"])
        self.period = int(state["period"])
        self.sigma = state["sigma"]
        self.sharpness = float(state.get("sharpness", 1.0))  # older checkpoints: the paper's
        self._weights = np.asarray(state["weights"], dtype=np.float64).copy()
        self.num_updates = int(state["num_updates"])
        self.window_steps = int(state["window_steps"])
        self.window_episodes = int(state["window_episodes"])
        self._mean = np.asarray(state["window_mean"], dtype=np.float64).copy()
        self._m2 = np.asarray(state["window_m2"], dtype=np.float64).copy()


def _check_rewards(rewards: Any, k: int, names: Sequence[str] | None = None) -> np.ndarray:
    r = np.asarray(rewards, dtype=np.float64)
    if r.ndim not in (1, 2) or r.shape[-1] != k:
        label = f" {list(names)}" if names else ""
        raise DecompositionError(
            f"expected rewards of shape (K,) or (n_envs, K) with K={k} components{label}, "
            f"got shape {r.shape}"
        )
    if not np.isfinite(r).all():
        raise DecompositionError(f"reward components must be finite, got {r.tolist()}")
    return r


def _check_count(state: dict[str, Any], k: int) -> None:
    if int(state["num_components"]) != k:
        raise DecompositionError(
            f"saved weights have {int(state['num_components'])} components, this scheduler has {k}"
        )
