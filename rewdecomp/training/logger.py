"""TensorBoard logging with tags named by reward component. See docs/logging.md."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np


class Logger:
    """Writes scalars to TensorBoard event files under ``logdir`` (no-op when ``logdir`` is None).

    ``purge_step`` drops events at and after that step from an earlier, interrupted run, so a
    resumed run's curves continue cleanly.
    """

    def __init__(self, logdir: str | Path | None, purge_step: int | None = None) -> None:
        self.writer = None
        if logdir is not None:
            from torch.utils.tensorboard import SummaryWriter

            self.writer = SummaryWriter(str(logdir), purge_step=purge_step)

    def scalar(self, tag: str, value: float, step: int) -> None:
        if self.writer is not None:
            self.writer.add_scalar(tag, float(value), step)

    def scalars(self, values: Mapping[str, float], step: int) -> None:
        for tag, value in values.items():
            self.scalar(tag, value, step)

    def per_component(
        self, prefix: str, names: Sequence[str], values: np.ndarray, step: int
    ) -> None:
        """``prefix/name`` for each component."""
        for name, value in zip(names, np.asarray(values).reshape(-1)):
            self.scalar(f"{prefix}/{name}", value, step)

    def text(self, tag: str, text: str, step: int = 0) -> None:
        if self.writer is not None:
            self.writer.add_text(tag, text, step)

    def config(self, config: Mapping[str, Any]) -> None:
        self.text("config", "```\n" + json.dumps(config, indent=2, default=str) + "\n```")

    def flush(self) -> None:
        if self.writer is not None:
            self.writer.flush()

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None
