"""The deployment table: exported AIDA policies through a real loop's latency and sensor noise.

Each committed policy is exported (:mod:`rewdecomp.export`) and driven from its bundle alone
(:class:`rewdecomp.bundle.BundleController`) through the challenge harness's flat and 10 N push
trials under each of :data:`SETTINGS`; :func:`deploy_markdown` tabulates the trial records and
the inference timings (examples/deploy_table.py writes both).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from rewdecomp.envs.loop_faults import SENSOR_NOISE
from rewdecomp.studies.aida.challenges import PUSH_DIRECTIONS, Trial, wilson_interval

#: The loop settings of the table: name -> loop_faults.
SETTINGS: dict[str, dict[str, Any]] = {
    "none": {},
    "noise": dict(SENSOR_NOISE),
    "noise, 1 period": {"latency": 1, **SENSOR_NOISE},
    "noise, 2 periods": {"latency": 2, **SENSOR_NOISE},
}
PUSH_N = 10.0
#: The trials' seeds start here, apart from the benchmark's (0...) and selection's.
FIRST_SEED = 5000
COLUMNS = ("flat", *PUSH_DIRECTIONS)


def deploy_trials(controller: str, n: int, first_seed: int = FIRST_SEED) -> list[Trial]:
    """``n`` flat trials and ``n`` 10 N pushes in each direction."""
    out = [Trial(controller, "flat", 0.0, "", first_seed + i) for i in range(n)]
    for d in PUSH_DIRECTIONS:
        out += [Trial(controller, "push", PUSH_N, d, first_seed + i) for i in range(n)]
    return out


def column(record: Mapping[str, Any]) -> str:
    return "flat" if record["challenge"] == "flat" else record["direction"]


def deploy_rows(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per (policy, setting), in first-seen order: per column successes and trials,
    and falls over all of them."""
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in records:
        groups.setdefault((r["policy"], r["setting"]), []).append(r)
    rows = []
    for (policy, setting), group in groups.items():
        row: dict[str, Any] = {"policy": policy, "setting": setting}
        for c in COLUMNS:
            cell = [r for r in group if column(r) == c]
            row[c] = (sum(bool(r["success"]) for r in cell), len(cell))
        row["falls"] = (sum(bool(r["fell"]) for r in group), len(group))
        rows.append(row)
    return rows


def _cell(wins: int, n: int) -> str:
    if n == 0:
        return "-"
    lo, hi = wilson_interval(wins, n)
    return f"{wins}/{n} [{lo:.2f}, {hi:.2f}]"


def deploy_markdown(
    records: Sequence[Mapping[str, Any]], latency: Mapping[str, Mapping[str, Any]]
) -> str:
    """The success table (successes / trials with Wilson 95% intervals) and the inference
    timings of every policy."""
    head = ["policy", "robot", "loop", "flat", *(f"push {d} {PUSH_N:g} N" for d in PUSH_DIRECTIONS)]
    lines = [
        "| " + " | ".join([*head, "falls"]) + " |",
        "|" + "---|" * (len(head) + 1),
    ]
    robots = {r["policy"]: r.get("robot", "") for r in records}
    for row in deploy_rows(records):
        cells = [_cell(*row[c]) for c in COLUMNS]
        falls = f"{row['falls'][0]}/{row['falls'][1]}"
        lines.append(
            "| "
            + " | ".join([row["policy"], robots[row["policy"]], row["setting"], *cells, falls])
            + " |"
        )
    lines += [
        "",
        "| policy | torch `predict` p50 / p99 (ms) | onnxruntime p50 / p99 (ms) | steps timed |",
        "|---|---|---|---|",
    ]
    for policy, t in latency.items():
        lines.append(
            f"| {policy} | {t['torch']['p50_ms']:.3f} / {t['torch']['p99_ms']:.3f} | "
            f"{t['onnx']['p50_ms']:.3f} / {t['onnx']['p99_ms']:.3f} | {t['onnx']['n']} |"
        )
    return "\n".join(lines) + "\n"
