"""A user's own env with a decomposed reward, from its class to a trained, reloaded and
evaluated policy (docs/extending.md walks through it).

PointMass-v0: a point mass on a plane, pushed by a force in [-1, 1]^2, must reach the origin
and stay there. Its reward is the sum of three parts, each reported in ``info``:

- progress: 10 x the distance to the goal the step removed (negative when it moves away),
- ctrl: -0.05 |force|^2, the effort,
- goal: 1 on every step that ends within 0.1 of the goal.

Importing this module registers the env with Gymnasium and its decomposition with rewdecomp,
so ``rewdecomp.make("PointMass-v0")``, ``HDPG("PointMass-v0")`` and, from this folder,
``rewdecomp train --env point_mass:PointMass-v0`` all work.

Run: python examples/point_mass.py  (trains HDPG for 6,000 steps, saves, reloads, evaluates)
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

import rewdecomp
from rewdecomp import Component, Decomposition

ENV_ID = "PointMass-v0"
DT = 0.1
DAMPING = 0.95
CTRL_WEIGHT = 0.05
GOAL_RADIUS = 0.1
#: The speed at which damping balances the largest force, per axis; it bounds the progress.
TOP_SPEED = math.sqrt(2.0) * DT * DAMPING / (1.0 - DAMPING)


class PointMassEnv(gym.Env):
    """Observation (x, y, vx, vy); action the force (fx, fy) in [-1, 1]^2; the goal is (0, 0)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}
    observation_space = gym.spaces.Box(-np.inf, np.inf, (4,), np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.pos = self.np_random.uniform(-1.0, 1.0, 2)
        self.vel = np.zeros(2)
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        force = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        before = float(np.linalg.norm(self.pos))
        self.vel = DAMPING * (self.vel + DT * force)
        self.pos = self.pos + DT * self.vel
        after = float(np.linalg.norm(self.pos))
        info = {
            "reward_progress": 10.0 * (before - after),
            "reward_ctrl": -CTRL_WEIGHT * float(force @ force),
            "reward_goal": float(after < GOAL_RADIUS),
        }
        reward = info["reward_progress"] + info["reward_ctrl"] + info["reward_goal"]
        return self._obs(), reward, False, False, info

    def _obs(self) -> np.ndarray:
        return np.concatenate([self.pos, self.vel])

    # Optional: with these two, PPO checkpoints hold the running episodes and resume them exactly.
    def episode_state(self) -> dict[str, Any]:
        return {"pos": self.pos.copy(), "vel": self.vel.copy()}

    def restore_episode_state(self, state: dict[str, Any]) -> None:
        self.pos = np.asarray(state["pos"], dtype=np.float64).copy()
        self.vel = np.asarray(state["vel"], dtype=np.float64).copy()


#: Bounds from the env's limits: a step moves at most TOP_SPEED * DT; |force|^2 <= 2.
DECOMP = Decomposition(
    [
        Component(
            "progress",
            info_key="reward_progress",
            low=-10.0 * TOP_SPEED * DT,
            high=10.0 * TOP_SPEED * DT,
        ),
        Component("ctrl", info_key="reward_ctrl", low=-2.0 * CTRL_WEIGHT, high=0.0),
        Component("goal", info_key="reward_goal", low=0.0, high=1.0),
    ],
    name=ENV_ID,
)

#: Another reading of the same reward, for ``--decomposition point_mass:MOVE_AND_REST``: the
#: progress alone, and the rest (effort and goal bonus) as the remainder.
MOVE_AND_REST = Decomposition(
    [
        Component("progress", info_key="reward_progress"),
        Component("rest", remainder=True),
    ],
    name=f"{ENV_ID} (two parts)",
)


def make_env() -> gym.Env:
    """A factory: ``HDPG(point_mass.make_env)``. Being a module-level function, it is recorded
    in checkpoints by its import path, so ``HDPG.load`` rebuilds the env without ``env=``."""
    return rewdecomp.make(ENV_ID)


if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point=PointMassEnv, max_episode_steps=50)
rewdecomp.register_decomposition(ENV_ID, DECOMP, overwrite=True)


def main() -> None:
    from rewdecomp.algos import HDPG, OffPolicyConfig

    config = OffPolicyConfig(
        start_steps=1_000, batch_size=64, eval_every=2_000, eval_episodes=5, checkpoint_every=0
    )
    agent = HDPG(ENV_ID, config, seed=0, threads=1).learn(6_000, progress=False)
    path = agent.save("point_mass_hdpg.pt", include_buffer=False)
    loaded = HDPG.load(path)
    result = loaded.evaluate(episodes=10)
    parts = ", ".join(
        f"{n} {v:.2f}" for n, v in zip(loaded.component_names, result.component_means())
    )
    print(f"reloaded from {path}: return {result.mean:.2f} +- {result.std:.2f} ({parts})")


if __name__ == "__main__":
    main()
