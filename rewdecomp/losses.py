"""The losses of the hybrid policy gradient, one equation each."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Literal

import torch


def multihead_critic_loss(
    q: torch.Tensor, targets: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Paper, Eq. (loss:multi-head): L(theta^Q) = sum_k E_B[(y_k - Q_k(s, a))^2].

    The same loss trains a multi-head value function (HD-PPO), with V_k(s) for Q_k(s, a) and
    the per-component returns for y_k.

    Args:
        q: Q_k(s, a), shape (B, K), or (N, B, K) for N independent agents stacked (the mean is
            over the batch axis only, so each agent's gradient is its own loss's).
        targets: y_k (no gradient), shaped like ``q``.

    Returns:
        (loss, per_head): the scalar loss (summed over agents) and the per-head mean squared
        errors, shape (K,) or (N, K); ``loss == per_head.sum()``. With K = 1 it is DDPG's
        critic loss.
    """
    per_head = (q - targets).pow(2).mean(dim=-2)
    return per_head.sum(), per_head


def hybrid_actor_loss(q_pi: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """Paper, "Dynamic policy gradient": grad J = sum_k m_k grad J_k, i.e. the loss
    -E_B[sum_k m_k Q_k(s, pi(s))].

    Args:
        q_pi: Q_k(s, pi(s)), shape (B, K), or (N, B, K) for N stacked agents.
        weights: m, shape (K,), or (N, 1, K).

    Returns:
        The scalar actor loss (with N agents, the sum of their losses, each a mean over its
        batch). With K = 1 and m = [1] it is DDPG's -E[Q(s, pi(s))].
    """
    return -(q_pi * weights).sum(dim=-1).mean(dim=-1).sum()


def per_agent(loss_fn: Callable[..., torch.Tensor], *stacked: torch.Tensor) -> torch.Tensor:
    """Each of N stacked agents' own value of ``loss_fn`` (for its logs): ``loss_fn`` on slice i
    of every argument (each with a leading N axis). Shape (N,)."""
    return torch.stack([loss_fn(*parts) for parts in zip(*stacked)])


@torch.no_grad()
def soft_update(target: Iterable[torch.Tensor], source: Iterable[torch.Tensor], tau: float) -> None:
    """Polyak averaging of target networks: theta' <- tau * theta + (1 - tau) * theta'."""
    torch._foreach_lerp_(list(target), list(source), tau)


def hybrid_advantage(advantages: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """HD-PPO's hybrid and dynamic advantage: A = sum_k m_k A_k.

    Args:
        advantages: per-component GAE A_k, shape (..., K).
        weights: m, shape (K,).

    Returns:
        A, shape (...). With K = 1 and m = [1] it is the ordinary advantage.
    """
    return (advantages * weights).sum(dim=-1)


def ppo_clip_loss(
    log_prob: torch.Tensor,
    old_log_prob: torch.Tensor,
    advantage: torch.Tensor,
    clip: float,
    diagnostics: bool = True,
) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor | None]:
    """PPO's clipped surrogate (Schulman et al. 2017) on the (hybrid) advantage A:

        L = -E[min(rho A, clip(rho, 1 - eps, 1 + eps) A)],  rho = exp(log pi(a|s) - log pi_old(a|s))

    Args:
        log_prob, old_log_prob, advantage: shape (B,), or (N, B) for N stacked agents (means
            over the batch axis only).
        clip: eps.
        diagnostics: also compute the clip fraction and the KL estimate.

    Returns:
        (loss, clip_fraction, approx_kl): the loss; the fraction of samples whose ratio was
        clipped; the estimate E[(rho - 1) - log rho] of KL(pi_old || pi) (None, None without
        ``diagnostics``).
    """
    log_ratio = log_prob - old_log_prob
    ratio = log_ratio.exp()
    surrogate = torch.min(ratio * advantage, ratio.clamp(1.0 - clip, 1.0 + clip) * advantage)
    if not diagnostics:
        return -surrogate.mean(dim=-1), None, None
    with torch.no_grad():
        clip_fraction = ((ratio - 1.0).abs() > clip).float().mean(dim=-1)
        approx_kl = ((ratio - 1.0) - log_ratio).mean(dim=-1)
    return -surrogate.mean(dim=-1), clip_fraction, approx_kl


def bc_regularised_actor_loss(
    q: torch.Tensor,
    weights: torch.Tensor,
    demo_pred: torch.Tensor,
    demo_actions: torch.Tensor,
    bc_weight: float,
) -> torch.Tensor:
    """-E[sum_k m_k Q_k(s, pi(s))] / E|sum_k m_k Q_k| + bc_weight E[|pi(s_d) - a_d|^2].

    The hybrid objective scaled to unit size (the scale detached, as in TD3+BC) plus a
    behaviour-cloning term on demonstrated pairs. Shapes: q (B, K), weights (K,), demo_pred and
    demo_actions (D, act_dim)."""
    mixed = q @ weights
    scale = mixed.abs().mean().detach().clamp_min(1e-6)
    bc = (demo_pred - demo_actions).pow(2).sum(dim=-1).mean()
    return -mixed.mean() / scale + bc_weight * bc


TwinChoice = Literal["weighted", "per_head"]


def clipped_twin(q: torch.Tensor, weights: torch.Tensor, choice: TwinChoice) -> torch.Tensor:
    """Clipped double Q (Fujimoto et al. 2018) for K-head twins: one (B, K) set of values out of
    the two critics' (2, B, K).

    - ``"weighted"``: per sample, the twin j whose mixed value sum_k m_k Q^j_k is smaller, and
      all K of that twin's heads (the heads stay those of one critic):
      j*(i) = argmin_j sum_k m_k Q^j_k(s_i, a_i), result[i] = Q^{j*(i)}[i].
    - ``"per_head"``: min_j Q^j_k for every head on its own.

    With K = 1 and m = [1] both are min(Q^1, Q^2). Ties pick Q^1.

    Args:
        q: (2, B, K), or (2, N, B, K) for N stacked agents.
        weights: m, (K,), or (N, 1, K).
        choice: "weighted" or "per_head".

    Returns:
        (B, K), or (N, B, K).
    """
    if choice == "per_head":
        return q.min(dim=0).values
    pick = (q * weights).sum(dim=-1).argmin(dim=0, keepdim=True)
    return q.gather(0, pick.unsqueeze(-1).expand_as(q[:1])).squeeze(0)


def sac_actor_loss(
    q_pi: torch.Tensor, log_prob: torch.Tensor, weights: torch.Tensor, alpha: torch.Tensor
) -> torch.Tensor:
    """HD-SAC's actor loss: E_B[alpha log pi(a|s) - sum_k m_k Q_k(s, a)], a ~ pi(.|s)
    reparameterised (docs/sac.md). With K = 1 and m = [1] it is SAC's.

    Shapes: q_pi (B, K) (the clipped twin, :func:`clipped_twin`), log_prob (B,), weights (K,),
    alpha scalar (no gradient); or N stacked agents: (N, B, K), (N, B), (N, 1, K), (N, 1), and
    the loss is the sum of their losses."""
    return (alpha * log_prob - (q_pi * weights).sum(dim=-1)).mean(dim=-1).sum()


def temperature_loss(
    log_alpha: torch.Tensor, log_prob: torch.Tensor, target_entropy: float
) -> torch.Tensor:
    """SAC's automatic temperature (Haarnoja et al. 2018b): J(alpha) = E[-alpha (log pi(a|s) +
    H_target)], optimised in log alpha: loss -E[log alpha (log pi + H_target)] with log pi
    detached. Shapes: log_alpha scalar, log_prob (B,); or (N, 1) and (N, B) for N stacked
    agents (the sum of their losses)."""
    return -(log_alpha * (log_prob.detach() + target_entropy)).mean(dim=-1).sum()
