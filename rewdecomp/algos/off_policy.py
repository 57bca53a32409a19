"""The collection loop every replay-buffer learner runs, and the settings they share.

:class:`OffPolicyAgent` steps the env, fills the replay buffer with per-head rewards, keeps the
observation statistics and the weights m_k, evaluates, logs and checkpoints. It holds one
learner (:mod:`rewdecomp.algos.learner`: act, update, state), which it builds from its
:attr:`~OffPolicyAgent.Learner` class and calls; the learner never calls back into the loop.
The learners' own attributes read through the agent (``agent.actor`` is
``agent.learner.actor``).

The families: :mod:`rewdecomp.algos.ddpg` (DDPG, MHDDPG, HDPG), :mod:`rewdecomp.algos.td3`
(TD3, MHTD3, HDTD3) and :mod:`rewdecomp.algos.sac` (SAC, MHSAC, HDSAC), each an agent class
naming its learner and three presets.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import torch
from torch import nn

from rewdecomp.algos.buffer import ReplayBuffer
from rewdecomp.algos.learner import HookLearner, LearnerSpec, OffPolicyLearner, Replay
from rewdecomp.algos.obs_norm import ObsNormalizer
from rewdecomp.envs.snapshot import SnapshotUnsupportedError, restore_env, snapshot_env
from rewdecomp.returns import return_bounds
from rewdecomp.training.agent import CHECKPOINT_NAME, Agent, NonFiniteLossError
from rewdecomp.training.checkpoint import load_checkpoint, to_storable
from rewdecomp.training.config import AgentConfig, ConfigError
from rewdecomp.training.envs import EnvSource
from rewdecomp.training.loading import (
    class_for,
    continued_changes,
    continued_config,
    saved_config_dict,
    settings_differences,
)
from rewdecomp.training.ranges import COUNT, NON_NEGATIVE, POSITIVE, STEPS, UNIT, Range
from rewdecomp.training.stopping import stop_requested, stop_signals
from rewdecomp.wrappers import reward_vector

#: The paper's AIDA networks and learning settings, shared by every learner's "aida" presets.
AIDA_NETWORKS: dict[str, Any] = {
    "actor_hidden": (128, 256),
    "critic_state_hidden": (128,),
    "critic_action_hidden": (128,),
    "critic_shared_hidden": (256,),
    "actor_lr": 1e-5,
    "critic_lr": 1e-4,
    "batch_size": 64,
    "weight_period": 20,
    "frame_stack": 3,
}


@dataclasses.dataclass
class ReplayConfig(AgentConfig):
    """Settings every replay-buffer learner has (networks, optimisers, buffer, schedule)."""

    actor_hidden: tuple[int, ...] = (256, 256)
    """Hidden layer sizes of the actor (ReLU)."""
    critic_state_hidden: tuple[int, ...] = ()
    """Layers of the critic's state branch before the concatenation (empty: the raw state)."""
    critic_action_hidden: tuple[int, ...] = ()
    """Layers of the critic's action branch before the concatenation (empty: the raw action)."""
    critic_shared_hidden: tuple[int, ...] = (256, 256)
    """Shared layers after the concatenation; then one linear output per head."""
    actor_lr: float = 1e-3
    """Adam learning rate of the actor."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critic."""
    gamma: float = 0.99
    """Discount factor."""
    tau: float = 0.005
    """Soft target update rate: theta' <- tau theta + (1 - tau) theta'."""
    batch_size: int = 256
    """Transitions per gradient step (at most buffer_size)."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity in transitions."""
    start_steps: int = 25_000
    """Uniformly random actions (and no updates) for this many steps first."""
    updates_per_step: int = 1
    """Gradient steps per env step."""
    obs_norm: bool = False
    """Running observation normalisation (saved with the model)."""
    log_every: int = 1_000
    """Env steps between training logs."""
    eval_every: int = 5_000
    """Env steps between deterministic evaluations (checked after every step)."""
    checkpoint_every: int = 50_000
    """Env steps between checkpoints, taken at the first episode end after them; 0: only at the
    end."""

    RANGES: ClassVar[dict[str, Range]] = {
        "actor_hidden": COUNT,
        "critic_state_hidden": COUNT,
        "critic_action_hidden": COUNT,
        "critic_shared_hidden": COUNT,
        "actor_lr": POSITIVE,
        "critic_lr": POSITIVE,
        "gamma": UNIT,
        "tau": Range(0.0, 1.0, low_open=True),
        "batch_size": COUNT,
        "buffer_size": COUNT,
        "start_steps": STEPS,
        "updates_per_step": COUNT,
        "log_every": COUNT,
    }

    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        "tianshou": {},
        "aida": {**AIDA_NETWORKS, "reward_scale": "normalized"},
        # For rewdecomp/AidaWalk-v1 (docs/aida.md, "The walking variant"): the heads learn the
        # raw weighted components (the dynamic weights still use normalised statistics) and the
        # observations are normalised.
        "aida-walk": {**AIDA_NETWORKS, "reward_scale": "raw", "obs_norm": True},
    }

    def critic_sizes(self) -> dict[str, tuple[int, ...]]:
        """The critic's layer sizes as keyword arguments of MultiHeadCritic."""
        return {
            "state_hidden": self.critic_state_hidden,
            "action_hidden": self.critic_action_hidden,
            "shared_hidden": self.critic_shared_hidden,
        }

    def check_consistency(self) -> None:
        super().check_consistency()
        if self.batch_size > self.buffer_size:
            raise ConfigError(
                f"batch_size ({self.batch_size}) exceeds buffer_size ({self.buffer_size}): the "
                "buffer would never hold a batch, so no update would ever be made"
            )


#: The paper's exploration noise on AIDA (an OU process), added to the "aida" presets.
AIDA_NOISE: dict[str, Any] = {"noise": "ou", "noise_sigma": 0.2}


@dataclasses.dataclass
class OffPolicyConfig(ReplayConfig):
    """Settings of the deterministic-actor learners (DDPG family, and TD3's through
    :class:`~rewdecomp.algos.td3.TD3Config`): exploration noise and the behaviour-cloning term.
    Defaults: tianshou's MuJoCo DDPG (docs/algorithms.md)."""

    bc_weight: float = 0.0
    """> 0 (with demonstrations, rewdecomp.algos.demos): the actor loss becomes
    -E[sum_k m_k Q_k] / E|sum_k m_k Q_k| + bc_weight E|pi(s_d) - a_d|^2 over demonstrated (s_d, a_d)
    (TD3+BC's normalisation; beyond the paper). 0: the paper's actor loss."""
    noise: Literal["gaussian", "ou"] = "gaussian"
    """Exploration noise: Gaussian, or Ornstein-Uhlenbeck ("ou")."""
    noise_sigma: float = 0.1
    """Exploration noise scale, as a fraction of the action range's half-width."""
    target_clip: bool = False
    """Clamp each head's TD target to the range of discounted returns its component's declared
    bounds allow (:func:`rewdecomp.returns.return_bounds`; beyond the paper). False: the
    paper's targets."""
    ou_theta: float = 0.15
    """Mean reversion rate of the OU noise."""
    ou_dt: float = 1e-2
    """Time step of the OU noise."""

    RANGES: ClassVar[dict[str, Range]] = {
        "bc_weight": NON_NEGATIVE,
        "noise_sigma": NON_NEGATIVE,
        "ou_theta": NON_NEGATIVE,
        "ou_dt": POSITIVE,
    }
    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        name: {**values, **(AIDA_NOISE if name.startswith("aida") else {})}
        for name, values in ReplayConfig.PRESETS.items()
    }


class OffPolicyAgent(Agent):
    """The shared collection loop around one learner (module docstring)."""

    Config: ClassVar[type[ReplayConfig]] = ReplayConfig
    config: ReplayConfig
    #: the learner class a family's agent builds (:meth:`_make_learner`)
    Learner: ClassVar[type[OffPolicyLearner]]
    learner: OffPolicyLearner

    weights_tensor: torch.Tensor
    """The weights m_k (K,) as the update takes them, made again whenever they change."""

    @classmethod
    def continue_from(
        cls,
        path: str | os.PathLike[str],
        logdir: str | os.PathLike[str] | None,
        overrides: Mapping[str, Any] | None = None,
        env: EnvSource | None = None,
        device: str = "cpu",
        threads: int | None = None,
    ) -> OffPolicyAgent:
        """A new run that goes on from the checkpoint at ``path`` (its networks, optimiser
        moments, replay buffer, observation statistics, weights m_k, counters and generators)
        with ``overrides`` of :data:`~rewdecomp.training.loading.TUNABLE_ON_CONTINUE` and
        ``env.NAME`` ones of :data:`~rewdecomp.training.loading.ENV_TUNABLE_ON_CONTINUE` (values
        or ``key=value`` strings' values) for the steps from there: a fine-tuning phase at a
        lower learning rate or noise, or on a wider randomisation. It writes to ``logdir``,
        never to the source run, and records the source in :attr:`continued_from`. Unlike
        :meth:`load`, the optimisers take the new learning rates."""
        overrides = dict(overrides or {})
        state = load_checkpoint(path, map_location=device)
        agent_cls = class_for(cls, state["algo"], path)
        if not issubclass(agent_cls, OffPolicyAgent):
            raise ConfigError(
                f"{path} holds a {state['algo']} run; continue_from takes replay learners"
            )
        saved = agent_cls.Config.from_dict(saved_config_dict(state))
        config = continued_config(saved, overrides)
        agent = agent_cls._rebuild(state, path, config, env, logdir, device, threads)
        optimisers = {
            name: m
            for name, m in agent._saved_modules().items()
            if isinstance(m, torch.optim.Optimizer)
        }
        rates = {name: [g["lr"] for g in opt.param_groups] for name, opt in optimisers.items()}
        agent.load_state_dict(state)
        for name, opt in optimisers.items():
            for group, lr in zip(opt.param_groups, rates[name], strict=True):
                group["lr"] = lr
        agent.continued_from = {
            "checkpoint": str(path),
            "step": agent.num_steps,
            "changed": continued_changes(saved, config),
            "source": state.get("continued_from"),
        }
        return agent

    # ----------------------------------------------------------------- the learner
    def _make_learner(self, spec: LearnerSpec) -> OffPolicyLearner:
        """This agent's learner (:attr:`Learner` built from ``spec``); a subclass written
        against the former hooks (``_build_networks`` and no ``Learner``) runs through
        :class:`~rewdecomp.algos.learner.HookLearner`, with a deprecation warning."""
        if getattr(type(self), "Learner", None) is None and hasattr(self, "_build_networks"):
            warnings.warn(
                f"{type(self).__name__} fills the former OffPolicyAgent hooks "
                "(_build_networks, _explore, _update, _saved_modules); write a "
                "rewdecomp.algos.learner.OffPolicyLearner and set Learner = it instead "
                "(docs/extending.md)",
                DeprecationWarning,
                stacklevel=4,
            )
            return HookLearner(spec, self)
        return self.Learner(spec)

    def __getattr__(self, name: str) -> Any:
        """The learner's attributes read through: ``agent.actor`` is ``agent.learner.actor``."""
        learner = self.__dict__.get("learner")
        if learner is not None and not name.startswith("__"):
            try:
                return getattr(learner, name)
            except AttributeError:
                pass
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def _saved_modules(self) -> dict[str, nn.Module | torch.optim.Optimizer]:
        """Every module and optimiser a checkpoint holds (the learner's), by name."""
        return self.learner.modules()

    # ----------------------------------------------------------------- shared
    def _build(self) -> None:
        cfg, dev = self.config, self.device
        k = len(self.heads)
        self.obs_norm = ObsNormalizer(self.obs_dim, cfg.obs_norm)
        spec = LearnerSpec(
            cfg, self.obs_dim, self.act_dim, k, dev, self.rng, self.torch_gen, self.obs_norm,
            self.head_return_bounds,
        )  # fmt: skip
        self.learner = self._make_learner(spec)
        """The networks, optimisers and update (:class:`OffPolicyLearner`)."""
        self._refresh_weights()
        self.buffer = ReplayBuffer(cfg.buffer_size, self.obs_dim, self.act_dim, k, device=dev)
        self.replay = Replay(
            self.buffer, cfg.batch_size, self.torch_gen, self.obs_norm if cfg.obs_norm else None
        )
        """What the learner's updates sample from."""
        self._last_metrics: dict[str, torch.Tensor] = {}
        self._episode = {"return": 0.0, "components": np.zeros(self.num_components), "length": 0}

    def head_return_bounds(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Per head, the range of discounted returns its rewards allow
        (:func:`rewdecomp.returns.return_bounds` of ``Heads.reward_bounds``), (K,), (K,)."""
        low, high = (
            torch.as_tensor(b, dtype=torch.float32, device=self.device)
            for b in self.heads.reward_bounds()
        )
        return return_bounds(low, high, self.config.gamma)

    def _refresh_weights(self) -> None:
        self.weights_tensor = torch.as_tensor(self.weights, dtype=torch.float32, device=self.device)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        """The exploration action in [-1, 1] for the current training step."""
        if self.num_steps < self.config.start_steps:
            return self.rng.uniform(-1.0, 1.0, self.act_dim)
        t = torch.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device).unsqueeze(0)
        with torch.no_grad():
            return self.learner.explore(self.obs_norm(t))

    def _policy_actions(self, obs: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        return self.learner.policy(self.obs_norm(obs), generator)

    def _train_step(self) -> None:
        for _ in range(self.config.updates_per_step):
            self.num_updates += 1
            metrics, finite = self.learner.update(
                self.replay, self.weights_tensor, self.num_updates
            )
            if not finite:
                raise NonFiniteLossError(
                    f"non-finite loss at step {self.num_steps} (update {self.num_updates}): "
                    f"critic loss {metrics['critic_loss'].item()}, actor loss "
                    f"{metrics['actor_loss'].item()}; the last good checkpoint is kept"
                )
            self._last_metrics = metrics

    def learn(
        self, total_steps: int, progress: bool = True, finalize: bool = True
    ) -> OffPolicyAgent:
        """Train until ``total_steps`` env steps in all; then evaluate, checkpoint and write the
        metrics (``finalize=False`` stops there mid-episode without them, as if the run went on:
        rewdecomp.algos.batched brings seeds to a common step that way)."""
        cfg = self.config
        if not self._wants_steps(total_steps):
            return self
        with stop_signals():
            self._open_run(total_steps, progress)
            try:
                self._warn_if_no_update(total_steps)
                obs = self._start_obs()
                while self.num_steps < total_steps:
                    if (signum := stop_requested()) is not None:
                        self._obs = obs
                        self._checkpoint_on_stop()
                        raise self._stopped(signum)
                    action = self._act(obs)
                    next_obs, terminated, truncated = self._env_step(obs, action)
                    if self.num_steps >= cfg.start_steps and len(self.buffer) >= cfg.batch_size:
                        self._train_step()
                    self._advance_progress()
                    if self.num_steps % cfg.log_every == 0:
                        self._log_training()
                    self._maybe_evaluate()
                    obs = next_obs
                    if terminated or truncated:
                        ep = self._episode
                        self._record_episode(ep["return"], ep["components"], ep["length"])
                        self._maybe_checkpoint()
                        obs = self._reset()
                self._obs = obs
                if finalize:
                    self._maybe_evaluate(force=True)
                    self._maybe_checkpoint(force=True)
                    self.write_metrics()
            finally:
                self._close_run()
        return self

    def _start_obs(self) -> np.ndarray:
        """The observation the loop goes on from: the current one, the episode a stop
        checkpoint captured (restored exactly), or a new episode's first."""
        if not self._needs_reset:
            return self._obs
        pending, self._pending_episode = self._pending_episode, None
        if pending is None:
            return self._reset(first=self.num_steps == 0 and self.num_episodes == 0)
        self.env.reset()
        restore_env(self.env, pending["env"])
        self._episode = {
            "return": float(pending["return"]),
            "components": np.asarray(pending["components"], dtype=np.float64).copy(),
            "length": int(pending["length"]),
        }
        self._needs_reset = False
        return np.asarray(pending["obs"], dtype=np.float64).copy()

    def _episode_snapshot(self) -> dict[str, Any] | None:
        """The running episode, for a stop checkpoint; None where the env cannot be captured
        exactly (then a resume starts a new episode, as after any other checkpoint)."""
        if not self._snapshot_episode or self._needs_reset:
            return None
        try:
            env = snapshot_env(self.env)
        except SnapshotUnsupportedError as exc:
            if not self._warned_no_snapshot:
                self._warned_no_snapshot = True
                self._warn(f"a checkpoint taken mid-episode cannot hold the episode ({exc}); "
                           "a resume starts a new one")  # fmt: skip
            return None
        ep = self._episode
        return {
            "env": env,
            "obs": np.asarray(self._obs, dtype=np.float64),
            "return": float(ep["return"]),
            "components": np.asarray(ep["components"], dtype=np.float64),
            "length": int(ep["length"]),
        }

    def first_update_step(self) -> int:
        """The env step at which the next run of :meth:`learn` makes its first gradient update:
        once ``start_steps`` have been taken and the buffer holds a batch."""
        cfg = self.config
        batch_ready = self.num_steps + max(cfg.batch_size - len(self.buffer), 0)
        return max(cfg.start_steps, batch_ready, self.num_steps + 1)

    def _warn_if_no_update(self, total_steps: int) -> None:
        first = self.first_update_step()
        if total_steps < first:
            cfg = self.config
            self._warn(
                f"learn({total_steps:,}) makes no gradient update: updates start at step "
                f"{first:,} (start_steps={cfg.start_steps:,} uniformly random steps first, and "
                f"a full batch of batch_size={cfg.batch_size:,}); raise the budget or lower "
                "start_steps"
            )

    def _env_step(self, obs: np.ndarray, action: np.ndarray) -> tuple[np.ndarray, bool, bool]:
        """One training env step and its bookkeeping: the transition into the buffer, the
        observation statistics, the counters, the episode's returns and the weights m_k.
        Returns (next_obs, terminated, truncated)."""
        next_obs, _, terminated, truncated, info = self.env.step(self.to_env_action(action))
        vec = reward_vector(info)
        self.buffer.add(obs, action, self.heads.rewards(vec), next_obs, terminated)
        self.obs_norm.update(next_obs)
        self.num_steps += 1
        ep = self._episode
        ep["return"] += float(vec.sum())
        ep["components"] += vec
        ep["length"] += 1
        if self.heads.observe(vec, terminated or truncated):
            self._refresh_weights()
        return next_obs, terminated, truncated

    def _reset(self, first: bool = False) -> np.ndarray:
        obs, _ = self.env.reset(seed=self.seed if first else None)
        self.learner.start_episode()
        self._episode = {"return": 0.0, "components": np.zeros(self.num_components), "length": 0}
        self.obs_norm.update(obs)
        self._needs_reset = False
        return obs

    def _log_training(self) -> None:
        step, log = self.num_steps, self.logger
        log.scalar("perf/steps_per_second", self._steps_per_second(), step)
        log.per_component("weights", self.component_names, self.weight_scheduler.weights, step)
        m = self._last_metrics
        if m:
            log.scalars(
                {
                    "losses/critic": m["critic_loss"].item(),
                    "losses/actor": m["actor_loss"].item(),
                    **self.learner.logs(m),
                },
                step,
            )
            log.per_component(
                "losses/critic_head", self.head_names, m["critic_loss_per_head"].cpu(), step
            )
            log.per_component("q", self.head_names, m["q_per_head"].cpu(), step)

    def _algo_state(self, include_buffer: bool) -> dict[str, Any]:
        return {
            "modules": {name: m.state_dict() for name, m in self._saved_modules().items()},
            "weights": to_storable(self.weight_scheduler.state_dict()),
            "obs_norm": to_storable(self.obs_norm.state_dict()),
            "buffer": self.buffer.state_dict() if include_buffer else None,
            "episode": to_storable(self._episode_snapshot()),
            **self.learner.extra_state(include_buffer),
        }

    def _load_algo_state(self, state: dict[str, Any]) -> None:
        modules = self._saved_modules()
        # Checkpoints written before the learner hooks kept the modules at the top level.
        saved = state["modules"] if "modules" in state else {n: state[n] for n in modules}
        if set(saved) != set(modules):
            raise ConfigError(
                f"the checkpoint holds the modules {sorted(saved)}, but {self.algo} has "
                f"{sorted(modules)}: it was written by another learner or version"
            )
        for name, m in modules.items():
            m.load_state_dict(saved[name])
        self.weight_scheduler.load_state_dict(state["weights"])
        self.obs_norm.load_state_dict(state["obs_norm"])
        if state["buffer"] is not None:
            self.buffer.load_state_dict(state["buffer"])
        self.learner.load_extra_state(state)
        self._pending_episode = state.get("episode")
        self._refresh_weights()

    _pending_episode: dict[str, Any] | None = None
    _warned_no_snapshot = False


def continued_run(
    source: str | os.PathLike[str],
    logdir: str | os.PathLike[str],
    overrides: Mapping[str, Any] | None = None,
    env: EnvSource | None = None,
    device: str = "cpu",
    threads: int | None = None,
) -> tuple[OffPolicyAgent, bool]:
    """The run in ``logdir`` that continues the checkpoint ``source`` with ``overrides``
    (:meth:`OffPolicyAgent.continue_from`): started there if ``logdir`` holds no checkpoint,
    else resumed, after checking that it continues ``source`` with the same settings. Returns
    the agent and whether it was resumed. ``env``: as for :meth:`OffPolicyAgent.load`."""
    ckpt = Path(logdir) / CHECKPOINT_NAME
    if not ckpt.exists():
        agent = OffPolicyAgent.continue_from(source, logdir, overrides, env, device, threads)
        return agent, False
    agent = OffPolicyAgent.load(ckpt, env=env, logdir=logdir, device=device, threads=threads)
    started = (agent.continued_from or {}).get("checkpoint")
    if started != str(source):
        raise ConfigError(
            f"{logdir} holds a run that continues {started or 'no checkpoint'}, not {source}; "
            "use another folder"
        )
    wanted = continued_config(agent.config, dict(overrides or {}))
    differs = settings_differences(agent.config.to_dict(), wanted.to_dict())
    if differs:
        raise ConfigError(
            f"{logdir} continues {source} with other settings (saved, asked) {differs}"
        )
    return agent, True
