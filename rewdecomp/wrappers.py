"""Gymnasium wrappers that expose a reward vector next to the scalar reward."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from rewdecomp.decomposition import Component, Decomposition
from rewdecomp.errors import DecompositionError

#: The ``info`` key under which :class:`RewardVector` puts the component vector, shape (K,).
#: Through a Gymnasium vector env it arrives as shape (n_envs, K).
INFO_KEY = "reward_vector"

#: Default tolerance of the sum check: |sum_k r_k - r| <= ATOL + RTOL * |r|.
ATOL = 1e-5
RTOL = 1e-5
#: The ``info`` key under which :class:`ScalarizeVectorReward` puts the weighted reward vector.
VECTOR_KEY = "vector_reward"
#: When :class:`RewardVector` checks that the components sum to the reward.
CHECK_SUM = ("always", "first", "never")


def reward_vector(info: Mapping[str, Any]) -> np.ndarray:
    """The reward vector of the step an env just took, read from the step's ``info``: (K,) for
    one env, (n_envs, K) for a vector env. Every learner reads its rewards through this.

    A vector env under ``AutoresetMode.SAME_STEP`` puts a finished env's reset info (a zero
    vector) in ``info`` and its last step's vector in ``info["final_info"]``; the rows come from
    there. Under NEXT_STEP (Gymnasium's default) ``info[INFO_KEY]`` is already the step's, and
    the rows of envs that were only reset in this step are zero.

    Raises :class:`DecompositionError` when ``info`` has no ``INFO_KEY`` (an env not wrapped in
    :class:`RewardVector`).
    """
    if INFO_KEY not in info:
        keys = ", ".join(sorted(map(str, info))) or "none"
        raise DecompositionError(
            f"the step's info has no {INFO_KEY!r} (its keys: {keys}); expected an env wrapped in "
            "rewdecomp.RewardVector, as rewdecomp.make / make_vec build them"
        )
    vec = np.asarray(info[INFO_KEY], dtype=np.float64)
    final = info.get("final_info")
    if vec.ndim == 2 and final is not None and INFO_KEY in final:
        vec = vec.copy()
        mask = np.asarray(info["_final_info"], dtype=bool)
        vec[mask] = np.asarray(final[INFO_KEY])[mask]
    return vec


class RewardVector(gym.Wrapper):
    """Keeps the env's scalar reward and adds its components to ``info[INFO_KEY]``.

    ``info["reward_vector"]`` is a float64 array of shape (K,) in the order of
    ``decomposition.names``; after ``reset`` it is all zeros (no reward was paid), so the key is
    present in every info and a vector env's (n_envs, K) array is always filled.

    On every step (``check_sum="always"``, the default) it checks that the components sum to
    the env's reward within ``|sum - reward| <= atol + rtol * |reward|`` and raises a
    :class:`DecompositionError` naming the step and each component's value otherwise; the check
    costs about a microsecond per step (docs/extending.md). A missing info key, a non-finite
    component or a non-finite reward raises at any step, whatever ``check_sum`` says.

    Args:
        env: the environment.
        decomposition: how to read the components.
        atol, rtol: tolerance of the sum check.
        check_sum: ``"always"`` (default: every step), ``"first"`` (the first step only) or
            ``"never"``.
    """

    def __init__(
        self,
        env: gym.Env,
        decomposition: Decomposition,
        atol: float = ATOL,
        rtol: float = RTOL,
        check_sum: str = "always",
    ) -> None:
        super().__init__(env)
        if check_sum not in CHECK_SUM:
            raise DecompositionError(
                f"check_sum must be one of {list(CHECK_SUM)}, got {check_sum!r}"
            )
        self.decomposition = decomposition
        self.atol, self.rtol = atol, rtol
        self.check_sum = check_sum
        self._sum_checked = check_sum == "never"
        self._last_obs: Any = None
        self._episode_step = 0
        self._total_steps = 0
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
        self._episode_step = 0
        info = dict(info)
        info[INFO_KEY] = np.zeros(self.decomposition.num_components)
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._last_obs is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        next_obs, reward, terminated, truncated, info = self.env.step(action)
        self._episode_step += 1
        self._total_steps += 1
        vec = self.decomposition.compute(self._last_obs, action, next_obs, info, reward)
        total = float(vec.sum())
        reward_f = float(reward)
        if not (math.isfinite(total) and math.isfinite(reward_f)):  # NaN and inf reach the sum
            self._raise_non_finite(vec, reward_f)
        if not self._sum_checked:
            if not abs(total - reward_f) <= self.atol + self.rtol * abs(reward_f):
                self._raise_wrong_sum(vec, total, reward_f)
            self._sum_checked = self.check_sum == "first"
        self._last_obs = next_obs
        info = dict(info)
        info[INFO_KEY] = vec
        return next_obs, reward, terminated, truncated, info

    def get_state(self) -> dict[str, Any]:
        """What this wrapper remembers between steps (for exact env snapshots)."""
        return {
            "last_obs": np.asarray(self._last_obs).copy(),
            "sum_checked": self._sum_checked,
            "episode_step": self._episode_step,
            "total_steps": self._total_steps,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        self._last_obs = np.asarray(state["last_obs"]).copy()
        self._sum_checked = bool(state["sum_checked"])
        self._episode_step = int(state.get("episode_step", 0))
        self._total_steps = int(state.get("total_steps", 0))

    def _where(self) -> str:
        return (
            f"at step {self._episode_step} of the episode (step {self._total_steps} of this env, "
            f"{self.decomposition.name or 'unnamed decomposition'})"
        )

    def _raise_non_finite(self, vec: np.ndarray, reward: float) -> None:
        bad = {n: v for n, v in zip(self.decomposition.names, vec) if not np.isfinite(v)}
        what = f"non-finite reward components {bad}" if bad else f"non-finite reward {reward}"
        raise DecompositionError(
            f"{what} {self._where()}; reward {reward:.8g}, components: {self._fmt(vec)}"
        )

    def _raise_wrong_sum(self, vec: np.ndarray, total: float, reward: float) -> None:
        raise DecompositionError(
            f"reward components sum to {total:.8g} but the env's reward is {reward:.8g} "
            f"{self._where()} (difference {total - reward:.3g}, tolerance {self.atol:g} + "
            f"{self.rtol:g} * |reward|); components: {self._fmt(vec)}; the decomposition "
            f"reads:\n{self.decomposition.describe()}"
        )

    def _fmt(self, vec: np.ndarray) -> str:
        return ", ".join(f"{n}={v:.6g}" for n, v in zip(self.decomposition.names, vec))


class ScalarizeVectorReward(gym.Wrapper):
    """For MO-Gymnasium-style envs whose ``step`` returns a reward vector of shape (K,).

    Returns the weighted sum ``sum_k w_k r_k`` as the scalar reward and puts the weighted
    components ``w_k r_k`` into ``info[key]``. Usually used through :func:`from_vector_reward`.
    """

    def __init__(
        self, env: gym.Env, weights: Sequence[float] | None = None, key: str = VECTOR_KEY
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


def has_vector_reward(env: gym.Env) -> bool:
    """Whether ``env`` returns a reward vector from ``step`` (MO-Gymnasium's convention: the
    unwrapped env declares a one-dimensional ``reward_space``)."""
    space = getattr(env.unwrapped, "reward_space", None)
    return isinstance(space, gym.spaces.Box) and len(space.shape) == 1


def vector_reward_decomposition(
    env: gym.Env,
    names: Sequence[str] | None = None,
    weights: Sequence[float] | None = None,
    low: Sequence[float] | None = None,
    high: Sequence[float] | None = None,
    key: str = VECTOR_KEY,
) -> Decomposition:
    """The decomposition of a vector-reward env under :class:`ScalarizeVectorReward`: component
    k reads ``info[key][k]``, the weighted k-th entry. Names default to r0, r1, ...; bounds to
    the env's ``reward_space`` times the weights where that is finite."""
    space = env.unwrapped.reward_space
    (k,) = space.shape
    w = np.ones(k) if weights is None else np.asarray(weights, np.float64)
    if w.shape != (k,):
        raise DecompositionError(f"{len(w)} weights given for a reward vector of {k} components")
    names = list(names) if names is not None else [f"r{i}" for i in range(k)]
    if len(names) != k:
        raise DecompositionError(f"{len(names)} names given for a reward vector of {k} components")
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
        Component(n, info_key=key, index=i, low=lo_, high=hi_)
        for i, (n, lo_, hi_) in enumerate(zip(names, low, high))
    ]
    return Decomposition(comps, name=str(env.spec.id if env.spec else env.unwrapped))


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
    ``reward_space`` where it is finite (times the weights). ``rewdecomp.make`` applies this
    adapter by itself to ids whose env declares a vector ``reward_space``.

    >>> import mo_gymnasium as mo_gym  # doctest: +SKIP
    >>> env = from_vector_reward(mo_gym.make("mo-hopper-v5"), names=["forward", "jump", "energy"])
    """
    inner = ScalarizeVectorReward(env, weights=weights)
    decomposition = vector_reward_decomposition(env, names, inner.weights, low, high, inner.key)
    return RewardVector(inner, decomposition)
