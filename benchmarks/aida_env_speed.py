"""Env steps per second of rewdecomp/AidaWalk-v0 with random actions (one core).

python benchmarks/aida_env_speed.py --steps 5000
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym

import rewdecomp  # noqa: F401  (registers the env)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--control-hz", type=int, default=25)
    args = parser.parse_args()
    env = gym.make("rewdecomp/AidaWalk-v0", control_hz=args.control_hz)
    env.reset(seed=0)
    env.action_space.seed(0)
    t0 = time.perf_counter()
    for _ in range(args.steps):
        *_, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    dt = time.perf_counter() - t0
    sub = env.unwrapped.substeps
    print(
        f"AidaWalk-v0, {args.control_hz} Hz control ({sub} physics steps each): "
        f"{args.steps / dt:.0f} control steps/s, {args.steps * sub / dt:.0f} physics steps/s"
    )


if __name__ == "__main__":
    main()
