"""A replay buffer of reward vectors that keeps termination apart from truncation."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch


def _zeros(*shape: int) -> torch.Tensor:
    """A float32 tensor of zeros whose memory the system commits only as it is written (NumPy's
    zeros come from calloc; torch.zeros writes every page), so that a buffer of 1M transitions
    costs what it holds, and an agent loaded to act costs no more than its networks."""
    return torch.from_numpy(np.zeros(shape, dtype=np.float32))


class ReplayBuffer:
    """A circular buffer of transitions (s, a, r, s', terminated) in preallocated tensors.

    ``rewards`` has shape (capacity, K): one column per reward component (K = 1 for a summed
    reward). ``next_obs`` is the observation the step really returned, the final one at a
    truncation, never the observation after the reset. Only ``terminated`` stops the bootstrap;
    a truncated transition is stored like any other.
    """

    def __init__(
        self,
        capacity: int,
        obs_dim: int,
        act_dim: int,
        num_rewards: int,
        device: str | torch.device = "cpu",
    ) -> None:
        self.capacity = int(capacity)
        self.device = torch.device(device)
        self.obs = _zeros(self.capacity, obs_dim)
        self.actions = _zeros(self.capacity, act_dim)
        self.rewards = _zeros(self.capacity, num_rewards)
        self.next_obs = _zeros(self.capacity, obs_dim)
        self.terminated = _zeros(self.capacity)
        # NumPy views of the same memory: a transition is written without a tensor per field.
        self._views = [t.numpy() for t in (self.obs, self.actions, self.rewards, self.next_obs)]
        self._terminated = self.terminated.numpy()
        self.pos = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        next_obs: np.ndarray,
        terminated: bool,
    ) -> None:
        i = self.pos
        for view, value in zip(self._views, (obs, action, reward, next_obs)):
            view[i] = value  # cast to float32 as np.asarray(value, dtype=np.float32) does
        self._terminated[i] = float(terminated)
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, generator: torch.Generator) -> dict[str, torch.Tensor]:
        """A uniform batch (with replacement), on the buffer's device."""
        idx = torch.randint(0, self.size, (batch_size,), generator=generator)
        batch = {
            "obs": self.obs[idx],
            "actions": self.actions[idx],
            "rewards": self.rewards[idx],
            "next_obs": self.next_obs[idx],
            "terminated": self.terminated[idx],
        }
        if self.device.type != "cpu":
            batch = {k: v.to(self.device, non_blocking=True) for k, v in batch.items()}
        return batch

    _FIELDS = ("obs", "actions", "rewards", "next_obs", "terminated")

    def state_dict(self) -> dict[str, Any]:
        """The filled part only, in storage order, plus the write position."""
        return {
            "capacity": self.capacity,
            "pos": self.pos,
            "size": self.size,
            **{f: getattr(self, f)[: self.size].clone() for f in self._FIELDS},
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if int(state["capacity"]) != self.capacity:
            raise ValueError(
                f"replay buffer state has capacity {int(state['capacity'])}, this buffer has "
                f"{self.capacity}"
            )
        size = int(state["size"])
        for f in self._FIELDS:
            saved = state[f]
            target = getattr(self, f)
            if saved.shape[1:] != target.shape[1:]:
                raise ValueError(
                    f"replay buffer field {f!r} has shape {tuple(saved.shape[1:])} per "
                    f"transition, expected {tuple(target.shape[1:])}"
                )
            target[:size] = saved
        self.size, self.pos = size, int(state["pos"])
