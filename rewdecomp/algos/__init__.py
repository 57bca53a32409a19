"""Algorithms on the rewdecomp core. Each is a preset of one shared implementation."""

from __future__ import annotations

from rewdecomp.algos.off_policy import DDPG, HDPG, MHDDPG, OffPolicyAgent, OffPolicyConfig
from rewdecomp.algos.on_policy import HDPPO, MHPPO, PPO, OnPolicyAgent, OnPolicyConfig
from rewdecomp.training.config import BaseConfig, ConfigError

ALGORITHMS = {cls.algo: cls for cls in (DDPG, MHDDPG, HDPG, PPO, MHPPO, HDPPO)}

__all__ = [
    "ALGORITHMS",
    "DDPG",
    "HDPG",
    "HDPPO",
    "MHDDPG",
    "MHPPO",
    "PPO",
    "BaseConfig",
    "ConfigError",
    "OffPolicyAgent",
    "OffPolicyConfig",
    "OnPolicyAgent",
    "OnPolicyConfig",
]
