"""Capturing and restoring random-number-generator states, for exact resumption."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch


def seed_everything(seed: int) -> np.random.Generator:
    """Seed torch's global RNG and return a NumPy generator for everything else."""
    torch.manual_seed(seed)
    return np.random.default_rng(seed)


def generator_state(gen: np.random.Generator) -> dict[str, Any]:
    return gen.bit_generator.state


def restore_generator(gen: np.random.Generator, state: dict[str, Any]) -> None:
    gen.bit_generator.state = _plain(state)


def torch_rng_state() -> dict[str, Any]:
    state: dict[str, Any] = {"cpu": torch.get_rng_state()}
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_torch_rng(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["cpu"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def _plain(obj: Any) -> Any:
    """Tensors back to ints/arrays (a checkpoint stores NumPy arrays as tensors)."""
    if isinstance(obj, torch.Tensor):
        return obj.item() if obj.ndim == 0 else obj.numpy()
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    return obj
