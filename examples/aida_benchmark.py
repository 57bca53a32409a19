"""The paper's AIDA challenges for the controllers given: success rates with 95% intervals,
all trials as JSON, and plots like the paper's figures.

    python examples/aida_benchmark.py --controllers zmp stand --challenges push obstacle slope \
        --trials 100 --out results/aida
    python examples/aida_benchmark.py --controllers zmp examples/checkpoints/hdpg.pt --trials 20
"""

from __future__ import annotations

import argparse
import sys

from rewdecomp.control.challenges import run_challenges


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--controllers",
        nargs="+",
        default=["zmp"],
        help="zmp, stand, or checkpoint paths of trained policies",
    )
    parser.add_argument(
        "--challenges",
        nargs="+",
        default=["push", "obstacle", "slope"],
        choices=["push", "obstacle", "slope"],
    )
    parser.add_argument("--trials", type=int, default=100, help="trials per setting")
    parser.add_argument("--out", default="results/aida")
    parser.add_argument("--workers", type=int, help="worker processes (default: one per core)")
    args = parser.parse_args(argv)
    run_challenges(args.controllers, args.challenges, args.trials, args.out, args.workers)
    with open(f"{args.out}/summary.md") as f:
        print(f.read())
    return 0


if __name__ == "__main__":
    sys.exit(main())
