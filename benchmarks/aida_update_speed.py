"""HDPG training on AIDA through the baseline code (before the accelerated paths) and its three
update paths since,
side by side in one run.

    python benchmarks/aida_update_speed.py --rounds 5 --json docs/results/aida_update_speed_cpu.json

(the figures in JSON, and the table docs/aida.md includes beside it, ``.md``)

Four HDPG agents with the train_aida.py settings (``aida-walk`` preset, the committed runs'
overrides, ``target_clip``) and the same seed:

- ``before``: the training step as it was before the accelerated paths (the baseline): the autograd
  update, the env's original physics loop (``StepByStepAidaWalkEnv``, one minimum-jerk
  evaluation per physics step), and the per-step bookkeeping as it was then (the replay add
  one tensor per field, the observation statistics and the dynamic weights through their
  batch paths; reconstructed below from the commits that replaced them, d56beaa and 9c8ae86);
- ``autograd``: :func:`rewdecomp.algos.ddpg.update` through autograd and ``torch.optim``, the
  physics steps from Python with a control period's controls in one product (the first
  step of that work, 9938f4e), today's per-step bookkeeping;
- ``lean``: :func:`rewdecomp.algos.lean.lean_update`, the gradients written out in Python, the
  physics steps from Python;
- ``native``: :mod:`rewdecomp.algos.native` (replay sample, normalisation and the lean update
  in one C++ call, the exploration action in another) and :mod:`rewdecomp.envs.native_physics`
  (a control step's 20 physics steps in one call): the defaults where they build.

All take ``--warmup`` steps; then in each round each trains ``--calls`` more steps (the order
rotates between rounds) and afterwards each one's update (``_train_step``: sample, normalise,
update) is timed alone. ``autograd``, ``lean`` and ``native`` compute the same numbers, so those
agents follow one trajectory: the script checks at the end that their parameters are equal, and
fails if not. ``before`` evaluates the controls in another order (equal to rounding), so its
trajectory drifts from theirs; the episodes each agent ends per round are recorded to show the
phases compare.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from aida_step_breakdown import per_call_us, timing_config
from aida_train_speed import factory

from rewdecomp.algos import HDPG, native
from rewdecomp.algos.buffer import ReplayBuffer
from rewdecomp.algos.obs_norm import ObsNormalizer
from rewdecomp.envs import native_physics
from rewdecomp.envs.aida import AidaWalkEnv, StepByStepAidaWalkEnv
from rewdecomp.training.checkpoint import write_text_atomic


class LeanHDPG(HDPG):
    """HDPG with the Python hand-written update (rewdecomp.algos.lean)."""

    update_path = "lean"


class AutogradHDPG(HDPG):
    """HDPG with the autograd update (the path before rewdecomp.algos.lean)."""

    update_path = "autograd"


class BeforeReplayBuffer(ReplayBuffer):
    """The replay add before d56beaa: a tensor made from each field."""

    def add(self, obs, action, reward, next_obs, terminated) -> None:
        i = self.pos
        self.obs[i] = torch.from_numpy(np.asarray(obs, dtype=np.float32))
        self.actions[i] = torch.from_numpy(np.asarray(action, dtype=np.float32))
        self.rewards[i] = torch.from_numpy(np.asarray(reward, dtype=np.float32))
        self.next_obs[i] = torch.from_numpy(np.asarray(next_obs, dtype=np.float32))
        self.terminated[i] = float(terminated)
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)


class BeforeObsNormalizer(ObsNormalizer):
    """The observation statistics before d56beaa: every observation through the batch merge."""

    def update(self, obs: np.ndarray) -> None:
        if self.enabled:
            self._merge(np.asarray(obs, dtype=np.float64).reshape(-1, self.mean.shape[0]))


class BeforeHDPG(AutogradHDPG):
    """HDPG's training step of the baseline: the autograd update and the per-step bookkeeping of
    then (the replay add, the observation statistics, and the dynamic weights' batch path,
    which 9c8ae86's one-step path replaced)."""

    def _build(self) -> None:
        super()._build()
        cfg = self.config
        k = len(self.head_names)
        self.buffer = BeforeReplayBuffer(cfg.buffer_size, self.obs_dim, self.act_dim, k)
        self.obs_norm = BeforeObsNormalizer(self.obs_dim, cfg.obs_norm)
        batch_observe = self.weight_scheduler.observe
        self.weight_scheduler.observe = lambda r, done: batch_observe(
            np.reshape(r, (1, -1)), np.array([done])
        )


class PythonPhysicsEnv(AidaWalkEnv):
    """AIDA with its physics steps from Python (the loop before rewdecomp.envs.native_physics)."""

    native_physics = False


#: Each path's agent class and env class.
PATHS = {
    "before": (BeforeHDPG, StepByStepAidaWalkEnv),
    "autograd": (AutogradHDPG, PythonPhysicsEnv),
    "lean": (LeanHDPG, PythonPhysicsEnv),
    "native": (HDPG, AidaWalkEnv),
}
LABELS = {
    "before": "baseline: autograd update, step-by-step physics loop, batch-path statistics",
    "autograd": "autograd update, vectorised controls, Python physics",
    "lean": "lean update (Python), Python physics",
    "native": "native update and physics",
}


def paired(a: list[float], b: list[float]) -> list[float]:
    """a / b round by round (the paths of a round ran one after another, at one moment of the
    machine, so their ratio is steadier than the ratio of the medians)."""
    return [x / y for x, y in zip(a, b, strict=True)]


def summary(learn: dict[str, list[float]], upd: dict[str, list[float]]) -> dict:
    """Per path the median steps/s and update time; per pair of paths the median of the
    rounds' ratios (and for native / before the lowest and highest round)."""
    median = {f"learn_{n}": statistics.median(v) for n, v in learn.items()}
    median |= {f"update_us_{n}": statistics.median(v) for n, v in upd.items()}
    ratios = {}
    pairs = [(n, "before") for n in ("autograd", "lean", "native")]
    pairs += [("lean", "autograd"), ("native", "autograd"), ("native", "lean")]
    for a, b in pairs:
        ratios[f"training steps/s, {a} / {b}"] = statistics.median(paired(learn[a], learn[b]))
    per_round = paired(learn["native"], learn["before"])
    ratios["training steps/s, native / before, lowest round"] = min(per_round)
    ratios["training steps/s, native / before, highest round"] = max(per_round)
    for name in ("before", "lean", "native"):
        ratios[f"update time, autograd / {name}"] = statistics.median(
            paired(upd["autograd"], upd[name])
        )
    return {"steps_per_second": learn, "update_us": upd, "median": median, "ratios": ratios}


def speed_table(result: dict) -> str:
    """The figures of a run as the markdown table docs/aida.md includes."""
    median = result["median"]
    lines = [
        "| path | training steps/s | vs baseline | update (sample to soft targets) | vs autograd |",
        "|---|---|---|---|---|",
    ]
    ratios = result["ratios"]
    for name, label in LABELS.items():
        steps, upd = median[f"learn_{name}"], median[f"update_us_{name}"]
        vs_before = ratios.get(f"training steps/s, {name} / before", 1.0)
        vs_autograd = ratios.get(f"update time, autograd / {name}", 1.0)
        lines.append(
            f"| {label} | {steps:.0f} | {vs_before:.2f}x | {upd:,.0f} us | {vs_autograd:.2f}x |"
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
    episodes: dict[str, list[int]] = {name: [] for name in names}
    upd: dict[str, list[float]] = {name: [] for name in names}
    for r in range(args.rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            agent = agents[name]
            ended = agent.num_episodes
            t0 = time.perf_counter()
            agent.learn(agent.num_steps + args.calls, progress=False)
            learn[name].append(args.calls / (time.perf_counter() - t0))
            episodes[name].append(agent.num_episodes - ended)
    assert agents["native"].accelerated.native is not None
    ref = agents["autograd"]
    same = {
        name: all(
            torch.equal(p, q)
            for m in ("actor", "critic", "actor_target", "critic_target")
            for p, q in zip(getattr(agent, m).parameters(), getattr(ref, m).parameters())
        )
        for name, agent in agents.items()
        if name != "before"
    }
    for _ in range(args.rounds):
        for name, agent in agents.items():  # after the check: these updates change the agents
            upd[name].append(per_call_us(agent._train_step, 300))
    result = summary(learn, upd)
    result |= {
        "threads": args.threads,
        "torch": torch.__version__,
        "rounds": args.rounds,
        "calls": args.calls,
        "episodes_ended": episodes,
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
