"""HDPG training throughput on AIDA (the aida-walk preset): the original physics loop vs today's.

    python benchmarks/aida_train_speed.py --steps 3000 --rounds 3 --json FILE

Both variants train HDPG with the paper's networks on ``rewdecomp/AidaWalk-v1`` settings (CoM
randomisation, 10 s episodes, action scale 0.7), from the same seed, after ``--warmup`` random
steps, in alternating rounds in this one process. ``loop`` steps the env with
``StepByStepAidaWalkEnv`` (one minimum-jerk evaluation per physics step, the original code),
``vectorised`` with ``AidaWalkEnv`` stepping its physics from Python (a control period's
controls in one product; the same trajectories, tests/test_aida.py), ``native`` with
``AidaWalkEnv`` as it is by default (those 20 physics steps in one native call,
rewdecomp.envs.native_physics; the same trajectories, tests/test_aida_native.py). The env alone
is timed too.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from rounds import run_rounds

import rewdecomp
from rewdecomp.algos import HDPG
from rewdecomp.algos.off_policy import OffPolicyConfig
from rewdecomp.envs.aida import AidaWalkEnv, StepByStepAidaWalkEnv


class VectorisedAidaWalkEnv(AidaWalkEnv):
    """The vectorised controls with the physics steps from Python (before native_physics)."""

    native_physics = False


SETTINGS = {"com_offset": 0.015, "duration": 10.0, "action_scale": 0.7}
V1 = {**rewdecomp.AIDA_VARIANTS["rewdecomp/AidaWalk-v1"], **SETTINGS}


def factory(cls: type[AidaWalkEnv]):
    def make_env():
        return rewdecomp.RewardVector(env := cls(**V1), env.decomposition)

    make_env.__name__ = cls.__name__
    return make_env


def train_speed(cls: type[AidaWalkEnv], steps: int, warmup: int, seed: int) -> float:
    cfg = OffPolicyConfig.preset(
        "aida-walk", start_steps=warmup, eval_every=10**12, eval_episodes=0, checkpoint_every=0
    )
    agent = HDPG(factory(cls), cfg, seed=seed)
    agent.learn(warmup, progress=False)
    t0 = time.perf_counter()
    agent.learn(warmup + steps, progress=False)
    return steps / (time.perf_counter() - t0)


def env_speed(cls: type[AidaWalkEnv], steps: int, seed: int) -> float:
    env = cls(**V1)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    for _ in range(steps):
        *_, terminated, truncated, _ = env.step(rng.uniform(-0.2, 0.2, 10))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="training steps timed per round")
    parser.add_argument("--warmup", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    runs = {
        "env-loop": lambda r: env_speed(StepByStepAidaWalkEnv, args.steps, r),
        "env-vector": lambda r: env_speed(VectorisedAidaWalkEnv, args.steps, r),
        "env-native": lambda r: env_speed(AidaWalkEnv, args.steps, r),
        "train-loop": lambda r: train_speed(StepByStepAidaWalkEnv, args.steps, args.warmup, r),
        "train-vec": lambda r: train_speed(VectorisedAidaWalkEnv, args.steps, args.warmup, r),
        "train-native": lambda r: train_speed(AidaWalkEnv, args.steps, args.warmup, r),
    }
    run_rounds(
        runs,
        args.rounds,
        [
            ("env-vector", "env-loop"),
            ("env-native", "env-vector"),
            ("train-vec", "train-loop"),
            ("train-native", "train-vec"),
        ],
        args.threads,
        args.json,
        label="AIDA (v1, HDPG aida-walk preset)",
    )


if __name__ == "__main__":
    main()
