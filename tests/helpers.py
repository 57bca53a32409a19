"""Shared test helpers: small configs and the Pendulum decomposition of the example."""

from __future__ import annotations

import functools
import importlib.util
import os
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np

import rewdecomp
from rewdecomp import Component, Decomposition
from rewdecomp.algos import OffPolicyConfig, OnPolicyConfig

ROOT = Path(__file__).resolve().parents[1]


def load_example(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


PENDULUM = load_example("custom_env").PENDULUM
pendulum_env = functools.partial(rewdecomp.make, "Pendulum-v1", decomposition=PENDULUM)


#: examples/train_aida.py on a tiny budget (2 s episodes, 400 steps).
TINY_AIDA = [
    "--steps", "400", "--start-steps", "200", "--eval-every", "200", "--eval-episodes", "1",
    "--checkpoint-every", "200", "--walk-episodes", "2", "--action-scale", "0.5",
    "--duration", "2", "--no-progress",
]  # fmt: skip

#: Small PPO-family settings.
SMALL_PPO = {
    "num_envs": 4,
    "steps_per_collect": 256,
    "repeats": 2,
    "minibatch_size": 64,
    "eval_every": 512,
    "eval_episodes": 2,
    "checkpoint_every": 256,
    "actor_hidden": (32, 32),
    "critic_hidden": (32, 32),
    "weight_period": 3,
}

#: Small off-policy settings shared by the tests of every replay-buffer learner.
SMALL_OFF_POLICY = {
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


def small_config(**overrides) -> OffPolicyConfig:
    return OffPolicyConfig(**{**SMALL_OFF_POLICY, **overrides})


def small_ppo(**overrides) -> OnPolicyConfig:
    return OnPolicyConfig(**{**SMALL_PPO, **overrides})


def descendants(pid: int) -> list[int]:
    """The processes ``pid`` started, and theirs, from /proc (Linux)."""
    parents: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parents.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = [], [pid]
    while todo:
        children = parents.get(todo.pop(), [])
        out += children
        todo += children
    return out


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, dead but not yet reaped, does not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def kill_once_checkpointed(
    cmd: list[str],
    checkpoint: Path,
    min_steps: int,
    env: dict,
    children: list[int] | None = None,
) -> int:
    """Start ``cmd``, SIGKILL it as soon as ``checkpoint`` holds at least ``min_steps`` steps,
    and return the step count of the checkpoint it left. ``children`` receives the ids of the
    processes it had started, as they were just before the kill."""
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
    if children is not None:
        children += descendants(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return load_checkpoint(checkpoint)["counters"]["num_steps"]


def train_cmd(
    algo: str,
    logdir: Path,
    steps: int,
    seed: int,
    overrides: list[str],
    resume: bool = False,
    env_id: str = "Hopper-v5",
) -> list[str]:
    """``python -m rewdecomp.cli train`` on ``env_id`` with one torch thread and no progress
    bar."""
    import sys

    cmd = [
        sys.executable,
        "-m",
        "rewdecomp.cli",
        "train",
        "--algo",
        algo,
        "--env",
        env_id,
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


class OnePerStep(gym.Env):
    """Pays 1 per step forever (observation constant); a time limit truncates it. With
    ``as_termination`` the time limit is (wrongly) reported as a termination."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,))
    action_space = gym.spaces.Box(-1.0, 1.0, (1,))

    def __init__(self, limit: int = 20, as_termination: bool = False):
        self.limit, self.as_termination = limit, as_termination

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {"half": 0.5}

    def step(self, action):
        self.t += 1
        end = self.t >= self.limit
        terminated, truncated = (end, False) if self.as_termination else (False, end)
        return np.zeros(1, np.float32), 1.0, terminated, truncated, {"half": 0.5}


HALVES = Decomposition([Component("a", info_key="half"), Component("b", remainder=True)])


def one_per_step_env(as_termination: bool) -> rewdecomp.RewardVector:
    return rewdecomp.RewardVector(OnePerStep(as_termination=as_termination), HALVES)


def assert_same_next_rollout(agent, loaded) -> None:
    """A PPO-family agent and its reloaded checkpoint collect the same next rollout (both sample
    from torch's global generator, set to the same state for each)."""
    import torch

    rng = torch.get_rng_state()
    a = agent._collect()
    torch.set_rng_state(rng)
    b = loaded._collect()
    for key in ("rewards", "next_obs", "terminated"):
        assert torch.equal(a[key], b[key]), key


def require_native(load, failure, what: str) -> None:
    """Skip (with the reason) where the native extension cannot be built here: no C++ compiler
    or REWDECOMP_NATIVE=0, since the extension is optional; fail where a compiler is there and
    the build still failed, which is a bug."""
    import pytest

    from rewdecomp import native_build

    if not native_build.enabled():
        pytest.skip(f"{what}: REWDECOMP_NATIVE=0")
    compiler = os.environ.get("CXX", "c++")
    if shutil.which(compiler) is None:
        pytest.skip(f"{what}: no C++ compiler ({compiler}) on PATH; the extension is optional")
    if load() is None:
        pytest.fail(f"{what} did not build: {failure()}")
