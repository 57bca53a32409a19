"""The one list of algorithms: name, class (as an import path, so that this layer imports
nothing above it), label for tables, family, and whether the paper's comparison table has it.
The command line, the experiment grid, the reports and ``Agent.load`` all read it."""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any, Literal

from rewdecomp.errors import ConfigError

Family = Literal["off_policy", "on_policy"]


@dataclasses.dataclass(frozen=True)
class AlgorithmInfo:
    name: str
    """What ``--algo`` and checkpoints call it."""
    entry_point: str
    """``"module:Class"`` of its :class:`~rewdecomp.training.agent.Agent` subclass."""
    label: str
    """How tables and plots name it."""
    family: Family
    in_table: bool = True
    """Part of the MuJoCo comparison grid by default."""


ALGORITHMS: dict[str, AlgorithmInfo] = {
    info.name: info
    for info in (
        AlgorithmInfo("ddpg", "rewdecomp.algos.ddpg:DDPG", "DDPG", "off_policy"),
        AlgorithmInfo("mhddpg", "rewdecomp.algos.ddpg:MHDDPG", "MHDDPG", "off_policy"),
        AlgorithmInfo("hdpg", "rewdecomp.algos.ddpg:HDPG", "HDPG", "off_policy"),
        AlgorithmInfo("ppo", "rewdecomp.algos.on_policy:PPO", "PPO", "on_policy"),
        AlgorithmInfo(
            "mhppo", "rewdecomp.algos.on_policy:MHPPO", "MH-PPO", "on_policy", in_table=False
        ),
        AlgorithmInfo("hdppo", "rewdecomp.algos.on_policy:HDPPO", "HD-PPO", "on_policy"),
        # Beyond the paper (docs/td3_sac.md): in an extended table with --algos.
        AlgorithmInfo("td3", "rewdecomp.algos.td3:TD3", "TD3", "off_policy", in_table=False),
        AlgorithmInfo("mhtd3", "rewdecomp.algos.td3:MHTD3", "MHTD3", "off_policy", in_table=False),
        AlgorithmInfo("hdtd3", "rewdecomp.algos.td3:HDTD3", "HDTD3", "off_policy", in_table=False),
        AlgorithmInfo("sac", "rewdecomp.algos.sac:SAC", "SAC", "off_policy", in_table=False),
        AlgorithmInfo("mhsac", "rewdecomp.algos.sac:MHSAC", "MHSAC", "off_policy", in_table=False),
        AlgorithmInfo("hdsac", "rewdecomp.algos.sac:HDSAC", "HDSAC", "off_policy", in_table=False),
    )
}


def register_algorithm(info: AlgorithmInfo, overwrite: bool = False) -> None:
    """Add an algorithm of your own (its class must set ``algo = info.name``)."""
    if info.name in ALGORITHMS and not overwrite:
        raise ConfigError(f"algorithm {info.name!r} is already registered; pass overwrite=True")
    ALGORITHMS[info.name] = info


def algorithm_info(name: str) -> AlgorithmInfo:
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise ConfigError(f"unknown algorithm {name!r}; known: {list(ALGORITHMS)}") from None


def algorithm_class(name: str) -> Any:
    """The agent class registered under ``name`` (ddpg, mhddpg, hdpg, ...), imported on use."""
    module, _, attr = algorithm_info(name).entry_point.partition(":")
    cls = getattr(importlib.import_module(module), attr)
    if getattr(cls, "algo", None) != name:
        raise ConfigError(f"{module}:{attr} does not declare algo = {name!r}")
    return cls


def algorithm_names(family: Family | None = None, table_only: bool = False) -> tuple[str, ...]:
    """Registered names in registration order, optionally of one family or only the table's."""
    return tuple(
        n
        for n, info in ALGORITHMS.items()
        if (family is None or info.family == family) and (info.in_table or not table_only)
    )


def label(name: str) -> str:
    """The table label of ``name``: "SB3 TD3" for examples/sb3_baseline.py's ``sb3-td3``, the
    name itself if it is not registered."""
    info = ALGORITHMS.get(name)
    if info is None and name.startswith("sb3-"):
        return "SB3 " + label(name[len("sb3-") :])
    return info.label if info else name
