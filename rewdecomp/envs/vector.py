"""A synchronous vector env for the on-policy learners: Gymnasium's ``SyncVectorEnv`` with
same-step autoreset, minus the per-key merging of every env's ``info`` dict.

Gymnasium's vector env merges each sub-env's whole ``info`` into batched arrays on every step
(``VectorEnv._add_info``, one array and one mask per key), though a learner reads only the
reward vector and, at an episode's end, the final observation. :class:`LeanSyncVectorEnv`
steps the same envs in the same order with the same resets, and gives exactly those: the same
observations, rewards, terminations, truncations and reward vectors to the bit
(tests/test_vector_env.py), in about a tenth of the vector env's own time.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector.utils import batch_space

from rewdecomp.wrappers import INFO_KEY

__all__ = ["LeanSyncVectorEnv", "lean_supported"]


def lean_supported(env: gym.Env) -> bool:
    """Whether :class:`LeanSyncVectorEnv` can batch ``env``: Box observations and actions."""
    return isinstance(env.observation_space, gym.spaces.Box) and isinstance(
        env.action_space, gym.spaces.Box
    )


class LeanSyncVectorEnv:
    """``len(env_fns)`` envs stepped one after another; a finished env is reset in the same step.

    ``step`` returns ``(obs, rewards, terminated, truncated, info)`` as Gymnasium's
    ``SyncVectorEnv(autoreset_mode=SAME_STEP)`` does, with ``info`` holding only
    ``info["reward_vector"]`` (n, K): every env's reward vector of the step it took (for a
    finished env its last step's, not the reset's), ``info["final_obs"]`` (n, obs_dim): the
    last observation of the envs that finished (rows of the others are undefined) and
    ``info["_final_obs"]`` (n,), which envs finished.
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]]) -> None:
        self.envs = [fn() for fn in env_fns]
        first = self.envs[0]
        if not all(lean_supported(e) for e in self.envs):
            raise TypeError("LeanSyncVectorEnv batches Box observation and action spaces only")
        self.num_envs = len(self.envs)
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, self.num_envs)
        self.action_space = batch_space(first.action_space, self.num_envs)
        self.metadata = first.metadata
        n, shape = self.num_envs, first.observation_space.shape
        self._obs = np.zeros((n, *shape), dtype=first.observation_space.dtype)
        self._final = np.zeros_like(self._obs)

    def reset(
        self, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is None or isinstance(seed, int):
            seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"{len(seeds)} seeds for {self.num_envs} envs")
        for i, (env, s) in enumerate(zip(self.envs, seeds, strict=True)):
            self._obs[i], _ = env.reset(seed=s, options=options)
        return self._obs.copy(), {}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        n = self.num_envs
        rewards = np.zeros(n, dtype=np.float64)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        finished = np.zeros(n, dtype=bool)
        vectors: list[np.ndarray] = []
        for i, env in enumerate(self.envs):
            obs, rewards[i], terminated[i], truncated[i], info = env.step(actions[i])
            vectors.append(info[INFO_KEY])
            if terminated[i] or truncated[i]:
                finished[i] = True
                self._final[i] = obs
                obs, _ = env.reset()
            self._obs[i] = obs
        info = {
            INFO_KEY: np.stack(vectors),
            "final_obs": self._final.copy(),
            "_final_obs": finished,
        }
        return self._obs.copy(), rewards, terminated, truncated, info

    def close(self) -> None:
        for env in self.envs:
            env.close()

    @property
    def unwrapped(self) -> LeanSyncVectorEnv:
        return self
