"""TD3, MHTD3 and HDTD3: twin K-head critics, target-policy smoothing, delayed policy updates.

TD3 (Fujimoto et al. 2018) is DDPG with three changes; here each critic has K heads and the
actor follows sum_k m_k Q^1_k, as in the paper's HDPG:

- TD3: the summed reward, K = 1, m = [1] (textbook TD3).
- MHTD3: K heads, one per reward component, m_k = 1.
- HDTD3: K heads and the paper's dynamic priority weights m_k.

The clipped double-Q target of K-head twins is :func:`rewdecomp.losses.clipped_twin` (config
``twin_target``); docs/td3_sac.md derives it and compares the two choices.
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Any, ClassVar

import torch
from torch import nn

from rewdecomp.algos.ddpg import ActorLoss, DeterministicActorLearner
from rewdecomp.algos.learner import LearnerSpec, Replay, losses_finite, module_params
from rewdecomp.algos.off_policy import OffPolicyAgent, OffPolicyConfig
from rewdecomp.losses import (
    TwinChoice,
    clipped_twin,
    hybrid_actor_loss,
    multihead_critic_loss,
    per_agent,
    soft_update,
)
from rewdecomp.networks import Generators, TwinMultiHeadCritic, standard_normal
from rewdecomp.returns import td_targets
from rewdecomp.training.ranges import COUNT, NON_NEGATIVE, Range


@dataclasses.dataclass
class TD3Config(OffPolicyConfig):
    """Settings of the TD3 family. Defaults: tianshou's MuJoCo TD3 (docs/td3_sac.md)."""

    actor_lr: float = 3e-4
    """Adam learning rate of the actor."""
    critic_lr: float = 3e-4
    """Adam learning rate of both critics."""
    policy_noise: float = 0.2
    """Target-policy smoothing: std of the Gaussian noise on pi'(s'), in the [-1, 1] scale."""
    noise_clip: float = 0.5
    """Target-policy smoothing: the noise is clipped to [-noise_clip, noise_clip]."""
    policy_delay: int = 2
    """Critic updates per actor (and target) update."""
    twin_target: TwinChoice = "weighted"
    """Clipped double Q for K heads: "weighted" (per sample the twin with the smaller
    sum_k m_k Q'_k, all its heads) or "per_head" (min over the twins head by head)."""

    RANGES: ClassVar[dict[str, Range]] = {
        "policy_noise": NON_NEGATIVE,
        "noise_clip": NON_NEGATIVE,
        "policy_delay": COUNT,
    }


class TwinNets:
    """The actor, the twin critics, their targets and optimisers, parameter lists cached. The
    targets are copies of the networks unless given (stacked agents bring their own)."""

    def __init__(
        self,
        actor: nn.Module,
        critic: nn.Module,
        actor_opt: torch.optim.Optimizer,
        critic_opt: torch.optim.Optimizer,
        actor_target: nn.Module | None = None,
        critic_target: nn.Module | None = None,
    ) -> None:
        self.actor, self.critic = actor, critic
        if actor_target is None:
            actor_target = copy.deepcopy(actor).requires_grad_(False)
        if critic_target is None:
            critic_target = copy.deepcopy(critic).requires_grad_(False)
        self.actor_target, self.critic_target = actor_target, critic_target
        self.actor_opt, self.critic_opt = actor_opt, critic_opt
        self.actor_params = module_params(actor)
        self.critic_params = module_params(critic)
        self.actor_target_params = module_params(self.actor_target)
        self.critic_target_params = module_params(self.critic_target)


def smoothed_target_actions(
    actor_target: nn.Module,
    next_obs: torch.Tensor,
    sigma: float,
    clip: float,
    generator: Generators,
) -> torch.Tensor:
    """TD3's target-policy smoothing: a' = clip(pi'(s') + clip(eps, -c, c), -1, 1),
    eps ~ N(0, sigma^2) from ``generator`` (:func:`standard_normal`). Shapes: next_obs
    (B, obs_dim) -> (B, act_dim), or (N, B, ...) for N stacked agents."""
    a = actor_target(next_obs)
    eps = standard_normal(a.shape, generator, a.dtype).to(a.device) * sigma
    return (a + eps.clamp(-clip, clip)).clamp(-1.0, 1.0)


def update(
    nets: TwinNets,
    batch: dict[str, torch.Tensor],
    weights: torch.Tensor,
    cfg: TD3Config,
    update_actor: bool,
    generator: Generators,
    actor_loss_fn: ActorLoss = hybrid_actor_loss,
    target_bounds: tuple[torch.Tensor, torch.Tensor] | None = None,
) -> dict[str, torch.Tensor]:
    """One TD3-family update on a batch (observations already normalised).

    1. Critics: a' by :func:`smoothed_target_actions`; Q'(s', a') (2, B, K) reduced to (B, K)
       by :func:`clipped_twin`; y_k = r_k + gamma (1 - terminated) Q'_k (:func:`td_targets`),
       clamped to ``target_bounds`` if given (:func:`rewdecomp.returns.return_bounds`);
       loss sum_j sum_k E[(y_k - Q^j_k(s, a))^2] (:func:`multihead_critic_loss` on both twins).
    2. If ``update_actor`` (every ``policy_delay``-th update): the actor on
       -E[sum_k m_k Q^1_k(s, pi(s))] (or ``actor_loss_fn``), then soft updates of the target
       actor and both target critics.

    Shapes: obs, next_obs (B, obs_dim); actions (B, act_dim); rewards (B, K); terminated (B,);
    weights (K,); or each with a leading axis of N stacked agents (weights (N, 1, K), one
    generator per agent; rewdecomp.algos.batched). Returns detached metrics: the losses (the
    actor loss only when the actor was updated), per-head critic losses summed over the twins
    (K,), mean Q^1 per head (K,) (each (N, K) with stacked agents, the actor loss (N,)).
    """
    with torch.no_grad():
        a_next = smoothed_target_actions(
            nets.actor_target, batch["next_obs"], cfg.policy_noise, cfg.noise_clip, generator
        )
        next_q = clipped_twin(
            nets.critic_target(batch["next_obs"], a_next), weights, cfg.twin_target
        )
        y = td_targets(batch["rewards"], next_q, batch["terminated"], cfg.gamma)
        if target_bounds is not None:
            y = y.clamp(*target_bounds)
    q = nets.critic(batch["obs"], batch["actions"])
    critic_loss, per_head = multihead_critic_loss(q, y.expand_as(q))
    nets.critic_opt.zero_grad(set_to_none=True)
    critic_loss.backward()
    nets.critic_opt.step()
    metrics = {
        "critic_loss": critic_loss.detach(),
        "critic_loss_per_head": per_head.detach().sum(dim=0),
        "q_per_head": q[0].detach().mean(dim=-2),
    }
    if update_actor:
        q_pi = nets.critic.q1(batch["obs"], nets.actor(batch["obs"]))
        actor_loss = actor_loss_fn(q_pi, weights)
        nets.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward(inputs=nets.actor_params)
        nets.actor_opt.step()
        soft_update(nets.actor_target_params, nets.actor_params, cfg.tau)
        soft_update(nets.critic_target_params, nets.critic_params, cfg.tau)
        if q_pi.ndim == 3:  # stacked agents: each one's own actor loss, for its logs
            actor_loss = per_agent(actor_loss_fn, q_pi.detach(), weights)
        metrics["actor_loss"] = actor_loss.detach()
    return metrics


class TD3Learner(DeterministicActorLearner):
    """An actor, twin K-head critics, their targets, and :func:`update` with the actor
    updated every ``policy_delay``-th update."""

    def __init__(self, spec: LearnerSpec) -> None:
        super().__init__(spec)
        cfg: TD3Config = self.config  # type: ignore[assignment]
        self._build_actor()
        self.critic = TwinMultiHeadCritic(
            spec.obs_dim, spec.act_dim, spec.num_heads, **cfg.critic_sizes()
        ).to(self.device)
        self.critic_opt = cfg.adam(self.critic.parameters(), cfg.critic_lr)
        self.nets = TwinNets(self.actor, self.critic, self.actor_opt, self.critic_opt)
        self.actor_target, self.critic_target = self.nets.actor_target, self.nets.critic_target
        self._last_actor_loss = torch.tensor(0.0)

    def update(
        self, replay: Replay, weights: torch.Tensor, index: int
    ) -> tuple[dict[str, torch.Tensor], bool]:
        cfg: TD3Config = self.config  # type: ignore[assignment]
        delayed = index % cfg.policy_delay == 0
        metrics = update(
            self.nets,
            replay.sample(),
            weights,
            cfg,
            delayed,
            self.spec.torch_gen,
            self.actor_loss() if delayed else hybrid_actor_loss,
            self.target_bounds,
        )
        # Between actor updates, the logs show the last actor loss.
        self._last_actor_loss = metrics.setdefault("actor_loss", self._last_actor_loss)
        return metrics, losses_finite(metrics)

    def extra_state(self, include_buffer: bool) -> dict[str, Any]:
        return {**super().extra_state(include_buffer), "last_actor_loss": self._last_actor_loss}

    def load_extra_state(self, state: dict[str, Any]) -> None:
        super().load_extra_state(state)
        self._last_actor_loss = state["last_actor_loss"]


class TD3Agent(OffPolicyAgent):
    """The shared implementation: the off-policy loop around a :class:`TD3Learner`; use the
    presets :class:`TD3`, :class:`MHTD3`, :class:`HDTD3`."""

    Config: ClassVar[type[TD3Config]] = TD3Config
    config: TD3Config
    Learner: ClassVar[type[TD3Learner]] = TD3Learner
    learner: TD3Learner

    #: rewdecomp.algos.batched.SeedBatch can stack several seeds of it.
    seed_batch: ClassVar[bool] = True


class TD3(TD3Agent):
    """TD3 on the summed reward: the K = 1 case, textbook TD3."""

    algo = "td3"
    PRESET: ClassVar[dict[str, Any]] = {"heads": "sum", "weights": "static"}


class MHTD3(TD3Agent):
    """TD3 with twin K-head critics, one head per reward component, and m_k = 1."""

    algo = "mhtd3"
    PRESET: ClassVar[dict[str, Any]] = {"heads": "components", "weights": "static"}


class HDTD3(TD3Agent):
    """TD3 with twin K-head critics and the paper's dynamic priority weights m_k."""

    algo = "hdtd3"
    PRESET: ClassVar[dict[str, Any]] = {"heads": "components", "weights": "dynamic"}
