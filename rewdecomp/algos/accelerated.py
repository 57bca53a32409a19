"""The DDPG family's update in less time, behind one call.

:class:`AcceleratedUpdate` computes one training update (a replay sample, its normalisation and
:func:`rewdecomp.algos.ddpg.update`) along the fastest path that applies, as torch keeps its
single-tensor, foreach and fused Adam behind one optimiser:

- ``"native"``: sample, normalisation and update in one C++ call (:mod:`rewdecomp.algos.native`),
  where the extension builds, on the CPU, with fused Adam whose state exists (from the second
  update on); else
- ``"lean"``: the sample in Python and the update with its gradients written out by hand
  (:func:`rewdecomp.algos.lean.lean_update`).

Both give the numbers of the autograd update, :func:`rewdecomp.algos.ddpg.update`, to the last
bit (tests/test_native.py, tests/test_lean.py); that update stays the reference, and the path
of a behaviour-cloning loss, which neither accelerated path computes.
"""

from __future__ import annotations

from typing import Any, Literal

import torch

from rewdecomp.algos import native
from rewdecomp.algos.lean import LeanNets, lean_update
from rewdecomp.algos.learner import Replay, losses_finite

#: Which update an agent runs: the fastest that applies, the hand-written one, or autograd's.
UpdatePath = Literal["native", "lean", "autograd"]
UPDATE_PATHS: tuple[UpdatePath, ...] = ("native", "lean", "autograd")


class AcceleratedUpdate:
    """One agent's networks bound to the accelerated update.

    With ``native`` it tries the native call at every update and binds it once it applies; a
    checkpoint load that replaces the optimisers' state unbinds it (:meth:`NativeTrainStep.current`)
    and the next update binds it again. Without, it never tries it."""

    def __init__(self, nets: Any, native: bool = True) -> None:
        self.lean_nets = LeanNets.of(nets)
        self.use_native = native
        self.native: native.NativeTrainStep | None = None
        """The native update while it is bound, else None."""

    def _bind_native(self, device: torch.device) -> native.NativeTrainStep | None:
        if not self.use_native or device.type != "cpu" or not native.enabled():
            self.native = None
            return None
        if self.native is not None and self.native.current():
            return self.native
        self.native = None
        nets = self.lean_nets
        if not (native.supported(nets.actor_opt) and native.supported(nets.critic_opt)):
            return None
        module = native.load()
        if module is not None:
            self.native = native.NativeTrainStep(module, nets)
        return self.native

    def policy(self, obs: torch.Tensor) -> torch.Tensor | None:
        """pi(s), (act_dim,), of one normalised observation (1, obs_dim) in the native module
        while it is bound (the same numbers as the actor's); else None."""
        return None if self.native is None else self.native.policy(obs)

    def __call__(
        self,
        replay: Replay,
        weights: torch.Tensor,
        gamma: float,
        tau: float,
        bounds: tuple[torch.Tensor, torch.Tensor] | None,
    ) -> tuple[dict[str, torch.Tensor], bool]:
        """One update on a fresh batch of ``replay`` with the weights m_k ``weights`` (K,) and
        TD targets clamped to ``bounds``: the metrics of :func:`rewdecomp.algos.ddpg.update`
        and whether both losses are finite."""
        step = self._bind_native(weights.device)
        if step is not None:
            norm = replay.obs_norm
            tensors = norm.tensors() if norm is not None else None
            clip = norm.clip if norm is not None else 0.0
            return step(
                replay.buffer, replay.batch_size, replay.generator, tensors, clip, weights,
                gamma, tau, bounds,
            )  # fmt: skip
        metrics = lean_update(self.lean_nets, replay.sample(), weights, gamma, tau, bounds)
        return metrics, losses_finite(metrics)
