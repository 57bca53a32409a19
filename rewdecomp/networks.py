"""Multi-head critic and value networks: one output per reward component."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

Activation = type[nn.Module]


def mlp(
    in_dim: int,
    hidden: Sequence[int],
    out_dim: int | None = None,
    activation: Activation = nn.ReLU,
) -> nn.Sequential:
    """Linear layers of sizes ``hidden`` each followed by ``activation``; then a final linear
    layer to ``out_dim`` (no activation) if given. ``hidden=()`` and ``out_dim=None`` is the
    identity."""
    layers: list[nn.Module] = []
    last = in_dim
    for size in hidden:
        act = activation()
        if hasattr(act, "inplace"):  # ReLU and friends: no extra tensor per layer
            act.inplace = True
        layers += [nn.Linear(last, size), act]
        last = size
    if out_dim is not None:
        layers.append(nn.Linear(last, out_dim))
    return nn.Sequential(*layers)


def _out_dim(in_dim: int, hidden: Sequence[int]) -> int:
    return hidden[-1] if hidden else in_dim


class MultiHeadCritic(nn.Module):
    """Q(s, a) -> (Q_1, ..., Q_K): paper, Eq. (Q_vec) and "Multi-head critic".

    The state and the action each pass through their own branch (``state_hidden``,
    ``action_hidden``; empty means the raw input), the branch outputs are concatenated and pass
    through the ``shared_hidden`` layers, and a last linear layer gives the K values. That last
    layer is K independent heads: head k is row k of its weight (its own ``theta_k``); all lower
    layers are shared.

    The paper's AIDA critic is ``state_hidden=(128,), action_hidden=(128,), shared_hidden=(256,)``;
    tianshou's MuJoCo DDPG critic (concat(s, a) -> 256 -> 256 -> 1) is ``state_hidden=(),
    action_hidden=(), shared_hidden=(256, 256)``. ``num_heads=1`` is an ordinary critic.

    Shapes: obs (B, obs_dim), act (B, act_dim) -> (B, K).
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        num_heads: int,
        state_hidden: Sequence[int] = (),
        action_hidden: Sequence[int] = (),
        shared_hidden: Sequence[int] = (256, 256),
        activation: Activation = nn.ReLU,
    ) -> None:
        super().__init__()
        if num_heads < 1:
            raise ValueError(f"num_heads must be >= 1, got {num_heads}")
        self.num_heads = num_heads
        self.state_branch = mlp(obs_dim, state_hidden, activation=activation)
        self.action_branch = mlp(act_dim, action_hidden, activation=activation)
        joint = _out_dim(obs_dim, state_hidden) + _out_dim(act_dim, action_hidden)
        self.shared = mlp(joint, shared_hidden, activation=activation)
        self.heads = nn.Linear(_out_dim(joint, shared_hidden), num_heads)

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        features = torch.cat([self.state_branch(obs), self.action_branch(act)], dim=-1)
        return self.heads(self.shared(features))


class MultiHeadValue(nn.Module):
    """V(s) -> (V_1, ..., V_K): a shared trunk and a last linear layer of K heads.

    ``num_heads=1`` is an ordinary state-value network. Shapes: obs (B, obs_dim) -> (B, K).
    """

    def __init__(
        self,
        obs_dim: int,
        num_heads: int,
        hidden: Sequence[int] = (64, 64),
        activation: Activation = nn.Tanh,
    ) -> None:
        super().__init__()
        if num_heads < 1:
            raise ValueError(f"num_heads must be >= 1, got {num_heads}")
        self.num_heads = num_heads
        self.trunk = mlp(obs_dim, hidden, activation=activation)
        self.heads = nn.Linear(_out_dim(obs_dim, hidden), num_heads)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.heads(self.trunk(obs))
