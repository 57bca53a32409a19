"""HDPG training on AIDA with the hand-written update against the autograd one, side by side.

    python benchmarks/aida_lean_update.py --json docs/results/aida_lean_update_cpu.json

Two HDPG agents with the train_aida.py settings (``aida-walk`` preset, the committed runs'
overrides, ``target_clip``) and the same seed: one runs :func:`rewdecomp.algos.lean.lean_update`
(DDPGAgent's default), the other :func:`rewdecomp.algos.ddpg.update` through autograd. Both take
``--warmup`` steps, then in each round each trains ``--calls`` more steps (the order alternates
between rounds) and its update is timed alone on one replay batch. The two updates compute the
same numbers, so both agents follow one trajectory: the script checks at the end that their
parameters are equal.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from aida_step_breakdown import per_call_us, timing_config
from aida_train_speed import factory

from rewdecomp.algos import HDPG
from rewdecomp.envs.aida import AidaWalkEnv
from rewdecomp.training.checkpoint import write_text_atomic


class AutogradHDPG(HDPG):
    """HDPG with the autograd update (the path before rewdecomp.algos.lean)."""

    def _update(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return self.autograd_update(batch)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warmup", type=int, default=1500, help="training steps before timing")
    parser.add_argument("--calls", type=int, default=1000, help="training steps per round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    cfg = timing_config()
    agents = {
        name: cls(factory(AidaWalkEnv), cfg, seed=0)
        for name, cls in (("autograd", AutogradHDPG), ("lean", HDPG))
    }
    for agent in agents.values():
        agent.learn(args.warmup, progress=False)
    learn: dict[str, list[float]] = {name: [] for name in agents}
    upd: dict[str, list[float]] = {name: [] for name in agents}
    for r in range(args.rounds):
        for name in list(agents)[:: 1 if r % 2 == 0 else -1]:
            agent = agents[name]
            t0 = time.perf_counter()
            agent.learn(agent.num_steps + args.calls, progress=False)
            learn[name].append(args.calls / (time.perf_counter() - t0))
    lean, ref = agents["lean"], agents["autograd"]
    same = all(
        torch.equal(p, q)
        for m in ("actor", "critic", "actor_target", "critic_target")
        for p, q in zip(getattr(lean, m).parameters(), getattr(ref, m).parameters())
    )
    for name, agent in agents.items():
        batch = agent.buffer.sample(cfg.batch_size, torch.Generator().manual_seed(0))
        upd[name] = [
            per_call_us(lambda a=agent, b=batch: a._update(dict(b)), 300)
            for _ in range(args.rounds)
        ]
    median = {f"learn_{n}": statistics.median(v) for n, v in learn.items()}
    median |= {f"update_us_{n}": statistics.median(v) for n, v in upd.items()}
    result = {
        "threads": args.threads,
        "torch": torch.__version__,
        "steps_per_second": learn,
        "update_us": upd,
        "median": median,
        "ratios": {
            "training steps/s, lean / autograd": median["learn_lean"] / median["learn_autograd"],
            "update time, autograd / lean": median["update_us_autograd"] / median["update_us_lean"],
        },
        "same_parameters": same,
    }
    print(
        json.dumps(
            {"median": median, **{k: result[k] for k in ("ratios", "same_parameters")}}, indent=2
        )
    )
    if not same:
        raise SystemExit("the two updates diverged: lean_update no longer equals update")
    if args.json:
        write_text_atomic(args.json, json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
