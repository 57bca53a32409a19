"""One process per run folder: a claim held with an advisory lock on ``RUN_LOCK``.

The operating system drops the lock when its process ends, however it ends, so a claim left by
a killed process is taken over by the next one; a live holder is refused with its pid, host
and command line. Within one process a folder may be claimed again (nested claims count).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path

from rewdecomp.errors import RunFolderInUseError, WriteError

__all__ = ["RUN_LOCK", "RunFolderInUseError", "claim", "holder", "release"]

RUN_LOCK = ".rewdecomp.lock"

_held: dict[Path, list] = {}  # folder -> [fd, count]


def _key(folder: str | os.PathLike[str]) -> Path:
    return Path(folder).resolve()


def holder(folder: str | os.PathLike[str]) -> dict | None:
    """What the lock file of ``folder`` says about the process holding it, if one does."""
    path = Path(folder) / RUN_LOCK
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                return json.loads(os.read(fd, 65536) or b"{}")
            except ValueError:
                return {}
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def _describe(info: dict) -> str:
    since = info.get("since")
    when = time.strftime(" since %Y-%m-%d %H:%M:%S", time.localtime(since)) if since else ""
    command = f" ({info['command'][:160]})" if info.get("command") else ""
    return f"process {info.get('pid', '?')} on {info.get('host', '?')}{command}{when}"


def claim(folder: str | os.PathLike[str]) -> None:
    """Claim ``folder`` for this process; RunFolderInUseError if a live process holds it."""
    key = _key(folder)
    if key in _held:
        _held[key][1] += 1
        return
    path = key / RUN_LOCK
    while True:
        try:
            key.mkdir(parents=True, exist_ok=True)
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            failure = WriteError(f"could not write {path}: {exc.strerror or exc}")
            failure.errno = exc.errno
            raise failure from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            info = holder(key)
            if info is None:  # released in between: try again
                continue
            raise RunFolderInUseError(
                f"{folder} is in use by {_describe(info)}: one process trains in a run folder "
                "at a time; wait for it, stop it, or choose another folder"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:  # else the holder removed the file as we opened it: take the new one
            break
        os.close(fd)
    info = {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "command": " ".join(sys.argv),
        "since": time.time(),
    }
    os.ftruncate(fd, 0)
    os.pwrite(fd, json.dumps(info).encode(), 0)
    _held[key] = [fd, 1]


def release(folder: str | os.PathLike[str]) -> None:
    """Undo one :func:`claim`; the last one removes the lock file and drops the lock."""
    key = _key(folder)
    entry = _held.get(key)
    if entry is None:
        return
    entry[1] -= 1
    if entry[1] > 0:
        return
    del _held[key]
    fd = entry[0]
    with contextlib.suppress(OSError):
        (key / RUN_LOCK).unlink(missing_ok=True)
    os.close(fd)
