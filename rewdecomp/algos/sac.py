"""SAC, MHSAC and HDSAC: a squashed Gaussian actor, twin K-head critics and an automatic entropy
temperature.

- SAC: the summed reward, K = 1, m = [1] (textbook SAC, Haarnoja et al. 2018b).
- MHSAC: K heads, one per reward component, m_k = 1.
- HDSAC: K heads and the paper's dynamic priority weights m_k.

The entropy bonus is spread evenly over the heads (:func:`rewdecomp.returns.soft_next_values`),
so that sum_k m_k Q_k is the soft value of the mixed reward; docs/td3_sac.md derives it.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from rewdecomp.algos.learner import (
    LearnerSpec,
    OffPolicyLearner,
    Replay,
    losses_finite,
    module_params,
)
from rewdecomp.algos.off_policy import OffPolicyAgent, ReplayConfig
from rewdecomp.losses import (
    TwinChoice,
    clipped_twin,
    multihead_critic_loss,
    per_agent,
    sac_actor_loss,
    soft_update,
    temperature_loss,
)
from rewdecomp.networks import Generators, SquashedGaussianActor, TwinMultiHeadCritic
from rewdecomp.returns import soft_next_values, td_targets
from rewdecomp.training.ranges import POSITIVE, Range


@dataclasses.dataclass
class SACConfig(ReplayConfig):
    """Settings of the SAC family. Defaults: the SAC paper's (Haarnoja et al. 2018b; also
    Stable-Baselines3's), with tianshou's 10,000 random start steps (docs/td3_sac.md)."""

    actor_lr: float = 3e-4
    """Adam learning rate of the actor."""
    critic_lr: float = 3e-4
    """Adam learning rate of both critics."""
    start_steps: int = 10_000
    """Uniformly random actions (and no updates) for this many steps first."""
    alpha: float = 0.2
    """The entropy temperature alpha: its initial value (``auto_alpha``) or its fixed value."""
    auto_alpha: bool = True
    """Tune alpha towards ``target_entropy`` (Haarnoja et al. 2018b, section 5)."""
    alpha_lr: float = 3e-4
    """Adam learning rate of log alpha."""
    target_entropy: float | None = None
    """The entropy alpha aims at; None: -act_dim."""
    twin_target: TwinChoice = "weighted"
    """Clipped double Q for K heads (as in TD3): "weighted" or "per_head"."""

    RANGES: ClassVar[dict[str, Range]] = {"alpha": POSITIVE, "alpha_lr": POSITIVE}
    # aida-walk keeps SAC's own learning rates: with them HD-SAC learns to walk AIDA from
    # scratch in 276k steps (docs/results/aida/README.md); the paper's 1e-5 / 1e-4 are DDPG's.
    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        **ReplayConfig.PRESETS,
        "aida-walk": {**ReplayConfig.PRESETS["aida-walk"], "actor_lr": 3e-4, "critic_lr": 3e-4},
    }


class SACNets:
    """The actor, the twin critics and their target, log alpha and the three optimisers. The
    target is a copy of the critics unless given (stacked agents bring their own)."""

    def __init__(
        self,
        actor: nn.Module,
        critic: nn.Module,
        log_alpha: torch.Tensor,
        actor_opt: torch.optim.Optimizer,
        critic_opt: torch.optim.Optimizer,
        alpha_opt: torch.optim.Optimizer | None,
        critic_target: nn.Module | None = None,
    ) -> None:
        self.actor, self.critic, self.log_alpha = actor, critic, log_alpha
        if critic_target is None:
            critic_target = copy.deepcopy(critic).requires_grad_(False)
        self.critic_target = critic_target
        self.actor_opt, self.critic_opt, self.alpha_opt = actor_opt, critic_opt, alpha_opt
        self.actor_params = module_params(actor)
        self.critic_params = module_params(critic)
        self.critic_target_params = module_params(self.critic_target)


def update(
    nets: SACNets,
    batch: dict[str, torch.Tensor],
    weights: torch.Tensor,
    gamma: float,
    tau: float,
    twin: TwinChoice,
    target_entropy: float,
    generator: Generators,
) -> dict[str, torch.Tensor]:
    """One SAC-family update on a batch (observations already normalised).

    1. Critics, with alpha = exp(log alpha) fixed: a' ~ pi(.|s'); Q'(s', a') (2, B, K) reduced
       by :func:`clipped_twin`; V_k(s') by :func:`soft_next_values`; y_k = r_k + gamma
       (1 - terminated) V_k(s') (:func:`td_targets`); loss sum_j sum_k E[(y_k - Q^j_k(s, a))^2].
    2. Actor, with the updated critics: a ~ pi(.|s) reparameterised, loss
       E[alpha log pi(a|s) - sum_k m_k Q_k(s, a)] (:func:`sac_actor_loss`, Q the clipped twin).
    3. Temperature (if ``nets.alpha_opt``): :func:`temperature_loss` on that log pi.
    4. Soft update of the target critics.

    Shapes: obs, next_obs (B, obs_dim); actions (B, act_dim); rewards (B, K); terminated (B,);
    weights (K,); log alpha scalar; or each with a leading axis of N stacked agents (weights
    (N, 1, K), log alpha (N, 1), one generator per agent; rewdecomp.algos.batched). Returns
    detached metrics: losses, per-head critic losses summed over the twins (K,), mean Q^1 per
    head (K,), alpha and the policy's entropy estimate -E[log pi] (with N agents, each of them
    per agent, the actor and temperature losses too).
    """
    alpha = nets.log_alpha.detach().exp()
    with torch.no_grad():
        a_next, logp_next = nets.actor.sample(batch["next_obs"], generator)
        next_q = clipped_twin(nets.critic_target(batch["next_obs"], a_next), weights, twin)
        v_next = soft_next_values(next_q, logp_next, alpha, weights)
        y = td_targets(batch["rewards"], v_next, batch["terminated"], gamma)
    q = nets.critic(batch["obs"], batch["actions"])
    critic_loss, per_head = multihead_critic_loss(q, y.expand_as(q))
    nets.critic_opt.zero_grad(set_to_none=True)
    critic_loss.backward()
    nets.critic_opt.step()

    a, logp = nets.actor.sample(batch["obs"], generator)
    q_pi = clipped_twin(nets.critic(batch["obs"], a), weights, twin)
    actor_loss = sac_actor_loss(q_pi, logp, weights, alpha)
    nets.actor_opt.zero_grad(set_to_none=True)
    actor_loss.backward(inputs=nets.actor_params)
    nets.actor_opt.step()

    stacked = logp.ndim == 2
    if stacked:  # each agent's own actor loss, for its logs
        actor_loss = per_agent(sac_actor_loss, q_pi.detach(), logp.detach(), weights, alpha)
    metrics = {
        "critic_loss": critic_loss.detach(),
        "actor_loss": actor_loss.detach(),
        "critic_loss_per_head": per_head.detach().sum(dim=0),
        "q_per_head": q[0].detach().mean(dim=-2),
        "alpha": alpha.squeeze(-1),
        "entropy": -logp.detach().mean(dim=-1),
    }
    if nets.alpha_opt is not None:
        alpha_loss = temperature_loss(nets.log_alpha, logp, target_entropy)
        if stacked:  # each agent's own, before the step
            loss_fn = functools.partial(temperature_loss, target_entropy=target_entropy)
            metrics["alpha_loss"] = per_agent(loss_fn, nets.log_alpha, logp).detach()
        else:
            metrics["alpha_loss"] = alpha_loss.detach()
        nets.alpha_opt.zero_grad(set_to_none=True)
        alpha_loss.backward()
        nets.alpha_opt.step()
    soft_update(nets.critic_target_params, nets.critic_params, tau)
    return metrics


class SACLearner(OffPolicyLearner):
    """A squashed-Gaussian actor, twin K-head critics and their target, the temperature, and
    :func:`update`."""

    config: SACConfig

    def __init__(self, spec: LearnerSpec) -> None:
        super().__init__(spec)
        cfg, dev = self.config, self.device
        self.actor = SquashedGaussianActor(spec.obs_dim, spec.act_dim, cfg.actor_hidden).to(dev)
        self.critic = TwinMultiHeadCritic(
            spec.obs_dim, spec.act_dim, spec.num_heads, **cfg.critic_sizes()
        ).to(dev)
        self.log_alpha = torch.tensor(math.log(cfg.alpha), device=dev, requires_grad=True)
        self.actor_opt = cfg.adam(self.actor.parameters(), cfg.actor_lr)
        self.critic_opt = cfg.adam(self.critic.parameters(), cfg.critic_lr)
        self.alpha_opt = (
            torch.optim.Adam([self.log_alpha], lr=cfg.alpha_lr) if cfg.auto_alpha else None
        )
        self.nets = SACNets(
            self.actor, self.critic, self.log_alpha, self.actor_opt, self.critic_opt, self.alpha_opt
        )
        self.critic_target = self.nets.critic_target
        self.target_entropy = (
            float(cfg.target_entropy) if cfg.target_entropy is not None else -float(spec.act_dim)
        )

    def policy(self, obs: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        if generator is None:
            return self.actor.deterministic(obs)
        return self.actor.sample(obs, generator)[0]

    def explore(self, obs: torch.Tensor) -> np.ndarray:
        return self.actor.sample(obs, self.spec.torch_gen)[0][0].cpu().numpy().astype(np.float64)

    def update(
        self, replay: Replay, weights: torch.Tensor, index: int
    ) -> tuple[dict[str, torch.Tensor], bool]:
        cfg = self.config
        metrics = update(
            self.nets,
            replay.sample(),
            weights,
            cfg.gamma,
            cfg.tau,
            cfg.twin_target,
            self.target_entropy,
            self.spec.torch_gen,
        )
        return metrics, losses_finite(metrics)

    def logs(self, metrics: dict[str, torch.Tensor]) -> dict[str, float]:
        logs = {"sac/alpha": metrics["alpha"].item(), "sac/entropy": metrics["entropy"].item()}
        if "alpha_loss" in metrics:
            logs["losses/alpha"] = metrics["alpha_loss"].item()
        return logs

    @property
    def alpha(self) -> float:
        """The current entropy temperature."""
        return float(self.log_alpha.detach().exp())

    def modules(self) -> dict[str, nn.Module | torch.optim.Optimizer]:
        modules: dict[str, nn.Module | torch.optim.Optimizer] = {
            "actor": self.actor,
            "critic": self.critic,
            "critic_target": self.critic_target,
            "actor_opt": self.actor_opt,
            "critic_opt": self.critic_opt,
        }
        if self.alpha_opt is not None:
            modules["alpha_opt"] = self.alpha_opt
        return modules

    def extra_state(self, include_buffer: bool) -> dict[str, Any]:
        return {"log_alpha": self.log_alpha.detach().clone()}

    def load_extra_state(self, state: dict[str, Any]) -> None:
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])


class SACAgent(OffPolicyAgent):
    """The shared implementation: the off-policy loop around a :class:`SACLearner`; use the
    presets :class:`SAC`, :class:`MHSAC`, :class:`HDSAC`."""

    Config: ClassVar[type[SACConfig]] = SACConfig
    config: SACConfig
    Learner: ClassVar[type[SACLearner]] = SACLearner
    learner: SACLearner

    #: rewdecomp.algos.batched.SeedBatch can stack several seeds of it.
    seed_batch: ClassVar[bool] = True


class SAC(SACAgent):
    """SAC on the summed reward: the K = 1 case, textbook SAC."""

    algo = "sac"
    PRESET: ClassVar[dict[str, Any]] = {"heads": "sum", "weights": "static"}


class MHSAC(SACAgent):
    """SAC with twin K-head critics, one head per reward component, and m_k = 1."""

    algo = "mhsac"
    PRESET: ClassVar[dict[str, Any]] = {"heads": "components", "weights": "static"}


class HDSAC(SACAgent):
    """SAC with twin K-head critics and the paper's dynamic priority weights m_k."""

    algo = "hdsac"
    PRESET: ClassVar[dict[str, Any]] = {"heads": "components", "weights": "dynamic"}
