"""Running timed variants side by side in alternating rounds and reporting ratios."""

from __future__ import annotations

import json
import statistics
from collections.abc import Callable

import torch

from rewdecomp.training.checkpoint import write_text_atomic


def run_rounds(
    runs: dict[str, Callable[[int], float]],
    rounds: int,
    ratios: list[tuple[str, str]],
    threads: int,
    json_path: str | None = None,
    label: str = "Hopper-v5",
) -> dict[str, float]:
    """Run each variant once per round (order reversed every other round, the round number as
    seed), print medians and the ratios ``a / b`` asked for, and optionally write them as JSON."""
    results: dict[str, list[float]] = {k: [] for k in runs}
    for r in range(rounds):
        order = list(runs) if r % 2 == 0 else list(reversed(runs))
        for name in order:
            sps = runs[name](r)
            results[name].append(sps)
            print(f"round {r + 1}: {name:<10} {sps:8.1f} steps/s", flush=True)
    med = {k: statistics.median(v) for k, v in results.items()}
    print(f"\n{label}, torch {torch.__version__}, {threads} thread(s), median of {rounds}")
    for k, v in med.items():
        print(f"  {k:<9} {v:8.1f} env steps/s")
    out = {f"{a} / {b}": med[a] / med[b] for a, b in ratios}
    for k, v in out.items():
        print(f"  {k:<16} {v:5.2f}x")
    if json_path:
        payload = {
            "label": label,
            "threads": threads,
            "runs": results,
            "median": med,
            "ratios": out,
        }
        write_text_atomic(json_path, json.dumps(payload, indent=2))
    return out
