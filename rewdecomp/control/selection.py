"""Choose a run's policy by the walking goal rather than by its test return.

A run trained with ``keep_policies`` holds the policy of every evaluation under ``policies/``.
Its ``best.pt`` is the policy of the highest test return, and the final ``policy.pt`` is wherever
training stopped; neither is chosen for what the AIDA goal asks (walk 1 m in 10 s without a fall).
:func:`select_policy` runs every kept policy on flat-ground trials whose seeds are disjoint from
the benchmark's (selection seeds from 1000, benchmark seeds from 0), so that the benchmark of
the chosen policy stays a held-out measurement, and copies the winner to ``selected.pt``.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rewdecomp.control.challenges import run_trials, summarise, trials_for
from rewdecomp.training.agent import policy_snapshots
from rewdecomp.training.checkpoint import atomic_file, write_text_atomic

#: Selection trials' first seed: the benchmark's trials use seeds 0 to 999.
SELECTION_SEED = 1000
SELECTED_NAME = "selected.pt"
SELECTION_NAME = "selection.json"


def select_policy(
    run_dir: str | os.PathLike[str],
    trials: int = 50,
    first_seed: int = SELECTION_SEED,
    workers: int | None = None,
    echo: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run each kept policy of ``run_dir`` on ``trials`` flat-ground trials (seeds from
    ``first_seed``); the one with the highest success rate (ties: the longer mean distance,
    then the later step) is copied to ``run_dir/selected.pt``. Writes and returns the table
    (``selection.json``): per policy its step, success rate and distance."""
    run = Path(run_dir)
    kept = policy_snapshots(run)
    if not kept:
        raise FileNotFoundError(
            f"{run} holds no kept policies (policies/step-*.pt): train with --set "
            "keep_policies=true"
        )
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    todo = [t for _, path in kept for t in trials_for(str(path), ["flat"], trials, first_seed)]
    rows = {r["controller"]: r for r in summarise(run_trials(todo, workers, echo))}
    table = []
    for step, path in kept:
        row = rows[str(path)]
        table.append(
            {
                "step": step,
                "policy": str(path.relative_to(run)),
                "success_rate": row["success_rate"],
                "distance_mean": row["distance_mean"],
            }
        )
    best = max(table, key=lambda r: (r["success_rate"], r["distance_mean"], r["step"]))
    with atomic_file(run / SELECTED_NAME) as tmp:
        shutil.copyfile(run / best["policy"], tmp)
    result = {
        "criterion": "flat-ground success (>= 1 m in 10 s without a fall)",
        "trials": trials,
        "first_seed": first_seed,
        "selected": best,
        "policies": table,
    }
    write_text_atomic(run / SELECTION_NAME, json.dumps(result, indent=2))
    return result
