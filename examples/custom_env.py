"""Declaring a reward decomposition for an env rewdecomp does not bundle, and using the core on it.

Pendulum-v1 pays reward = -(theta^2 + 0.1 * theta_dot^2 + 0.001 * u^2), computed from the state
*before* the step and the torque clipped to [-2, 2]. Nothing of it is in `info`, so each
component is a function of (obs, action, next_obs, info), with obs = (cos theta, sin theta,
theta_dot). The bounds follow from the env's limits: |theta| <= pi, |theta_dot| <= 8, |u| <= 2.

Run: python examples/custom_env.py
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import torch

import rewdecomp
from rewdecomp import Component, Decomposition, DynamicWeights, MultiHeadValue, gae
from rewdecomp.envs import make_vec
from rewdecomp.wrappers import reward_vector


def angle_cost(obs, action, next_obs, info):
    return -(math.atan2(obs[1], obs[0]) ** 2)


def velocity_cost(obs, action, next_obs, info):
    return -0.1 * float(obs[2]) ** 2


def torque_cost(obs, action, next_obs, info):
    return -0.001 * float(np.clip(action, -2.0, 2.0)[0]) ** 2


PENDULUM = Decomposition(
    [
        Component("angle", fn=angle_cost, low=-(math.pi**2), high=0.0),
        Component("velocity", fn=velocity_cost, low=-0.1 * 8.0**2, high=0.0),
        Component("torque", fn=torque_cost, low=-0.001 * 2.0**2, high=0.0),
    ],
    name="Pendulum-v1",
)


def main(num_envs: int = 4, steps: int = 400, seed: int = 0) -> None:
    rewdecomp.register_decomposition("Pendulum-v1", PENDULUM, overwrite=True)
    print(PENDULUM.describe(), "\n")

    # 1. A vector env whose info carries the reward vector; the wrapper checks the sum once.
    #    SAME_STEP autoreset: a finished env is reset in the same step, its last observation
    #    and reward vector move to info["final_obs"] and info["final_info"].
    envs = make_vec(
        "Pendulum-v1",
        num_envs,
        vector_kwargs={"autoreset_mode": gym.vector.AutoresetMode.SAME_STEP},
    )
    obs, _ = envs.reset(seed=seed)
    envs.action_space.seed(seed)
    weights = DynamicWeights(3, period=4, normalizer=PENDULUM.normalizer(), names=PENDULUM.names)
    value = MultiHeadValue(envs.single_observation_space.shape[0], num_heads=3)

    def v(x: np.ndarray) -> torch.Tensor:
        with torch.no_grad():
            return value(torch.as_tensor(np.asarray(x, dtype=np.float32)))

    rollout: dict[str, list[torch.Tensor]] = {k: [] for k in ("r", "v", "nv", "term", "trunc")}
    for _ in range(steps):
        action = envs.action_space.sample()
        next_obs, reward, terminated, truncated, info = envs.step(action)
        vec = reward_vector(info)  # (num_envs, 3), sums to reward
        assert np.allclose(vec.sum(axis=1), reward, atol=1e-4)
        # 2. The dynamic weights m_k, recomputed every 4 episodes.
        if weights.observe(vec, terminated | truncated):
            m = ", ".join(f"{n}={w:.3f}" for n, w in zip(PENDULUM.names, weights.weights))
            print(f"weights m_k after update {weights.num_updates}: {m}")
        # 3. A rollout for per-component GAE with a 3-head value network; at a time limit the
        #    bootstrap value is that of the real final observation.
        real_next = next_obs.copy()
        for i in np.flatnonzero(terminated | truncated):
            real_next[i] = info["final_obs"][i]
        rollout["r"].append(torch.as_tensor(vec, dtype=torch.float32))
        rollout["v"].append(v(obs))
        rollout["nv"].append(v(real_next))
        rollout["term"].append(torch.as_tensor(terminated))
        rollout["trunc"].append(torch.as_tensor(truncated))
        obs = next_obs
    envs.close()

    r, vals, next_vals, term, trunc = (torch.stack(rollout[k]) for k in rollout)
    adv, _ = gae(r, vals, next_vals, term, trunc, gamma=0.99, lam=0.95)
    print(f"\nper-component advantages A_k: shape {tuple(adv.shape)} = (T, n_envs, K)")
    for k, name in enumerate(PENDULUM.names):
        print(
            f"  {name:<9} mean episode return {r[..., k].sum(0).mean() / (steps / 200):9.2f}"
            f"   mean |A_k| {adv[..., k].abs().mean():8.3f}"
        )
    combined = (adv * torch.as_tensor(weights.weights, dtype=torch.float32)).sum(-1)
    print(f"combined advantage sum_k m_k A_k: shape {tuple(combined.shape)}")


if __name__ == "__main__":
    main()
