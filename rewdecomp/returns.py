"""Per-component TD targets and generalised advantage estimation (GAE).

Both functions treat the last axis of rewards and values as the K reward components; K = 1 is
the ordinary scalar case. Episode ends carry two masks, as in tianshou:

- ``terminated``: the episode really ended (the robot fell); the next state's value is 0, so
  there is no bootstrap.
- ``truncated`` (a time limit): the episode was cut, not ended; the target bootstraps from the
  value of the real final observation, which the caller passes in ``next_values``. For GAE the
  recursion still stops there, because the next step belongs to a new episode.
"""

from __future__ import annotations

import torch


def _expand_mask(mask: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    """A boolean/0-1 mask of shape like.shape[:mask.ndim] as floats broadcastable to ``like``."""
    mask = mask.to(like.dtype)
    return mask.reshape(mask.shape + (1,) * (like.ndim - mask.ndim))


def td_targets(
    rewards: torch.Tensor,
    next_q: torch.Tensor,
    terminated: torch.Tensor,
    gamma: float,
) -> torch.Tensor:
    """Paper, Eq. (loss:multi-head): y_k = r_k + gamma * (1 - terminated) * Q'_k(s', pi'(s')).

    All heads bootstrap from the same next action pi'(s') (not per-head argmaxes as in HRA).
    Truncated transitions are bootstrapped: ``next_q`` must be evaluated at the real final
    observation, not at the observation after the reset.

    Args:
        rewards: r, shape (B, K).
        next_q: Q'_k(s', pi'(s')), shape (B, K).
        terminated: shape (B,), true where s' is terminal.
        gamma: discount factor.

    Returns:
        y, shape (B, K). Summed over k it equals the scalar target of the summed reward and
        the summed Q.
    """
    if rewards.shape != next_q.shape:
        raise ValueError(f"rewards {tuple(rewards.shape)} and next_q {tuple(next_q.shape)} differ")
    return rewards + gamma * (1.0 - _expand_mask(terminated, rewards)) * next_q


def gae(
    rewards: torch.Tensor,
    values: torch.Tensor,
    next_values: torch.Tensor,
    terminated: torch.Tensor,
    truncated: torch.Tensor,
    gamma: float,
    lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-component GAE (Schulman et al. 2016), one recursion per component:

        delta_t,k = r_t,k + gamma * (1 - terminated_t) * V_k(s_{t+1}) - V_k(s_t)
        A_t,k     = delta_t,k + gamma * lam * (1 - (terminated_t or truncated_t)) * A_{t+1},k

    ``next_values[t]`` is V(s_{t+1}) for the observation step t really led to (the final
    observation at a truncation), so the last step of a rollout needs no special case.

    Args:
        rewards: r, shape (T, *B, K) (any batch dims *B, e.g. (T, n_envs, K)).
        values: V(s_t), shape (T, *B, K).
        next_values: V(s_{t+1}), shape (T, *B, K).
        terminated, truncated: shape (T, *B).
        gamma, lam: discount and GAE lambda.

    Returns:
        (advantages, returns), each (T, *B, K), with returns = advantages + values. With the
        same gamma and lam, the sum over k of the advantages is the scalar GAE of the summed
        reward and summed value.
    """
    if not rewards.shape == values.shape == next_values.shape:
        raise ValueError(
            f"rewards {tuple(rewards.shape)}, values {tuple(values.shape)} and next_values "
            f"{tuple(next_values.shape)} must have the same shape (T, *B, K)"
        )
    if terminated.shape != rewards.shape[:-1] or truncated.shape != rewards.shape[:-1]:
        raise ValueError(
            f"terminated {tuple(terminated.shape)} and truncated {tuple(truncated.shape)} must "
            f"have shape (T, *B) = {tuple(rewards.shape[:-1])}"
        )
    not_terminal = 1.0 - _expand_mask(terminated, rewards)
    not_done = 1.0 - _expand_mask(terminated.bool() | truncated.bool(), rewards)
    deltas = rewards + gamma * not_terminal * next_values - values
    advantages = torch.empty_like(rewards)
    running = torch.zeros_like(rewards[0])
    for t in range(rewards.shape[0] - 1, -1, -1):
        running = deltas[t] + gamma * lam * not_done[t] * running
        advantages[t] = running
    return advantages, advantages + values


def return_bounds(
    low: torch.Tensor, high: torch.Tensor, gamma: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """The range of a discounted return G = sum_{t<T} gamma^t r_t over any horizon T >= 1 when
    every reward r_t lies in [low, high] (per head):

        G_min = min(low, low / (1 - gamma)),   G_max = max(high, high / (1 - gamma)).

    A TD target y = r + gamma Q'(s', a') outside that range is an error of the bootstrap, so
    config ``target_clip`` clamps the targets to it (beyond the paper). Heads without declared
    bounds (NaN) get (-inf, inf). Shapes: low, high (K,) -> (K,), (K,)."""
    horizon = 1.0 / (1.0 - gamma)
    g_min = torch.minimum(low, low * horizon).nan_to_num(nan=-torch.inf)
    g_max = torch.maximum(high, high * horizon).nan_to_num(nan=torch.inf)
    return g_min, g_max


def soft_next_values(
    next_q: torch.Tensor, next_log_prob: torch.Tensor, alpha: torch.Tensor, weights: torch.Tensor
) -> torch.Tensor:
    """HD-SAC's per-head soft values of the next state (docs/sac.md):

        V_k(s') = Q'_k(s', a') - alpha / (sum_j m_j) log pi(a'|s'),   a' ~ pi(.|s'),

    the entropy bonus spread evenly over the heads so that sum_k m_k V_k(s') is SAC's soft value
    sum_k m_k Q'_k - alpha log pi of the mixed reward, whatever the weights. With K = 1 and
    m = [1] it is SAC's V(s') = Q'(s', a') - alpha log pi(a'|s'). Feed it to :func:`td_targets`.

    Shapes: next_q (B, K), next_log_prob (B,), alpha scalar, weights (K,) -> (B, K); or N
    stacked agents: (N, B, K), (N, B), (N, 1), (N, 1, K) -> (N, B, K)."""
    bonus = alpha.unsqueeze(-1) / weights.sum(dim=-1, keepdim=True)
    return next_q - bonus * next_log_prob.unsqueeze(-1)
