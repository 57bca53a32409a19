"""Algorithms on the rewdecomp core. Each is a preset of one shared implementation."""

from __future__ import annotations

from rewdecomp.algos.config import BaseConfig, ConfigError
from rewdecomp.algos.off_policy import DDPG, HDPG, MHDDPG, OffPolicyAgent, OffPolicyConfig

ALGORITHMS = {cls.algo: cls for cls in (DDPG, MHDDPG, HDPG)}

__all__ = [
    "ALGORITHMS",
    "DDPG",
    "HDPG",
    "MHDDPG",
    "BaseConfig",
    "ConfigError",
    "OffPolicyAgent",
    "OffPolicyConfig",
]
