"""How much exploration noise AIDA's reference behaviours survive.

A learner explores by adding noise to its actions; if the noise alone topples every behaviour
worth learning, no training episode shows the learner what standing or walking pays. This
module adds the noise processes the learners use (rewdecomp.algos.noise, in the policy's [-1, 1]
action scale) to the stand pose and the ZMP walkers and counts falls in 10 s:

    rows = noise_tolerance(sigmas=(0.0, 0.05, 0.1), seeds=range(20))
    print(tolerance_markdown(rows))
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from rewdecomp.algos.noise import GaussianNoise, OUNoise

#: The behaviours, the harness's classical controllers
#: (rewdecomp.studies.aida.challenges.Controller): the stand pose (action 0), the closed-loop
#: ZMP walker at its 0.27 m pelvis (``zmp-tall``, the baseline until 2026-12-18) and the
#: open-loop one. The baseline's deep crouch needs knee angles beyond the learners' stand
#: pose ± 0.7 rad (``TRAIN_ENV``) and falls there at once.
BEHAVIOURS = ("stand", "zmp-tall", "zmp-open")
#: The learners' exploration noises: i.i.d. Gaussian (TD3, tianshou's DDPG; PPO's and SAC's
#: sampling is of this kind) and the paper's Ornstein-Uhlenbeck process (theta 0.15, dt 0.01).
NOISES = ("gaussian", "ou")
#: The training settings of examples/train_aida.py.
TRAIN_ENV = {"action_scale": 0.7, "com_offset": 0.015, "duration": 10.0}


def _noise(kind: str, sigma: float, rng: np.random.Generator) -> GaussianNoise:
    if kind == "gaussian":
        return GaussianNoise(10, sigma, rng)
    if kind == "ou":
        return OUNoise(10, sigma, rng)
    raise ValueError(f"noise must be one of {NOISES}, got {kind!r}")


def noisy_rollout(
    behaviour: str,
    noise: str,
    sigma: float,
    seed: int,
    env_id: str = "rewdecomp/AidaWalk-v1",
    env_kwargs: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """One episode of ``behaviour`` with ``noise`` of scale ``sigma`` added to its actions
    (clipped to [-1, 1]); the env and the noise seeded by ``seed``. Returns fell, steps, the
    pelvis x at the end and the return."""
    from rewdecomp.studies.aida.challenges import Controller

    if behaviour not in BEHAVIOURS:
        raise ValueError(f"behaviour must be one of {BEHAVIOURS}, got {behaviour!r}")
    env = gym.make(env_id, **{**TRAIN_ENV, **dict(env_kwargs or {})})
    u = env.unwrapped
    obs, _ = env.reset(seed=seed)
    perturb = _noise(noise, sigma, np.random.default_rng(seed))
    controller = Controller(behaviour)
    controller.reset(env)
    ret, steps, terminated, info = 0.0, 0, False, {}
    while steps < u.max_steps:
        steps += 1
        action = np.clip(controller.act(obs, env) + perturb(), -1.0, 1.0).astype(np.float32)
        obs, r, terminated, truncated, info = env.step(action)
        ret += float(r)
        if terminated or truncated:
            break
    env.close()
    return {"fell": bool(terminated), "steps": steps, "x": info["x_position"], "return": ret}


def noise_tolerance(
    behaviours: Sequence[str] = BEHAVIOURS,
    noises: Sequence[str] = NOISES,
    sigmas: Sequence[float] = (0.0, 0.025, 0.05, 0.1, 0.2),
    seeds: Iterable[int] = range(20),
    env_id: str = "rewdecomp/AidaWalk-v1",
    env_kwargs: Mapping[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """One row per (behaviour, noise, sigma): episodes, falls, mean steps, mean x, mean return.
    sigma 0 appears once per behaviour (under the first noise), as every noise is then zero."""
    seeds = list(seeds)
    rows = []
    for b in behaviours:
        for n in noises:
            for s in sigmas:
                if s == 0 and n != noises[0]:
                    continue
                runs = [noisy_rollout(b, n, s, k, env_id, env_kwargs) for k in seeds]
                rows.append(
                    {
                        "behaviour": b,
                        "noise": n if s else "none",
                        "sigma": float(s),
                        "episodes": len(runs),
                        "falls": sum(r["fell"] for r in runs),
                        "steps": float(np.mean([r["steps"] for r in runs])),
                        "x": float(np.mean([r["x"] for r in runs])),
                        "return": float(np.mean([r["return"] for r in runs])),
                    }
                )
    return rows


def tolerance_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """A Markdown table of :func:`noise_tolerance`'s rows."""
    lines = [
        "| behaviour | noise | σ (action units) | falls | mean steps | mean x (m) | mean return |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['behaviour']} | {r['noise']} | {r['sigma']:g} | {r['falls']} of "
            f"{r['episodes']} | {r['steps']:.0f} | {r['x']:.2f} | {r['return']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def write_tolerance(rows: Sequence[Mapping[str, Any]], out: str | Path) -> None:
    """``out/noise_tolerance.json`` (the rows and the env settings) and ``noise_tolerance.md``
    generated from it, atomically."""
    from rewdecomp.training.checkpoint import write_text_atomic

    out = Path(out)
    data = {"env_kwargs": TRAIN_ENV, "rows": list(rows)}
    write_text_atomic(out / "noise_tolerance.json", json.dumps(data, indent=1))
    write_text_atomic(out / "noise_tolerance.md", tolerance_markdown(rows))
