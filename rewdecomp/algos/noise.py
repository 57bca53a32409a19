"""Exploration noise for deterministic policies, in the policy's [-1, 1] action scale."""

from __future__ import annotations

from typing import Any

import numpy as np


class GaussianNoise:
    """Independent N(0, sigma^2) per action dimension and step."""

    def __init__(self, act_dim: int, sigma: float, rng: np.random.Generator) -> None:
        self.act_dim, self.sigma, self.rng = act_dim, sigma, rng

    def __call__(self) -> np.ndarray:
        return self.rng.normal(0.0, self.sigma, self.act_dim)

    def reset(self) -> None:
        pass

    def state_dict(self) -> dict[str, Any]:
        """The noise's own state; its generator belongs to (and is saved by) the agent."""
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        pass


class OUNoise(GaussianNoise):
    """Ornstein-Uhlenbeck noise (as in the DDPG paper):
    x <- x + theta (mu - x) dt + sigma sqrt(dt) N(0, 1); reset to mu at each episode start."""

    def __init__(
        self,
        act_dim: int,
        sigma: float,
        rng: np.random.Generator,
        theta: float = 0.15,
        dt: float = 1e-2,
        mu: float = 0.0,
    ) -> None:
        super().__init__(act_dim, sigma, rng)
        self.theta, self.dt, self.mu = theta, dt, mu
        self.x = np.full(act_dim, mu)

    def __call__(self) -> np.ndarray:
        dx = self.theta * (self.mu - self.x) * self.dt
        dx += self.sigma * np.sqrt(self.dt) * self.rng.normal(size=self.act_dim)
        self.x = self.x + dx
        return self.x.copy()

    def reset(self) -> None:
        self.x = np.full(self.act_dim, self.mu)

    def state_dict(self) -> dict[str, Any]:
        return {"x": self.x.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.x = np.asarray(state["x"], dtype=np.float64).copy()
