"""Networks of N independent agents stacked along a leading axis, so that one call runs all N.

Each layer keeps N weight matrices, shape (N, out, in), and multiplies a batch of shape
(N, B, in) with one batched matrix product. The agents share nothing: agent i's output depends
only on slice i of every parameter, and a loss that sums the agents' losses gives each slice its
own agent's gradient. Built from N ordinary networks (:func:`stack_sequential`,
:class:`EnsembleCritic`) and unstacked back into them (:func:`unstack_into`), so every agent keeps
its own single-agent checkpoint.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from rewdecomp.networks import MultiHeadCritic, SquashedGaussianActor, TwinMultiHeadCritic


class EnsembleLinear(nn.Module):
    """N linear layers: y_i = x_i W_i^T + b_i. Shapes: x (N, B, in) -> (N, B, out)."""

    def __init__(self, layers: Sequence[nn.Linear]) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.stack([layer.weight.detach() for layer in layers]))
        self.bias = nn.Parameter(torch.stack([layer.bias.detach() for layer in layers]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias.unsqueeze(1), x, self.weight.transpose(1, 2))


def stack_sequential(nets: Sequence[nn.Sequential]) -> nn.Sequential:
    """One Sequential running ``nets`` (same architecture) side by side: each Linear becomes an
    :class:`EnsembleLinear`, activations are shared (they have no parameters)."""
    layers: list[nn.Module] = []
    for parts in zip(*nets):
        first = parts[0]
        if isinstance(first, nn.Linear):
            layers.append(EnsembleLinear(parts))
        elif any(True for _ in first.parameters()):
            raise TypeError(f"cannot stack {type(first).__name__}: only Linear layers have weights")
        else:
            layers.append(first)
    return nn.Sequential(*layers)


class EnsembleActor(nn.Module):
    """N DDPG actors (``rewdecomp.algos.ddpg.Actor``): tanh(MLP_i(s_i)).
    Shapes: obs (N, B, obs_dim) -> (N, B, act_dim)."""

    def __init__(self, actors: Sequence[nn.Module]) -> None:
        super().__init__()
        self.net = stack_sequential([a.net for a in actors])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.net(obs))


class EnsembleSquashedGaussianActor(SquashedGaussianActor):
    """N SAC actors (:class:`~rewdecomp.networks.SquashedGaussianActor`, same sizes and log-std
    bounds): mu_i, log sigma_i from MLP_i(s_i); ``sample`` takes one generator per actor.
    Shapes: obs (N, B, obs_dim) -> mu, log_std (N, B, act_dim)."""

    def __init__(self, actors: Sequence[SquashedGaussianActor]) -> None:
        nn.Module.__init__(self)
        self.net = stack_sequential([a.net for a in actors])
        self.log_std_min, self.log_std_max = actors[0].log_std_min, actors[0].log_std_max


class EnsembleCritic(nn.Module):
    """N :class:`~rewdecomp.networks.MultiHeadCritic` s side by side.
    Shapes: obs (N, B, obs_dim), act (N, B, act_dim) -> (N, B, K)."""

    def __init__(self, critics: Sequence[MultiHeadCritic]) -> None:
        super().__init__()
        self.state_branch = stack_sequential([c.state_branch for c in critics])
        self.action_branch = stack_sequential([c.action_branch for c in critics])
        self.shared = stack_sequential([c.shared for c in critics])
        self.heads = EnsembleLinear([c.heads for c in critics])

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        features = torch.cat([self.state_branch(obs), self.action_branch(act)], dim=-1)
        return self.heads(self.shared(features))


class EnsembleTwinCritic(nn.Module):
    """N :class:`~rewdecomp.networks.TwinMultiHeadCritic` s side by side, Q^1 and Q^2 each an
    :class:`EnsembleCritic` (parameters in the twins' order: all of Q^1, then Q^2).
    Shapes: obs (N, B, obs_dim), act (N, B, act_dim) -> (2, N, B, K)."""

    def __init__(self, critics: Sequence[TwinMultiHeadCritic]) -> None:
        super().__init__()
        self.q1 = EnsembleCritic([c.q1 for c in critics])
        self.q2 = EnsembleCritic([c.q2 for c in critics])

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        return torch.stack([self.q1(obs, act), self.q2(obs, act)])


@torch.no_grad()
def unstack_into(ensemble: nn.Module, net: nn.Module, index: int) -> None:
    """Copy slice ``index`` of every parameter of ``ensemble`` into ``net`` (same parameter
    order, as built by this module from such networks)."""
    params, stacked = list(net.parameters()), list(ensemble.parameters())
    if len(params) != len(stacked):
        raise ValueError("the ensemble and the network have different parameter lists")
    for p, s in zip(params, stacked):
        p.copy_(s[index])


def stack_adam_state(
    optimizers: Sequence[torch.optim.Optimizer], target: torch.optim.Optimizer
) -> None:
    """Give ``target`` (over the stacked parameters) the Adam moments of ``optimizers`` (one per
    agent, over its own parameters in the same order). Adam is elementwise, so the stacked
    optimiser then takes exactly each agent's step."""
    stacked = target.param_groups[0]["params"]
    per_agent = [opt.param_groups[0]["params"] for opt in optimizers]
    states = [[opt.state.get(p, {}) for p in params] for opt, params in zip(optimizers, per_agent)]
    for j, p in enumerate(stacked):
        parts = [s[j] for s in states]
        if not parts[0]:
            continue
        target.state[p] = {
            "step": parts[0]["step"].clone(),
            "exp_avg": torch.stack([s["exp_avg"] for s in parts]).view_as(p),
            "exp_avg_sq": torch.stack([s["exp_avg_sq"] for s in parts]).view_as(p),
        }


def unstack_adam_state(
    source: torch.optim.Optimizer, target: torch.optim.Optimizer, index: int
) -> None:
    """The inverse of :func:`stack_adam_state` for one agent: ``target`` gets slice ``index`` of
    the stacked moments."""
    for p_i, p in zip(target.param_groups[0]["params"], source.param_groups[0]["params"]):
        state = source.state.get(p)
        if state:
            target.state[p_i] = {
                "step": state["step"].clone(),
                "exp_avg": state["exp_avg"][index].clone().view_as(p_i),
                "exp_avg_sq": state["exp_avg_sq"][index].clone().view_as(p_i),
            }
