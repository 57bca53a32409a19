"""Multi-head critic and value networks: one output per reward component."""

from __future__ import annotations

import math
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


class TwinMultiHeadCritic(nn.Module):
    """Two independent :class:`MultiHeadCritic` (TD3's and SAC's clipped double Q), each with K
    heads. Shapes: obs (B, obs_dim), act (B, act_dim) -> (2, B, K): index 0 is Q^1, 1 is Q^2."""

    def __init__(self, obs_dim: int, act_dim: int, num_heads: int, **sizes: Sequence[int]) -> None:
        super().__init__()
        self.num_heads = num_heads
        self.q1 = MultiHeadCritic(obs_dim, act_dim, num_heads, **sizes)
        self.q2 = MultiHeadCritic(obs_dim, act_dim, num_heads, **sizes)

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        return torch.stack([self.q1(obs, act), self.q2(obs, act)])


Generators = torch.Generator | Sequence[torch.Generator] | None


def standard_normal(shape: torch.Size, generator: Generators, dtype: torch.dtype) -> torch.Tensor:
    """N(0, I) noise of ``shape`` on the CPU from ``generator``; with a sequence of N generators
    (N stacked agents, ``shape`` (N, ...)), slice i from generator i, as agent i alone draws it."""
    if isinstance(generator, Sequence):
        return torch.stack([torch.randn(shape[1:], generator=g, dtype=dtype) for g in generator])
    return torch.randn(shape, generator=generator, dtype=dtype)


class SquashedGaussianActor(nn.Module):
    """SAC's policy: u ~ N(mu(s), sigma(s)^2), a = tanh(u) in (-1, 1)^act_dim.

    One MLP gives mu and log sigma (clamped to [log_std_min, log_std_max]). Shapes: obs
    (B, obs_dim) -> mu, log_std (B, act_dim)."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: Sequence[int],
        log_std_min: float = -20.0,
        log_std_max: float = 2.0,
    ) -> None:
        super().__init__()
        self.net = mlp(obs_dim, hidden, 2 * act_dim, activation=nn.ReLU)
        self.log_std_min, self.log_std_max = log_std_min, log_std_max

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mu, log_std = self.net(obs).chunk(2, dim=-1)
        return mu, log_std.clamp(self.log_std_min, self.log_std_max)

    def sample(
        self, obs: torch.Tensor, generator: Generators = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised action a = tanh(mu + sigma eps), eps ~ N(0, I) from ``generator``
        (:func:`standard_normal`: drawn on the CPU, then moved, so that a CPU generator serves a
        CUDA network), and its log-density (B,) (:func:`squashed_log_prob`)."""
        mu, log_std = self(obs)
        eps = standard_normal(mu.shape, generator, mu.dtype).to(mu.device)
        u = mu + log_std.exp() * eps
        return torch.tanh(u), squashed_log_prob(u, mu, log_std)

    def deterministic(self, obs: torch.Tensor) -> torch.Tensor:
        """tanh(mu(s)): the policy's mode, used for evaluation."""
        return torch.tanh(self(obs)[0])


def squashed_log_prob(u: torch.Tensor, mu: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log pi(a|s) for a = tanh(u), u ~ N(mu, sigma^2) (Haarnoja et al. 2018, appendix C):

        log pi(a|s) = sum_i [log N(u_i; mu_i, sigma_i^2) - log(1 - tanh(u_i)^2)],

    with log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)) (exact and stable). Shapes: u, mu,
    log_std (B, act_dim) -> (B,)."""
    gauss = -0.5 * ((u - mu) / log_std.exp()).pow(2) - log_std - 0.5 * math.log(2.0 * math.pi)
    log_det = 2.0 * (math.log(2.0) - u - nn.functional.softplus(-2.0 * u))
    return (gauss - log_det).sum(dim=-1)
