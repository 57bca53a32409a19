"""Several seeds of one PPO-family algorithm trained as one stacked network.

The PPO counterpart of :class:`rewdecomp.algos.batched.SeedBatch`. Each agent keeps its vector
env, generators, observation and return normalisers, dynamic weights, rollouts, logger,
evaluations and checkpoints; the N policies and value networks are stacked
(:mod:`rewdecomp.algos.ensemble`), the N vector envs step in lockstep, one batched forward gives
the N actions (each agent's noise from its own generator), and every minibatch step updates all
N networks with one call of :func:`~rewdecomp.algos.on_policy.ppo_update` (losses averaged over
each agent's own minibatch, gradient norms clipped per agent). Each seed's results are those of
the same seed trained alone, to float rounding (tests/test_batched.py).

    batch = PPOSeedBatch.create("hdppo", "Hopper-v5", config, seeds=[0, 1, 2], logdir="runs/p")
    batch.learn(300_000)
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import torch
from torch import nn

from rewdecomp.algos.batched import check_compatible, create_agents, learn_together, load_agents
from rewdecomp.algos.ensemble import (
    EnsembleLinear,
    stack_adam_state,
    stack_sequential,
    unstack_adam_state,
    unstack_into,
)
from rewdecomp.algos.on_policy import (
    MINIBATCH_KEYS,
    GaussianPolicy,
    OnPolicyAgent,
    flat_rollout,
    ppo_update,
)
from rewdecomp.algos.ppo_lean import LOG_SQRT_2PI
from rewdecomp.networks import MultiHeadValue
from rewdecomp.training.agent import algorithm_class
from rewdecomp.training.config import ConfigError
from rewdecomp.training.stopping import stop_requested


class EnsembleGaussianPolicy(nn.Module):
    """N :class:`~rewdecomp.algos.on_policy.GaussianPolicy` side by side.
    Shapes: obs (N, B, obs_dim) -> mean (N, B, act_dim); log_std (N, act_dim)."""

    def __init__(self, policies: Sequence[GaussianPolicy]) -> None:
        super().__init__()
        self.mu = stack_sequential([p.mu for p in policies])
        self.log_std = nn.Parameter(torch.stack([p.log_std.detach() for p in policies]))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.mu(obs)

    def sample(
        self, obs: torch.Tensor, generators: Sequence[torch.Generator]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(actions (N, B, act_dim), log-densities (N, B)); agent i's noise from generator i."""
        mu = self.mu(obs)
        eps = torch.stack(
            [
                torch.randn(mu.shape[1:], generator=g, dtype=mu.dtype).to(mu.device)
                for g in generators
            ]
        )
        action = mu + self.log_std.exp().unsqueeze(1) * eps
        return action, self.log_prob_of(mu, action)

    def log_prob_of(self, mu: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        log_std = self.log_std.unsqueeze(1)
        z = (action - mu) * torch.exp(-log_std)
        return (-0.5 * z.pow(2) - log_std - LOG_SQRT_2PI).sum(-1)

    def entropy(self) -> torch.Tensor:
        """Each agent's entropy, shape (N,)."""
        return (self.log_std + LOG_SQRT_2PI + 0.5).sum(-1)


class EnsembleValue(nn.Module):
    """N :class:`~rewdecomp.networks.MultiHeadValue` side by side: (N, B, obs_dim) -> (N, B, K)."""

    def __init__(self, values: Sequence[MultiHeadValue]) -> None:
        super().__init__()
        self.trunk = stack_sequential([v.trunk for v in values])
        self.heads = EnsembleLinear([v.heads for v in values])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.heads(self.trunk(obs))


@torch.no_grad()
def clip_grad_norm_per_agent(params: list[torch.Tensor], max_norm: float) -> None:
    """For stacked parameters (leading axis N): scale agent i's gradients so that their joint
    2-norm is at most ``max_norm``, as torch.nn.utils.clip_grad_norm_ does for one agent."""
    grads = [p.grad for p in params if p.grad is not None]
    norms = torch.stack([g.flatten(1).norm(dim=1) for g in grads])  # (P, N)
    total = norms.norm(dim=0)
    coef = (max_norm / (total + 1e-6)).clamp(max=1.0)
    for g in grads:
        g.mul_(coef.view(-1, *([1] * (g.ndim - 1))))


class PPOSeedBatch:
    """N agents of one PPO-family algorithm, trained in lockstep with stacked networks."""

    def __init__(self, agents: Sequence[OnPolicyAgent]) -> None:
        self.agents = list(agents)
        check_compatible(self.agents)
        first = self.agents[0]
        self.device = first.device
        self.policy = EnsembleGaussianPolicy([a.policy for a in self.agents]).to(self.device)
        self.value = EnsembleValue([a.value for a in self.agents]).to(self.device)
        params = [*self.policy.parameters(), *self.value.parameters()]
        self.optimizer = self.config.adam(params, first.optimizer.param_groups[0]["lr"])
        stack_adam_state([a.optimizer for a in self.agents], self.optimizer)

    @property
    def config(self) -> Any:
        """The agents' settings (the same for all; a resumed run's free settings included)."""
        return self.agents[0].config

    @classmethod
    def create(
        cls,
        algo: str,
        env: Any,
        config: Any,
        seeds: Sequence[int],
        logdir: str | os.PathLike[str] | None = None,
        device: str = "cpu",
    ) -> PPOSeedBatch:
        """Fresh agents of ``algo`` on ``env``, one per seed, each in ``logdir/seed-<s>``."""
        agent_cls = algorithm_class(algo)
        if not issubclass(agent_cls, OnPolicyAgent):
            raise ConfigError(f"PPOSeedBatch trains the PPO family; {algo!r} is not one of them")
        return cls(create_agents(agent_cls, env, config, seeds, logdir, device))

    @classmethod
    def resume(
        cls, run_dirs: Sequence[str | os.PathLike[str]], env: Any = None, device: str = "cpu"
    ) -> PPOSeedBatch:
        """The agents saved in ``run_dirs``, stacked again. PPO checkpoints after rollouts, which
        the agents of a batch take together, so their checkpoints must be at one step (a batch
        killed between two agents' checkpoints is refused: resume those runs alone)."""
        agents = load_agents(OnPolicyAgent, run_dirs, env, device)
        return cls(agents)

    # ----------------------------------------------------------------- training
    def _collect(self) -> list[dict[str, torch.Tensor]]:
        """One rollout per agent, the actions of all agents from one stacked forward."""
        bufs = [a._rollout_buffers() for a in self.agents]
        gens = [a.torch_gen for a in self.agents]
        for t in range(len(bufs[0]["log_prob"])):
            obs = torch.stack([a._policy_input() for a in self.agents])
            with torch.no_grad():
                action, logp = self.policy.sample(obs.to(self.device), gens)
            for i, a in enumerate(self.agents):
                a._store_step(bufs[i], t, obs[i], action[i], logp[i])
        return [a._finish_rollout(b) for a, b in zip(self.agents, bufs)]

    def _train_on(self, rolls: list[dict[str, torch.Tensor]]) -> None:
        cfg, agents = self.config, self.agents
        T, n = rolls[0]["log_prob"].shape
        flats = [flat_rollout(r) for r in rolls]
        obs = torch.stack([f["obs"] for f in flats])
        next_obs = torch.stack([r["next_obs"].reshape(T * n, -1) for r in rolls])
        sums = torch.zeros(len(agents), 2)
        count = 0
        for repeat in range(cfg.repeats):
            if repeat == 0 or cfg.recompute_advantage:
                with torch.no_grad():
                    v, nv = self.value(obs), self.value(next_obs)
                for i, (a, r, f) in enumerate(zip(agents, rolls, flats)):
                    adv, ret_k, _ = a._advantages_from(
                        r, v[i].reshape(T, n, -1), nv[i].reshape(T, n, -1)
                    )
                    if repeat == 0:
                        f["raw_returns"] = ret_k
                    f["advantage"] = adv.reshape(-1)
                    f["returns"] = (ret_k / a._value_scale()).reshape(T * n, -1)
            orders = [torch.randperm(T * n, generator=a.torch_gen) for a in agents]
            shuffled = {
                k: torch.stack([f[k][o.to(self.device)] for f, o in zip(flats, orders)])
                for k in MINIBATCH_KEYS
            }
            for start in range(0, T * n, cfg.minibatch_size):
                end = start + cfg.minibatch_size
                batch = {k: v[:, start:end] for k, v in shuffled.items()}
                losses = ppo_update(
                    self.policy, self.value, self.optimizer, batch, cfg, clip_grad_norm_per_agent
                )
                sums += torch.stack(losses, dim=1).cpu()
                count += 1
            for i, a in enumerate(agents):
                a._check_finite(sums[i] / count, repeat)
        self.sync(optimizers=False)
        for i, (a, f) in enumerate(zip(agents, flats)):
            a._after_training(f, f.pop("raw_returns"), sums[i] / count)

    def learn(self, total_steps: int, progress: bool = True) -> PPOSeedBatch:
        """Train every agent until it has taken ``total_steps`` env steps."""
        learn_together(self.agents, total_steps, progress, self._learn)
        return self

    def _learn(self, total_steps: int) -> None:
        agents = self.agents
        for a in agents:
            if a._needs_reset:
                a._start_envs()
        while agents[0].num_steps < total_steps:
            if (signum := stop_requested()) is not None:  # between rollouts: exact
                self.sync()
                for a in agents:
                    a._checkpoint_on_stop()
                raise agents[0]._stopped(signum)
            agents[0]._set_lr(self.optimizer, total_steps)
            for a in agents:
                a._set_lr(a.optimizer, total_steps)
            self._train_on(self._collect())
            for i, a in enumerate(agents):
                a.num_updates += 1
                if a.num_updates % self.config.log_every == 0:
                    a._log_training()
                a._maybe_evaluate()
                if a._checkpoint_due():
                    self.sync(i)
                    a._maybe_checkpoint()
        self.sync()
        for a in agents:
            a._maybe_evaluate(force=True)
            a._maybe_checkpoint(force=True)
            a.write_metrics()

    def sync(self, index: int | None = None, optimizers: bool = True) -> None:
        """Copy the stacked parameters (and Adam moments) into agent ``index`` (all if None)."""
        picked = range(len(self.agents)) if index is None else [index]
        for i in picked:
            a = self.agents[i]
            unstack_into(self.policy, a.policy, i)
            unstack_into(self.value, a.value, i)
            if optimizers:
                unstack_adam_state(self.optimizer, a.optimizer, i)
