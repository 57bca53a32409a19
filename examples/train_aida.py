"""Train HDPG (or any of rewdecomp's learners) to walk the AIDA biped, with the paper's settings.

    python examples/train_aida.py --algo hdpg --steps 1000000 --out runs/aida-hdpg
    python examples/train_aida.py --algo hdpg --steps 2000000 --out runs/aida-hdpg   # continues

The paper's preset (``--preset aida``: actor 69-128-256-10, critic with 128-unit state and action
branches and a 256-unit shared layer, lr 1e-5/1e-4, batch 64, OU noise, weights updated every
T = 20 episodes, 3 stacked frames) on ``rewdecomp/AidaWalk-v0`` with pelvis centre-of-mass
randomisation. Rerunning with the same ``--out`` resumes from its checkpoint (also after a kill).
At the end it writes, under ``--out``: ``components.png`` (the six per-component training
curves), ``rise.json`` (the episode at which each component's return rose:
``rewdecomp.training.curves.component_rise``), ``curves.json`` (their moving averages, for
``python -m rewdecomp.studies.aida.training_report --compare``), ``walk.json`` (distance walked in
10 s over seeded episodes) and ``policy.pt`` (a small checkpoint without the replay buffer, for
``aida_benchmark.py`` and ``rewdecomp eval``).

``--demos N`` (beyond the paper) starts a fresh run from the ZMP walker instead of random actions:
N steps of its (noisy) walking go into the replay buffer, the actor is behaviour-cloned on them
and the critic pretrained on them before HDPG's own updates begin (``demos.json`` records it);
``--set bc_weight=W`` keeps a behaviour-cloning term in the actor loss during training.
``--train-pushes benchmark`` (beyond the paper) pushes the pelvis at random in every training
episode (rewdecomp.envs.push_training.RandomPushes; the ZMP walker still demonstrates unpushed).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import torch

from rewdecomp.algos.ddpg import DDPGAgent
from rewdecomp.algos.off_policy import ReplayConfig, continued_run
from rewdecomp.algos.on_policy import OnPolicyAgent, OnPolicyConfig
from rewdecomp.control.zmp import WALKERS
from rewdecomp.envs.aida_model import BENCHMARK_SOLE_SCALE
from rewdecomp.envs.push_training import random_pushes_setting
from rewdecomp.errors import CheckpointError, TrainingStoppedError, WriteError, report_stop
from rewdecomp.studies.aida.challenges import Trial, run_trial
from rewdecomp.training.agent import CHECKPOINT_NAME, algorithm_class, resume_mismatch
from rewdecomp.training.checkpoint import atomic_file, write_text_atomic
from rewdecomp.training.config import ConfigError, parse_items
from rewdecomp.training.curves import (
    component_curve_tags,
    component_rise,
    critic_summary,
    curve_summary,
    plot_component_curves,
    read_scalars,
    weight_summary,
)
from rewdecomp.training.loading import adopt_free_settings

ALGOS = (
    *("ddpg", "mhddpg", "hdpg"),
    *("td3", "mhtd3", "hdtd3"),
    *("sac", "mhsac", "hdsac"),
    *("ppo", "mhppo", "hdppo"),
)
ENV_IDS = (
    "rewdecomp/AidaWalk-v2",
    "rewdecomp/AidaWalk-v3",
    "rewdecomp/AidaWalk-v1",
    "rewdecomp/AidaWalk-v0",
)
#: The preset each id is trained with unless --preset says otherwise.
DEFAULT_PRESET = {
    "rewdecomp/AidaWalk-v2": "aida-walk",
    "rewdecomp/AidaWalk-v3": "aida-walk",
    "rewdecomp/AidaWalk-v1": "aida-walk",
    "rewdecomp/AidaWalk-v0": "aida",
}


def build_config(args: argparse.Namespace) -> ReplayConfig | OnPolicyConfig:
    """The algorithm's config: the preset, the AIDA env settings, then ``--set`` overrides."""
    env_kwargs = {"com_offset": args.com_offset, "duration": args.duration}
    if args.step_vmax is not None:
        env_kwargs["step_vmax"] = args.step_vmax
    if args.action_scale > 0:
        env_kwargs["action_scale"] = args.action_scale
    env_kwargs["sole_scale"] = [args.sole_length, args.sole_width]
    if args.loop_faults:
        env_kwargs["loop_faults"] = _loop_faults(args.loop_faults)
    if args.train_pushes:
        env_kwargs["random_pushes"] = random_pushes_setting(args.train_pushes, "--train-pushes")
    cls = algorithm_class(args.algo)
    schedule = {
        "eval_every": args.eval_every,
        "eval_episodes": args.eval_episodes,
        "checkpoint_every": args.checkpoint_every,
    }
    on_policy = issubclass(cls, OnPolicyAgent)
    if not on_policy:
        schedule["start_steps"] = args.start_steps
    preset = args.preset or DEFAULT_PRESET[args.env]
    if on_policy and preset == "aida":
        raise ConfigError(
            f"{args.algo} has no 'aida' preset (the paper trains DDPG-family learners only on "
            "AIDA); use --env rewdecomp/AidaWalk-v2 (preset aida-walk) or --preset tianshou"
        )
    config = cls.Config.preset(preset, env_kwargs=env_kwargs, **schedule)
    return config.with_overrides(args.set or [])


def _loop_faults(text: str) -> dict | None:
    """--loop-faults: a JSON object of rewdecomp.envs.loop_faults.LoopFaults's fields, or
    "deploy" for the deployment table's one period of latency and sensor noise."""
    from rewdecomp.envs.loop_faults import loop_faults_setting

    return loop_faults_setting(text, "--loop-faults")


def start_from_zmp(agent, args: argparse.Namespace, out: Path) -> None:
    """ZMP demonstrations, behaviour cloning, critic pretraining; then a checkpoint."""
    from rewdecomp.algos.demos import (
        behaviour_clone,
        collect_demonstrations,
        keep_demonstrations,
        pretrain_critic,
    )

    env = agent.env.unwrapped
    walker = WALKERS[args.demo_walker](sole_scale=env.sole_scale)
    pushes, env.random_pushes = env.random_pushes, None  # the walker demonstrates unpushed
    try:
        demos = collect_demonstrations(
            agent,
            controller=walker.action,
            steps=args.demos,
            reset=lambda env: walker.reset(env.unwrapped.dt),
            noise_sigma=args.demo_noise,
            seed=agent.seed + 7_000_000,
        )
    finally:
        env.random_pushes = pushes
    keep_demonstrations(agent, demos["obs"], demos["actions"])
    bc = behaviour_clone(agent, demos["obs"], demos["actions"], epochs=args.bc_epochs)
    critic = pretrain_critic(agent, args.critic_pretrain)
    record = {k: v for k, v in demos.items() if k not in ("obs", "actions")}
    record.update(
        walker=args.demo_walker,
        noise_sigma=args.demo_noise,
        bc_epochs=args.bc_epochs,
        bc_loss_first=bc[0] if bc else None,
        bc_loss_last=bc[-1] if bc else None,
        critic_pretrain_updates=args.critic_pretrain,
        critic_loss_last=critic,
    )
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "demos.json", json.dumps(record, indent=2))
    agent.save(out / CHECKPOINT_NAME)
    print(f"started from the ZMP walker: {json.dumps(record)}", file=sys.stderr)


def walk_report(policy: Path, episodes: int) -> dict:
    """Seeded 10 s episodes on flat ground: falls, straight walks (the harness's flat-ground
    success) and the distance walked."""
    records = [run_trial(Trial(str(policy), "flat", 0.0, "", s)) for s in range(episodes)]
    dist = np.array([r["distance"] for r in records])
    return {
        "episodes": episodes,
        "falls": int(sum(r["fell"] for r in records)),
        "straight_walks": int(sum(r["success"] for r in records)),
        "distance_mean_m": float(dist.mean()),
        "distance_std_m": float(dist.std()),
        "distance_max_m": float(dist.max()),
        "time_mean_s": float(np.mean([r["time"] for r in records])),
        "trials": records,
    }


def main(argv: list[str] | None = None) -> int:
    """The command; a stop signal (after its checkpoint) or a failed write is one line."""
    try:
        return train(argv)
    except (TrainingStoppedError, WriteError) as exc:
        return report_stop("train_aida.py", exc, continues="the same command continues")


def build_parser() -> argparse.ArgumentParser:
    """The command line of :func:`train`."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--algo",
        choices=ALGOS,
        default="hdpg",
        help="the paper's DDPG family, the TD3 and SAC families (docs/td3_sac.md) or the PPO "
        "family (vector envs, no replay: --start-steps does not apply); --seeds batches the "
        "DDPG, TD3 and SAC families",
    )
    parser.add_argument("--steps", type=int, default=20_000, help="total environment steps")
    parser.add_argument("--out", default="runs/aida-hdpg", help="run folder (resumed if present)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        help="train these seeds as one stacked network (rewdecomp.algos.batched), each in "
        "OUT/seed-<s>; one process, one core",
    )
    parser.add_argument(
        "--env",
        choices=ENV_IDS,
        default=ENV_IDS[0],
        help="v2: the straight-walking variant of the reward (default); v1: the walking "
        "variant; v0: the paper's as written",
    )
    parser.add_argument(
        "--preset",
        help="aida (the paper's), aida-walk (v1's and v2's: raw heads, normalised observations) "
        "or tianshou; default: the env's (aida-walk for v1 and v2, aida for v0)",
    )
    parser.add_argument("--com-offset", type=float, default=0.015, help="pelvis CoM +- (m)")
    parser.add_argument(
        "--action-scale",
        type=float,
        default=0.0,
        help="rad around the stand pose per unit action; 0: the whole joint range",
    )
    parser.add_argument(
        "--step-vmax",
        type=float,
        help="top speed (m/s) in the step component's bounds (default: the env's, 0.5)",
    )
    parser.add_argument(
        "--sole-length",
        type=float,
        default=BENCHMARK_SOLE_SCALE[0],
        help="scale of the soles' length from the 12 cm reference sole (default 1.5: the "
        "benchmark robot's 18 cm; 1: the 12 x 7 cm sensitivity variant)",
    )
    parser.add_argument(
        "--sole-width",
        type=float,
        default=BENCHMARK_SOLE_SCALE[1],
        help="scale of the soles' width (1: 7 cm)",
    )
    parser.add_argument("--duration", type=float, default=10.0, help="episode length (s)")
    parser.add_argument(
        "--loop-faults",
        metavar="JSON",
        help='train through a real loop\'s faults: {"latency": 1, "gyro_noise": 0.02, ...} '
        "(rewdecomp.envs.loop_faults.LoopFaults), or deploy: one period and the sensor noise",
    )
    parser.add_argument(
        "--train-pushes",
        metavar="JSON",
        help="push the pelvis at random while training (beyond the paper): benchmark (one push "
        "per episode, 6-14 N, forward, backward, left or right, 0.2 s, within 2-8 s) or "
        '{"count": 2, "force": [8, 12], ...} (rewdecomp.envs.push_training.RandomPushes)',
    )
    parser.add_argument("--start-steps", type=int, default=10_000)
    parser.add_argument("--eval-every", type=int, default=10_000)
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument("--checkpoint-every", type=int, default=25_000)
    parser.add_argument("--walk-episodes", type=int, default=10, help="for walk.json; 0: skip")
    parser.add_argument("--demos", type=int, default=0, help="ZMP demonstration steps (fresh run)")
    parser.add_argument("--demo-noise", type=float, default=0.05, help="on the ZMP's actions")
    parser.add_argument(
        "--demo-walker",
        choices=tuple(WALKERS),
        default="zmp-open",
        help="the ZMP walker that demonstrates (the harness's names; zmp: the closed-loop "
        "baseline; default zmp-open, the open-loop plan)",
    )
    parser.add_argument("--bc-epochs", type=int, default=20)
    parser.add_argument("--critic-pretrain", type=int, default=20_000, help="critic updates")
    parser.add_argument("--set", nargs="*", metavar="KEY=VALUE", help="config overrides")
    parser.add_argument(
        "--continue-from",
        metavar="CHECKPOINT",
        help="start --out from another run's checkpoint.pt (networks, buffer, counters) with "
        "--set's changes of the learning rates, noise and schedule (a fine-tuning phase); the "
        "other settings are the checkpoint's, --steps counts its steps too",
    )
    parser.add_argument("--export", help="also copy the small policy checkpoint here")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--no-progress", action="store_true")
    return parser


def train(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)

    if args.continue_from:
        # the checkpoint's algorithm and settings, not --algo's preset: no build_config
        if args.seeds or args.demos > 0:
            print(
                "train_aida.py: error: --continue-from takes neither --seeds nor --demos",
                file=sys.stderr,
            )
            return 2
        agent = continue_run(args)
        return 2 if agent is None else train_and_report(agent, Path(args.out), args)
    try:
        config = build_config(args)
    except ConfigError as exc:
        print(f"train_aida.py: error: {exc}", file=sys.stderr)
        return 2
    if args.demos > 0 and not issubclass(algorithm_class(args.algo), DDPGAgent):
        print(
            f"train_aida.py: error: --demos needs the DDPG family (ddpg, mhddpg, hdpg), not "
            f"{args.algo}",
            file=sys.stderr,
        )
        return 2
    if args.seeds and issubclass(algorithm_class(args.algo), OnPolicyAgent):
        print(
            "train_aida.py: error: --seeds batches the replay learners (the DDPG, TD3 and SAC "
            f"families), not {args.algo}",
            file=sys.stderr,
        )
        return 2
    if args.seeds:
        return train_seed_batch(args, config)
    cls = algorithm_class(args.algo)
    out = Path(args.out)
    ckpt = out / CHECKPOINT_NAME
    if ckpt.exists():
        agent = cls.load(ckpt, logdir=out)
        mismatch = resume_mismatch(agent, config, args.env, args.seed)
        if agent.algo != args.algo:
            mismatch = f"algorithm {agent.algo} vs {args.algo}"
        if mismatch:
            print(f"train_aida.py: error: {out} holds a run with other {mismatch}", file=sys.stderr)
            print("use another --out", file=sys.stderr)
            return 2
        adopt_free_settings(agent, config)
        print(f"resuming {out} at step {agent.num_steps:,}", file=sys.stderr)
    else:
        agent = cls(args.env, config, seed=args.seed, logdir=out)
        if args.demos > 0:
            start_from_zmp(agent, args, out)
    return train_and_report(agent, out, args)


def train_and_report(agent, out: Path, args: argparse.Namespace) -> int:
    """Train ``agent`` to --steps, write its result files (:func:`finish`), --export, print."""
    agent.learn(args.steps, progress=not args.no_progress)
    summary = finish(agent, out, args)
    if args.export:
        with atomic_file(args.export) as tmp:
            shutil.copyfile(summary["policy"], tmp)
    print(json.dumps(summary, indent=2))
    return 0


def continue_run(args: argparse.Namespace):
    """--continue-from: the agent of --out, going on from another run's checkpoint with
    --set's changes (rewdecomp.algos.off_policy.continued_run), or resumed; None after an
    error (printed)."""
    try:
        agent, resumed = continued_run(args.continue_from, args.out, parse_items(args.set or []))
    except (ConfigError, CheckpointError) as exc:
        print(f"train_aida.py: error: {exc}", file=sys.stderr)
        return None
    verb = "resuming" if resumed else "continuing"
    print(f"{verb} {args.continue_from} in {args.out} at step {agent.num_steps:,}", file=sys.stderr)
    return agent


def critic_tags(agent) -> list[str]:
    """The TensorBoard tags of a replay learner's Q heads (none for the PPO family)."""
    return [] if isinstance(agent, OnPolicyAgent) else [f"q/{h}" for h in agent.head_names]


def critic_report(agent, data: dict[str, np.ndarray]) -> dict | None:
    """The Q heads' logged values (``data``: read_scalars of :func:`critic_tags`) against the
    range of returns their rewards allow (rewdecomp.training.curves.critic_summary); None for
    the PPO family and before the first training log."""
    tags = critic_tags(agent)
    if not tags or any(len(data.get(t, ())) == 0 for t in tags):
        return None
    low, high = agent.head_return_bounds()
    return critic_summary(data, list(agent.head_names), (low.tolist(), high.tolist()))


def finish(agent, out: Path, args: argparse.Namespace) -> dict:
    """policy.pt (no buffer), components.png, rise.json, curves.json, critic.json (replay
    learners), weights.json (the weights m_k over the run, where logged) and walk.json of a
    trained agent; its summary."""
    policy = agent.save(out / "policy.pt", include_buffer=False)
    names = agent.component_names
    # the event files, read once
    weight_tags = [f"weights/{n}" for n in names]
    data = read_scalars(out, [*component_curve_tags(names), *critic_tags(agent), *weight_tags])
    curves = plot_component_curves(
        out,
        names,
        out / "components.png",
        title=f"{agent.algo.upper()} on AIDA, seed {agent.seed}: per-component episode returns",
        data=data,
    )
    if all(len(data[f"train/component_return/{n}"]) for n in names):  # an episode ended
        rise = component_rise(out, names, data=data)
        write_text_atomic(out / "rise.json", json.dumps(rise, indent=2))
        write_text_atomic(out / "curves.json", json.dumps(curve_summary(data, names)))
    critic = critic_report(agent, data)
    if critic is not None:
        write_text_atomic(out / "critic.json", json.dumps(critic))
    if all(len(data[t]) for t in weight_tags):
        weights = weight_summary(data, names)
        write_text_atomic(out / "weights.json", json.dumps(weights))
    summary = {"algo": agent.algo, "seed": agent.seed, "steps": agent.num_steps}
    if args.walk_episodes > 0:
        walk = walk_report(policy, args.walk_episodes)
        write_text_atomic(out / "walk.json", json.dumps(walk, indent=2))
        summary.update({k: v for k, v in walk.items() if k != "trials"})
    return {
        **summary,
        "metrics": str(out / "metrics.json"),
        "policy": str(policy),
        "curves": str(curves),
        **({"rise": str(out / "rise.json")} if (out / "rise.json").exists() else {}),
    }


def train_seed_batch(args: argparse.Namespace, config: ReplayConfig) -> int:
    """--seeds: the seeds as one stacked network (rewdecomp.algos.batched), each in
    ``--out/seed-<s>``; resumed when every folder holds a checkpoint."""
    from rewdecomp.algos.batched import SeedBatch, seed_folders

    if args.demos > 0 or args.export:
        print(
            "train_aida.py: error: --seeds does not combine with --demos or --export",
            file=sys.stderr,
        )
        return 2
    dirs = seed_folders(args.out, args.seeds)
    have = [(d / CHECKPOINT_NAME).exists() for d in dirs]
    if any(have):
        if not all(have):
            missing = [str(d) for d, h in zip(dirs, have) if not h]
            print(f"train_aida.py: error: no checkpoint in {missing} to resume", file=sys.stderr)
            return 2
        batch = SeedBatch.resume(dirs)
        for agent in batch.agents:
            mismatch = resume_mismatch(agent, config, args.env, agent.seed)
            if agent.algo != args.algo:
                mismatch = f"algorithm {agent.algo} vs {args.algo}"
            if mismatch:
                print(
                    f"train_aida.py: error: {agent.logdir} holds a run with other {mismatch}",
                    file=sys.stderr,
                )
                return 2
            adopt_free_settings(agent, config)
        print(f"resuming {args.out} at step {batch.agents[0].num_steps:,}", file=sys.stderr)
    else:
        batch = SeedBatch.create(args.algo, args.env, config, args.seeds, logdir=args.out)
    batch.learn(args.steps, progress=not args.no_progress)
    summaries = [finish(agent, Path(agent.logdir), args) for agent in batch.agents]
    print(json.dumps(summaries, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
