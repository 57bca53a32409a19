"""Deterministic evaluation episodes with per-component returns."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from rewdecomp.wrappers import reward_vector


@dataclass
class EvalResult:
    """Returns of ``n`` evaluation episodes."""

    returns: np.ndarray  # (n,)
    component_returns: np.ndarray  # (n, K)
    lengths: np.ndarray  # (n,)

    @property
    def mean(self) -> float:
        return float(self.returns.mean())

    @property
    def std(self) -> float:
        return float(self.returns.std())

    def component_means(self) -> np.ndarray:
        return self.component_returns.mean(axis=0)


def run_episodes(
    env: gym.Env,
    act: Callable[[np.ndarray], np.ndarray],
    episodes: int,
    seed: int,
    num_components: int,
    frame_hook: Callable[[np.ndarray], None] | None = None,
    max_steps: int | None = None,
) -> EvalResult:
    """Run ``episodes`` episodes of ``env`` with ``act(obs) -> action``; episode i is reset with
    ``seed + i``, so the same seed always gives the same episodes."""
    returns = np.zeros(episodes)
    comps = np.zeros((episodes, num_components))
    lengths = np.zeros(episodes, dtype=np.int64)
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        if frame_hook is not None:
            frame_hook(env.render())
        while True:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            returns[i] += float(reward)
            comps[i] += reward_vector(info)
            lengths[i] += 1
            if frame_hook is not None:
                frame_hook(env.render())
            if terminated or truncated or (max_steps is not None and lengths[i] >= max_steps):
                break
    return EvalResult(returns, comps, lengths)
