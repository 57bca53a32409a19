"""Atomic checkpoints that load with ``torch.load(..., weights_only=True)``.

A checkpoint is a nested dict of tensors, numbers, strings, lists, tuples and dicts; NumPy
arrays are stored as tensors (and read back with ``np.asarray``), so no pickled objects are
needed. ``save_checkpoint`` writes to a temporary file in the same folder, fsyncs it, keeps the
previous checkpoint as ``<name>.prev<suffix>``, then renames the new file into place: a crash at
any moment leaves the last good checkpoint intact.
"""

from __future__ import annotations

import contextlib
import errno
import io
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch

from rewdecomp.errors import CheckpointError, WriteError

__all__ = [
    "CheckpointError",
    "WriteError",
    "atomic_file",
    "load_checkpoint",
    "save_checkpoint",
    "to_storable",
]

FORMAT = "rewdecomp-checkpoint"
VERSION = 1


def to_storable(obj: Any) -> Any:
    """Replace NumPy arrays and scalars by tensors and Python numbers, recursively."""
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(obj)).clone()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, str):  # also str subclasses such as torch.__version__
        return str(obj)
    if isinstance(obj, dict):
        return {k: to_storable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(to_storable(v) for v in obj)
    return obj


def previous_path(path: Path) -> Path:
    return path.with_name(f"{path.stem}.prev{path.suffix}")


def save_checkpoint(state: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """Write ``state`` atomically to ``path``; the file it replaces becomes ``previous_path``.
    A failed write (a full disk, no permission) raises WriteError and leaves both as they
    were."""
    path = Path(path)
    payload = io.BytesIO()  # serialised first, so that a failed write is the OS's own error
    torch.save({"format": FORMAT, "version": VERSION, **to_storable(state)}, payload)
    with _reporting(path, "the previous checkpoint there is intact"):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            os.fchmod(fd, 0o644)
            with os.fdopen(fd, "wb") as f:
                f.write(payload.getbuffer())
                f.flush()
                os.fsync(f.fileno())
            if path.exists():  # keep it as the previous one; `path` itself never goes missing
                link = f"{tmp}.prev"
                os.link(path, link)
                os.replace(link, previous_path(path))
            os.replace(tmp, path)
            _fsync_dir(path.parent)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    return path


@contextlib.contextmanager
def _reporting(path: Path, kept: str) -> Iterator[None]:
    """Turn an OSError while writing ``path`` into a WriteError that names it."""
    try:
        yield
    except OSError as exc:
        if isinstance(exc, WriteError):
            raise
        reason = exc.strerror or str(exc)
        if not path.parent.is_dir():
            reason = f"its folder {path.parent} no longer exists"
        elif exc.errno is not None:
            reason = f"{reason} [{errno.errorcode.get(exc.errno, exc.errno)}]"
        state = kept if path.exists() else "nothing was written there"
        failure = WriteError(f"could not write {path}: {reason}; {state}")
        failure.errno = exc.errno
        raise failure from exc


def load_checkpoint(
    path: str | os.PathLike[str], map_location: str | torch.device = "cpu"
) -> dict[str, Any]:
    """Load a checkpoint written by :func:`save_checkpoint` (``weights_only=True``)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    try:
        state = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:
        prev = previous_path(path)
        hint = f"; the previous checkpoint {prev} is kept" if prev.is_file() else ""
        lines = str(exc).splitlines() or [""]
        refused = [ln.strip() for ln in lines if "Unsupported global" in ln]
        if refused:
            raise CheckpointError(
                f"{path} holds objects that torch.load(weights_only=True) refuses to unpickle: "
                f"{refused[0][:300]}"
            ) from exc
        raise CheckpointError(
            f"checkpoint {path} is truncated or corrupt and cannot be read "
            f"({type(exc).__name__}: {lines[0][:200]}){hint}"
        ) from exc
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a rewdecomp checkpoint")
    if state.get("version") != VERSION:
        raise CheckpointError(
            f"{path} has checkpoint format version {state.get('version')}, this rewdecomp reads "
            f"version {VERSION}"
        )
    return state


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` with the same suffix (so that writers that pick a
    format from it, such as matplotlib or Pillow, still do); on success it replaces ``path``, on
    an error it is removed and ``path`` is left as it was (an OSError becomes WriteError)."""
    path = Path(path)
    with _reporting(path, "the file there is left as it was"):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
        os.close(fd)
        os.chmod(tmp, 0o644)
        try:
            yield Path(tmp)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write a text file atomically (temporary file in the same folder, then rename); a failed
    write raises WriteError and leaves the file there as it was."""
    path = Path(path)
    with _reporting(path, "the file there is left as it was"):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            os.fchmod(fd, 0o644)
            with os.fdopen(fd, "w") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
