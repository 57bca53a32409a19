"""The losses of the hybrid policy gradient, one equation each."""

from __future__ import annotations

from collections.abc import Iterable

import torch


def multihead_critic_loss(
    q: torch.Tensor, targets: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Paper, Eq. (loss:multi-head): L(theta^Q) = sum_k E_B[(y_k - Q_k(s, a))^2].

    Args:
        q: Q_k(s, a), shape (B, K).
        targets: y_k (no gradient), shape (B, K).

    Returns:
        (loss, per_head): the scalar loss and the K per-head mean squared errors, shape (K,);
        ``loss == per_head.sum()``. With K = 1 it is DDPG's critic loss.
    """
    per_head = (q - targets).pow(2).mean(dim=0)
    return per_head.sum(), per_head


def hybrid_actor_loss(q_pi: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """Paper, "Dynamic policy gradient": grad J = sum_k m_k grad J_k, i.e. the loss
    -E_B[sum_k m_k Q_k(s, pi(s))].

    Args:
        q_pi: Q_k(s, pi(s)), shape (B, K).
        weights: m, shape (K,).

    Returns:
        The scalar actor loss. With K = 1 and m = [1] it is DDPG's -E[Q(s, pi(s))].
    """
    return -(q_pi * weights).sum(dim=-1).mean()


@torch.no_grad()
def soft_update(target: Iterable[torch.Tensor], source: Iterable[torch.Tensor], tau: float) -> None:
    """Polyak averaging of target networks: theta' <- tau * theta + (1 - tau) * theta'."""
    torch._foreach_lerp_(list(target), list(source), tau)
