"""Python function calls per env step of one replay learner's training loop on Hopper-v5: a
count, not a time, so it is exact on a shared machine. Run it with ``PYTHONPATH`` set to each of
two source trees to see what a change adds to the loop:

    PYTHONPATH=/tmp/before python benchmarks/call_count.py --algo hdpg
    python benchmarks/call_count.py --algo hdpg

The first ``--start`` steps are random actions and the first updates bind the native update;
the count covers the ``--steps`` after them (env steps, replay, gradient updates).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats

import rewdecomp
from rewdecomp.training.registry import algorithm_class


def calls_per_step(algo: str, start: int, steps: int, seed: int = 0) -> float:
    """Function calls (cProfile's count) per env step of ``algo``'s loop after ``start`` + 50
    warm-up steps, over ``steps`` steps."""
    cls = algorithm_class(algo)
    cfg = cls.Config(
        start_steps=start, batch_size=64, eval_every=10**9, log_every=10**9,
        checkpoint_every=10**9,
    )  # fmt: skip
    agent = cls("Hopper-v5", cfg, seed=seed)
    agent.learn(start + 50, progress=False, finalize=False)
    profile = cProfile.Profile()
    profile.enable()
    agent.learn(start + 50 + steps, progress=False, finalize=False)
    profile.disable()
    return pstats.Stats(profile).total_calls / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algo", default="hdpg")
    parser.add_argument("--start", type=int, default=100, help="random steps before updates")
    parser.add_argument("--steps", type=int, default=200, help="counted steps")
    args = parser.parse_args()
    n = calls_per_step(args.algo, args.start, args.steps)
    print(f"{args.algo} ({rewdecomp.__file__}): {n:.3f} Python calls per env step")


if __name__ == "__main__":
    main()
