"""Building rewdecomp's small C++ extensions on first use, with a Python fallback.

Each extension (the DDPG family's update, rewdecomp/algos/native.py; AIDA's physics loop,
rewdecomp/envs/native_physics.py) is compiled by ``torch.utils.cpp_extension`` the first time
it is needed and cached under ``TORCH_EXTENSIONS_DIR`` (by default
``~/.cache/torch_extensions``), so later processes load it at once. The cache name carries a
digest of the sources and flags, and the build compiles a copy of the sources kept in the cached
folder, so checkouts with other sources never rebuild each other's and checkouts with the same
sources share one build; a line on stderr says when a build starts (about a minute). Builds are
serialised by a lock the operating system drops when its process dies, so a build killed midway
cannot leave later processes waiting on torch's own lock file. Where a build fails (no C++
compiler, no ninja) a warning names the reason once and the caller keeps its Python path, which
computes the same numbers. ``REWDECOMP_NATIVE=0`` skips every extension.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import sys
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
            _modules[name] = _load(name, what, options())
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


def cache_name(name: str, opts: dict[str, Any]) -> str:
    """``name`` and a digest of the sources' contents and the build options."""
    digest = hashlib.sha256(
        repr(sorted((k, v) for k, v in opts.items() if k != "sources")).encode()
    )
    for source in opts.get("sources", ()):
        with open(source, "rb") as f:
            digest.update(f.read())
    return f"{name}_{digest.hexdigest()[:12]}"


def _load(name: str, what: str, opts: dict[str, Any]) -> ModuleType:
    from torch.utils import cpp_extension

    cached = cache_name(name, opts)
    folder = cpp_extension._get_build_directory(cached, verbose=False)
    with open(os.path.join(folder, "build.flock"), "w") as guard:
        fcntl.flock(guard, fcntl.LOCK_EX)  # another process builds it: wait for that one
        stale = os.path.join(folder, "lock")  # torch's baton; nobody else builds now
        if os.path.exists(stale):
            os.unlink(stale)
        if not os.path.exists(os.path.join(folder, f"{cached}.so")) and not os.environ.get(
            "REWDECOMP_QUIET"
        ):
            print(
                f"rewdecomp: building the native {what} (once, about a minute; cached in {folder})",
                file=sys.stderr,
                flush=True,
            )
        sources = [_stable_copy(src, folder) for src in opts.get("sources", ())]
        return cpp_extension.load(name=cached, verbose=False, **{**opts, "sources": sources})


def _stable_copy(source: str, folder: str) -> str:
    """``source`` copied into the build folder (atomically, where not there yet), so that the
    build's command lines name the same file whichever checkout asks: ninja rebuilds whenever
    a command line changes, so two checkouts compiling their own paths into one cached folder
    would rebuild it for each other."""
    import filecmp
    import shutil

    from rewdecomp.training.checkpoint import atomic_file

    target = os.path.join(folder, "src", os.path.basename(source))
    if not (os.path.exists(target) and filecmp.cmp(source, target, shallow=False)):
        with atomic_file(target) as partial:
            shutil.copyfile(source, partial)
    return target


def failure(name: str) -> str | None:
    """Why extension ``name`` could not be built, or None."""
    return _failures.get(name)


def forget(name: str) -> None:
    """Drop what is known about extension ``name`` (tests simulate failed builds with it)."""
    with _lock:
        _modules.pop(name, None)
        _failures.pop(name, None)
