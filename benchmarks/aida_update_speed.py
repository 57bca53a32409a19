"""HDPG training on AIDA through its three update paths, side by side in one run.

    python benchmarks/aida_update_speed.py --rounds 5 --json docs/results/aida_update_speed_cpu.json

(the figures in JSON, and the table docs/aida.md includes beside it, ``.md``)

Three HDPG agents with the train_aida.py settings (``aida-walk`` preset, the committed runs'
overrides, ``target_clip``) and the same seed, differing only in how an update is computed:

- ``autograd``: :func:`rewdecomp.algos.ddpg.update` through autograd and ``torch.optim``, the
  physics steps from Python (the path before issue 11 §6, the baseline);
- ``lean``: :func:`rewdecomp.algos.lean.lean_update`, the gradients written out in Python, the
  physics steps from Python;
- ``native``: :mod:`rewdecomp.algos.native` (replay sample, normalisation and the lean update
  in one C++ call, the exploration action in another) and :mod:`rewdecomp.envs.native_physics`
  (a control step's 20 physics steps in one call): the defaults where they build.

All take ``--warmup`` steps; then in each round each trains ``--calls`` more steps (the order
rotates between rounds) and each one's update (``_train_step``: sample, normalise, update) is
timed alone. The three compute the same numbers, so the agents follow one trajectory: the
script checks at the end that their parameters are equal, and fails if not.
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

from rewdecomp.algos import HDPG, native
from rewdecomp.envs import native_physics
from rewdecomp.envs.aida import AidaWalkEnv
from rewdecomp.training.checkpoint import write_text_atomic


class LeanHDPG(HDPG):
    """HDPG with the Python hand-written update (rewdecomp.algos.lean)."""

    def _native_step(self) -> None:
        return None


class AutogradHDPG(LeanHDPG):
    """HDPG with the autograd update (the path before rewdecomp.algos.lean)."""

    def _update(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return self.autograd_update(batch)


class PythonPhysicsEnv(AidaWalkEnv):
    """AIDA with its physics steps from Python (the loop before rewdecomp.envs.native_physics)."""

    native_physics = False


#: Each path's agent class and env class.
PATHS = {
    "autograd": (AutogradHDPG, PythonPhysicsEnv),
    "lean": (LeanHDPG, PythonPhysicsEnv),
    "native": (HDPG, AidaWalkEnv),
}
LABELS = {
    "autograd": "autograd update, Python physics (before §6)",
    "lean": "lean update (Python), Python physics",
    "native": "native update and physics",
}


def speed_table(result: dict) -> str:
    """The figures of a run as the markdown table docs/aida.md includes."""
    median = result["median"]
    lines = [
        "| path | training steps/s | vs autograd | update (sample to soft targets) | vs autograd |",
        "|---|---|---|---|---|",
    ]
    for name, label in LABELS.items():
        steps, upd = median[f"learn_{name}"], median[f"update_us_{name}"]
        lines.append(
            f"| {label} | {steps:.0f} | {steps / median['learn_autograd']:.2f}x | "
            f"{upd:,.0f} us | {median['update_us_autograd'] / upd:.2f}x |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warmup", type=int, default=1500, help="training steps before timing")
    parser.add_argument("--calls", type=int, default=1000, help="training steps per round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    if native.load() is None or native_physics.load() is None:
        raise SystemExit(
            f"a native extension did not build: {native.failure()}, {native_physics.failure()}"
        )

    cfg = timing_config()
    agents = {name: cls(factory(env), cfg, seed=0) for name, (cls, env) in PATHS.items()}
    for agent in agents.values():
        agent.learn(args.warmup, progress=False)
    names = list(agents)
    learn: dict[str, list[float]] = {name: [] for name in names}
    upd: dict[str, list[float]] = {name: [] for name in names}
    for r in range(args.rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            agent = agents[name]
            t0 = time.perf_counter()
            agent.learn(agent.num_steps + args.calls, progress=False)
            learn[name].append(args.calls / (time.perf_counter() - t0))
    assert agents["native"]._native is not None
    ref = agents["autograd"]
    same = {
        name: all(
            torch.equal(p, q)
            for m in ("actor", "critic", "actor_target", "critic_target")
            for p, q in zip(getattr(agent, m).parameters(), getattr(ref, m).parameters())
        )
        for name, agent in agents.items()
    }
    for _ in range(args.rounds):
        for name, agent in agents.items():  # after the check: these updates change the agents
            upd[name].append(per_call_us(agent._train_step, 300))
    median = {f"learn_{n}": statistics.median(v) for n, v in learn.items()}
    median |= {f"update_us_{n}": statistics.median(v) for n, v in upd.items()}
    ratios = {}
    for name in ("lean", "native"):
        ratios[f"training steps/s, {name} / autograd"] = (
            median[f"learn_{name}"] / median["learn_autograd"]
        )
        ratios[f"update time, autograd / {name}"] = (
            median["update_us_autograd"] / median[f"update_us_{name}"]
        )
    ratios["training steps/s, native / lean"] = median["learn_native"] / median["learn_lean"]
    result = {
        "threads": args.threads,
        "torch": torch.__version__,
        "rounds": args.rounds,
        "calls": args.calls,
        "steps_per_second": learn,
        "update_us": upd,
        "median": median,
        "ratios": ratios,
        "same_parameters": all(same.values()),
    }
    print(json.dumps({k: result[k] for k in ("median", "ratios", "same_parameters")}, indent=2))
    if not result["same_parameters"]:
        raise SystemExit(f"the update paths diverged from autograd's: {same}")
    print(speed_table(result))
    if args.json:
        write_text_atomic(args.json, json.dumps(result, indent=2))
        write_text_atomic(Path(args.json).with_suffix(".md"), speed_table(result))


if __name__ == "__main__":
    main()
