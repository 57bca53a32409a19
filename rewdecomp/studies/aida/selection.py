"""Choose a run's policy by the walking goal rather than by its test return.

A run trained with ``keep_policies`` holds the policy of every evaluation under ``policies/``.
Its ``best.pt`` is the policy of the highest test return, and the final ``policy.pt`` is wherever
training stopped; neither is chosen for what the AIDA goal asks (walk 1 m in 10 s without a fall).
:func:`select_policy` runs every kept policy on flat-ground trials whose seeds are disjoint from
the benchmark's (selection seeds from 1000, benchmark seeds from 0), so that the benchmark of
the chosen policy stays a held-out measurement, and copies the winner to ``selected.pt``.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rewdecomp.studies.aida.challenges import run_trials, summarise, trials_for
from rewdecomp.training.agent import policy_snapshots
from rewdecomp.training.checkpoint import atomic_file, write_text_atomic

#: Selection trials' first seed: the benchmark's trials use seeds 0 to 999.
SELECTION_SEED = 1000
SELECTED_NAME = "selected.pt"
SELECTION_NAME = "selection.json"
#: What a selection counts (the harness's flat-ground success); figures of an earlier
#: selection.json are reused only under the same criterion.
CRITERION = (
    "flat-ground success: a straight walk (>= 1 m in 10 s without a fall, heading within "
    "20 deg and pelvis within 0.3 m of the start line throughout, <= 2% of steps airborne)"
)


def select_policy(
    run_dir: str | os.PathLike[str],
    trials: int = 50,
    first_seed: int = SELECTION_SEED,
    workers: int | None = None,
    echo: Callable[[str], None] = print,
    confirm: int = 0,
    confirm_trials: int = 200,
) -> dict[str, Any]:
    """Run each kept policy of ``run_dir`` on ``trials`` flat-ground trials (seeds from
    ``first_seed``; taken from an earlier ``selection.json`` of the same policies, trials and
    seeds instead, since the trials are deterministic); the one with the highest success rate
    (ties: the longer mean distance, then the later step) is copied to ``run_dir/selected.pt``.
    Writes and returns the table (``selection.json``): per policy its step, success rate and
    distance.

    With ``confirm`` = n > 0 the n best of that first round run ``confirm_trials`` more trials
    each (the seeds after the first round's, still disjoint from the benchmark's), and the best
    of those second figures is selected: picking the maximum of many noisy 50-trial rates
    favours a lucky policy, and the second round measures the few candidates afresh."""
    run = Path(run_dir)
    kept = policy_snapshots(run)
    if not kept:
        raise FileNotFoundError(
            f"{run} holds no kept policies (policies/step-*.pt): train with --set "
            "keep_policies=true"
        )
    if trials < 1 or (confirm > 0 and confirm_trials < 1):
        raise ValueError(
            f"trials and confirm_trials must be >= 1, got {trials} and {confirm_trials}"
        )
    if confirm < 0:
        raise ValueError(f"confirm must be >= 0 (candidates for a second round), got {confirm}")
    digests = {str(path): file_digest(path) for _, path in kept}
    earlier = _earlier_selection(run)
    reused = _reusable(earlier, run, digests, "", trials, first_seed)
    if reused:
        echo(
            f"first round: the figures of {run / SELECTION_NAME} for {len(reused)} of "
            f"{len(kept)} policies (same policies and trials)"
        )
    todo = [p for p in digests if p not in reused]
    rates = {**reused, **(flat_rates(todo, trials, first_seed, workers, echo) if todo else {})}
    table = []
    for step, path in kept:
        rate, distance = rates[str(path)]
        table.append(
            {
                "step": step,
                "policy": str(path.relative_to(run)),
                "sha256": digests[str(path)],
                "success_rate": rate,
                "distance_mean": distance,
            }
        )
    result: dict[str, Any] = {
        "criterion": CRITERION,
        "trials": trials,
        "first_seed": first_seed,
    }
    ranked = sorted(table, key=_rank, reverse=True)
    best = ranked[0]
    if confirm > 0:
        candidates = ranked[:confirm]
        seed = first_seed + trials
        again = _reusable(earlier, run, digests, "confirm_", confirm_trials, seed)
        todo = [str(run / r["policy"]) for r in candidates if str(run / r["policy"]) not in again]
        if len(todo) < len(candidates):
            echo(f"second round: {len(candidates) - len(todo)} candidates' figures reused")
        if todo:
            again |= flat_rates(todo, confirm_trials, seed, workers, echo)
        for r in candidates:
            r["confirm_success_rate"], r["confirm_distance_mean"] = again[str(run / r["policy"])]
        best = max(
            candidates,
            key=lambda r: (r["confirm_success_rate"], r["confirm_distance_mean"], r["step"]),
        )
        result["confirm"] = {
            "candidates": len(candidates),
            "trials": confirm_trials,
            "first_seed": seed,
        }
    with atomic_file(run / SELECTED_NAME) as tmp:
        shutil.copyfile(run / best["policy"], tmp)
    result |= {"selected": best, "policies": table}
    write_text_atomic(run / SELECTION_NAME, json.dumps(result, indent=2))
    return result


def _rank(row: dict[str, Any]) -> tuple[float, float, int]:
    return row["success_rate"], row["distance_mean"], row["step"]


def flat_rates(
    policies: list[str],
    trials: int,
    first_seed: int,
    workers: int | None,
    echo: Callable[[str], None],
) -> dict[str, tuple[float, float]]:
    """Per policy path, its success rate and mean distance on ``trials`` flat-ground trials
    with seeds from ``first_seed``."""
    todo = [t for path in policies for t in trials_for(path, ["flat"], trials, first_seed)]
    rows = summarise(run_trials(todo, workers, echo))
    return {r["controller"]: (r["success_rate"], r["distance_mean"]) for r in rows}


def file_digest(path: Path) -> str:
    """The SHA-256 of a file's bytes (hex)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _earlier_selection(run: Path) -> dict[str, Any] | None:
    try:
        earlier = json.loads((run / SELECTION_NAME).read_text())
    except (OSError, ValueError):
        return None
    return earlier if isinstance(earlier, dict) else None


def _reusable(
    earlier: dict[str, Any] | None,
    run: Path,
    digests: dict[str, str],
    prefix: str,
    trials: int,
    first_seed: int,
) -> dict[str, tuple[float, float]]:
    """Per policy path, the figures (``prefix`` "" for the first round, "confirm_" for the
    second) an earlier ``selection.json`` holds for that policy on the same trials: the same
    number from the same seed, and the same file (its SHA-256, where the row records one)."""
    if earlier is None or earlier.get("criterion") != CRITERION:
        return {}
    try:
        where = earlier["confirm"] if prefix else earlier
        if (where["trials"], where["first_seed"]) != (trials, first_seed):
            return {}
        rows = earlier["policies"]
        found = {}
        for r in rows:
            path = str(run / r["policy"])
            same_file = path in digests and r.get("sha256", digests[path]) == digests[path]
            if same_file and f"{prefix}success_rate" in r:
                found[path] = (r[f"{prefix}success_rate"], r[f"{prefix}distance_mean"])
        return found
    except (KeyError, TypeError):
        return {}
