"""Where trials fail: each controller's success rate by the pelvis CoM offset its trials drew.

Every trial of the harness moves the pelvis CoM uniformly within +-``TRIAL_ENV["com_offset"]``
per axis at reset (rewdecomp.envs.aida), from the trial's seed. The offset is the same for every
controller on the same trial, so it is recomputed here from the seed rather than stored.

``python -m rewdecomp.studies.aida.failures docs/results/aida/benchmark/trials.csv
--controllers A B`` prints (or ``--out`` writes) the table.
"""

from __future__ import annotations

import argparse
import functools
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rewdecomp.studies.aida.challenges import Controller, Trial, read_trials_csv, trial_env_kwargs
from rewdecomp.training.checkpoint import write_text_atomic

#: Offsets within +-BAND (m) of nominal count as "near"; the others as backward or forward (x),
#: right or left (y), down or up (z).
BAND = 0.005
AXES = ("x", "y", "z")


@functools.lru_cache(maxsize=4096)
def trial_com_offset(challenge: str, value: float, direction: str, seed: int) -> tuple[float, ...]:
    """The pelvis CoM offset (m, x y z) that the trial of these fields draws at reset."""
    kwargs, _ = trial_env_kwargs(Trial("stand", challenge, value, direction, seed))
    env = Controller("stand").make_env(kwargs)
    env.reset(seed=seed)
    offset = env.unwrapped.pelvis_com_offset()
    env.close()
    return tuple(float(v) for v in offset)


def success_by_com_offset(
    records: Sequence[dict[str, Any]], controllers: Sequence[str] | None = None
) -> list[dict[str, Any]]:
    """Per controller and axis: trials and success rate with the offset below -BAND, within
    +-BAND and above +BAND, in the order of ``controllers`` (default: as they come)."""
    names = (
        list(controllers) if controllers else list(dict.fromkeys(r["controller"] for r in records))
    )
    rows = []
    for name in names:
        mine = [r for r in records if r["controller"] == name]
        if not mine:
            raise ValueError(f"no trials of {name!r}")
        offsets = np.array(
            [trial_com_offset(r["challenge"], r["value"], r["direction"], r["seed"]) for r in mine]
        )
        success = np.array([bool(r["success"]) for r in mine])
        for axis, label in enumerate(AXES):
            bins = [
                offsets[:, axis] < -BAND,
                np.abs(offsets[:, axis]) <= BAND,
                offsets[:, axis] > BAND,
            ]
            rows.append(
                {
                    "controller": name,
                    "axis": label,
                    "trials": [int(b.sum()) for b in bins],
                    "success_rate": [float(success[b].mean()) if b.any() else None for b in bins],
                }
            )
    return rows


def com_offset_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The table of :func:`success_by_com_offset`."""
    cm = BAND * 100
    lines = [
        f"| controller | axis | below -{cm:g} cm: rate (trials) | within ±{cm:g} cm | "
        f"above +{cm:g} cm |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [
            f"{rate:.2f} ({n})" if rate is not None else f"- ({n})"
            for rate, n in zip(r["success_rate"], r["trials"], strict=True)
        ]
        lines.append(f"| {r['controller']} | {r['axis']} | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trials", help="a trials.csv of examples/aida_benchmark.py")
    parser.add_argument("--controllers", nargs="+", help="default: every controller in it")
    parser.add_argument("--out", help="write the table here instead of printing it")
    args = parser.parse_args(argv)
    table = com_offset_markdown(
        success_by_com_offset(read_trials_csv(args.trials), args.controllers)
    )
    if args.out:
        write_text_atomic(Path(args.out), table)
    else:
        print(table, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
