"""Starting a DDPG-family agent from a controller's demonstrations (beyond the paper).

Three steps, each optional: :func:`collect_demonstrations` runs a controller (e.g. the ZMP
walker) in the agent's training env and stores its transitions, reward vectors included, in the
replay buffer; :func:`behaviour_clone` fits the actor to the demonstrated actions;
:func:`pretrain_critic` trains the critic heads on the buffer with the actor fixed, so that the
first actor updates follow a critic that already knows the demonstrations' returns.
:func:`keep_demonstrations` keeps them for a behaviour-cloning term in the actor loss during
training (config ``bc_weight``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from rewdecomp.algos.ddpg import DDPGAgent, DeterministicActorLearner
from rewdecomp.algos.off_policy import OffPolicyAgent
from rewdecomp.wrappers import reward_vector

#: controller(env) -> the env's action for this step; reset(env) after every env reset.
Controller = Callable[[gym.Env], np.ndarray]


def collect_demonstrations(
    agent: OffPolicyAgent,
    controller: Controller,
    steps: int,
    reset: Callable[[gym.Env], None] | None = None,
    noise_sigma: float = 0.0,
    seed: int = 0,
) -> dict[str, Any]:
    """Run ``controller`` for ``steps`` env steps in ``agent.env`` (Gaussian noise of
    ``noise_sigma`` on the policy-scale action in [-1, 1]) and add every transition to the
    agent's replay buffer. The agent's own step counters do not move. Returns the demonstrated
    (obs, action) arrays, shapes (steps, obs_dim) and (steps, act_dim), and episode statistics."""
    env, rng = agent.env, np.random.default_rng(seed)
    half = 0.5 * (agent.act_high - agent.act_low)
    centre = 0.5 * (agent.act_high + agent.act_low)
    obs_out = np.zeros((steps, agent.obs_dim), np.float32)
    act_out = np.zeros((steps, agent.act_dim), np.float32)
    returns, lengths, falls = [], [], 0
    obs, _ = env.reset(seed=seed)
    if reset is not None:
        reset(env)
    ep_return, ep_length = 0.0, 0
    for t in range(steps):
        a = (np.asarray(controller(env), np.float64) - centre) / half
        a = np.clip(a + noise_sigma * rng.standard_normal(agent.act_dim), -1.0, 1.0)
        next_obs, _, terminated, truncated, info = env.step(agent.to_env_action(a))
        vec = reward_vector(info)
        agent.buffer.add(obs, a, agent.heads.rewards(vec), next_obs, terminated)
        agent.obs_norm.update(next_obs)
        obs_out[t], act_out[t] = obs, a
        ep_return += float(vec.sum())
        ep_length += 1
        obs = next_obs
        if terminated or truncated:
            returns.append(ep_return)
            lengths.append(ep_length)
            falls += int(terminated)
            obs, _ = env.reset()
            if reset is not None:
                reset(env)
            ep_return, ep_length = 0.0, 0
    agent._needs_reset = True
    return {
        "obs": obs_out,
        "actions": act_out,
        "steps": steps,
        "episodes": len(returns),
        "falls": falls,
        "return_mean": float(np.mean(returns)) if returns else float("nan"),
        "length_mean": float(np.mean(lengths)) if lengths else float("nan"),
    }


def keep_demonstrations(agent: OffPolicyAgent, obs: np.ndarray, actions: np.ndarray) -> None:
    """Keep (obs (N, obs_dim), actions (N, act_dim)) with the agent, saved in its checkpoints, for
    the behaviour-cloning term of the actor loss (config ``bc_weight`` > 0)."""
    if len(obs) != len(actions) or len(obs) == 0:
        raise ValueError(
            f"need as many observations as actions (> 0), got {len(obs)}, {len(actions)}"
        )
    if not isinstance(agent.learner, DeterministicActorLearner):
        raise TypeError(
            f"demonstrations train a deterministic actor (DDPG and TD3 families); {agent.algo} "
            "is not one"
        )
    agent.learner.demos = {
        "obs": torch.as_tensor(np.asarray(obs, np.float32)),
        "actions": torch.as_tensor(np.asarray(actions, np.float32)),
    }


def behaviour_clone(
    agent: OffPolicyAgent,
    obs: np.ndarray,
    actions: np.ndarray,
    epochs: int = 20,
    batch_size: int = 256,
    lr: float = 1e-3,
) -> list[float]:
    """Fit the actor to the demonstrated actions: minimise E[|pi(s) - a_demo|^2] with Adam
    (obs (N, obs_dim), actions (N, act_dim) in [-1, 1]); the target actor is set to the result.
    Returns the mean loss of each epoch."""
    x = agent.obs_norm(torch.as_tensor(obs, device=agent.device))
    y = torch.as_tensor(actions, device=agent.device)
    opt = torch.optim.Adam(agent.actor.parameters(), lr=lr)
    gen = torch.Generator().manual_seed(agent.seed)
    history = []
    for _ in range(epochs):
        perm = torch.randperm(len(x), generator=gen)
        total = 0.0
        for i in range(0, len(x), batch_size):
            idx = perm[i : i + batch_size]
            loss = (agent.actor(x[idx]) - y[idx]).pow(2).sum(dim=1).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        history.append(total / len(x))
    agent.actor_target.load_state_dict(agent.actor.state_dict())
    return history


def pretrain_critic(agent: DDPGAgent, updates: int, batch_size: int | None = None) -> float:
    """``updates`` critic steps (:meth:`~rewdecomp.algos.ddpg.DDPGLearner.critic_update`) on
    batches of
    the replay buffer, the actor fixed, the target critic following with the config's tau.
    Returns the last critic loss."""
    if not isinstance(agent, DDPGAgent):
        raise TypeError(f"pretrain_critic trains a DDPG-family critic; {agent.algo} is not one")
    cfg = agent.config
    n = batch_size or cfg.batch_size
    loss = torch.tensor(float("nan"))
    for _ in range(updates):
        batch = agent.buffer.sample(n, agent.torch_gen)
        if cfg.obs_norm:
            batch["obs"] = agent.obs_norm(batch["obs"])
            batch["next_obs"] = agent.obs_norm(batch["next_obs"])
        loss = agent.critic_update(batch)
    return float(loss.detach())
