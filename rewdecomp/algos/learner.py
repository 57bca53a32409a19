"""What the off-policy loop asks of a learner: act, update, state.

:class:`~rewdecomp.algos.off_policy.OffPolicyAgent` runs the loop (env steps, replay buffer,
observation statistics, weights m_k, evaluation, logs, checkpoints) and holds one learner, built
from a :class:`LearnerSpec`. The learner holds the networks and optimisers and answers:

- :meth:`~OffPolicyLearner.explore`: the exploration action for one normalised observation;
- :meth:`~OffPolicyLearner.policy`: actions for normalised observations, deterministic or
  sampled (evaluation, ``predict``, export);
- :meth:`~OffPolicyLearner.update`: one gradient update drawn from a :class:`Replay`, with the
  weights m_k passed in;
- :meth:`~OffPolicyLearner.modules`, :meth:`~OffPolicyLearner.extra_state`,
  :meth:`~OffPolicyLearner.load_extra_state`: what a checkpoint holds of it;
- :meth:`~OffPolicyLearner.start_episode`, :meth:`~OffPolicyLearner.logs`: noise resets and
  its own TensorBoard scalars.

The learners: :class:`rewdecomp.algos.ddpg.DDPGLearner`, :class:`rewdecomp.algos.td3.TD3Learner`
and :class:`rewdecomp.algos.sac.SACLearner`.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from torch import nn

from rewdecomp.algos.buffer import ReplayBuffer
from rewdecomp.algos.obs_norm import ObsNormalizer
from rewdecomp.training.config import AgentConfig

#: An update's detached metrics: ``critic_loss``, ``actor_loss`` (scalars),
#: ``critic_loss_per_head`` and ``q_per_head`` (K,) at least.
Metrics = dict[str, torch.Tensor]


def sample_batch(
    buffer: ReplayBuffer,
    batch_size: int,
    generator: torch.Generator,
    obs_norm: ObsNormalizer | None,
) -> dict[str, torch.Tensor]:
    """A replay batch with ``obs`` and ``next_obs`` normalised by ``obs_norm`` (if given)."""
    batch = buffer.sample(batch_size, generator)
    if obs_norm is not None:
        batch["obs"] = obs_norm(batch["obs"])
        batch["next_obs"] = obs_norm(batch["next_obs"])
    return batch


@dataclasses.dataclass
class Replay:
    """Where a training update draws its batch: the buffer, the batch size, the generator and
    the observation normaliser (None: the observations as stored)."""

    buffer: ReplayBuffer
    batch_size: int
    generator: torch.Generator
    obs_norm: ObsNormalizer | None

    def sample(self) -> dict[str, torch.Tensor]:
        """A fresh batch (:func:`sample_batch`)."""
        return sample_batch(self.buffer, self.batch_size, self.generator, self.obs_norm)


def losses_finite(metrics: Metrics) -> bool:
    """Whether an update's critic and actor losses are both finite."""
    losses = torch.stack([metrics["critic_loss"], metrics["actor_loss"]])
    return bool(torch.isfinite(losses).all())


def module_params(*modules: nn.Module) -> list[torch.Tensor]:
    """The parameters of ``modules`` as one list (cached by the learners: walking the module tree
    on every update costs more than the soft update itself)."""
    return [p for m in modules for p in m.parameters()]


@dataclasses.dataclass(frozen=True)
class LearnerSpec:
    """What a learner is built from."""

    config: AgentConfig
    obs_dim: int
    act_dim: int
    num_heads: int
    device: torch.device
    rng: np.random.Generator
    """The run's NumPy stream (exploration noise draws from it)."""
    torch_gen: torch.Generator
    """The run's torch stream (replay sampling, policy samples, target smoothing)."""
    obs_norm: ObsNormalizer
    """The run's observation statistics (demonstrations are normalised like replay batches)."""
    return_bounds: Callable[[], tuple[torch.Tensor, torch.Tensor]]
    """Per head, the range of discounted returns its rewards allow, (K,), (K,)."""


class OffPolicyLearner(abc.ABC):
    """The networks and optimisers of one replay learner and its update (module docstring)."""

    def __init__(self, spec: LearnerSpec) -> None:
        self.spec = spec
        self.config = spec.config
        self.device = spec.device

    @abc.abstractmethod
    def explore(self, obs: torch.Tensor) -> np.ndarray:
        """The exploration action in [-1, 1], shape (act_dim,), for one normalised observation
        (1, obs_dim), after the random start steps."""

    @abc.abstractmethod
    def policy(self, obs: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        """Actions in [-1, 1], (n, act_dim), for normalised observations (n, obs_dim): the
        deterministic policy if ``generator`` is None, else sampled with ``generator`` alone."""

    @abc.abstractmethod
    def update(self, replay: Replay, weights: torch.Tensor, index: int) -> tuple[Metrics, bool]:
        """Gradient update number ``index`` (from 1) on a fresh batch of ``replay`` with the
        weights m_k ``weights`` (K,). Returns its detached :data:`Metrics` and whether both
        losses are finite."""

    @abc.abstractmethod
    def modules(self) -> dict[str, nn.Module | torch.optim.Optimizer]:
        """Every module and optimiser a checkpoint holds, by name."""

    def extra_state(self, include_buffer: bool) -> dict[str, Any]:
        """State beyond the modules, saved with them (``include_buffer``: with the data a
        buffer-less checkpoint leaves out)."""
        return {}

    def load_extra_state(self, state: dict[str, Any]) -> None:  # noqa: B027 (optional)
        """Restore what :meth:`extra_state` saved."""

    def logs(self, metrics: Metrics) -> dict[str, float]:
        """Scalars of its own to log beside the losses (TensorBoard tag -> value)."""
        return {}

    def start_episode(self) -> None:  # noqa: B027 (optional)
        """Called at every episode start (e.g. to reset exploration noise)."""


class HookLearner(OffPolicyLearner):
    """A learner written against the former agent hooks (an ``OffPolicyAgent`` subclass with
    ``_build_networks``, ``_explore``, ``_update``, ``_saved_modules`` and optionally
    ``train_update``, ``_extra_state``, ``_load_extra_state``, ``_extra_logs``, ``_on_reset``),
    run through this interface. Deprecated: write an :class:`OffPolicyLearner`
    (docs/extending.md)."""

    def __init__(self, spec: LearnerSpec, agent: Any) -> None:
        super().__init__(spec)
        self.agent = agent
        agent._build_networks(spec.num_heads)

    def explore(self, obs: torch.Tensor) -> np.ndarray:
        return self.agent._explore(obs)

    def policy(self, obs: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        raise NotImplementedError(
            f"{type(self.agent).__name__} defines no _policy_actions for evaluation"
        )

    def update(self, replay: Replay, weights: torch.Tensor, index: int) -> tuple[Metrics, bool]:
        train_update = getattr(self.agent, "train_update", None)
        if train_update is not None:
            return train_update(replay, weights)
        metrics = self.agent._update(replay.sample(), weights)
        return metrics, losses_finite(metrics)

    def modules(self) -> dict[str, nn.Module | torch.optim.Optimizer]:
        return self.agent._saved_modules()

    def extra_state(self, include_buffer: bool) -> dict[str, Any]:
        hook = getattr(self.agent, "_extra_state", None)
        return hook(include_buffer) if hook is not None else {}

    def load_extra_state(self, state: dict[str, Any]) -> None:
        hook = getattr(self.agent, "_load_extra_state", None)
        if hook is not None:
            hook(state)

    def logs(self, metrics: Metrics) -> dict[str, float]:
        hook = getattr(self.agent, "_extra_logs", None)
        return hook(metrics) if hook is not None else {}

    def start_episode(self) -> None:
        hook = getattr(self.agent, "_on_reset", None)
        if hook is not None:
            hook()
