"""Several seeds of one DDPG-, TD3- or SAC-family algorithm trained as one stacked network.

:class:`SeedBatch` (the DDPG family), :class:`TD3SeedBatch` (the TD3 family, twin critics) and
:class:`SACSeedBatch` (the SAC family) take N agents of the same algorithm and settings that
differ in their seed (and run folder); ``SeedBatch.create`` and ``SeedBatch.resume`` pick the
right one. Each agent keeps everything that makes it a run: its env, replay buffer,
generators, exploration noise, observation normaliser, dynamic weights, logger, evaluations
and checkpoints. What is shared is the arithmetic: the N actors and critics are stacked
(:mod:`rewdecomp.algos.ensemble`), the envs step in lockstep, one batched forward gives the N
actions and one call of the family's update (:func:`rewdecomp.algos.ddpg.update`,
:func:`rewdecomp.algos.td3.update`, :func:`rewdecomp.algos.sac.update`) updates all N
networks. Each seed's results are those of the same seed trained alone, to float rounding
(tests/test_batched.py), and each run folder holds an ordinary single-agent checkpoint, so
``rewdecomp eval``, the experiment reports and resuming alone all work on it.

    batch = SeedBatch.create("hdpg", "Hopper-v5", config, seeds=[0, 1, 2], logdir="runs/hdpg")
    batch.learn(100_000)            # runs/hdpg/seed-0, seed-1, seed-2
    batch = SeedBatch.resume(["runs/hdpg/seed-0", ...]); batch.learn(200_000)
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from rewdecomp.algos import sac, td3
from rewdecomp.algos.ddpg import ActorCritic, DDPGAgent, update
from rewdecomp.algos.ensemble import (
    EnsembleActor,
    EnsembleCritic,
    EnsembleSquashedGaussianActor,
    EnsembleTwinCritic,
    stack_adam_state,
    unstack_adam_state,
    unstack_into,
)
from rewdecomp.algos.off_policy import OffPolicyAgent
from rewdecomp.training.agent import CHECKPOINT_NAME, Agent, NonFiniteLossError, algorithm_class
from rewdecomp.training.config import ConfigError
from rewdecomp.training.stopping import stop_requested, stop_signals


def seed_folders(logdir: str | os.PathLike[str], seeds: Sequence[int]) -> list[Path]:
    """``logdir/seed-<s>`` for every seed."""
    return [Path(logdir) / f"seed-{s}" for s in seeds]


def batch_class(agent_cls: type[Agent]) -> type[SeedBatch]:
    """The seed batch that stacks agents of ``agent_cls``; a ConfigError for other families."""
    if issubclass(agent_cls, td3.TD3Agent):
        return TD3SeedBatch
    if issubclass(agent_cls, sac.SACAgent):
        return SACSeedBatch
    if issubclass(agent_cls, DDPGAgent):
        return SeedBatch
    raise ConfigError(
        "SeedBatch trains the DDPG family (ddpg, mhddpg, hdpg), the TD3 family (td3, mhtd3, "
        f"hdtd3) and the SAC family (sac, mhsac, hdsac); {agent_cls.algo!r} is not one of them "
        "(the PPO family: rewdecomp.algos.batched_ppo.PPOSeedBatch)"
    )


class SeedBatch:
    """N agents of one DDPG-family algorithm, trained in lockstep with stacked networks.
    Subclasses stack other networks and call another update (:class:`TD3SeedBatch`,
    :class:`SACSeedBatch`)."""

    #: the agents' networks and optimisers the batch stacks (attribute names on both)
    NETWORKS: tuple[str, ...] = ("actor", "critic", "actor_target", "critic_target")
    OPTIMIZERS: tuple[str, ...] = ("actor_opt", "critic_opt")
    #: the ensemble that stacks the agents' critics
    CRITIC: type[nn.Module] = EnsembleCritic

    def __init__(self, agents: Sequence[OffPolicyAgent]) -> None:
        self.agents = list(agents)
        check_compatible(self.agents)
        first = self.agents[0]
        if batch_class(type(first)) is not type(self):
            raise ConfigError(
                f"{type(self).__name__} cannot stack {first.algo} agents; use "
                f"{batch_class(type(first)).__name__} (SeedBatch.create and .resume pick it)"
            )
        if getattr(first.config, "bc_weight", 0.0) > 0:
            raise ConfigError("SeedBatch does not support bc_weight > 0 (demonstrations)")
        self.device = first.device
        self._stack()
        for name in self.OPTIMIZERS:
            if getattr(self, name) is not None:
                stack_adam_state([getattr(a, name) for a in self.agents], getattr(self, name))

    @property
    def config(self) -> Any:
        """The agents' settings (the same for all; a resumed run's free settings included)."""
        return self.agents[0].config

    def _stacked(self, ensemble: type[nn.Module], name: str, frozen: bool = False) -> nn.Module:
        """The agents' networks ``name`` as one ``ensemble``, on the batch's device."""
        module = ensemble([getattr(a, name) for a in self.agents]).to(self.device)
        return module.requires_grad_(False) if frozen else module

    def _stack(self) -> None:
        """Build the stacked networks, their optimisers (states stacked afterwards) and
        ``self.nets`` as the family's update takes them."""
        cfg = self.config
        self.actor = self._stacked(EnsembleActor, "actor")
        self.critic = self._stacked(self.CRITIC, "critic")
        self.actor_target = self._stacked(EnsembleActor, "actor_target", frozen=True)
        self.critic_target = self._stacked(self.CRITIC, "critic_target", frozen=True)
        self.actor_opt = cfg.adam(self.actor.parameters(), cfg.actor_lr)
        self.critic_opt = cfg.adam(self.critic.parameters(), cfg.critic_lr)
        self.nets = self._networks()

    def _networks(self) -> Any:
        """The stacked networks and optimisers as the family's update takes them."""
        return ActorCritic.of(self)

    def _update(
        self, batch: dict[str, torch.Tensor], weights: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """One update of all N networks on the stacked batch; metrics with a leading N axis
        (but the critic loss, summed over agents)."""
        cfg, bounds = self.config, self.agents[0].target_bounds
        return update(self.nets, batch, weights, cfg.gamma, cfg.tau, target_bounds=bounds)

    def _explore(self, x: torch.Tensor) -> list[np.ndarray]:
        """Each agent's exploration action for its normalised observation ``x[i]`` (N, 1, obs),
        as its own ``_explore`` gives it: the actor's action plus the agent's noise."""
        mean = self.actor(x)[:, 0].cpu().numpy().astype(np.float64)
        return [np.clip(m + a.noise(), -1.0, 1.0) for a, m in zip(self.agents, mean)]

    def _sync_extra(self, index: int) -> None:
        """Copy what the batch holds beyond NETWORKS and OPTIMIZERS into agent ``index``."""

    # ----------------------------------------------------------------- construction
    @classmethod
    def create(
        cls,
        algo: str,
        env: Any,
        config: Any,
        seeds: Sequence[int],
        logdir: str | os.PathLike[str] | None = None,
        device: str = "cpu",
    ) -> SeedBatch:
        """Fresh agents of ``algo`` on ``env`` (an id or a factory), one per seed, each in
        ``logdir/seed-<s>`` (no files if ``logdir`` is None)."""
        agent_cls = algorithm_class(algo)
        batch_cls = batch_class(agent_cls)
        return batch_cls(create_agents(agent_cls, env, config, seeds, logdir, device))

    @classmethod
    def resume(
        cls, run_dirs: Sequence[str | os.PathLike[str]], env: Any = None, device: str = "cpu"
    ) -> SeedBatch:
        """The agents saved in ``run_dirs`` (each holding a checkpoint), stacked again.

        A batch checkpoints every seed at one step; killed while it wrote them, it leaves the
        seeds written last at the previous step, and those written first go back to their
        previous checkpoint, so that the batch resumes exactly. Checkpoints at other steps
        (each seed trained alone, or older versions that checkpointed at each seed's episode
        ends) are brought to the furthest one by training the agents behind alone (the same
        computation as in the batch up to float rounding), then stacked."""
        agents = load_agents(OffPolicyAgent, run_dirs, env, device)
        agents = _at_common_step(agents, run_dirs, env, device)
        target = max(a.num_steps for a in agents)
        for a in agents:
            if a.num_steps < target:
                a.learn(target, progress=False, finalize=False)
        return batch_class(type(agents[0]))(agents)

    # ----------------------------------------------------------------- training
    def _actions(self, obs: list[np.ndarray]) -> list[np.ndarray]:
        """Each agent's exploration action, as its own ``_act`` would give it."""
        a0 = self.agents[0]
        if a0.num_steps < self.config.start_steps:
            return [a.rng.uniform(-1.0, 1.0, a.act_dim) for a in self.agents]
        x = torch.stack(
            [
                a.obs_norm(torch.as_tensor(np.asarray(o, np.float32), device=self.device))
                for a, o in zip(self.agents, obs)
            ]
        ).unsqueeze(1)
        with torch.no_grad():
            return self._explore(x)

    def _weights(self) -> torch.Tensor:
        return torch.stack([a.weights_tensor for a in self.agents]).unsqueeze(1)

    def _train_step(self) -> None:
        cfg = self.config
        for _ in range(cfg.updates_per_step):
            batches = []
            for a in self.agents:
                b = a.buffer.sample(cfg.batch_size, a.torch_gen)
                if cfg.obs_norm:
                    b["obs"], b["next_obs"] = a.obs_norm(b["obs"]), a.obs_norm(b["next_obs"])
                batches.append(b)
            batch = {k: torch.stack([b[k] for b in batches]) for k in batches[0]}
            metrics = self._update(batch, self._weights())
            for i, a in enumerate(self.agents):
                a.num_updates += 1
                m = {k: v[i] for k, v in metrics.items() if k != "critic_loss"}
                m["critic_loss"] = m["critic_loss_per_head"].sum()
                if not bool(torch.isfinite(torch.stack([m["critic_loss"], m["actor_loss"]])).all()):
                    raise NonFiniteLossError(
                        f"seed {a.seed}: non-finite loss at step {a.num_steps} (update "
                        f"{a.num_updates}); the last good checkpoints are kept"
                    )
                a._last_metrics = m

    def learn(self, total_steps: int, progress: bool = True) -> SeedBatch:
        """Train every agent until it has taken ``total_steps`` env steps."""
        learn_together(self.agents, total_steps, progress, self._learn)
        return self

    def _learn(self, total_steps: int) -> None:
        agents = self.agents
        obs = [a._start_obs() for a in agents]
        while agents[0].num_steps < total_steps:
            if (signum := stop_requested()) is not None:
                self._checkpoint_all(obs)
                raise agents[0]._stopped(signum)
            actions = self._actions(obs)
            ended = []
            for i, a in enumerate(agents):
                obs[i], terminated, truncated = a._env_step(obs[i], actions[i])
                ended.append(terminated or truncated)
            a0 = agents[0]
            if a0.num_steps >= self.config.start_steps and len(a0.buffer) >= self.config.batch_size:
                self._train_step()
            for i, a in enumerate(agents):
                a._advance_progress()
                if a.num_steps % self.config.log_every == 0:
                    a._log_training()
                if a._evaluation_due():
                    self.sync(i, optimizers=False)
                    a._maybe_evaluate()
                if ended[i]:
                    ep = a._episode
                    a._record_episode(ep["return"], ep["components"], ep["length"])
                    obs[i] = a._reset()
            if a0._checkpoint_due():
                self._checkpoint_all(obs)
        self.sync()
        for i, a in enumerate(agents):
            a._obs = obs[i]
            a._maybe_evaluate(force=True)
            a._maybe_checkpoint(force=True)
            a.write_metrics()

    def _checkpoint_all(self, obs: list[np.ndarray]) -> None:
        """Every seed's checkpoint at one common step, each holding its running episode, so
        that a batch killed at any moment resumes stacked, as it would have gone on."""
        self.sync()
        for a, o in zip(self.agents, obs):
            a._obs = o
            a._needs_reset = False
            a._checkpoint_on_stop()

    def sync(self, index: int | None = None, optimizers: bool = True) -> None:
        """Copy the stacked parameters (and Adam moments) into agent ``index`` (all if None), so
        that its own evaluation and checkpoint see the current networks."""
        picked = range(len(self.agents)) if index is None else [index]
        for i in picked:
            a = self.agents[i]
            for name in self.NETWORKS:
                unstack_into(getattr(self, name), getattr(a, name), i)
            self._sync_extra(i)
            if optimizers:
                for name in self.OPTIMIZERS:
                    if getattr(self, name) is not None:
                        unstack_adam_state(getattr(self, name), getattr(a, name), i)


class TD3SeedBatch(SeedBatch):
    """N agents of one TD3-family algorithm: twin critics stacked, each agent's target-policy
    smoothing noise drawn from its own generator, the actor updated every ``policy_delay``-th
    update of all N at once (they update in lockstep)."""

    CRITIC = EnsembleTwinCritic

    def _networks(self) -> td3.TwinNets:
        return td3.TwinNets(
            self.actor,
            self.critic,
            self.actor_opt,
            self.critic_opt,
            self.actor_target,
            self.critic_target,
        )

    def _update(
        self, batch: dict[str, torch.Tensor], weights: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        agents = self.agents
        delayed = (agents[0].num_updates + 1) % self.config.policy_delay == 0
        generators = [a.torch_gen for a in agents]
        metrics = td3.update(
            self.nets,
            batch,
            weights,
            self.config,
            delayed,
            generators,
            target_bounds=agents[0].target_bounds,
        )
        if delayed:
            for a, loss in zip(agents, metrics["actor_loss"]):
                a.learner._last_actor_loss = loss.clone()
        else:  # between actor updates each agent logs its last actor loss, as alone
            metrics["actor_loss"] = torch.stack([a.learner._last_actor_loss for a in agents])
        return metrics


class SACSeedBatch(SeedBatch):
    """N agents of one SAC-family algorithm: squashed Gaussian actors and twin critics stacked,
    log alpha as an (N, 1) tensor with its own optimiser, every sample (exploration, the
    critic's next actions, the actor's actions) drawn from each agent's own generator."""

    NETWORKS = ("actor", "critic", "critic_target")
    OPTIMIZERS = ("actor_opt", "critic_opt", "alpha_opt")

    def _stack(self) -> None:
        cfg = self.config
        self.actor = self._stacked(EnsembleSquashedGaussianActor, "actor")
        self.critic = self._stacked(EnsembleTwinCritic, "critic")
        self.critic_target = self._stacked(EnsembleTwinCritic, "critic_target", frozen=True)
        alphas = torch.stack([a.log_alpha.detach() for a in self.agents]).unsqueeze(-1)
        self.log_alpha = alphas.clone().to(self.device).requires_grad_(True)
        self.actor_opt = cfg.adam(self.actor.parameters(), cfg.actor_lr)
        self.critic_opt = cfg.adam(self.critic.parameters(), cfg.critic_lr)
        self.alpha_opt = (
            torch.optim.Adam([self.log_alpha], lr=cfg.alpha_lr) if cfg.auto_alpha else None
        )
        self.nets = sac.SACNets(
            self.actor,
            self.critic,
            self.log_alpha,
            self.actor_opt,
            self.critic_opt,
            self.alpha_opt,
            self.critic_target,
        )

    def _update(
        self, batch: dict[str, torch.Tensor], weights: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        cfg, first = self.config, self.agents[0]
        return sac.update(
            self.nets,
            batch,
            weights,
            cfg.gamma,
            cfg.tau,
            cfg.twin_target,
            first.target_entropy,
            [a.torch_gen for a in self.agents],
        )

    def _explore(self, x: torch.Tensor) -> list[np.ndarray]:
        actions = self.actor.sample(x, [a.torch_gen for a in self.agents])[0][:, 0]
        return list(actions.cpu().numpy().astype(np.float64))

    @torch.no_grad()
    def _sync_extra(self, index: int) -> None:
        self.agents[index].log_alpha.copy_(self.log_alpha[index, 0])


def learn_together(
    agents: Sequence[Agent], total_steps: int, progress: bool, learn: Callable[[int], None]
) -> None:
    """Open every agent's run (the first one's progress bar only), ``learn(total_steps)`` under
    the stop signals, then close every run, whatever ``learn`` raised."""
    with stop_signals():
        try:
            for i, a in enumerate(agents):
                a._open_run(total_steps, progress and i == 0)
            learn(total_steps)
        finally:
            for a in agents:
                a._close_run()


def create_agents(
    agent_cls: type[Agent],
    env: Any,
    config: Any,
    seeds: Sequence[int],
    logdir: str | os.PathLike[str] | None,
    device: str,
) -> list[Any]:
    """Fresh agents of ``agent_cls``, one per seed, each in ``logdir/seed-<s>`` (no files if
    ``logdir`` is None)."""
    if len(set(seeds)) != len(seeds) or not seeds:
        raise ConfigError(f"seeds must be distinct and at least one, got {list(seeds)}")
    dirs = seed_folders(logdir, seeds) if logdir is not None else [None] * len(seeds)
    return [agent_cls(env, config, seed=s, logdir=d, device=device) for s, d in zip(seeds, dirs)]


def _at_common_step(
    agents: list[Any], run_dirs: Sequence[str | os.PathLike[str]], env: Any, device: str
) -> list[Any]:
    """``agents``, those ahead of the others replaced by their previous checkpoint where that
    one is at the others' step."""
    from rewdecomp.training.checkpoint import load_checkpoint, previous_path

    low = min(a.num_steps for a in agents)
    out = []
    for a, d in zip(agents, run_dirs):
        prev = previous_path(Path(d) / CHECKPOINT_NAME)
        if (
            a.num_steps > low
            and prev.is_file()
            and load_checkpoint(prev)["counters"]["num_steps"] == low
        ):
            a = type(a).load(prev, env=env, logdir=d, device=device)
        out.append(a)
    return out if len({a.num_steps for a in out}) == 1 else agents


def load_agents(
    agent_cls: type[Agent], run_dirs: Sequence[str | os.PathLike[str]], env: Any, device: str
) -> list[Any]:
    """The agents checkpointed in ``run_dirs`` (each with its own logdir), by ``agent_cls.load``;
    a FileNotFoundError names the folder without a checkpoint."""
    agents = []
    for d in run_dirs:
        path = Path(d) / CHECKPOINT_NAME
        if not path.exists():
            raise FileNotFoundError(f"{path} not found: no run to resume in {d}")
        agents.append(agent_cls.load(path, env=env, logdir=d, device=device))
    return agents


def check_compatible(agents: Sequence[Agent]) -> None:
    """Agents that can train as one seed batch: one algorithm, the same settings, env shapes
    and components, the same step count, distinct seeds; else a ConfigError saying why."""
    if not agents:
        raise ConfigError("a seed batch needs at least one agent")
    first = agents[0]
    for a in agents[1:]:
        if type(a) is not type(first):
            raise ConfigError(f"a seed batch holds one algorithm; got {first.algo} and {a.algo}")
        if a.config.to_dict() != first.config.to_dict():
            diff = sorted(
                k for k, v in a.config.to_dict().items() if first.config.to_dict()[k] != v
            )
            raise ConfigError(f"the agents of a seed batch need the same settings; {diff} differ")
        if a.num_steps != first.num_steps:
            raise ConfigError(
                f"the agents of a seed batch step in lockstep; seed {first.seed} is at step "
                f"{first.num_steps:,}, seed {a.seed} at {a.num_steps:,}"
            )
        if (a.obs_dim, a.act_dim, a.component_names) != (
            first.obs_dim,
            first.act_dim,
            first.component_names,
        ):
            raise ConfigError("the agents of a seed batch need the same env shapes and components")
    seeds = [a.seed for a in agents]
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"the agents of a seed batch need distinct seeds, got {seeds}")
