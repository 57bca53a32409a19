"""A demo of the core on a bundled env: per-component episode returns and dynamic weights.

It runs a random policy (no learning) in a Gymnasium vector env, feeds every step's reward
vector to :class:`~rewdecomp.weights.DynamicWeights`, and prints each finished episode's
per-component returns and the weights m_k each time they are recomputed.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rewdecomp.envs import component_names, make_vec
from rewdecomp.weights import DynamicWeights
from rewdecomp.wrappers import reward_vector


def run_demo(
    env_id: str = "Hopper-v5",
    episodes: int = 60,
    num_envs: int = 4,
    period: int = 20,
    seed: int = 0,
    sigma: str = "std",
    echo: Callable[[str], None] = print,
) -> DynamicWeights:
    """Run ``episodes`` random-policy episodes of ``env_id``; return the weight scheduler."""
    envs = make_vec(env_id, num_envs)
    names = component_names(envs)
    decomposition = envs.get_attr("decomposition")[0]
    weights = DynamicWeights(
        len(names), period=period, normalizer=decomposition.normalizer(), sigma=sigma, names=names
    )
    envs.action_space.seed(seed)
    envs.reset(seed=seed)
    returns = np.zeros((num_envs, len(names)))
    lengths = np.zeros(num_envs, dtype=int)
    header = f"{'episode':>7} {'env':>3} {'steps':>5} " + " ".join(f"{n:>10}" for n in names)
    echo(f"{env_id}: random policy, {num_envs} envs, weights recomputed every {period} episodes")
    echo(decomposition.describe() + "\n")
    echo(header + f" {'total':>10}")
    done_episodes = 0
    resetting = np.zeros(num_envs, dtype=bool)  # NEXT_STEP autoreset: these envs only reset now
    while done_episodes < episodes:
        _, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        live = np.flatnonzero(~resetting)
        vec, done = reward_vector(info)[live], (terminated | truncated)[live]
        if not np.allclose(vec.sum(axis=1), reward[live], atol=1e-5, rtol=1e-5):
            raise AssertionError("components do not sum to the reward")
        returns[live] += vec
        lengths[live] += 1
        changed = weights.observe(vec, done)
        for i in live[done]:
            done_episodes += 1
            cells = " ".join(f"{v:>10.3f}" for v in returns[i])
            echo(f"{done_episodes:>7} {i:>3} {lengths[i]:>5} {cells} {returns[i].sum():>10.3f}")
            returns[i], lengths[i] = 0.0, 0
        if changed:
            m = " ".join(f"{n}={w:.4f}" for n, w in zip(names, weights.weights))
            echo(
                f"-- weights m_k (update {weights.num_updates}, "
                f"sum {weights.weights.sum():.4f}): {m}"
            )
        resetting = terminated | truncated
    envs.close()
    return weights
