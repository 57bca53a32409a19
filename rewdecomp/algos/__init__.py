"""Algorithms on the rewdecomp core. Each is a preset of one shared implementation."""

from __future__ import annotations

from rewdecomp.algos.ddpg import DDPG, HDPG, MHDDPG
from rewdecomp.algos.off_policy import OffPolicyAgent, OffPolicyConfig, ReplayConfig
from rewdecomp.algos.on_policy import HDPPO, MHPPO, PPO, OnPolicyAgent, OnPolicyConfig
from rewdecomp.algos.sac import HDSAC, MHSAC, SAC, SACConfig
from rewdecomp.algos.td3 import HDTD3, MHTD3, TD3, TD3Config
from rewdecomp.training.config import BaseConfig, ConfigError
from rewdecomp.training.registry import algorithm_class, algorithm_names

#: name -> class of every registered algorithm (rewdecomp.training.registry is the list).
ALGORITHMS = {name: algorithm_class(name) for name in algorithm_names()}

__all__ = [
    "ALGORITHMS",
    "DDPG",
    "HDPG",
    "HDPPO",
    "HDSAC",
    "HDTD3",
    "MHDDPG",
    "MHPPO",
    "MHSAC",
    "MHTD3",
    "PPO",
    "SAC",
    "TD3",
    "BaseConfig",
    "ConfigError",
    "OffPolicyAgent",
    "OffPolicyConfig",
    "OnPolicyAgent",
    "OnPolicyConfig",
    "ReplayConfig",
    "SACConfig",
    "TD3Config",
]
