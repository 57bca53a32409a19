"""Shared test helpers: small configs and the Pendulum decomposition of the example."""

from __future__ import annotations

import functools
import importlib.util
from pathlib import Path

import rewdecomp
from rewdecomp.algos import OffPolicyConfig

ROOT = Path(__file__).resolve().parents[1]


def load_example(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


PENDULUM = load_example("custom_env").PENDULUM
pendulum_env = functools.partial(rewdecomp.make, "Pendulum-v1", decomposition=PENDULUM)


def small_config(**overrides) -> OffPolicyConfig:
    base = {
        "actor_hidden": (32, 32),
        "critic_shared_hidden": (32, 32),
        "batch_size": 32,
        "buffer_size": 5_000,
        "start_steps": 200,
        "eval_every": 500,
        "eval_episodes": 2,
        "checkpoint_every": 300,
        "log_every": 100,
        "weight_period": 3,
    }
    return OffPolicyConfig(**{**base, **overrides})
