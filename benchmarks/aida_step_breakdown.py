"""Where one HDPG training step on AIDA spends its time, and how fast it could be at best.

    python benchmarks/aida_step_breakdown.py --json docs/results/aida_step_breakdown_cpu.json

HDPG with the aida-walk preset on ``rewdecomp/AidaWalk-v1`` (the train_aida.py settings) takes
``--warmup`` steps, then each part of a training step is timed on its own, in rounds:

- ``env``: one control step of the env (20 MuJoCo substeps and the reward);
- ``act``: the exploration action (normalised observation, actor forward, noise);
- ``update``: one ``_train_step`` (replay sample, normalisation, critic and actor updates, soft
  target updates);
- ``learn``: a whole training step as ``agent.learn`` runs it (all of the above and the
  bookkeeping).

The update's floor: torch's profiler records the shapes of every matrix product in one update
(``aten::mm``, ``aten::addmm``), and those products alone are timed on random tensors. What is
left of the update above that floor is framework overhead (autograd, optimiser and module
calls, small element-wise kernels). ``bound`` is the speed-up of a training step if all of that
overhead went away: learn / (learn - update + floor).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections import Counter
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from aida_train_speed import env_speed, factory

from rewdecomp.algos import HDPG
from rewdecomp.algos.off_policy import OffPolicyConfig
from rewdecomp.envs.aida import AidaWalkEnv
from rewdecomp.training.checkpoint import write_text_atomic

#: The train_aida.py overrides of the committed HDPG-clip runs (docs/results/aida/README.md).
G05 = {
    "actor_lr": 3e-4,
    "critic_lr": 3e-4,
    "noise": "gaussian",
    "noise_sigma": 0.05,
    "target_clip": True,
}


def timing_config() -> OffPolicyConfig:
    """The committed runs' settings, without an evaluation or checkpoint inside a timed call."""
    return OffPolicyConfig.preset(
        "aida-walk", start_steps=1000, eval_every=10**12, eval_episodes=0, checkpoint_every=0
    ).replace(**G05)


def per_call_us(fn, n: int) -> float:
    """Mean wall time of ``fn()`` over ``n`` calls, in microseconds."""
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e6


def matmul_shapes(agent: HDPG) -> Counter:
    """(op, input shapes) -> count of the matrix products in one update."""
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CPU], record_shapes=True) as prof:
        agent._train_step()
    shapes: Counter = Counter()
    for event in prof.events():
        if event.name in ("aten::mm", "aten::addmm"):
            dims = tuple(tuple(s) for s in event.input_shapes if s)
            shapes[(event.name, dims)] += 1
    return shapes


def matmul_floor_us(shapes: Counter, n: int) -> float:
    """The time of the update's matrix products alone, on random tensors of the same shapes."""
    total = 0.0
    for (op, dims), count in shapes.items():
        if op == "aten::mm":
            a, b = (torch.randn(*d) for d in dims[:2])
            total += count * per_call_us(lambda a=a, b=b: torch.mm(a, b), n)
        else:  # addmm(bias, a, b)
            bias, a, b = (torch.randn(*d) for d in dims[:3])
            total += count * per_call_us(lambda c=bias, a=a, b=b: torch.addmm(c, a, b), n)
    return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warmup", type=int, default=1500, help="training steps before timing")
    parser.add_argument("--calls", type=int, default=500, help="calls timed per part and round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    agent = HDPG(factory(AidaWalkEnv), timing_config(), seed=0)
    agent.learn(args.warmup, progress=False)
    obs = agent.buffer.sample(1, agent.torch_gen)["obs"][0].numpy()
    shapes = matmul_shapes(agent)

    steps = agent.num_steps
    parts: dict[str, list[float]] = {k: [] for k in ("env", "act", "update", "learn", "floor")}
    for r in range(args.rounds):
        parts["env"].append(1e6 / env_speed(AidaWalkEnv, args.calls, r))
        parts["act"].append(per_call_us(lambda: agent._act(obs), args.calls))
        parts["update"].append(per_call_us(agent._train_step, args.calls))
        t0 = time.perf_counter()
        steps += args.calls
        agent.learn(steps, progress=False)
        parts["learn"].append((time.perf_counter() - t0) / args.calls * 1e6)
        parts["floor"].append(matmul_floor_us(shapes, args.calls))
    median = {k: statistics.median(v) for k, v in parts.items()}
    rest = median["learn"] - median["update"]
    result = {
        "threads": args.threads,
        "torch": torch.__version__,
        "matmuls_per_update": sum(shapes.values()),
        "matmul_shapes": [
            {"op": op, "shapes": [list(d) for d in dims], "count": c}
            for (op, dims), c in sorted(shapes.items())
        ],
        "runs_us": parts,
        "median_us": median,
        "shares_of_learn": {k: median[k] / median["learn"] for k in ("env", "act", "update")},
        "update_overhead_share": 1.0 - median["floor"] / median["update"],
        "steps_per_second": 1e6 / median["learn"],
        "bound": median["learn"] / (rest + median["floor"]),
    }
    print(
        f"per training step: learn {median['learn']:.0f} us ({result['steps_per_second']:.0f} "
        f"steps/s); env {median['env']:.0f}, act {median['act']:.0f}, update "
        f"{median['update']:.0f} us, of which {result['matmuls_per_update']} matrix products "
        f"take {median['floor']:.0f} us"
    )
    print(
        f"the update is {result['update_overhead_share']:.0%} overhead; without any, a training "
        f"step would be at most {result['bound']:.2f}x faster"
    )
    if args.json:
        write_text_atomic(args.json, json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
