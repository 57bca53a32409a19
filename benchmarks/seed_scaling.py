"""Env steps per second per seed as more seeds share one stacked network, and the wall time the
paper's MuJoCo table would take at that rate.

For each N of ``--seeds``, HDPG and HD-PPO on ``--env`` train N seeds as one batch
(rewdecomp.algos.batched.SeedBatch / batched_ppo.PPOSeedBatch; N = 1 is a plain single run) for
``--steps`` timed steps per seed after a warm-up, and the figures printed are all seeds' steps/s
and steps/s per seed. The projection: the paper's grid is 90 DDPG-family runs (DDPG, MHDDPG,
HDPG x 3 envs x 10 seeds) and 60 PPO-family runs (PPO, HD-PPO) of 1M steps; with the best N of
each family and ``--processes`` batches running at once (each at the measured rate, i.e.
assuming they do not slow each other down: a lower bound on the wall time), it takes
runs x 1M / (aggregate steps/s x processes) seconds. The env here is Hopper, the slowest
physics of the three after Walker2d (ANCHORS.md), so the projection is indicative.

    python benchmarks/seed_scaling.py --device cuda --seeds 1 10 30 90 --processes 8 \\
        --json docs/results/seed_scaling_cuda.json
    python benchmarks/seed_scaling.py --seeds 1 3 --steps 500      # a CPU check
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import torch

from rewdecomp.algos.batched import SeedBatch
from rewdecomp.algos.batched_ppo import PPOSeedBatch
from rewdecomp.algos.off_policy import OffPolicyConfig
from rewdecomp.algos.on_policy import OnPolicyConfig
from rewdecomp.training.checkpoint import write_text_atomic

PAPER_RUNS = {"hdpg": 90, "hdppo": 60}
PAPER_STEPS = 1_000_000


def measure(algo: str, env: str, n: int, steps: int, device: str) -> float:
    """All n seeds' env steps per second, timed after a warm-up (a first update or rollout)."""
    seeds = list(range(n))
    if algo == "hdpg":
        cfg = OffPolicyConfig(start_steps=1_000, eval_every=10**12, checkpoint_every=0)
        batch = SeedBatch.create(algo, env, cfg, seeds, device=device)
        warm = 1_001
    else:
        cfg = OnPolicyConfig(eval_every=10**12, checkpoint_every=0)
        batch = PPOSeedBatch.create(algo, env, cfg, seeds, device=device)
        warm = cfg.steps_per_collect
    batch.learn(warm, progress=False)
    before = batch.agents[0].num_steps
    if device == "cuda":
        torch.cuda.synchronize()
    t0 = time.perf_counter()
    batch.learn(before + steps, progress=False)
    if device == "cuda":
        torch.cuda.synchronize()
    return n * (batch.agents[0].num_steps - before) / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="Hopper-v5")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 10, 30, 90])
    parser.add_argument("--steps", type=int, default=2_000, help="timed steps per seed")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--processes", type=int, default=1, help="batches running at once")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--algos", nargs="+", default=["hdpg", "hdppo"])
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    device_name = (
        torch.cuda.get_device_name() if args.device == "cuda" else platform.processor() or "cpu"
    )
    results: dict[str, dict[str, float]] = {a: {} for a in args.algos}
    for algo in args.algos:
        for n in args.seeds:
            sps = measure(algo, args.env, n, args.steps, args.device)
            results[algo][str(n)] = sps
            print(
                f"{algo:6} N={n:3}: {sps:9.1f} steps/s in all, {sps / n:8.1f} per seed", flush=True
            )
    projection = {}
    for algo, by_n in results.items():
        best_n, best = max(by_n.items(), key=lambda kv: kv[1])
        hours = PAPER_RUNS[algo] * PAPER_STEPS / (best * args.processes) / 3600
        projection[algo] = {"best_n": int(best_n), "hours": hours}
        print(f"{algo}: {PAPER_RUNS[algo]} runs x 1M steps at N={best_n}: {hours:.1f} h")
    total = sum(p["hours"] for p in projection.values())
    print(f"paper grid, {args.processes} batch process(es) at once: {total:.1f} h (lower bound)")
    if args.json:
        out = {
            "device": args.device,
            "device_name": device_name,
            "env": args.env,
            "steps_per_seed": args.steps,
            "threads": args.threads,
            "processes": args.processes,
            "torch": torch.__version__,
            "steps_per_second": results,
            "projection_hours": projection,
            "paper_grid_hours": total,
        }
        write_text_atomic(args.json, json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
