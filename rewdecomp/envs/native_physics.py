"""AIDA's physics loop as one native call (``native_physics.cpp``), built on first use.

:func:`load` compiles the extension against the MuJoCo library the ``mujoco`` package ships
(its headers and ``libmujoco.so``), through :mod:`rewdecomp.native_build`; where that fails the
env warns once and keeps its Python loop, which gives the same trajectory.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import Any

from rewdecomp import native_build

SOURCE = Path(__file__).with_name("native_physics.cpp")
NAME = "rewdecomp_native_physics"


def _options() -> dict[str, Any]:
    import mujoco

    root = Path(mujoco.__file__).resolve().parent
    libs = sorted(root.glob("libmujoco.so*")) or sorted(root.glob("libmujoco*.dylib"))
    if not libs or not (root / "include" / "mujoco" / "mujoco.h").exists():
        raise FileNotFoundError(f"no MuJoCo library and headers in {root}")
    return {
        "sources": [str(SOURCE)],
        "extra_cflags": ["-O2", "-ffp-contract=off"],
        "extra_include_paths": [str(root / "include")],
        "extra_ldflags": [f"-L{root}", f"-l:{libs[0].name}", f"-Wl,-rpath,{root}"],
    }


def load() -> ModuleType | None:
    """The compiled extension, or None where it cannot be built (see :func:`failure`) or
    ``REWDECOMP_NATIVE=0``."""
    return native_build.build(
        NAME,
        "AIDA physics loop",
        "the env steps MuJoCo from Python, the same trajectory a little slower",
        _options,
    )


def failure() -> str | None:
    """Why the extension could not be built, or None."""
    return native_build.failure(NAME)
