"""TensorBoard logging with tags named by reward component. See docs/logging.md."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rewdecomp.errors import WriteError


class Logger:
    """Writes scalars to TensorBoard event files under ``logdir`` (no-op when ``logdir`` is None).

    ``purge_step`` drops events at and after that step from an earlier, interrupted run, so a
    resumed run's curves continue cleanly.
    """

    def __init__(self, logdir: str | Path | None, purge_step: int | None = None) -> None:
        self.writer = None
        self.logdir = Path(logdir) if logdir is not None else None
        if logdir is not None:
            from torch.utils.tensorboard import SummaryWriter

            with self._reporting():
                self.writer = SummaryWriter(str(logdir), purge_step=purge_step)

    @contextlib.contextmanager
    def _reporting(self) -> Iterator[None]:
        """An OSError of the event writer (a full disk, a vanished folder) as a WriteError."""
        try:
            yield
        except OSError as exc:
            if isinstance(exc, WriteError):
                raise
            name = os.fsdecode(exc.filename) if exc.filename else f"{self.logdir}/events.out.*"
            reason = exc.strerror or str(exc)
            if self.logdir is not None and not self.logdir.is_dir():
                reason = f"the run folder {self.logdir} no longer exists"
            failure = WriteError(f"could not write the TensorBoard log {name}: {reason}")
            failure.errno = exc.errno
            self.writer = None  # broken: later calls do nothing
            raise failure from exc

    def scalar(self, tag: str, value: float, step: int) -> None:
        if self.writer is not None:
            with self._reporting():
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
            with self._reporting():
                self.writer.add_text(tag, text, step)

    def config(self, config: Mapping[str, Any]) -> None:
        self.text("config", "```\n" + json.dumps(config, indent=2, default=str) + "\n```")

    def flush(self) -> None:
        if self.writer is not None:
            with self._reporting():
                self.writer.flush()

    def close(self) -> None:
        """Close the event files; an error here is left to the write that meets it first (a
        run's close comes while another error may be on its way out)."""
        if self.writer is not None:
            writer, self.writer = self.writer, None
            with contextlib.suppress(OSError):
                writer.close()
