"""Env steps per second of rewdecomp's DDPG and HDPG against Stable-Baselines3's DDPG.

Identical settings (tianshou's MuJoCo DDPG: actor and critic [256, 256] ReLU, Adam lr 1e-3,
batch 256, buffer 1e6, gamma 0.99, tau 0.005, Gaussian noise 0.1, one gradient step per env
step) on Hopper-v5, run side by side in one process, in rounds of alternating order, and printed
as ratios. Each measurement: ``--warmup`` steps (random actions, then a few updates), then
``--steps`` timed training steps. Evaluation, logging and checkpoints are off for all.

    pip install -e ".[bench]"
    python benchmarks/offpolicy_throughput.py --threads 1 --steps 3000 --rounds 3
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
from rounds import run_rounds


def ours(algo: str, warmup: int, steps: int, seed: int) -> float:
    from rewdecomp.algos import DDPG, HDPG, OffPolicyConfig

    cls = {"ddpg": DDPG, "hdpg": HDPG}[algo]
    cfg = OffPolicyConfig(start_steps=warmup, eval_every=0, eval_episodes=0, checkpoint_every=0)
    agent = cls("Hopper-v5", cfg, seed=seed)
    agent.learn(warmup + 100, progress=False)
    t0 = time.perf_counter()
    agent.learn(warmup + 100 + steps, progress=False)
    return steps / (time.perf_counter() - t0)


def sb3(warmup: int, steps: int, seed: int) -> float:
    from stable_baselines3 import DDPG
    from stable_baselines3.common.noise import NormalActionNoise

    env = gym.make("Hopper-v5")
    model = DDPG(
        "MlpPolicy",
        env,
        learning_rate=1e-3,
        buffer_size=1_000_000,
        learning_starts=warmup,
        batch_size=256,
        tau=0.005,
        gamma=0.99,
        train_freq=1,
        gradient_steps=1,
        action_noise=NormalActionNoise(np.zeros(3), 0.1 * np.ones(3)),
        policy_kwargs={"net_arch": [256, 256]},
        seed=seed,
        device="cpu",
    )
    model.learn(warmup + 100)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="timed training steps per run")
    parser.add_argument("--warmup", type=int, default=1000, help="random steps before updates")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads for all")
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    runs = {
        "sb3_ddpg": lambda s: sb3(args.warmup, args.steps, s),
        "ddpg": lambda s: ours("ddpg", args.warmup, args.steps, s),
        "hdpg": lambda s: ours("hdpg", args.warmup, args.steps, s),
    }
    ratios = [("ddpg", "sb3_ddpg"), ("hdpg", "sb3_ddpg"), ("hdpg", "ddpg")]
    run_rounds(runs, args.rounds, ratios, args.threads, args.json)


if __name__ == "__main__":
    main()
