"""Building rewdecomp's small C++ extensions on first use, with a Python fallback.

Each extension (the DDPG family's update, rewdecomp/algos/native.py; AIDA's physics loop,
rewdecomp/envs/native_physics.py) is compiled by ``torch.utils.cpp_extension`` the first time
it is needed and cached under ``TORCH_EXTENSIONS_DIR`` (by default
``~/.cache/torch_extensions``), so later processes load it at once. Where a build fails (no C++
compiler, no ninja) a warning names the reason once and the caller keeps its Python path, which
computes the same numbers. ``REWDECOMP_NATIVE=0`` skips every extension.
"""

from __future__ import annotations

import os
import threading
import warnings
from collections.abc import Callable
from types import ModuleType
from typing import Any

_lock = threading.Lock()
_modules: dict[str, ModuleType | None] = {}
_failures: dict[str, str] = {}


def enabled() -> bool:
    """Whether native extensions may be used (``REWDECOMP_NATIVE`` is not 0)."""
    return os.environ.get("REWDECOMP_NATIVE", "1").strip().lower() not in ("0", "false", "no")


def build(
    name: str, what: str, fallback: str, options: Callable[[], dict[str, Any]]
) -> ModuleType | None:
    """Extension ``name``, built on the first call with ``torch.utils.cpp_extension.load(name=
    name, **options())``; None where it cannot be built or :func:`enabled` is false. ``what``
    and ``fallback`` word the warning ("the native {what} could not be built (...);
    {fallback}"). Called once per env step, so a known answer is returned without the lock."""
    if not enabled():
        return None
    if name in _modules:
        return _modules[name]
    with _lock:
        if name in _modules:
            return _modules[name]
        try:
            from torch.utils.cpp_extension import load

            _modules[name] = load(name=name, verbose=False, **options())
        except Exception as err:  # a missing compiler or ninja, a failed build
            _modules[name] = None
            _failures[name] = f"{type(err).__name__}: {err}".strip()
            warnings.warn(
                f"rewdecomp: the native {what} could not be built ({_failures[name]}); "
                f"{fallback} (set REWDECOMP_NATIVE=0 to skip the attempt)",
                RuntimeWarning,
                stacklevel=3,
            )
        return _modules[name]


def failure(name: str) -> str | None:
    """Why extension ``name`` could not be built, or None."""
    return _failures.get(name)


def forget(name: str) -> None:
    """Drop what is known about extension ``name`` (tests simulate failed builds with it)."""
    with _lock:
        _modules.pop(name, None)
        _failures.pop(name, None)
