"""The ``rewdecomp`` command line: demo, envs, train, eval."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

ALGOS = ("ddpg", "mhddpg", "hdpg", "ppo", "mhppo", "hdppo")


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


def _set_threads(n: int | None) -> None:
    if n:
        import torch

        torch.set_num_threads(n)


def build_config(args: argparse.Namespace):
    """The config of ``train``: preset, then the file, then ``--set`` overrides."""
    from rewdecomp.training.agent import algorithm_class

    cls = algorithm_class(args.algo)
    config = cls.Config.preset(args.preset)
    if args.config:
        config = config.with_file(args.config)
    return config.with_overrides(args.set or [])


def _train(args: argparse.Namespace) -> int:
    from rewdecomp.training.agent import CHECKPOINT_NAME, algorithm_class, resume_mismatch

    _set_threads(args.threads)
    cls = algorithm_class(args.algo)
    config = build_config(args)
    logdir = Path(args.logdir or f"runs/{args.algo}-{args.env}-s{args.seed}")
    ckpt = logdir / CHECKPOINT_NAME
    if ckpt.exists() and not args.resume:
        print(
            f"rewdecomp: error: {logdir} already holds a run ({ckpt}); pass --resume to continue "
            "it, or choose another --logdir",
            file=sys.stderr,
        )
        return 2
    if args.resume and ckpt.exists():
        agent = cls.load(ckpt, logdir=logdir, device=args.device)
        mismatch = resume_mismatch(agent, config, args.env, args.seed)
        if mismatch:
            print(f"rewdecomp: error: --resume with other {mismatch}", file=sys.stderr)
            return 2
        print(f"resuming {logdir} at step {agent.num_steps:,}", file=sys.stderr)
    else:
        agent = cls(args.env, config, seed=args.seed, logdir=logdir, device=args.device)
    agent.learn(args.steps, progress=not args.no_progress)
    m = agent.metrics()
    print(
        f"{args.algo} {args.env} seed {args.seed}: {agent.num_steps:,} steps, best average test "
        f"return {m['best_return']:.1f}, final {m['final_return']:.1f} ({logdir})"
    )
    return 0


def _eval(args: argparse.Namespace) -> int:
    if args.video:
        os.environ.setdefault("MUJOCO_GL", "egl")
    from rewdecomp.training.agent import Agent, build_env
    from rewdecomp.training.video import write_video

    _set_threads(args.threads)
    agent = Agent.load(args.checkpoint, device=args.device)
    seed = args.seed if args.seed is not None else agent.seed + 2_000_000
    result = agent.evaluate(episodes=args.episodes, seed=seed)
    names = agent.component_names
    report = {
        "checkpoint": str(args.checkpoint),
        "algo": agent.algo,
        "env": agent.env_id,
        "steps_trained": agent.num_steps,
        "episodes": args.episodes,
        "return_mean": result.mean,
        "return_std": result.std,
        "length_mean": float(result.lengths.mean()),
        "components": dict(zip(names, result.component_means().tolist())),
    }
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(
            f"{agent.algo} on {agent.env_id} ({agent.num_steps:,} training steps), "
            f"{args.episodes} deterministic episodes:"
        )
        print(
            f"  return      {result.mean:10.2f} +- {result.std:.2f}"
            f"   (length {report['length_mean']:.0f})"
        )
        for name, value in report["components"].items():
            print(f"  {name:<11} {value:10.2f}")
    if args.video:
        cfg = agent.config
        env = build_env(
            agent.env_id,
            {**cfg.env_kwargs, "render_mode": "rgb_array", "width": 480, "height": 360},
            cfg.frame_stack,
        )
        frames: list = []
        agent.evaluate(episodes=1, seed=seed, env=env, frame_hook=frames.append)
        fps = int(env.metadata.get("render_fps", 30))
        path = write_video(frames, args.video, fps=fps)
        print(f"  video: {path} ({len(frames)} frames)")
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

    train = sub.add_parser(
        "train", help="train an agent; logs, checkpoints and metrics in --logdir"
    )
    train.add_argument("--algo", choices=ALGOS, required=True)
    train.add_argument("--env", required=True, help="a bundled env id, e.g. Hopper-v5")
    train.add_argument("--steps", type=int, required=True, help="total env steps")
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--logdir", help="run folder (default runs/ALGO-ENV-sSEED)")
    train.add_argument("--preset", default="tianshou", help="settings preset: tianshou or aida")
    train.add_argument("--config", help="a JSON or TOML file of config keys")
    train.add_argument(
        "--set", nargs="*", metavar="KEY=VALUE", help="config overrides, e.g. --set batch_size=64"
    )
    train.add_argument("--device", default="cpu", help="cpu or cuda")
    train.add_argument("--threads", type=int, help="torch CPU threads (default: torch's choice)")
    train.add_argument("--resume", action="store_true", help="continue the run in --logdir")
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.set_defaults(func=_train)

    ev = sub.add_parser("eval", help="evaluate a checkpoint with deterministic actions")
    ev.add_argument("checkpoint")
    ev.add_argument("--episodes", type=int, default=10)
    ev.add_argument("--seed", type=int, help="seed of the first episode")
    ev.add_argument("--video", help="render one episode to this .gif or .mp4")
    ev.add_argument("--device", default="cpu")
    ev.add_argument("--threads", type=int)
    ev.add_argument("--json", action="store_true", help="print the results as JSON")
    ev.set_defaults(func=_eval)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from rewdecomp.decomposition import DecompositionError
    from rewdecomp.training.checkpoint import CheckpointError
    from rewdecomp.training.config import ConfigError

    try:
        return args.func(args)
    except (DecompositionError, ConfigError, CheckpointError) as exc:
        print(f"rewdecomp: error: {exc}", file=sys.stderr)
        return 2
    except FloatingPointError as exc:  # NonFiniteLossError
        print(f"rewdecomp: training stopped: {exc}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
