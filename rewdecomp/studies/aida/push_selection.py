"""Choose a run's policy by the whole walking goal: straight on flat ground, then 10 N pushes.

:func:`rewdecomp.studies.aida.selection.select_policy` ranks the kept policies by flat-ground
success alone. Where every kept policy walks straight (the runs started from the ZMP walker),
that picks among ties, and the challenge figures follow the pick more than the learner.
:func:`select_robust` keeps the flat selection's rounds as a gate (a policy must walk straight
in >= :data:`GOAL_FLAT` of its flat trials) and ranks the policies that pass by the worst of the
four 10 N push directions, on seeds after the flat rounds' (from :data:`PUSH_SEED`) and so
still disjoint from the benchmark's (0 to 999). The best few are measured again on fresh push
seeds, and the best of those second figures is copied to ``selected_push.pt``; the table is
``selection_push.json``, whose keys extend ``selection.json``'s.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rewdecomp.studies.aida.challenges import Trial, run_trials, summarise
from rewdecomp.studies.aida.seed_challenges import GOAL_FLAT, PUSH_DIRECTIONS_SHOWN
from rewdecomp.studies.aida.selection import (
    SELECTION_SEED,
    flat_rates,
    select_policy,
)
from rewdecomp.training.checkpoint import atomic_file, write_text_atomic

#: How a run's policy is selected: "flat" (select_policy: flat-ground success) or "push"
#: (select_robust: that as a gate, then the worst 10 N push direction).
CRITERIA = ("flat", "push")
PUSH_SELECTED_NAME = "selected_push.pt"
PUSH_SELECTION_NAME = "selection_push.json"
#: Pushes per direction in the first push round and in the second.
PUSH_TRIALS = 25
CONFIRM_PUSH_TRIALS = 50
#: The push rounds' first seed: after the flat rounds' 1000-1249 (50 + 200 trials).
PUSH_SEED = 1250
PUSH_FORCE = 10.0
PUSH_CRITERION = (
    f"the flat-ground selection's success (a straight walk) >= {GOAL_FLAT:.2f} as a gate, then "
    f"the lowest success rate over the four {PUSH_FORCE:g} N push directions (ties: their "
    "mean, then the flat success, then the later step)"
)


def push_rates(
    policies: list[str],
    trials: int,
    first_seed: int,
    workers: int | None,
    echo: Callable[[str], None],
) -> dict[str, dict[str, float]]:
    """Per policy path, its success rate per push direction (:data:`PUSH_DIRECTIONS_SHOWN`) on
    ``trials`` :data:`PUSH_FORCE` N pushes per direction with seeds from ``first_seed``."""
    seeds = range(first_seed, first_seed + trials)
    todo = [
        Trial(path, "push", PUSH_FORCE, d, s)
        for path in policies
        for d in PUSH_DIRECTIONS_SHOWN
        for s in seeds
    ]
    out: dict[str, dict[str, float]] = {p: {} for p in policies}
    for row in summarise(run_trials(todo, workers, echo)):
        if row["direction"] in PUSH_DIRECTIONS_SHOWN:
            out[row["controller"]][row["direction"]] = row["success_rate"]
    return out


def _score(rates: dict[str, float]) -> tuple[float, float]:
    """(the worst direction's rate, the mean over directions)."""
    values = [rates[d] for d in PUSH_DIRECTIONS_SHOWN]
    return min(values), sum(values) / len(values)


def select_robust(
    run_dir: str | Path,
    trials: int = 50,
    confirm: int = 3,
    confirm_trials: int = 200,
    push_trials: int = PUSH_TRIALS,
    confirm_push_trials: int = CONFIRM_PUSH_TRIALS,
    first_seed: int = SELECTION_SEED,
    workers: int | None = None,
    echo: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Select ``run_dir``'s policy by :data:`PUSH_CRITERION` and write ``selected_push.pt``
    and ``selection_push.json``; returns the table.

    1. The flat selection (:func:`select_policy` with ``trials``, ``confirm`` and
       ``confirm_trials``; its ``selection.json`` figures are reused when they are there).
    2. Every kept policy whose flat rate is >= :data:`GOAL_FLAT` (every policy when none is)
       runs ``push_trials`` 10 N pushes per direction, seeds from :data:`PUSH_SEED`.
    3. The ``confirm`` best by the worst direction run ``confirm_push_trials`` more pushes per
       direction (the seeds after step 2's) and, where the flat selection has not, its
       ``confirm_trials`` flat confirmation trials; among those that still walk straight in
       >= :data:`GOAL_FLAT` of them (all candidates when none does), the best worst direction
       of the second push figures is selected.

    The figures of an earlier ``selection_push.json`` of the same policy files and trials are
    reused, so that selecting again (the run went on, or more candidates) costs only the new
    trials."""
    run = Path(run_dir)
    if min(push_trials, confirm_push_trials, confirm) < 1:
        raise ValueError(
            "push_trials, confirm_push_trials and confirm must be >= 1, got "
            f"{push_trials}, {confirm_push_trials} and {confirm}"
        )
    flat = select_policy(run, trials, first_seed, workers, echo, confirm, confirm_trials)
    rows = [dict(r) for r in flat["policies"]]
    for r in rows:
        if r["policy"] == flat["selected"]["policy"]:
            r["flat_selected"] = True
    gate = [r for r in rows if r["success_rate"] >= GOAL_FLAT] or rows
    earlier = _earlier(run)
    push = {"force": PUSH_FORCE, "trials": push_trials, "first_seed": PUSH_SEED}
    _measure(run, gate, "push_rates", ("push", push), earlier, workers, echo)
    for r in gate:
        r["push_worst"], r["push_mean"] = _score(r["push_rates"])
    ranked = sorted(
        gate, key=lambda r: (r["push_worst"], r["push_mean"], r["success_rate"], r["step"])
    )
    candidates = ranked[::-1][:confirm]
    again = {"candidates": len(candidates), "trials": confirm_push_trials}
    again["first_seed"] = PUSH_SEED + push_trials
    _measure(run, candidates, "confirm_push_rates", ("push_confirm", again), earlier, workers, echo)
    _reuse_flat_confirm(candidates, flat["confirm"], earlier)
    flat_todo = [str(run / r["policy"]) for r in candidates if "confirm_success_rate" not in r]
    if flat_todo:
        figures = flat_rates(flat_todo, confirm_trials, first_seed + trials, workers, echo)
        for r in candidates:
            if str(run / r["policy"]) in figures:
                r["confirm_success_rate"], r["confirm_distance_mean"] = figures[
                    str(run / r["policy"])
                ]
    for r in candidates:
        r["confirm_push_worst"], r["confirm_push_mean"] = _score(r["confirm_push_rates"])
    straight = [r for r in candidates if r["confirm_success_rate"] >= GOAL_FLAT] or candidates
    best = max(
        straight,
        key=lambda r: (
            r["confirm_push_worst"],
            r["confirm_push_mean"],
            r["confirm_success_rate"],
            r["step"],
        ),
    )
    with atomic_file(run / PUSH_SELECTED_NAME) as tmp:
        shutil.copyfile(run / best["policy"], tmp)
    result = {
        "criterion": PUSH_CRITERION,
        "trials": trials,
        "first_seed": first_seed,
        "confirm": flat["confirm"],
        "gate": GOAL_FLAT,
        "push": push,
        "push_confirm": again,
        "selected": best,
        "policies": rows,
    }
    write_text_atomic(run / PUSH_SELECTION_NAME, json.dumps(result, indent=2))
    return result


def _earlier(run: Path) -> dict[str, Any]:
    try:
        earlier = json.loads((run / PUSH_SELECTION_NAME).read_text())
    except (OSError, ValueError):
        return {}
    return earlier if isinstance(earlier, dict) else {}


def _earlier_rows(
    earlier: dict[str, Any], where: str, settings: dict[str, Any]
) -> dict[tuple[str, str | None], dict[str, Any]]:
    """``earlier``'s policy rows by (policy, SHA-256), where it is a push selection whose
    ``where`` round ran the same trials as ``settings`` (its number of candidates aside);
    otherwise none."""
    same = {k: v for k, v in earlier.get(where, {}).items() if k != "candidates"}
    mine = {k: v for k, v in settings.items() if k != "candidates"}
    if earlier.get("criterion") != PUSH_CRITERION or same != mine:
        return {}
    return {(r["policy"], r.get("sha256")): r for r in earlier["policies"]}


def _reuse_flat_confirm(
    rows: list[dict[str, Any]], confirm: dict[str, Any], earlier: dict[str, Any]
) -> None:
    """Fill the flat confirmation figures of ``rows`` that lack them from ``earlier``'s rows
    of the same file, where it ran the same confirmation trials."""
    old = _earlier_rows(earlier, "confirm", confirm)
    for r in rows:
        found = old.get((r["policy"], r.get("sha256")), {})
        if "confirm_success_rate" not in r and "confirm_success_rate" in found:
            r["confirm_success_rate"] = found["confirm_success_rate"]
            r["confirm_distance_mean"] = found["confirm_distance_mean"]


def _measure(
    run: Path,
    rows: list[dict[str, Any]],
    key: str,
    round_: tuple[str, dict[str, Any]],
    earlier: dict[str, Any],
    workers: int | None,
    echo: Callable[[str], None],
) -> None:
    """Fill ``row[key]`` (rates per direction) for every row: from ``earlier`` where it holds
    them for the same file (SHA-256) and the same trials (``round_``: the table's key for the
    round's settings, and those settings), otherwise by :func:`push_rates`."""
    where, settings = round_
    old = _earlier_rows(earlier, where, settings)
    todo = []
    for r in rows:
        found = old.get((r["policy"], r.get("sha256")), {})
        if key in found:
            r[key] = found[key]
        else:
            todo.append(str(run / r["policy"]))
    if len(todo) < len(rows):
        echo(f"{key}: {len(rows) - len(todo)} policies' figures reused")
    if todo:
        figures = push_rates(todo, settings["trials"], settings["first_seed"], workers, echo)
        for r in rows:
            if str(run / r["policy"]) in figures:
                r[key] = figures[str(run / r["policy"])]
