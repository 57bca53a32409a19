"""The ``rewdecomp`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def _demo(args: argparse.Namespace) -> int:
    from rewdecomp.demo import run_demo

    run_demo(
        env_id=args.env,
        episodes=args.episodes,
        num_envs=args.num_envs,
        period=args.period,
        seed=args.seed,
        sigma=args.sigma,
    )
    return 0


def _envs(args: argparse.Namespace) -> int:
    import rewdecomp

    for env_id in rewdecomp.bundled_env_ids():
        env = rewdecomp.make(env_id)
        print(f"{env_id}\n{env.decomposition.describe()}\n")
        env.close()
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rewdecomp", description="Reinforcement learning with decomposed rewards."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser(
        "demo",
        help="run a random policy on a bundled env; print per-component returns and weights m_k",
    )
    demo.add_argument("--env", default="Hopper-v5", help="a bundled env id (see `rewdecomp envs`)")
    demo.add_argument("--episodes", type=int, default=60, help="episodes to run")
    demo.add_argument("--num-envs", type=int, default=4, help="envs in the vector env")
    demo.add_argument("--period", type=int, default=20, help="T: episodes between weight updates")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument(
        "--sigma", choices=("std", "variance"), default="std", help="reading of sigma in m_k"
    )
    demo.set_defaults(func=_demo)

    envs = sub.add_parser("envs", help="list the bundled decompositions")
    envs.set_defaults(func=_envs)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except Exception as exc:  # a clear one-line error on the terminal, not a traceback
        from rewdecomp.decomposition import DecompositionError

        if isinstance(exc, DecompositionError):
            print(f"rewdecomp: error: {exc}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
