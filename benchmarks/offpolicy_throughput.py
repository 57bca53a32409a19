"""Env steps per second of rewdecomp's off-policy learners against Stable-Baselines3's.

``--family ddpg``: our DDPG and HDPG against SB3's DDPG; ``--family td3``: TD3 and HDTD3
against SB3's TD3; ``--family sac``: SAC and HDSAC against SB3's SAC. Identical settings on
Hopper-v5 (actor and critic [256, 256] ReLU, batch 256, buffer 1e6, gamma 0.99, tau 0.005, one
gradient step per env step; DDPG lr 1e-3 and Gaussian noise 0.1; TD3 lr 3e-4, noise 0.1,
policy delay 2, target noise 0.2 clipped at 0.5; SAC lr 3e-4 for actor, critics and
temperature, automatic temperature from 0.2, target entropy -dim(A)), run side by side in one
process, in rounds of alternating order, and printed as ratios. Each measurement: ``--warmup``
steps (random actions, then a few updates), then ``--steps`` timed training steps. Evaluation,
logging and checkpoints are off for all.

    pip install -e ".[bench]"
    python benchmarks/offpolicy_throughput.py --family sac --threads 1 --steps 2000 --rounds 3
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from rounds import run_rounds

#: Our settings per family, matching SB3's below.
OURS: dict[str, dict[str, Any]] = {
    "ddpg": {},
    "td3": {"actor_lr": 3e-4, "critic_lr": 3e-4},
    "sac": {"actor_lr": 3e-4, "critic_lr": 3e-4, "alpha_lr": 3e-4, "alpha": 0.2},
}
PAIRS = {"ddpg": ("ddpg", "hdpg"), "td3": ("td3", "hdtd3"), "sac": ("sac", "hdsac")}


def ours(algo: str, family: str, warmup: int, steps: int, seed: int) -> float:
    from rewdecomp.training.registry import algorithm_class

    cls = algorithm_class(algo)
    cfg = cls.Config(
        start_steps=warmup, eval_every=0, eval_episodes=0, checkpoint_every=0, **OURS[family]
    )
    agent = cls("Hopper-v5", cfg, seed=seed)
    agent.learn(warmup + 100, progress=False)
    t0 = time.perf_counter()
    agent.learn(warmup + 100 + steps, progress=False)
    return steps / (time.perf_counter() - t0)


def sb3(family: str, warmup: int, steps: int, seed: int) -> float:
    from stable_baselines3 import DDPG, SAC, TD3
    from stable_baselines3.common.noise import NormalActionNoise

    from rewdecomp.studies.mujoco_table.sb3_logging import without_log_folder

    env = gym.make("Hopper-v5")
    common = {
        "buffer_size": 1_000_000,
        "learning_starts": warmup,
        "batch_size": 256,
        "tau": 0.005,
        "gamma": 0.99,
        "train_freq": 1,
        "gradient_steps": 1,
        "policy_kwargs": {"net_arch": [256, 256]},
        "seed": seed,
        "device": "cpu",
    }
    noise = NormalActionNoise(np.zeros(3), 0.1 * np.ones(3))
    if family == "ddpg":
        model = DDPG("MlpPolicy", env, learning_rate=1e-3, action_noise=noise, **common)
    elif family == "td3":
        model = TD3(
            "MlpPolicy",
            env,
            learning_rate=3e-4,
            action_noise=noise,
            policy_delay=2,
            target_policy_noise=0.2,
            target_noise_clip=0.5,
            **common,
        )
    else:
        model = SAC("MlpPolicy", env, learning_rate=3e-4, ent_coef="auto_0.2", **common)
    without_log_folder(model).learn(warmup + 100)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=sorted(PAIRS), default="ddpg")
    parser.add_argument("--steps", type=int, default=3000, help="timed training steps per run")
    parser.add_argument("--warmup", type=int, default=1000, help="random steps before updates")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads for all")
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    fam = args.family
    single, heads = PAIRS[fam]
    peer = f"sb3_{fam}"
    runs = {
        peer: lambda s: sb3(fam, args.warmup, args.steps, s),
        single: lambda s: ours(single, fam, args.warmup, args.steps, s),
        heads: lambda s: ours(heads, fam, args.warmup, args.steps, s),
    }
    ratios = [(single, peer), (heads, peer), (heads, single)]
    run_rounds(runs, args.rounds, ratios, args.threads, args.json)


if __name__ == "__main__":
    main()
