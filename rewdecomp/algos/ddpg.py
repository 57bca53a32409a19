"""DDPG, MHDDPG and HDPG: the paper's deterministic actor with a K-head critic.

- DDPG: the summed reward, K = 1, m = [1]. Plain DDPG (Lillicrap et al. 2016): one critic, a
  policy update every step, no target-policy smoothing.
- MHDDPG: K heads, one per reward component, m_k = 1.
- HDPG: K heads and the paper's dynamic priority weights m_k, recomputed every T episodes.

All three run the same :func:`update`; the presets differ only in ``heads`` and ``weights``.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from rewdecomp.algos.accelerated import UPDATE_PATHS, AcceleratedUpdate, UpdatePath
from rewdecomp.algos.learner import (
    LearnerSpec,
    OffPolicyLearner,
    Replay,
    losses_finite,
    module_params,
)
from rewdecomp.algos.noise import GaussianNoise, OUNoise
from rewdecomp.algos.off_policy import OffPolicyAgent, OffPolicyConfig
from rewdecomp.losses import (
    bc_regularised_actor_loss,
    hybrid_actor_loss,
    multihead_critic_loss,
    per_agent,
    soft_update,
)
from rewdecomp.networks import MultiHeadCritic, mlp
from rewdecomp.returns import td_targets
from rewdecomp.training.checkpoint import to_storable
from rewdecomp.training.config import ConfigError

#: actor_loss(Q_k(s, pi(s)) (B, K), m (K,)) -> scalar; :func:`hybrid_actor_loss` is the paper's.
ActorLoss = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


class Actor(nn.Module):
    """pi(s) in [-1, 1]^act_dim: an MLP with a tanh output."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        self.net = mlp(obs_dim, hidden, act_dim, activation=nn.ReLU)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.net(obs))


class ActorCritic:
    """The four networks and two optimisers of one agent, with their parameter lists cached."""

    def __init__(
        self,
        actor: nn.Module,
        critic: nn.Module,
        actor_target: nn.Module,
        critic_target: nn.Module,
        actor_opt: torch.optim.Optimizer,
        critic_opt: torch.optim.Optimizer,
    ) -> None:
        self.actor, self.critic = actor, critic
        self.actor_target, self.critic_target = actor_target, critic_target
        self.actor_opt, self.critic_opt = actor_opt, critic_opt
        self.actor_params = module_params(actor)
        self.critic_params = module_params(critic)
        self.actor_target_params = module_params(actor_target)
        self.critic_target_params = module_params(critic_target)

    @classmethod
    def of(cls, owner: Any) -> ActorCritic:
        """The networks and optimisers ``owner`` holds under these same attribute names."""
        names = ("actor", "critic", "actor_target", "critic_target", "actor_opt", "critic_opt")
        return cls(*(getattr(owner, n) for n in names))


def update(
    nets: ActorCritic,
    batch: dict[str, torch.Tensor],
    weights: torch.Tensor,
    gamma: float,
    tau: float,
    actor_loss_fn: ActorLoss = hybrid_actor_loss,
    target_bounds: tuple[torch.Tensor, torch.Tensor] | None = None,
) -> dict[str, torch.Tensor]:
    """One DDPG-family update on a batch (observations already normalised).

    1. Critic: y_k = r_k + gamma (1 - terminated) Q'_k(s', pi'(s')) (:func:`td_targets`, one
       target action for every head; clamped to ``target_bounds`` if given,
       :func:`rewdecomp.returns.return_bounds`), loss sum_k E[(y_k - Q_k(s, a))^2]
       (:func:`multihead_critic_loss`).
    2. Actor, with the updated critic: loss -E[sum_k m_k Q_k(s, pi(s))]
       (:func:`hybrid_actor_loss`, or ``actor_loss_fn``); gradients reach only the actor.
    3. Soft target updates of both networks.

    Shapes: obs, next_obs (B, obs_dim); actions (B, act_dim); rewards (B, K); terminated (B,);
    weights (K,); or each with a leading axis of N stacked agents (weights (N, 1, K); see
    rewdecomp.algos.batched). Returns detached metrics: losses, per-head losses (K,), mean Q per
    head (K,) (each (N, K) with stacked agents, and the actor loss per agent, (N,)).
    """
    critic_loss, per_head, q = critic_step(nets, batch, gamma, target_bounds)
    q_pi = nets.critic(batch["obs"], nets.actor(batch["obs"]))
    actor_loss = actor_loss_fn(q_pi, weights)
    nets.actor_opt.zero_grad(set_to_none=True)
    actor_loss.backward(inputs=nets.actor_params)
    nets.actor_opt.step()

    soft_update(nets.actor_target_params, nets.actor_params, tau)
    soft_update(nets.critic_target_params, nets.critic_params, tau)
    if q_pi.ndim == 3:  # stacked agents: each one's own actor loss, for its logs
        actor_loss = per_agent(actor_loss_fn, q_pi.detach(), weights)
    return {
        "critic_loss": critic_loss.detach(),
        "actor_loss": actor_loss.detach(),
        "critic_loss_per_head": per_head.detach(),
        "q_per_head": q.detach().mean(dim=-2),
    }


def critic_step(
    nets: ActorCritic,
    batch: dict[str, torch.Tensor],
    gamma: float,
    target_bounds: tuple[torch.Tensor, torch.Tensor] | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Step 1 of :func:`update`: one optimiser step of the critic on
    sum_k E[(y_k - Q_k(s, a))^2], y_k = r_k + gamma (1 - terminated) Q'_k(s', pi'(s')), clamped
    to ``target_bounds`` (K,), (K,) if given. Returns the loss, the per-head losses (K,) and
    Q(s, a) (B, K), before the step."""
    with torch.no_grad():
        next_q = nets.critic_target(batch["next_obs"], nets.actor_target(batch["next_obs"]))
        y = td_targets(batch["rewards"], next_q, batch["terminated"], gamma)
        if target_bounds is not None:
            y = y.clamp(*target_bounds)
    q = nets.critic(batch["obs"], batch["actions"])
    critic_loss, per_head = multihead_critic_loss(q, y)
    nets.critic_opt.zero_grad(set_to_none=True)
    critic_loss.backward()
    nets.critic_opt.step()
    return critic_loss, per_head, q


class DeterministicActorLearner(OffPolicyLearner):
    """What the DDPG and TD3 learners share: a tanh actor with additive exploration noise
    (Gaussian or OU), the optional behaviour-cloning term on demonstrations (config
    ``bc_weight``) and, with ``target_clip``, TD targets clamped to the heads' return range."""

    config: OffPolicyConfig

    def __init__(self, spec: LearnerSpec) -> None:
        super().__init__(spec)
        self.demos: dict[str, torch.Tensor] | None = None
        """Demonstrated {"obs", "actions"} for ``bc_weight`` (see demos.keep_demonstrations)."""
        self.target_bounds: tuple[torch.Tensor, torch.Tensor] | None = (
            spec.return_bounds() if self.config.target_clip else None
        )
        """With ``target_clip``, the range each head's TD targets are clamped to (K,), (K,)."""

    def _build_actor(self) -> None:
        cfg, spec = self.config, self.spec
        self.actor = Actor(spec.obs_dim, spec.act_dim, cfg.actor_hidden).to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.actor_opt = cfg.adam(self.actor.parameters(), cfg.actor_lr)
        noise_cls = OUNoise if cfg.noise == "ou" else GaussianNoise
        extra = {"theta": cfg.ou_theta, "dt": cfg.ou_dt} if cfg.noise == "ou" else {}
        self.noise = noise_cls(spec.act_dim, cfg.noise_sigma, spec.rng, **extra)

    def _critic_module(self, num_heads: int) -> MultiHeadCritic:
        sizes, spec = self.config.critic_sizes(), self.spec
        return MultiHeadCritic(spec.obs_dim, spec.act_dim, num_heads, **sizes).to(self.device)

    def policy(self, obs: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        """The actor's actions plus, with ``generator``, Gaussian noise of scale
        ``noise_sigma`` (the OU process, whose state is training's, is left alone)."""
        a = self.actor(obs)
        if generator is not None:
            eps = torch.randn(a.shape, generator=generator).to(a.device)
            a = a + self.config.noise_sigma * eps
        return a.clamp(-1.0, 1.0)

    def explore(self, obs: torch.Tensor) -> np.ndarray:
        a = self._policy_of_one(obs).cpu().numpy().astype(np.float64)
        return np.clip(a + self.noise(), -1.0, 1.0)

    def _policy_of_one(self, obs: torch.Tensor) -> torch.Tensor:
        """pi(s), (act_dim,), of one normalised observation (1, obs_dim)."""
        return self.actor(obs)[0]

    def start_episode(self) -> None:
        self.noise.reset()

    def modules(self) -> dict[str, nn.Module | torch.optim.Optimizer]:
        """An actor, a critic, their targets and optimisers (the critic may be twins)."""
        return {
            "actor": self.actor,
            "critic": self.critic,
            "actor_target": self.actor_target,
            "critic_target": self.critic_target,
            "actor_opt": self.actor_opt,
            "critic_opt": self.critic_opt,
        }

    def actor_loss(self) -> ActorLoss:
        """The paper's hybrid actor loss, or with ``bc_weight`` > 0 the behaviour-regularised
        one on a fresh batch of demonstrations (:func:`bc_regularised_actor_loss`)."""
        cfg = self.config
        if cfg.bc_weight == 0:
            return hybrid_actor_loss
        demo_obs, demo_actions = self._demo_batch()

        def loss(q_pi: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
            pred = self.actor(demo_obs)
            return bc_regularised_actor_loss(q_pi, weights, pred, demo_actions, cfg.bc_weight)

        return loss

    def _demo_batch(self) -> tuple[torch.Tensor, torch.Tensor]:
        if self.demos is None:
            raise ConfigError(
                "bc_weight > 0 needs demonstrations: call rewdecomp.algos.demos."
                "keep_demonstrations(agent, obs, actions) before learn()"
            )
        n = len(self.demos["obs"])
        idx = torch.randint(0, n, (self.config.batch_size,), generator=self.spec.torch_gen)
        obs, actions = self.demos["obs"][idx], self.demos["actions"][idx]
        if self.device.type != "cpu":
            obs, actions = obs.to(self.device), actions.to(self.device)
        return self.spec.obs_norm(obs), actions

    def extra_state(self, include_buffer: bool) -> dict[str, Any]:
        return {
            "noise": to_storable(self.noise.state_dict()),
            "demos": self.demos if include_buffer else None,
        }

    def load_extra_state(self, state: dict[str, Any]) -> None:
        self.noise.load_state_dict(state["noise"])
        if state.get("demos") is not None:
            self.demos = dict(state["demos"])


class DDPGLearner(DeterministicActorLearner):
    """The paper's learner: an actor, a K-head critic, their targets, and :func:`update` (or
    the same numbers in less time through :class:`AcceleratedUpdate`)."""

    def __init__(self, spec: LearnerSpec, update_path: UpdatePath = "native") -> None:
        super().__init__(spec)
        if update_path not in UPDATE_PATHS:
            raise ConfigError(
                f"update_path is one of {', '.join(UPDATE_PATHS)}, got {update_path!r}"
            )
        self.update_path = update_path
        self._build_actor()
        self.critic = self._critic_module(spec.num_heads)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.critic_opt = self.config.adam(self.critic.parameters(), self.config.critic_lr)
        self.nets = ActorCritic.of(self)
        self.accelerated = AcceleratedUpdate(self.nets, native=update_path == "native")

    def _policy_of_one(self, obs: torch.Tensor) -> torch.Tensor:
        """With the native update bound (from the first update on), pi(s) in its module."""
        a = self.accelerated.policy(obs)
        return self.actor(obs)[0] if a is None else a

    def update(
        self, replay: Replay, weights: torch.Tensor, index: int
    ) -> tuple[dict[str, torch.Tensor], bool]:
        """One update with the weights m_k ``weights`` (K,): :class:`AcceleratedUpdate` (it
        samples ``replay`` itself), or with ``update_path="autograd"`` or a behaviour-cloning
        loss a batch of ``replay`` through :meth:`autograd_update`."""
        if self.update_path == "autograd" or self.config.bc_weight != 0:
            metrics = self.autograd_update(replay.sample(), weights)
            return metrics, losses_finite(metrics)
        cfg = self.config
        return self.accelerated(replay, weights, cfg.gamma, cfg.tau, self.target_bounds)

    def autograd_update(
        self, batch: dict[str, torch.Tensor], weights: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """The update through autograd (:func:`update`) with the weights m_k ``weights`` (K,):
        the reference that the accelerated paths equal."""
        cfg = self.config
        return update(
            self.nets,
            batch,
            weights,
            cfg.gamma,
            cfg.tau,
            self.actor_loss(),
            self.target_bounds,
        )

    def critic_update(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """A critic step and the critic's soft target update alone (the actor fixed), as
        rewdecomp.algos.demos.pretrain_critic uses. Returns the loss before the step."""
        loss, _, _ = critic_step(self.nets, batch, self.config.gamma, self.target_bounds)
        soft_update(self.nets.critic_target_params, self.nets.critic_params, self.config.tau)
        return loss


class DDPGAgent(OffPolicyAgent):
    """The shared implementation of the paper's learners: the off-policy loop around a
    :class:`DDPGLearner`; use the presets :class:`DDPG`, :class:`MHDDPG`, :class:`HDPG`."""

    Config: ClassVar[type[OffPolicyConfig]] = OffPolicyConfig
    config: OffPolicyConfig
    Learner: ClassVar[type[DDPGLearner]] = DDPGLearner
    learner: DDPGLearner

    #: rewdecomp.algos.batched.SeedBatch can stack several seeds of it.
    seed_batch: ClassVar[bool] = True

    update_path: UpdatePath = "native"
    """Which update trains it: ``"native"`` (the fastest that applies), ``"lean"`` (the
    hand-written gradients) or ``"autograd"`` (:func:`update`, the reference), all the same
    numbers (:mod:`rewdecomp.algos.accelerated`). A behaviour-cloning loss (``bc_weight`` > 0)
    always takes ``"autograd"``."""

    def _make_learner(self, spec: LearnerSpec) -> DDPGLearner:
        return self.Learner(spec, self.update_path)


class DDPG(DDPGAgent):
    """DDPG on the summed reward: the K = 1 case of the shared implementation."""

    algo = "ddpg"
    PRESET: ClassVar[dict[str, Any]] = {"heads": "sum", "weights": "static"}


class MHDDPG(DDPGAgent):
    """DDPG with a multi-head critic, one head per reward component, and m_k = 1."""

    algo = "mhddpg"
    PRESET: ClassVar[dict[str, Any]] = {"heads": "components", "weights": "static"}


class HDPG(DDPGAgent):
    """The paper's hybrid and dynamic policy gradient: K heads and dynamic weights m_k."""

    algo = "hdpg"
    PRESET: ClassVar[dict[str, Any]] = {"heads": "components", "weights": "dynamic"}
