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


def kill_once_checkpointed(cmd: list[str], checkpoint: Path, min_steps: int, env: dict) -> int:
    """Start ``cmd``, SIGKILL it as soon as ``checkpoint`` holds at least ``min_steps`` steps,
    and return the step count of the checkpoint it left."""
    import signal
    import subprocess
    import time

    from rewdecomp.training.checkpoint import load_checkpoint

    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if (
            checkpoint.exists()
            and load_checkpoint(checkpoint)["counters"]["num_steps"] >= min_steps
        ):
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return load_checkpoint(checkpoint)["counters"]["num_steps"]


def train_cmd(
    algo: str, logdir: Path, steps: int, seed: int, overrides: list[str], resume: bool = False
) -> list[str]:
    """``python -m rewdecomp.cli train`` on Hopper-v5 with one torch thread and no progress bar."""
    import sys

    cmd = [
        sys.executable,
        "-m",
        "rewdecomp.cli",
        "train",
        "--algo",
        algo,
        "--env",
        "Hopper-v5",
        "--steps",
        str(steps),
        "--seed",
        str(seed),
        "--logdir",
        str(logdir),
        "--no-progress",
        "--threads",
        "1",
        "--set",
        *overrides,
    ]
    return [*cmd, "--resume"] if resume else cmd
