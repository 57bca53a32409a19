"""The DDPG-family update with its gradients written out by hand.

:func:`lean_update` computes what :func:`rewdecomp.algos.ddpg.update` computes, to the last bit
(tests/test_lean.py), for the networks the DDPG family builds (ReLU MLPs, the tanh actor, the
branched :class:`~rewdecomp.networks.MultiHeadCritic`), without autograd, ``nn.Module`` calls
or the optimiser's Python wrapper. The matrix products are the same 32 as autograd's on the
paper's AIDA networks; what goes is the bookkeeping around them (benchmarks/aida_update_speed.py).

Each backward step is the derivative autograd would take, with the kernel it would call:

- y = x W^T + b (``addmm``): dL/dW = (x^T dL/dy)^T, dL/db = sum_B dL/dy, dL/dx = dL/dy W;
- ReLU, y = max(x, 0): dL/dx = dL/dy [y > 0] (``threshold_backward`` on the output);
- tanh, y = tanh(x): dL/dx = dL/dy (1 - y^2) (``tanh_backward``);
- the critic loss sum_k E_B[(Q_k - y_k)^2]: dL/dQ_bk = (1 / B) 2 (Q_bk - y_bk);
- the actor loss -E_B[sum_k m_k Q_k]: dL/dQ_bk = -(1 / B) m_k.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import torch
from torch import nn

from rewdecomp.losses import soft_update
from rewdecomp.networks import MultiHeadCritic
from rewdecomp.returns import td_targets

aten = torch.ops.aten


@dataclasses.dataclass(frozen=True)
class Dense:
    """One linear layer, y = x W^T + b, and whether a ReLU follows it. ``weight_t`` is a view
    of W^T taken once: the optimisers update W in place, so the view stays current."""

    weight: torch.Tensor
    bias: torch.Tensor
    relu: bool
    weight_t: torch.Tensor = dataclasses.field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "weight_t", self.weight.t())


Layers = tuple[Dense, ...]
#: What a forward pass keeps for its backward: each layer's input and output.
Trace = tuple[list[torch.Tensor], list[torch.Tensor]]


def dense_layers(module: nn.Module) -> Layers:
    """The layers of an ``nn.Sequential`` of Linear and ReLU (as rewdecomp.networks.mlp builds
    them) or of one ``nn.Linear``, sharing their parameters."""
    parts = list(module) if isinstance(module, nn.Sequential) else [module]
    layers: list[Dense] = []
    for part in parts:
        if isinstance(part, nn.Linear) and part.bias is not None:
            layers.append(Dense(part.weight, part.bias, False))
        elif isinstance(part, nn.ReLU) and layers and not layers[-1].relu:
            layers[-1] = dataclasses.replace(layers[-1], relu=True)
        else:
            raise TypeError(
                f"the lean update handles Linear layers with a bias, each optionally followed "
                f"by one ReLU; got {part!r} in {type(module).__name__}"
            )
    return tuple(layers)


def forward(layers: Layers, x: torch.Tensor) -> tuple[torch.Tensor, Trace]:
    """The layers applied to x (B, in) as nn.Linear and an in-place ReLU compute them."""
    inputs, outputs = [], []
    for layer in layers:
        inputs.append(x)
        x = torch.addmm(layer.bias, x, layer.weight_t)
        if layer.relu:
            x.relu_()
        outputs.append(x)
    return x, (inputs, outputs)


def backward(
    layers: Layers, trace: Trace, grad: torch.Tensor, need_input: bool, need_params: bool = True
) -> tuple[torch.Tensor | None, list[torch.Tensor]]:
    """dL/dx and the parameter gradients [dW_1, db_1, dW_2, ...] from dL/dy (B, out).

    Without ``need_params`` only dL/dx is computed (the list is empty); without ``need_input``
    dL/dx is None."""
    inputs, outputs = trace
    pairs: list[tuple[torch.Tensor, torch.Tensor]] = []
    for i in range(len(layers) - 1, -1, -1):
        layer = layers[i]
        if layer.relu:
            grad = aten.threshold_backward(grad, outputs[i], 0)
        if need_params:
            pairs.append((torch.mm(grad.t(), inputs[i]), grad.sum(0)))
        if i > 0 or need_input:
            grad = torch.mm(grad, layer.weight)
    grads = [g for pair in reversed(pairs) for g in pair]
    return (grad if need_input else None), grads


@dataclasses.dataclass(frozen=True)
class CriticLayers:
    """A :class:`~rewdecomp.networks.MultiHeadCritic`'s layers in the order of its
    ``parameters()``: state branch, action branch, shared trunk, heads."""

    state: Layers
    action: Layers
    shared: Layers
    heads: Layers

    @classmethod
    def of(cls, critic: nn.Module) -> CriticLayers:
        if type(critic) is not MultiHeadCritic:
            raise TypeError(f"the lean update needs a MultiHeadCritic, got {type(critic).__name__}")
        return cls(
            dense_layers(critic.state_branch),
            dense_layers(critic.action_branch),
            dense_layers(critic.shared),
            dense_layers(critic.heads),
        )

    def forward(
        self, obs: torch.Tensor, act: torch.Tensor
    ) -> tuple[torch.Tensor, tuple[Trace, ...], int]:
        """Q(s, a) (B, K), the traces, and the width of the state branch's output."""
        s, t_state = forward(self.state, obs)
        u, t_action = forward(self.action, act)
        h, t_shared = forward(self.shared, torch.cat([s, u], dim=-1))
        q, t_heads = forward(self.heads, h)
        return q, (t_state, t_action, t_shared, t_heads), s.shape[-1]

    def backward(
        self, traces: tuple[Trace, ...], width: int, grad_q: torch.Tensor, need_params: bool
    ) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """dL/da and (with ``need_params``) dL/dtheta in ``parameters()`` order, from dL/dQ."""
        t_state, t_action, t_shared, t_heads = traces
        g, heads = backward(self.heads, t_heads, grad_q, True, need_params)
        g_cat, shared = backward(self.shared, t_shared, g, True, need_params)
        g_s, g_u = g_cat[:, :width], g_cat[:, width:]
        state: list[torch.Tensor] = []
        if need_params and self.state:
            _, state = backward(self.state, t_state, g_s, False)
        if self.action:
            g_a, action = backward(self.action, t_action, g_u, not need_params, need_params)
        else:
            g_a, action = g_u, []
        return g_a, state + action + shared + heads


def actor_forward(layers: Layers, obs: torch.Tensor) -> tuple[torch.Tensor, Trace]:
    """pi(s) = tanh(MLP(s)), as rewdecomp.algos.ddpg.Actor computes it."""
    u, trace = forward(layers, obs)
    return torch.tanh(u), trace


def adam_step(opt: torch.optim.Optimizer, grads: list[torch.Tensor]) -> None:
    """One step of ``opt`` (torch.optim.Adam, one parameter group) with these gradients, in
    ``params`` order: torch's fused kernel called as Adam.step calls it once every state exists;
    before that (the first step), for the unfused optimiser, AMSGrad and AdamW's decoupled
    weight decay, Adam.step itself."""
    (group,) = opt.param_groups
    params = group["params"]
    states = [opt.state.get(p) for p in params]
    plain = group["amsgrad"] or group.get("decoupled_weight_decay", False)
    if not group.get("fused") or not all(states) or plain:
        for p, g in zip(params, grads):
            p.grad = g
        opt.step()
        for p in params:
            p.grad = None
        return
    steps = [s["step"] for s in states]
    torch._foreach_add_(steps, 1)
    beta1, beta2 = group["betas"]
    torch._fused_adam_(
        params,
        grads,
        [s["exp_avg"] for s in states],
        [s["exp_avg_sq"] for s in states],
        [],
        steps,
        amsgrad=False,
        lr=group["lr"],
        beta1=beta1,
        beta2=beta2,
        weight_decay=group["weight_decay"],
        eps=group["eps"],
        maximize=group["maximize"],
        grad_scale=None,
        found_inf=None,
    )


@dataclasses.dataclass(frozen=True)
class LeanNets:
    """The layers of an agent's four networks, and its two optimisers."""

    actor: Layers
    critic: CriticLayers
    actor_target: Layers
    critic_target: CriticLayers
    actor_opt: torch.optim.Optimizer
    critic_opt: torch.optim.Optimizer
    actor_params: list[torch.Tensor]
    critic_params: list[torch.Tensor]
    actor_target_params: list[torch.Tensor]
    critic_target_params: list[torch.Tensor]

    @classmethod
    def of(cls, nets: Any) -> LeanNets:
        """From a rewdecomp.algos.ddpg.ActorCritic whose actor is rewdecomp.algos.ddpg.Actor."""
        lean = cls(
            dense_layers(nets.actor.net),
            CriticLayers.of(nets.critic),
            dense_layers(nets.actor_target.net),
            CriticLayers.of(nets.critic_target),
            nets.actor_opt,
            nets.critic_opt,
            nets.actor_params,
            nets.critic_params,
            nets.actor_target_params,
            nets.critic_target_params,
        )
        for opt, params in (
            (lean.actor_opt, lean.actor_params),
            (lean.critic_opt, lean.critic_params),
        ):
            if len(opt.param_groups) != 1 or opt.param_groups[0]["params"] != params:
                raise TypeError("the lean update needs one optimiser group over each network")
        return lean


@torch.no_grad()
def lean_update(
    nets: LeanNets,
    batch: dict[str, torch.Tensor],
    weights: torch.Tensor,
    gamma: float,
    tau: float,
    target_bounds: tuple[torch.Tensor, torch.Tensor] | None = None,
) -> dict[str, torch.Tensor]:
    """:func:`rewdecomp.algos.ddpg.update` with the paper's hybrid actor loss, gradients by hand.

    Shapes: obs, next_obs (B, obs_dim); actions (B, act_dim); rewards (B, K); terminated (B,);
    weights (K,). Returns the same metrics as :func:`rewdecomp.algos.ddpg.update`."""
    obs, batch_size = batch["obs"], batch["obs"].shape[0]
    next_a, _ = actor_forward(nets.actor_target, batch["next_obs"])
    next_q, _, _ = nets.critic_target.forward(batch["next_obs"], next_a)
    y = td_targets(batch["rewards"], next_q, batch["terminated"], gamma)
    if target_bounds is not None:
        y = y.clamp(*target_bounds)
    q, traces, width = nets.critic.forward(obs, batch["actions"])
    diff = q - y
    per_head = diff.pow(2).mean(dim=-2)
    critic_loss = per_head.sum()
    grad_q = (1.0 / batch_size) * (2 * diff)
    _, critic_grads = nets.critic.backward(traces, width, grad_q, need_params=True)
    adam_step(nets.critic_opt, critic_grads)

    a, actor_trace = actor_forward(nets.actor, obs)
    q_pi, traces, width = nets.critic.forward(obs, a)
    actor_loss = -(q_pi * weights).sum(dim=-1).mean(dim=-1)
    grad_q_pi = torch.full_like(q_pi, -1.0 / batch_size) * weights
    grad_a, _ = nets.critic.backward(traces, width, grad_q_pi, need_params=False)
    _, actor_grads = backward(nets.actor, actor_trace, aten.tanh_backward(grad_a, a), False)
    adam_step(nets.actor_opt, actor_grads)

    soft_update(nets.actor_target_params, nets.actor_params, tau)
    soft_update(nets.critic_target_params, nets.critic_params, tau)
    return {
        "critic_loss": critic_loss,
        "actor_loss": actor_loss,
        "critic_loss_per_head": per_head,
        "q_per_head": q.mean(dim=-2),
    }
