"""How far from the stand pose the ZMP walkers' joint targets go, against an action range.

With ``action_scale`` s an AIDA env commands the stand pose ± s rad: a gait whose targets leave
that band is clipped, and no policy in that action space can command it. :func:`joint_excursions`
walks one of the harness's ZMP walkers on flat ground and records, per joint, the smallest and
largest commanded target minus the stand pose; :func:`range_markdown` tabulates them per joint
kind (both legs together) with whether the gait fits the comparison's range.

    python -m rewdecomp.studies.aida.action_range   # docs/results/aida/action_range.{json,md}
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import rewdecomp
from rewdecomp.control.zmp import WALKERS
from rewdecomp.envs import aida_model as am
from rewdecomp.training.checkpoint import write_text_atomic

#: the joint kinds, each the left and right leg's joint
JOINT_KINDS = ("hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
DEFAULT_OUT = Path("docs/results/aida/action_range.json")


def joint_excursions(walker: str, seconds: float = 10.0, seed: int = 0) -> dict[str, Any]:
    """Walk ``walker`` (a name of :data:`rewdecomp.control.zmp.WALKERS`) for ``seconds`` on flat
    ground of ``rewdecomp/AidaWalk-v3`` (the whole joint range, the benchmark robot) and return
    its targets' excursions from the stand pose: ``low`` and ``high`` (rad, one per joint of
    :data:`~rewdecomp.envs.aida_model.JOINTS`), the distance walked (m) and whether it fell."""
    if walker not in WALKERS:
        raise ValueError(f"unknown ZMP walker {walker!r}; expected one of {', '.join(WALKERS)}")
    env = rewdecomp.make("rewdecomp/AidaWalk-v3", duration=seconds)
    base = env.unwrapped
    control = WALKERS[walker](sole_scale=base.sole_scale)
    env.reset(seed=seed)
    control.reset(base.dt)
    deviations, fell = [], False
    while True:
        targets = control.targets(env)
        deviations.append(np.asarray(targets) - base.stand)
        _, _, terminated, truncated, _ = env.step(base.targets_to_action(targets))
        if terminated or truncated:
            fell = bool(terminated)
            break
    d = np.array(deviations)
    result = {
        "walker": walker,
        "seconds": seconds,
        "seed": seed,
        "distance_m": float(base.data.qpos[0]),
        "fell": fell,
        "low": [float(v) for v in d.min(axis=0)],
        "high": [float(v) for v in d.max(axis=0)],
    }
    env.close()
    return result


def largest_excursion(row: Mapping[str, Any]) -> float:
    """The largest |target - stand| (rad) of one :func:`joint_excursions` result."""
    return float(max(np.abs(row["low"]).max(), np.abs(row["high"]).max()))


def _kind_band(row: Mapping[str, Any], kind: str) -> tuple[float, float]:
    idx = [i for i, j in enumerate(am.JOINTS) if j.endswith(kind)]
    return min(row["low"][i] for i in idx), max(row["high"][i] for i in idx)


def range_markdown(rows: Sequence[Mapping[str, Any]], action_scale: float) -> str:
    """Per walker: distance, each joint kind's [low, high] excursion (rad), the largest and
    whether it fits stand ± ``action_scale``."""
    head = ["walker", "distance (m)", *JOINT_KINDS, "largest", f"fits ± {action_scale:g} rad"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        bands = [_kind_band(row, k) for k in JOINT_KINDS]
        big = largest_excursion(row)
        cells = [
            f"`{row['walker']}`",
            f"{row['distance_m']:.2f}" + (" (fell)" if row["fell"] else ""),
            *(f"[{lo:.2f}, {hi:.2f}]" for lo, hi in bands),
            f"{big:.2f}",
            "yes" if big <= action_scale else "no",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def markdown_from_results(results: Mapping[str, Any]) -> str:
    """The Markdown of :func:`write_ranges`'s JSON (a test regenerates it to check the docs)."""
    return range_markdown(results["walkers"], results["action_scale"])


def write_ranges(
    out: Path = DEFAULT_OUT, walkers: Sequence[str] = tuple(WALKERS), seconds: float = 10.0
) -> dict[str, Any]:
    """Measure ``walkers`` and write ``out`` (JSON) and its Markdown beside it (``.md``)."""
    from rewdecomp.studies.aida.training_report import V2_ACTION_SCALE

    results = {
        "action_scale": V2_ACTION_SCALE,
        "walkers": [joint_excursions(w, seconds) for w in walkers],
    }
    write_text_atomic(out, json.dumps(results, indent=2) + "\n")
    write_text_atomic(out.with_suffix(".md"), markdown_from_results(results))
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args(argv)
    results = write_ranges(args.out, seconds=args.seconds)
    print(markdown_from_results(results), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
