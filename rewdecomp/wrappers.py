"""Gymnasium wrappers that expose a reward vector next to the scalar reward."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from rewdecomp.decomposition import Component, Decomposition, DecompositionError

#: The ``info`` key under which :class:`RewardVector` puts the component vector, shape (K,).
#: Through a Gymnasium vector env it arrives as shape (n_envs, K).
INFO_KEY = "reward_vector"

#: Default tolerance of the sum check: |sum_k r_k - r| <= ATOL + RTOL * |r|.
ATOL = 1e-5
RTOL = 1e-5


class RewardVector(gym.Wrapper):
    """Keeps the env's scalar reward and adds its components to ``info[INFO_KEY]``.

    ``info["reward_vector"]`` is a float64 array of shape (K,) in the order of
    ``decomposition.names``; after ``reset`` it is all zeros (no reward was paid), so the key is
    present in every info and a vector env's (n_envs, K) array is always filled.

    At the first step it checks once that the components sum to the env's reward within
    ``|sum - reward| <= atol + rtol * |reward|`` and raises a :class:`DecompositionError`
    naming each component's value otherwise. A missing info key or a non-finite component
    raises at any step.

    Args:
        env: the environment.
        decomposition: how to read the components.
        atol, rtol: tolerance of the sum check.
        check_sum: ``"first"`` (default: the first step only), ``"always"`` or ``"never"``.
    """

    def __init__(
        self,
        env: gym.Env,
        decomposition: Decomposition,
        atol: float = ATOL,
        rtol: float = RTOL,
        check_sum: str = "first",
    ) -> None:
        super().__init__(env)
        if check_sum not in ("first", "always", "never"):
            raise ValueError(f"check_sum must be 'first', 'always' or 'never', got {check_sum!r}")
        self.decomposition = decomposition
        self.atol, self.rtol = atol, rtol
        self.check_sum = check_sum
        self._sum_checked = check_sum == "never"
        self._last_obs: Any = None
        k = decomposition.num_components
        self.reward_space = gym.spaces.Box(
            low=np.nan_to_num(decomposition.low, nan=-np.inf),
            high=np.nan_to_num(decomposition.high, nan=np.inf),
            shape=(k,),
            dtype=np.float64,
        )

    @property
    def component_names(self) -> tuple[str, ...]:
        return self.decomposition.names

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._last_obs = obs
        info = dict(info)
        info[INFO_KEY] = np.zeros(self.decomposition.num_components)
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._last_obs is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        next_obs, reward, terminated, truncated, info = self.env.step(action)
        vec = self.decomposition.compute(self._last_obs, action, next_obs, info, reward)
        if not math.isfinite(vec.sum()):  # NaN and +-inf propagate into the sum
            bad = {n: v for n, v in zip(self.decomposition.names, vec) if not np.isfinite(v)}
            raise DecompositionError(
                f"non-finite reward components {bad} (all values: {self._fmt(vec)})"
            )
        if not self._sum_checked:
            self._check_sum(vec, float(reward))
            self._sum_checked = self.check_sum == "first"
        self._last_obs = next_obs
        info = dict(info)
        info[INFO_KEY] = vec
        return next_obs, reward, terminated, truncated, info

    def snapshot(self) -> dict[str, Any]:
        """The exact state of this env and everything under it (MuJoCo envs only)."""
        from rewdecomp.envs.snapshot import snapshot_env

        return snapshot_env(self)

    def restore(self, state: dict[str, Any]) -> None:
        from rewdecomp.envs.snapshot import restore_env

        restore_env(self, state)

    def _check_sum(self, vec: np.ndarray, reward: float) -> None:
        total = float(vec.sum())
        if not abs(total - reward) <= self.atol + self.rtol * abs(reward):
            raise DecompositionError(
                f"reward components sum to {total:.8g} but the env's reward is {reward:.8g} "
                f"(difference {total - reward:.3g}, tolerance {self.atol:g} + {self.rtol:g} * "
                f"|reward|); components: {self._fmt(vec)}; the decomposition reads:\n"
                f"{self.decomposition.describe()}"
            )

    def _fmt(self, vec: np.ndarray) -> str:
        return ", ".join(f"{n}={v:.6g}" for n, v in zip(self.decomposition.names, vec))


class ScalarizeVectorReward(gym.Wrapper):
    """For MO-Gymnasium-style envs whose ``step`` returns a reward vector of shape (K,).

    Returns the weighted sum ``sum_k w_k r_k`` as the scalar reward and puts the weighted
    components ``w_k r_k`` into ``info[key]``. Usually used through :func:`from_vector_reward`.
    """

    def __init__(
        self, env: gym.Env, weights: Sequence[float] | None = None, key: str = "vector_reward"
    ) -> None:
        super().__init__(env)
        space = getattr(env.unwrapped, "reward_space", None)
        if space is None or not getattr(space, "shape", None):
            raise DecompositionError(
                f"{env} has no reward_space with a shape; vector-reward envs (MO-Gymnasium) "
                "declare env.unwrapped.reward_space"
            )
        (self.num_components,) = space.shape
        w = np.ones(self.num_components) if weights is None else np.asarray(weights, np.float64)
        if w.shape != (self.num_components,):
            raise DecompositionError(
                f"{len(w)} weights given for a reward vector of {self.num_components} components"
            )
        self.weights = w
        self.key = key

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        r = np.asarray(reward, dtype=np.float64).reshape(-1)
        if r.shape != (self.num_components,):
            raise DecompositionError(
                f"expected a reward vector of {self.num_components} components, got shape "
                f"{np.shape(reward)}"
            )
        info = dict(info)
        info[self.key] = self.weights * r
        return obs, float(info[self.key].sum()), terminated, truncated, info


def from_vector_reward(
    env: gym.Env,
    names: Sequence[str] | None = None,
    weights: Sequence[float] | None = None,
    low: Sequence[float] | None = None,
    high: Sequence[float] | None = None,
) -> RewardVector:
    """Adapt an env whose ``step`` returns a reward vector (MO-Gymnasium) to rewdecomp.

    The result is a :class:`RewardVector` with a scalar reward ``sum_k w_k r_k`` and the
    weighted components in ``info["reward_vector"]``. Bounds default to the env's
    ``reward_space`` where it is finite (times the weights).

    >>> import mo_gymnasium as mo_gym  # doctest: +SKIP
    >>> env = from_vector_reward(mo_gym.make("mo-hopper-v5"), names=["forward", "jump", "ctrl"])
    """
    inner = ScalarizeVectorReward(env, weights=weights)
    k = inner.num_components
    names = list(names) if names is not None else [f"r{i}" for i in range(k)]
    if len(names) != k:
        raise DecompositionError(f"{len(names)} names given for a reward vector of {k} components")
    space = env.unwrapped.reward_space
    w = inner.weights
    if low is None and high is None:
        lo = np.minimum(w * space.low, w * space.high).astype(np.float64)
        hi = np.maximum(w * space.low, w * space.high).astype(np.float64)
        usable = np.isfinite(lo) & np.isfinite(hi) & (lo < hi)
        low = [float(v) if ok else None for v, ok in zip(lo, usable)]
        high = [float(v) if ok else None for v, ok in zip(hi, usable)]
    elif low is None or high is None:
        raise DecompositionError("give both low= and high= bounds, or neither")
    if len(low) != k or len(high) != k:
        raise DecompositionError(f"bounds must have {k} entries, got {len(low)} and {len(high)}")
    comps = [
        Component(n, info_key=inner.key, index=i, low=lo_, high=hi_)
        for i, (n, lo_, hi_) in enumerate(zip(names, low, high))
    ]
    return RewardVector(inner, Decomposition(comps, name=str(env.spec.id if env.spec else env)))
