"""Env steps per second, all seeds together: N seeds trained alone, one after another, vs the
same N seeds trained as one stacked network (rewdecomp.algos.batched.SeedBatch), side by side in
one run.

    python benchmarks/batched_seeds.py --env rewdecomp/AidaWalk-v1 --preset aida-walk --seeds 3
    python benchmarks/batched_seeds.py --env Hopper-v5 --preset tianshou --seeds 3 --device cuda
    python benchmarks/batched_seeds.py --algo hdppo --env Hopper-v5 --preset tianshou --seeds 3 \
        --steps 8192 --warmup 2048
    python benchmarks/batched_seeds.py --table docs/results  # docs/algorithms.md's table

Each variant trains ``--algo`` (HDPG by default; any of the DDPG, TD3, SAC or PPO family) for
``--steps`` timed steps per seed after ``--warmup`` untimed ones (the random start steps and a
first update; for PPO whole rollouts); rounds alternate the order. PPO batches use
rewdecomp.algos.batched_ppo.PPOSeedBatch. The ratio
``batched / alone`` is the speed-up: above 1, N seeds batched finish sooner than N runs on one
core one after another (and each seed's steps/s is the figure divided by N).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from rounds import run_rounds

from rewdecomp.algos.batched import SeedBatch
from rewdecomp.algos.batched_ppo import PPOSeedBatch
from rewdecomp.algos.on_policy import OnPolicyAgent
from rewdecomp.training.checkpoint import write_text_atomic
from rewdecomp.training.config import AgentConfig
from rewdecomp.training.registry import algorithm_class

AIDA = {"com_offset": 0.015, "duration": 10.0, "action_scale": 0.7}


def config(args: argparse.Namespace) -> AgentConfig:
    cls = algorithm_class(args.algo)
    env_kwargs = AIDA if args.env.startswith("rewdecomp/Aida") else {}
    extra = {} if issubclass(cls, OnPolicyAgent) else {"start_steps": args.warmup}
    return cls.Config.preset(
        args.preset, env_kwargs=env_kwargs, eval_every=10**12, checkpoint_every=0, **extra
    )


def alone(args: argparse.Namespace, r: int) -> float:
    """Env steps/s of the N seeds trained one after another (all seeds' steps over the time)."""
    elapsed, taken = 0.0, 0
    for s in range(args.seeds):
        cls = algorithm_class(args.algo)
        agent = cls(args.env, config(args), seed=100 * r + s, device=args.device)
        agent.learn(args.warmup + 1, progress=False)
        before = agent.num_steps
        t0 = time.perf_counter()
        agent.learn(before + args.steps, progress=False)
        elapsed += time.perf_counter() - t0
        taken += agent.num_steps - before
    return taken / elapsed


def batched(args: argparse.Namespace, r: int) -> float:
    """Env steps/s of the N seeds as one SeedBatch (all seeds' steps over the time)."""
    seeds = [100 * r + s for s in range(args.seeds)]
    ppo = issubclass(algorithm_class(args.algo), OnPolicyAgent)
    batch_cls = PPOSeedBatch if ppo else SeedBatch
    batch = batch_cls.create(args.algo, args.env, config(args), seeds, device=args.device)
    batch.learn(args.warmup + 1, progress=False)
    before = batch.agents[0].num_steps
    t0 = time.perf_counter()
    batch.learn(before + args.steps, progress=False)
    return args.seeds * (batch.agents[0].num_steps - before) / (time.perf_counter() - t0)


#: docs/algorithms.md's table: (row label, result file stem) and the columns' file suffixes.
TABLE_ROWS = (
    ("AIDA v1, `aida-walk` (batch 64, 128-256 networks)", "batched_seeds_aida_cpu"),
    ("Hopper-v5, `tianshou` (batch 256, 256-256 networks)", "batched_seeds_hopper_cpu"),
)
TABLE_COLUMNS = (("", "native alone"), ("_lean", "lean alone"), ("_autograd", "autograd alone"))


def seeds_table(results: Path) -> str:
    """The markdown table of the committed runs in ``results`` (today's, and the two earlier
    ones a seed alone ran with the lean and the autograd update)."""
    head = "| env, preset | alone | batched | ratio |"
    head += "".join(f" ratio, {label} |" for _, label in TABLE_COLUMNS[1:])
    lines = [head, "|---" * (4 + len(TABLE_COLUMNS) - 1) + "|"]
    for label, stem in TABLE_ROWS:
        runs = [json.loads((results / f"{stem}{sfx}.json").read_text()) for sfx, _ in TABLE_COLUMNS]
        median, ratios = runs[0]["median"], [r["ratios"]["batched / alone"] for r in runs]
        cells = [f"{median['alone']:.1f}", f"{median['batched']:.1f}"]
        cells += [f"{r:.2f}x" for r in ratios]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", default="hdpg")
    parser.add_argument("--env", default="rewdecomp/AidaWalk-v1")
    parser.add_argument("--preset", default="aida-walk")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=1000, help="timed steps per seed")
    parser.add_argument("--warmup", type=int, default=500)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--json", help="write the figures here")
    parser.add_argument(
        "--table", metavar="RESULTS", help="only write RESULTS/batched_seeds_cpu.md from the files"
    )
    args = parser.parse_args()
    if args.table:
        out = Path(args.table) / "batched_seeds_cpu.md"
        write_text_atomic(out, seeds_table(Path(args.table)))
        print(out.read_text(), end="")
        return
    torch.set_num_threads(args.threads)
    run_rounds(
        {"alone": lambda r: alone(args, r), "batched": lambda r: batched(args, r)},
        args.rounds,
        [("batched", "alone")],
        args.threads,
        args.json,
        label=f"{args.env}, {args.algo} {args.preset}, {args.seeds} seeds, {args.device}",
    )


if __name__ == "__main__":
    main()
