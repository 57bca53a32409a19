"""Running observation normalisation, saved with the model."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch


class ObsNormalizer:
    """(obs - mean) / sqrt(var + eps), clipped to [-clip, clip]; statistics from every observation
    passed to :meth:`update` (float64, parallel-variance updates). Disabled: the identity."""

    def __init__(self, obs_dim: int, enabled: bool, clip: float = 10.0, eps: float = 1e-8) -> None:
        self.enabled = enabled
        self.clip, self.eps = clip, eps
        self.count = 0
        self.mean = np.zeros(obs_dim)
        self.var = np.ones(obs_dim)
        self._refresh()

    def _refresh(self) -> None:
        self._mean_t = torch.as_tensor(self.mean, dtype=torch.float32)
        self._scale_t = torch.as_tensor(1.0 / np.sqrt(self.var + self.eps), dtype=torch.float32)

    def update(self, obs: np.ndarray) -> None:
        if not self.enabled:
            return
        x = np.asarray(obs, dtype=np.float64).reshape(-1, self.mean.shape[0])
        if x.shape[0] == 1:
            self._update_one(x[0])
        else:
            self._merge(x)

    def _merge(self, x: np.ndarray) -> None:
        """Merge a batch (N, obs_dim) into the statistics (Chan et al.'s parallel variance)."""
        n_b = x.shape[0]
        mean_b, var_b = x.mean(axis=0), x.var(axis=0)
        n = self.count + n_b
        delta = mean_b - self.mean
        m2 = self.var * self.count + var_b * n_b + delta**2 * self.count * n_b / n
        self.mean = self.mean + delta * n_b / n
        self.var = m2 / n
        self.count = n
        self._refresh()

    def _update_one(self, x: np.ndarray) -> None:
        """:meth:`update` with one observation, the same numbers in fewer operations: its batch
        mean is x itself and its batch variance 0, so the merge's terms in them drop out
        exactly (x / 1 = x, v + 0 = v)."""
        n = self.count + 1
        delta = x - self.mean
        m2 = self.var * self.count + delta**2 * self.count / n
        self.mean = self.mean + delta / n
        self.var = m2 / n
        self.count = n
        self._refresh()

    def tensors(self) -> tuple[torch.Tensor, torch.Tensor] | None:
        """(mean, 1 / sqrt(var + eps)) as float32 tensors on the CPU, what :meth:`__call__`
        normalises with; None when disabled."""
        return (self._mean_t, self._scale_t) if self.enabled else None

    def __call__(self, obs: torch.Tensor) -> torch.Tensor:
        if not self.enabled:
            return obs
        mean, scale = self._mean_t.to(obs.device), self._scale_t.to(obs.device)
        return ((obs - mean) * scale).clamp(-self.clip, self.clip)

    def state_dict(self) -> dict[str, Any]:
        return {"enabled": self.enabled, "count": self.count, "mean": self.mean, "var": self.var}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.enabled = bool(state["enabled"])
        self.count = int(state["count"])
        self.mean = np.asarray(state["mean"], dtype=np.float64).copy()
        self.var = np.asarray(state["var"], dtype=np.float64).copy()
        self._refresh()
