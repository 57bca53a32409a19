"""Env steps per second of rewdecomp's PPO and HD-PPO against Stable-Baselines3's PPO.

Identical settings on Hopper-v5 (tianshou's MuJoCo PPO): 8 envs in a synchronous vector env,
2,048 steps per collect (256 per env), 10 epochs, minibatch 64, [64, 64] tanh actor and critic,
log-std -0.5, lr 3e-4, gamma 0.99, GAE lambda 0.95, clip 0.2, value coefficient 0.25, no
entropy bonus, grad-norm clip 0.5, observation and return normalisation (VecNormalize for
SB3), no advantage normalisation. Differences that remain: rewdecomp recomputes advantages
before each epoch (tianshou's setting), SB3 computes them once. Run side by side in one process,
in rounds of alternating order; evaluation and checkpoints off.

    pip install -e ".[bench]"
    python benchmarks/onpolicy_throughput.py --threads 1 --steps 16384 --rounds 3
"""

from __future__ import annotations

import argparse
import time

import torch
from rounds import run_rounds


def ours(algo: str, steps: int, seed: int) -> float:
    from rewdecomp.algos import HDPPO, PPO, OnPolicyConfig

    cls = {"ppo": PPO, "hdppo": HDPPO}[algo]
    cfg = OnPolicyConfig(eval_every=0, eval_episodes=0, checkpoint_every=0)
    agent = cls("Hopper-v5", cfg, seed=seed)
    agent.learn(2048, progress=False)
    t0 = time.perf_counter()
    agent.learn(2048 + steps, progress=False)
    return steps / (time.perf_counter() - t0)


def sb3(steps: int, seed: int) -> float:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    from rewdecomp.studies.mujoco_table.sb3_logging import without_log_folder

    env = VecNormalize(make_vec_env("Hopper-v5", n_envs=8, seed=seed), gamma=0.99)
    model = PPO(
        "MlpPolicy",
        env,
        learning_rate=3e-4,
        n_steps=256,
        batch_size=64,
        n_epochs=10,
        gamma=0.99,
        gae_lambda=0.95,
        clip_range=0.2,
        normalize_advantage=False,
        ent_coef=0.0,
        vf_coef=0.25,
        max_grad_norm=0.5,
        policy_kwargs={
            "net_arch": {"pi": [64, 64], "vf": [64, 64]},
            "activation_fn": torch.nn.Tanh,
            "log_std_init": -0.5,
        },
        seed=seed,
        device="cpu",
    )
    without_log_folder(model).learn(2048)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=16384, help="timed env steps per run")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    runs = {
        "sb3_ppo": lambda s: sb3(args.steps, s),
        "ppo": lambda s: ours("ppo", args.steps, s),
        "hdppo": lambda s: ours("hdppo", args.steps, s),
    }
    ratios = [("ppo", "sb3_ppo"), ("hdppo", "sb3_ppo"), ("hdppo", "ppo")]
    run_rounds(runs, args.rounds, ratios, args.threads, args.json)


if __name__ == "__main__":
    main()
