"""What an AIDA reward variant pays for: reference behaviours rolled out, their returns tabulated.

Before training a learner on a reward, check that its optimum is the behaviour wanted. This rolls
out fixed behaviours — the stand pose, the ZMP walker at several step lengths, the ZMP walker
turning (a yaw torque on the pelvis: the robot has no hip yaw joint) or sidestepping (each
footstep further left), an early fall — on any AIDA id and settings, and sums every component
over the episode in the scales the heads can learn from: ``raw`` (the weighted components,
``reward_scale="raw"``) and ``normalized`` (each min-max normalised with the declared bounds,
``reward_scale="normalized"``).

    rows = reference_returns("rewdecomp/AidaWalk-v2")
    print(analysis_markdown(rows))
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import rewdecomp  # noqa: F401  (registers the AIDA ids)
from rewdecomp.control.zmp import GaitParams, ZMPWalker
from rewdecomp.normalization import minmax_normalize
from rewdecomp.studies.aida.gait_metrics import GaitTrace

SCALES = ("raw", "normalized")


@dataclass(frozen=True)
class Behaviour:
    """A fixed controller: ``kind`` is "stand" (action 0), "zmp" (the open-loop ZMP walker with
    ``step_length`` m steps ``step_width`` m wide, each footstep ``lateral_step`` m further
    left) or "fall" (every joint at +1: it falls within a few steps). ``yaw_torque`` (N m) is
    applied to the pelvis about the vertical throughout the episode, which turns the walking
    robot."""

    name: str
    kind: str
    step_length: float = 0.06
    description: str = ""
    lateral_step: float = 0.0
    yaw_torque: float = 0.0
    step_width: float = 0.08


REFERENCE_BEHAVIOURS: tuple[Behaviour, ...] = (
    Behaviour("stand", "stand", description="the stand pose (action 0)"),
    Behaviour("zmp-4cm", "zmp", 0.04, "ZMP walker, 4 cm steps (0.08 m/s planned)"),
    Behaviour("zmp-6cm", "zmp", 0.06, "ZMP walker, 6 cm steps (0.12 m/s planned)"),
    Behaviour("zmp-9cm", "zmp", 0.09, "ZMP walker, 9 cm steps (0.18 m/s planned)"),
    Behaviour("fall", "fall", description="every joint at +1: falls within a few steps"),
)
#: Walks that are not straight, for the straight-walking variant, each beside the straight walk
#: of the same gait: the 6 cm ZMP walk turned by a yaw torque on the pelvis (about 15 deg in
#: 10 s), and the same on 12 cm wide steps (the open-loop walker's steadiest sideways) straight
#: and sidestepping 8 mm further left each step (about 0.23 m in 10 s).
DEVIATING_BEHAVIOURS: tuple[Behaviour, ...] = (
    Behaviour(
        "zmp-6cm-turning",
        "zmp",
        0.06,
        "ZMP walker, 6 cm steps, turned by a 0.2 N m yaw torque on the pelvis",
        yaw_torque=0.2,
    ),
    Behaviour("zmp-6cm-wide", "zmp", 0.06, "ZMP walker, 6 cm steps 12 cm wide", step_width=0.12),
    Behaviour(
        "zmp-6cm-sidestep",
        "zmp",
        0.06,
        "ZMP walker, 6 cm steps 12 cm wide, each footstep 8 mm further left",
        lateral_step=0.008,
        step_width=0.12,
    ),
)
#: (straight walk, the same gait deviating) pairs of DEVIATING_BEHAVIOURS' analysis.
DEVIATION_PAIRS = (("zmp-6cm", "zmp-6cm-turning"), ("zmp-6cm-wide", "zmp-6cm-sidestep"))


@dataclass
class Rollout:
    """One behaviour's episode: per-step reward vectors (T, K) and what happened."""

    behaviour: Behaviour
    vectors: np.ndarray
    x: float
    fell: bool
    info: dict[str, Any] = field(default_factory=dict)


def _controller(behaviour: Behaviour, env: gym.Env) -> Callable[[], np.ndarray]:
    if behaviour.kind == "stand":
        return lambda: np.zeros(10, np.float32)
    if behaviour.kind == "fall":
        return lambda: np.ones(10, np.float32)
    if behaviour.kind == "zmp":
        params = GaitParams(
            step_length=behaviour.step_length,
            step_width=behaviour.step_width,
            lateral_step=behaviour.lateral_step,
        )
        walker = ZMPWalker(params)
        walker.reset(env.unwrapped.dt)
        return lambda: walker.action(env)
    raise ValueError(f"behaviour kind must be 'stand', 'zmp' or 'fall', got {behaviour.kind!r}")


def rollout(
    behaviour: Behaviour,
    env_id: str = "rewdecomp/AidaWalk-v1",
    env_kwargs: Mapping[str, Any] | None = None,
    seconds: float = 10.0,
    seed: int = 0,
) -> Rollout:
    """Run ``behaviour`` for ``seconds`` (or until it falls) and keep every reward vector."""
    env = gym.make(env_id, duration=seconds, **dict(env_kwargs or {}))
    u = env.unwrapped
    _, info = env.reset(seed=seed)
    u.data.xfrc_applied[u.pelvis, 5] = behaviour.yaw_torque  # kept by every physics step
    act = _controller(behaviour, env)
    trace = GaitTrace(u.dt)
    trace.add(env)
    vectors, fell = [], False
    for _ in range(u.max_steps):
        _, _, terminated, truncated, info = env.step(act())
        vectors.append([info[f"reward_{n}"] for n in u.decomposition.names])
        trace.add(env, info["contact"])
        if terminated or truncated:
            fell = bool(terminated)
            break
    env.close()
    x = float(info["x_position"])
    return Rollout(behaviour, np.asarray(vectors, np.float64), x, fell, trace.metrics())


def component_returns(
    vectors: np.ndarray, low: np.ndarray, high: np.ndarray, gamma: float = 1.0
) -> dict[str, np.ndarray]:
    """Per-component returns in each scale.

    G_k = sum_t gamma^t r_{t,k} (raw) and sum_t gamma^t (r_{t,k} - low_k) / (high_k - low_k)
    (normalized). vectors: (T, K); low, high: (K,); returns {scale: (K,)}.
    """
    discount = gamma ** np.arange(len(vectors))[:, None]
    return {
        "raw": (discount * vectors).sum(axis=0),
        "normalized": (discount * minmax_normalize(vectors, low, high)).sum(axis=0),
    }


def reference_returns(
    env_id: str = "rewdecomp/AidaWalk-v1",
    env_kwargs: Mapping[str, Any] | None = None,
    behaviours: Sequence[Behaviour] = REFERENCE_BEHAVIOURS,
    seconds: float = 10.0,
    seed: int = 0,
    gamma: float = 0.99,
) -> list[dict[str, Any]]:
    """One row per behaviour: distance, fall, and per scale the component returns, their sum and
    the sum discounted by ``gamma`` from the first step (what a critic at the start state sees)."""
    probe = gym.make(env_id, **dict(env_kwargs or {}))
    decomp = probe.unwrapped.decomposition
    probe.close()
    low = np.array([c.low for c in decomp.components], np.float64)
    high = np.array([c.high for c in decomp.components], np.float64)
    rows = []
    for b in behaviours:
        r = rollout(b, env_id, env_kwargs, seconds, seed)
        undiscounted = component_returns(r.vectors, low, high)
        discounted = component_returns(r.vectors, low, high, gamma)
        row: dict[str, Any] = {
            "behaviour": b.name,
            "description": b.description,
            "steps": len(r.vectors),
            "x": r.x,
            "fell": r.fell,
            "yaw_max_deg": r.info["yaw_max_deg"],
            "lateral_max_m": r.info["lateral_max_m"],
        }
        for scale in SCALES:
            row[scale] = dict(zip(decomp.names, undiscounted[scale].tolist()))
            row[f"{scale}_sum"] = float(undiscounted[scale].sum())
            row[f"{scale}_discounted"] = float(discounted[scale].sum())
        rows.append(row)
    return rows


def ordering_margins(rows: Sequence[Mapping[str, Any]], scale: str) -> dict[str, float]:
    """Return differences the walking objective needs positive, in ``scale``: the worst ZMP walk
    minus stand, and stand minus fall; where the rows hold DEVIATING_BEHAVIOURS, also each
    straight walk minus the same gait turning or sidestepping (``straight_minus_<name>``), and
    the worst of those deviating walks minus stand (``deviating_minus_stand``)."""
    by_name = {r["behaviour"]: r[f"{scale}_sum"] for r in rows}
    deviating = {b for _, b in DEVIATION_PAIRS}
    walks = [v for n, v in by_name.items() if n.startswith("zmp") and n not in deviating]
    margins = {
        "walk_minus_stand": min(walks) - by_name["stand"],
        "stand_minus_fall": by_name["stand"] - by_name["fall"],
    }
    pairs = [(a, b) for a, b in DEVIATION_PAIRS if a in by_name and b in by_name]
    for straight, other in pairs:
        margins[f"straight_minus_{other}"] = by_name[straight] - by_name[other]
    if pairs:
        margins["deviating_minus_stand"] = min(by_name[b] for _, b in pairs) - by_name["stand"]
    return margins


def analysis_markdown(rows: Sequence[Mapping[str, Any]], title: str = "") -> str:
    """A Markdown table: per behaviour the distance, fall step and each scale's returns."""
    names = list(rows[0]["raw"])
    lines = [f"### {title}", ""] if title else []
    head = ["behaviour", "x (m)", "max yaw", "max lateral (m)", "steps", "raw sum", "raw γ-sum"]
    head += ["normalized sum"]
    head += [f"raw {n}" for n in names]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        steps = f"{r['steps']} (fell)" if r["fell"] else str(r["steps"])
        cells = [
            r["behaviour"],
            f"{r['x']:.2f}",
            f"{r['yaw_max_deg']:.0f} deg",
            f"{r['lateral_max_m']:.2f}",
            steps,
            f"{r['raw_sum']:.1f}",
            f"{r['raw_discounted']:.1f}",
            f"{r['normalized_sum']:.0f}",
        ]
        cells += [f"{r['raw'][n]:.2f}" for n in names]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


#: What :func:`write_analysis` rolls out on every variant.
ANALYSED_BEHAVIOURS = REFERENCE_BEHAVIOURS + DEVIATING_BEHAVIOURS


def write_analysis(
    variants: Mapping[str, tuple[str, Mapping[str, Any]]],
    path_json: str,
    path_md: str,
    behaviours: Sequence[Behaviour] = ANALYSED_BEHAVIOURS,
) -> dict[str, list[dict[str, Any]]]:
    """Roll out ``behaviours`` on every variant (label -> (env id, env kwargs)), write the rows
    as JSON and the tables as Markdown generated from that JSON (atomically)."""
    from rewdecomp.training.checkpoint import write_text_atomic

    results = {
        label: {
            "env_id": env_id,
            "env_kwargs": dict(kw),
            "rows": reference_returns(env_id, kw, behaviours),
        }
        for label, (env_id, kw) in variants.items()
    }
    write_text_atomic(path_json, json.dumps(results, indent=1))
    write_text_atomic(path_md, markdown_from_results(results))
    write_text_atomic(Path(path_md).with_name("reward_summary.md"), summary_markdown(results))
    return results


def summary_markdown(results: Mapping[str, Mapping[str, Any]]) -> str:
    """One line per (variant, scale): each behaviour's 10 s return (the short table of
    docs/aida.md)."""
    first = next(iter(results.values()))["rows"]
    names = [r["behaviour"] for r in first]
    lines = ["| variant | scale | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
    for label, res in results.items():
        for scale in SCALES:
            by = {r["behaviour"]: r[f"{scale}_sum"] for r in res["rows"]}
            fmt = "{:.1f}" if scale == "raw" else "{:.0f}"
            cells = [fmt.format(by[n]) for n in names]
            lines.append(f"| {label} | {scale} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def markdown_from_results(results: Mapping[str, Mapping[str, Any]]) -> str:
    """The Markdown of :func:`write_analysis`'s JSON (tests regenerate it to check the docs)."""
    parts = [
        "<!-- generated by examples/aida_reward_analysis.py from reward_analysis.json -->",
        "",
        "Returns over 10 s (250 control steps, seed 0, the benchmark robot) of reference "
        "behaviours; `raw` sums the weighted components, `normalized` the components min-max "
        "normalised with the declared bounds, `raw γ-sum` discounts the raw sum by γ = 0.99 "
        "from the first step; max yaw and max lateral are the largest heading change and "
        "distance from the start line.",
        "",
    ]
    for label, res in results.items():
        kw = ", ".join(f"{k}={v}" for k, v in res["env_kwargs"].items())
        title = f"{label}: `{res['env_id']}`" + (f" ({kw})" if kw else "")
        parts.append(analysis_markdown(res["rows"], title))
    return "\n".join(parts)
