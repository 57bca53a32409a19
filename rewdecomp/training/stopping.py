"""Stopping a run cleanly on SIGTERM or SIGINT, as cluster schedulers ask before they kill.

While :func:`stop_signals` is active (every ``learn`` loop enters it), the first SIGTERM or
SIGINT only records the signal: the loop finishes the step it is in, writes a checkpoint and
raises :class:`~rewdecomp.errors.TrainingStoppedError`. A second signal ends the process at once
(status 128 + signal); checkpoints are written atomically, so even that leaves the last one
intact. Outside the main thread (where Python cannot install handlers) nothing changes.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Iterator
from types import FrameType

__all__ = ["DUPLICATE_WINDOW_S", "clear_stop", "request_stop", "stop_requested", "stop_signals"]

SIGNALS = (signal.SIGTERM, signal.SIGINT)
#: A second signal within this many seconds of the first is taken as the same request, not
#: as "exit at once": a scheduler that signals every process of a job, and a parent that
#: passes its own signal on to its workers, deliver one request twice within milliseconds.
DUPLICATE_WINDOW_S = 1.0

_received: int | None = None
_received_at = 0.0
_depth = 0


def _handle(signum: int, frame: FrameType | None) -> None:
    global _received, _received_at
    now = time.monotonic()
    if _received is None:
        _received, _received_at = signum, now
    elif now - _received_at > DUPLICATE_WINDOW_S:
        os._exit(128 + signum)


def stop_requested() -> int | None:
    """The signal received since the outermost :func:`stop_signals` began, else None."""
    return _received


def request_stop(signum: int = signal.SIGTERM) -> None:
    """Ask the running loop to stop as if ``signum`` had arrived (for a controller thread)."""
    _handle(signum, None)


def clear_stop() -> None:
    global _received
    _received = None


@contextlib.contextmanager
def stop_signals() -> Iterator[None]:
    """Catch SIGTERM and SIGINT for the duration (nested uses share the outermost's handlers)."""
    global _depth
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    if _depth == 0:
        clear_stop()
        previous = {s: signal.signal(s, _handle) for s in SIGNALS}
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        for s, handler in previous.items():
            signal.signal(s, handler)
