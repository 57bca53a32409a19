"""PPO's minibatch step with its gradients written out: the forward and backward passes of the
tanh policy and value MLPs as a handful of matrix products, no autograd graph.

For networks of 64 units and minibatches of 64, PPO's update is dominated by per-operation
overhead (the autograd graph, gradient-clipping bookkeeping over every tensor), not by
arithmetic. :class:`LeanPPOStep` computes the gradient of the same loss as
:func:`rewdecomp.algos.on_policy.ppo_loss` (clipped surrogate on the hybrid advantage, K-head
value loss, entropy bonus) into one flat buffer that every parameter's ``.grad`` views, clips
its norm with one reduction, and takes the optimizer's step. It equals the autograd step to
float rounding (tests/test_ppo_lean.py); ``lean_update=False`` selects autograd.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import nn

__all__ = ["LOG_SQRT_2PI", "LeanPPOStep", "tanh_mlp_linears"]

#: log sqrt(2 pi), the Gaussian log-density's constant.
LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


def tanh_mlp_linears(seq: nn.Sequential) -> list[nn.Linear] | None:
    """The linear layers of an MLP that alternates Linear and Tanh (ending in either), or None
    when ``seq`` is anything else."""
    linears: list[nn.Linear] = []
    expect_linear = True
    for m in seq:
        if expect_linear and isinstance(m, nn.Linear):
            linears.append(m)
        elif not expect_linear and isinstance(m, nn.Tanh):
            pass
        else:
            return None
        expect_linear = not expect_linear
    return linears or None


def _forward(layers: list[nn.Linear], x: torch.Tensor, last_linear: bool) -> list[torch.Tensor]:
    """The activations of each layer's output (tanh applied except after the last layer when
    ``last_linear``); index 0 is the input."""
    out = [x]
    for i, lin in enumerate(layers):
        z = torch.addmm(lin.bias, out[-1], lin.weight.t())
        out.append(z if last_linear and i == len(layers) - 1 else torch.tanh(z))
    return out


def _backward(
    layers: list[nn.Linear],
    acts: list[torch.Tensor],
    d_out: torch.Tensor,
    grads: list[tuple[torch.Tensor, torch.Tensor]],
    last_linear: bool,
) -> None:
    """Write dL/dW and dL/db of every layer into ``grads`` given dL/d(output) ``d_out``."""
    d = d_out
    for i in range(len(layers) - 1, -1, -1):
        if not (last_linear and i == len(layers) - 1):
            h = acts[i + 1]
            d = d * (1.0 - h * h)  # tanh'
        g_w, g_b = grads[i]
        torch.mm(d.t(), acts[i], out=g_w)
        torch.sum(d, dim=0, out=g_b)
        if i > 0:
            d = d @ layers[i].weight


class LeanPPOStep:
    """One minibatch step of PPO for a :class:`~rewdecomp.algos.on_policy.GaussianPolicy` and a
    :class:`~rewdecomp.networks.MultiHeadValue` of tanh layers, with their optimizer over
    ``[*policy.parameters(), *value.parameters()]``. Call it with a minibatch (obs (B, obs_dim),
    actions (B, act_dim), log_prob (B,), advantage (B,), returns (B, K)); it returns the
    detached (policy_loss, value_loss) as :func:`~rewdecomp.algos.on_policy.ppo_update` does."""

    def __init__(
        self,
        policy: nn.Module,
        value: nn.Module,
        optimizer: torch.optim.Optimizer,
        cfg: Any,
    ) -> None:
        pi, trunk = tanh_mlp_linears(policy.mu), tanh_mlp_linears(value.trunk)
        if pi is None or trunk is None:
            raise ValueError("LeanPPOStep needs tanh MLPs (use lean_update=False)")
        self.policy, self.value, self.optimizer, self.cfg = policy, value, optimizer, cfg
        self.pi_layers = pi
        self.v_layers = [*trunk, value.heads]
        self.params: list[torch.Tensor] = list(optimizer.param_groups[0]["params"])
        expected = [*policy.parameters(), *value.parameters()]
        if len(self.params) != len(expected) or any(
            a is not b for a, b in zip(self.params, expected, strict=True)
        ):
            raise ValueError("the optimizer must hold the policy's then the value's parameters")
        p0 = self.params[0]
        self.flat = torch.zeros(
            sum(p.numel() for p in self.params), dtype=p0.dtype, device=p0.device
        )
        self.views: dict[int, torch.Tensor] = {}
        at = 0
        for p in self.params:
            self.views[id(p)] = self.flat[at : at + p.numel()].view_as(p)
            at += p.numel()

        def pairs(layers: list[nn.Linear]) -> list[tuple[torch.Tensor, torch.Tensor]]:
            return [(self.views[id(m.weight)], self.views[id(m.bias)]) for m in layers]

        self.pi_grads = pairs(self.pi_layers)
        self.v_grads = pairs(self.v_layers)
        self.log_std_grad = self.views[id(policy.log_std)]

    def serves(self, policy: nn.Module, value: nn.Module, optimizer, cfg) -> bool:
        """Whether this step was built for these networks, optimizer and config."""
        return (
            policy is self.policy
            and value is self.value
            and optimizer is self.optimizer
            and cfg is self.cfg
            and all(a is b for a, b in zip(self.params, optimizer.param_groups[0]["params"]))
        )

    @staticmethod
    def supported(policy: nn.Module, value: nn.Module) -> bool:
        return tanh_mlp_linears(policy.mu) is not None and tanh_mlp_linears(value.trunk) is not None

    def __call__(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        cfg = self.cfg
        with torch.no_grad():
            obs, actions = batch["obs"], batch["actions"]
            n = obs.shape[0]
            # the policy: log pi(a|s) of a diagonal Gaussian around the MLP's mean
            acts = _forward(self.pi_layers, obs, last_linear=True)
            log_std = self.policy.log_std
            inv_std = torch.exp(-log_std)
            z = (actions - acts[-1]) * inv_std
            log_prob = (-0.5 * z.pow(2) - log_std - LOG_SQRT_2PI).sum(-1)
            adv = batch["advantage"]
            if cfg.adv_norm:
                adv = (adv - adv.mean()) / (adv.std() + 1e-8)
            ratio = (log_prob - batch["log_prob"]).exp()
            surr1 = ratio * adv
            clipped = ratio.clamp(1.0 - cfg.clip, 1.0 + cfg.clip)
            surr2 = clipped * adv
            policy_loss = -torch.minimum(surr1, surr2).mean()
            # d(-mean(min(surr1, surr2)))/d ratio, torch.minimum's tie rule (half to each side)
            # and clamp's (the gradient passes at the bounds) included
            w1 = torch.where(surr1 < surr2, 1.0, torch.where(surr1 == surr2, 0.5, 0.0))
            inside = (ratio >= 1.0 - cfg.clip) & (ratio <= 1.0 + cfg.clip)
            d_ratio = -(adv * (w1 + (1.0 - w1) * inside)) / n
            d_logp = d_ratio * ratio
            d_mu = d_logp.unsqueeze(-1) * z * inv_std
            torch.sum(d_logp.unsqueeze(-1) * (z * z - 1.0), dim=0, out=self.log_std_grad)
            if cfg.ent_coef:
                self.log_std_grad.sub_(cfg.ent_coef)
            _backward(self.pi_layers, acts, d_mu, self.pi_grads, last_linear=True)
            # the K value heads: sum_k mean_B (V_k - R_k)^2
            v_acts = _forward(self.v_layers, obs, last_linear=True)
            err = v_acts[-1] - batch["returns"]
            value_loss = err.pow(2).mean(dim=0).sum()
            _backward(self.v_layers, v_acts, (2.0 * cfg.vf_coef / n) * err, self.v_grads, True)
            # the gradient norm clipped as nn.utils.clip_grad_norm_ does, in one reduction
            coef = cfg.max_grad_norm / (torch.linalg.vector_norm(self.flat) + 1e-6)
            self.flat.mul_(coef.clamp(max=1.0))
        for p in self.params:
            p.grad = self.views[id(p)]
        self.optimizer.step()
        return policy_loss, value_loss
