"""Stable-Baselines3's TD3 and SAC at the settings of rewdecomp's defaults, as grid runs.

Each run trains SB3's TD3 or SAC on a Gymnasium MuJoCo env and evaluates it the way rewdecomp
evaluates its own agents: every ``--eval-every`` steps, ``--eval-episodes`` deterministic
episodes on a separate env carrying rewdecomp's reward decomposition (so the per-component
returns are recorded too), seeded as rewdecomp seeds its evaluations. The result files
(``OUT/runs/ENV/sb3-ALGO/seedN/result.json``) have the grid's format, so the report of
``examples/mujoco_table.py --report-only --out OUT`` puts them beside TD3, HDTD3, SAC and HDSAC.

Settings (rewdecomp's ``TD3Config`` / ``SACConfig`` defaults): networks [256, 256], batch 256,
buffer 1e6, gamma 0.99, tau 0.005, one gradient step per env step; TD3 lr 3e-4, Gaussian
exploration 0.1, policy delay 2, target noise 0.2 clipped at 0.5, 25,000 random steps; SAC lr
3e-4 (actor, critics, temperature), automatic temperature from 0.2, target entropy -dim(A),
10,000 random steps.

    pip install -e ".[bench]"
    python examples/sb3_baseline.py --algos td3 sac --envs Hopper-v5 --seeds 0 1 2 \\
        --steps 300000 --out results/medium-hopper

Every ``--checkpoint-every`` steps a run writes ``sb3_checkpoint.pt`` into its folder (networks,
optimizers, replay buffer, counters, every RNG and the env's simulator state, without pickle:
``rewdecomp.studies.mujoco_table.sb3_resume``). Run the command again after an interruption and each
unfinished run continues from its last checkpoint exactly as if it had not stopped; a finished
run is skipped.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

import rewdecomp
from rewdecomp.studies.mujoco_table.grid import RESULT_NAME, read_result
from rewdecomp.studies.mujoco_table.sb3_logging import without_log_folder
from rewdecomp.studies.mujoco_table.sb3_resume import load_sb3_state, sb3_state
from rewdecomp.training.checkpoint import load_checkpoint, save_checkpoint, write_text_atomic
from rewdecomp.training.evaluation import run_episodes


def make_model(algo: str, env: Any, seed: int, learning_starts: int | None = None) -> Any:
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.noise import NormalActionNoise

    act_dim = env.action_space.shape[0]
    common = {
        "buffer_size": 1_000_000,
        "batch_size": 256,
        "tau": 0.005,
        "gamma": 0.99,
        "train_freq": 1,
        "gradient_steps": 1,
        "learning_rate": 3e-4,
        "policy_kwargs": {"net_arch": [256, 256]},
        "seed": seed,
        "device": "cpu",
    }
    if algo == "td3":
        model = TD3(
            "MlpPolicy",
            env,
            learning_starts=25_000 if learning_starts is None else learning_starts,
            action_noise=NormalActionNoise(np.zeros(act_dim), 0.1 * np.ones(act_dim)),
            policy_delay=2,
            target_policy_noise=0.2,
            target_noise_clip=0.5,
            **common,
        )
    else:
        start = 10_000 if learning_starts is None else learning_starts
        model = SAC("MlpPolicy", env, learning_starts=start, ent_coef="auto_0.2", **common)
    return without_log_folder(model)


CHECKPOINT_NAME = "sb3_checkpoint.pt"


def train(
    algo: str,
    env_id: str,
    seed: int,
    steps: int,
    eval_every: int,
    episodes: int,
    folder: Path,
    checkpoint_every: int = 20_000,
    learning_starts: int | None = None,
) -> dict[str, Any]:
    """One SB3 run with rewdecomp-style evaluations, checkpointed in ``folder`` every
    ``checkpoint_every`` steps and continued from there if a checkpoint exists; returns the grid
    record."""
    import gymnasium as gym
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = DummyVecEnv([lambda: gym.make(env_id)])
    eval_env = rewdecomp.make(env_id)
    names = list(eval_env.get_wrapper_attr("decomposition").names)
    model = make_model(algo, env, seed, learning_starts)
    evaluations: list[dict[str, Any]] = []
    settings = {"algo": algo, "env": env_id, "seed": seed, "eval_every": eval_every}
    settings.update(eval_episodes=episodes, learning_starts=model.learning_starts)
    wall_before = 0.0
    checkpoint = folder / CHECKPOINT_NAME
    if checkpoint.is_file():
        state = load_checkpoint(checkpoint)
        saved = {k: state["settings"][k] for k in settings}
        if saved != settings:
            raise ValueError(
                f"{checkpoint} was written by a run with {saved}, this run has {settings}; "
                "use another --out or the same settings"
            )
        load_sb3_state(model, state["sb3"])
        evaluations = list(state["evaluations"])
        wall_before = float(state["wall_time_s"])
        print(f"{env_id}/sb3-{algo}/seed{seed}: continuing from step {model.num_timesteps:,}")
    started = time.time()

    def evaluate(step: int) -> None:
        base = seed + 1_000_000 + 1_000 * len(evaluations)
        res = run_episodes(
            eval_env,
            lambda o: model.predict(o, deterministic=True)[0],
            episodes,
            base,
            len(names),
        )
        evaluations.append(
            {
                "step": step,
                "mean": res.mean,
                "std": res.std,
                "components": res.component_means().tolist(),
                "length": float(res.lengths.mean()),
            }
        )
        rate = step / max(wall_before + time.time() - started, 1e-9)
        print(
            f"{env_id}/sb3-{algo}/seed{seed} step {step:,} of {steps:,}: test return "
            f"{res.mean:.1f} ({rate:.0f} steps/s)",
            flush=True,
        )

    class Every(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0:
                evaluate(self.num_timesteps)
            return True

    while model.num_timesteps < steps:
        chunk = checkpoint_every - model.num_timesteps % checkpoint_every
        chunk = min(chunk, steps - model.num_timesteps)
        model.learn(chunk, callback=Every(), reset_num_timesteps=model._last_obs is None)
        state = {
            "settings": settings,
            "sb3": sb3_state(model),
            "evaluations": evaluations,
            "wall_time_s": wall_before + time.time() - started,
        }
        save_checkpoint(state, checkpoint)
    if not evaluations or evaluations[-1]["step"] != steps:
        evaluate(steps)
    final = evaluations[-1]
    return {
        "algo": f"sb3-{algo}",
        "env": env_id,
        "seed": seed,
        "steps": steps,
        "overrides": [] if learning_starts is None else [f"learning_starts={learning_starts}"],
        "key": f"{env_id}/sb3-{algo}/seed{seed}",
        "status": "done",
        "device": "cpu",
        "components": names,
        "num_steps": steps,
        "wall_time_s": wall_before + time.time() - started,
        "best_return": max(e["mean"] for e in evaluations),
        "final_return": final["mean"],
        "final_components": dict(zip(names, final["components"])),
        "evaluations": evaluations,
        "versions": {
            name: importlib.metadata.version(name)
            for name in ("gymnasium", "mujoco", "stable_baselines3")
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algos", nargs="+", choices=["td3", "sac"], default=["td3", "sac"])
    parser.add_argument("--envs", nargs="+", default=["Hopper-v5"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=300_000)
    parser.add_argument("--eval-every", type=int, default=5_000)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument(
        "--checkpoint-every", type=int, default=20_000, help="env steps between checkpoints"
    )
    parser.add_argument(
        "--learning-starts",
        type=int,
        default=None,
        help="random-action steps before the first update (default 25,000 for TD3, 10,000 for SAC)",
    )
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument("--out", default="results/medium-hopper")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(args.threads)
    for env_id in args.envs:
        for algo in args.algos:
            for seed in args.seeds:
                folder = Path(args.out) / "runs" / env_id / f"sb3-{algo}" / f"seed{seed}"
                done = read_result(folder)
                if done and done.get("status") == "done" and done["num_steps"] >= args.steps:
                    print(f"{done['key']}: done earlier")
                    continue
                folder.mkdir(parents=True, exist_ok=True)
                record = train(
                    algo,
                    env_id,
                    seed,
                    args.steps,
                    args.eval_every,
                    args.eval_episodes,
                    folder,
                    args.checkpoint_every,
                    args.learning_starts,
                )
                write_text_atomic(folder / RESULT_NAME, json.dumps(record, indent=2))
                print(
                    f"{record['key']}: best {record['best_return']:.1f}, final "
                    f"{record['final_return']:.1f} ({record['wall_time_s']:.0f} s)"
                )


if __name__ == "__main__":
    main()
