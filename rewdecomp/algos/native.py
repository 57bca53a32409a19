"""The DDPG family's training update as one native call (``native_update.cpp``).

:class:`NativeTrainStep` runs one training update (:meth:`DDPGLearner.update`) for DDPG, MHDDPG
and HDPG (replay sample, observation normalisation and :func:`rewdecomp.algos.lean.lean_update`)
in C++, with the same ATen kernels in the same order, so its numbers equal the Python update's
to the last bit (tests/test_native.py). It is built with ``torch.utils.cpp_extension`` the
first time it is needed (about 30 s, cached under ``TORCH_EXTENSIONS_DIR``, by default
``~/.cache/torch_extensions``); where that fails (no C++ compiler, no ninja) the agent warns
once and keeps the Python update. ``REWDECOMP_NATIVE=0`` switches it off.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import Any

import torch

from rewdecomp import native_build
from rewdecomp.algos.lean import CriticLayers, Layers, LeanNets

SOURCE = Path(__file__).with_name("native_update.cpp")
NAME = "rewdecomp_native_update"
enabled = native_build.enabled


def load() -> ModuleType | None:
    """The compiled extension, built on the first call; None where it cannot be built (the
    reason is in :func:`failure`, and a warning says it once)."""
    return native_build.build(
        NAME,
        "DDPG-family update",
        "training goes on with the Python update, the same numbers a little slower",
        lambda: {"sources": [str(SOURCE)], "extra_cflags": ["-O2"]},
    )


def failure() -> str | None:
    """Why the extension could not be built, or None."""
    return native_build.failure(NAME)


def _params(layers: Layers) -> list[torch.Tensor]:
    return [t for layer in layers for t in (layer.weight, layer.bias)]


def _relu(layers: Layers) -> list[bool]:
    return [layer.relu for layer in layers]


def _groups(critic: CriticLayers) -> list[Layers]:
    return [critic.state, critic.action, critic.shared, critic.heads]


def _adam(opt: torch.optim.Optimizer) -> list[float]:
    (group,) = opt.param_groups
    beta1, beta2 = group["betas"]
    return [
        float(group["lr"]),
        float(beta1),
        float(beta2),
        float(group["weight_decay"]),
        float(group["eps"]),
        float(bool(group["maximize"])),
    ]


def supported(opt: torch.optim.Optimizer) -> bool:
    """Whether ``opt`` steps as the native update steps it: torch's fused Adam, one group, no
    AMSGrad or decoupled weight decay, every parameter's state already created (the first
    step goes through ``Adam.step``, as in :func:`rewdecomp.algos.lean.adam_step`)."""
    if type(opt) is not torch.optim.Adam or len(opt.param_groups) != 1:
        return False
    (group,) = opt.param_groups
    if not group.get("fused") or group["amsgrad"] or group.get("decoupled_weight_decay", False):
        return False
    if isinstance(group["lr"], torch.Tensor):
        return False
    states = [opt.state.get(p) for p in group["params"]]
    return all(
        s and s["step"].dtype == torch.float32 and s["step"].device.type == "cpu"
        and s["step"].numel() == 1
        for s in states
    )  # fmt: skip


class NativeTrainStep:
    """One agent's networks, optimisers and replay buffer, bound to the native update.

    The extension object holds the parameter tensors, which the update changes in place, and
    the optimisers' state tensors, which a checkpoint load replaces: :meth:`current` tells
    whether those are still the agent's, and the agent rebuilds this object when not."""

    def __init__(self, module: ModuleType, nets: LeanNets) -> None:
        self.nets = nets
        states = [self._state(nets.actor_opt), self._state(nets.critic_opt)]
        self.native = module.NativeUpdate(
            _params(nets.actor),
            _relu(nets.actor),
            [_params(g) for g in _groups(nets.critic)],
            [_relu(g) for g in _groups(nets.critic)],
            _params(nets.actor_target),
            [_params(g) for g in _groups(nets.critic_target)],
            nets.actor_params,
            nets.critic_params,
            nets.actor_target_params,
            nets.critic_target_params,
            *states,
        )
        self._first = [s[0][0] for s in states]

    @staticmethod
    def _state(opt: torch.optim.Optimizer) -> list[list[torch.Tensor]]:
        (group,) = opt.param_groups
        states = [opt.state[p] for p in group["params"]]
        return [[s[key] for s in states] for key in ("exp_avg", "exp_avg_sq", "step")]

    def current(self) -> bool:
        """Whether the optimisers still hold the state tensors this object was built with."""
        opts = (self.nets.actor_opt, self.nets.critic_opt)
        for opt, first in zip(opts, self._first):
            state = opt.state.get(opt.param_groups[0]["params"][0])
            if state is None or state.get("exp_avg") is not first:
                return False
        return True

    def policy(self, obs: torch.Tensor) -> torch.Tensor:
        """pi(s), (act_dim,), of one normalised observation (1, obs_dim)."""
        return self.native.policy(obs)

    def __call__(
        self,
        buffer: Any,
        batch_size: int,
        generator: torch.Generator,
        norm: tuple[torch.Tensor, torch.Tensor] | None,
        clip: float,
        weights: torch.Tensor,
        gamma: float,
        tau: float,
        bounds: tuple[torch.Tensor, torch.Tensor] | None,
    ) -> tuple[dict[str, torch.Tensor], bool]:
        """One update: the metrics of :func:`rewdecomp.algos.lean.lean_update` and whether
        both losses are finite."""
        critic_loss, actor_loss, per_head, q_mean, finite = self.native.train_step(
            [buffer.obs, buffer.actions, buffer.rewards, buffer.next_obs, buffer.terminated],
            buffer.size,
            batch_size,
            generator,
            list(norm) if norm is not None else [],
            clip,
            weights,
            gamma,
            tau,
            list(bounds) if bounds is not None else [],
            _adam(self.nets.critic_opt),
            _adam(self.nets.actor_opt),
        )
        metrics = {
            "critic_loss": critic_loss,
            "actor_loss": actor_loss,
            "critic_loss_per_head": per_head,
            "q_per_head": q_mean,
        }
        return metrics, finite
