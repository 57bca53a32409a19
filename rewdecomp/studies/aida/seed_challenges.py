"""Every challenge trial of a landed run's selected policy, kept beside the run's records.

A run's records folder (``examples/aida_keep_records.py``) holds ``selected.pt``;
:func:`benchmark_selected` runs it through every setting of the paper's challenges (the
benchmark's seeds, 100 trials per setting by default) and writes

- ``challenges.csv.gz``: every trial (:func:`~rewdecomp.studies.aida.challenges.trials_csv`,
  controller named by the folder), gzip with no timestamp so that a rerun writes the same bytes;
- ``challenges.json``: the summary rows (:func:`~rewdecomp.studies.aida.challenges.summarise`).

Finished trials go to ``challenges.partial.csv`` after every chunk, so an interrupted run resumes
where it stopped; the partial file goes once both outputs are written.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from rewdecomp.studies.aida.challenges import (
    CHALLENGES,
    HEADLINE,
    MIN_DISTANCE,
    Trial,
    parse_trials_csv,
    run_trials,
    summarise,
    trials_csv,
    trials_for,
)
from rewdecomp.studies.aida.gait_metrics import STRAIGHT_LIMITS
from rewdecomp.studies.aida.stats import comparable_pairs, difference_cells, mean_sd
from rewdecomp.studies.power import detectable_difference, pooled_sd, seeds_cell
from rewdecomp.training.checkpoint import atomic_file, write_text_atomic

TRIALS_FILE = "challenges.csv.gz"
SUMMARY_FILE = "challenges.json"
PARTIAL_FILE = "challenges.partial.csv"
#: Trials run between two saves of the partial file.
CHUNK = 300


#: The AIDA variants the comparison trains on, each with its runs and report.
REWARDS = ("v2", "v3")


def variant_id(reward: str) -> str:
    """The registered env id of a reward of :data:`REWARDS`: ``"rewdecomp/AidaWalk-v3"``."""
    return f"rewdecomp/AidaWalk-{reward}"


def comparison_runs(results: str | os.PathLike[str], reward: str = "v2") -> list[Path]:
    """The committed runs of the comparison on ``rewdecomp/AidaWalk-<reward>`` (``reward`` may
    be a runs' label, ``"zmp_v3"``): ``results/training/<reward>_<algo>_s<seed>``, sorted (so
    ``"zmp_v3"`` leaves out ``zmp_v3_push_*``)."""
    pattern = re.compile(rf"{re.escape(reward)}_[a-z0-9]+_s\d+")
    folders = (Path(results) / "training").glob(f"{reward}_*")
    return sorted(p for p in folders if p.is_dir() and pattern.fullmatch(p.name))


def _key(record: dict[str, Any]) -> tuple[str, float, str, int]:
    """What identifies a trial, from its record or (``dataclasses.asdict``) its Trial."""
    return (record["challenge"], float(record["value"]), record["direction"], int(record["seed"]))


def _trial_key(trial: Trial) -> tuple[str, float, str, int]:
    return _key(dataclasses.asdict(trial))


def benchmark_selected(
    folder: str | os.PathLike[str],
    trials: int = 100,
    workers: int | None = None,
    challenges: Sequence[str] = CHALLENGES,
    controller: str | None = None,
    echo: Callable[[str], None] = print,
) -> list[dict[str, Any]]:
    """Run ``folder/selected.pt`` (or ``controller``, e.g. ``"stand"``) through ``challenges``,
    ``trials`` seeded trials per setting (seeds 0 to trials - 1), resuming from
    ``folder/challenges.partial.csv``; write :data:`TRIALS_FILE` and :data:`SUMMARY_FILE` and
    return the summary rows. Raises FileNotFoundError when the folder has no selected policy."""
    folder = Path(folder)
    if controller is None:
        policy = folder / "selected.pt"
        if not policy.exists():
            raise FileNotFoundError(
                f"{policy} not found: keep the run's records with examples/aida_keep_records.py "
                "after examples/select_policy.py"
            )
        controller = str(policy)
    todo = trials_for(controller, challenges, trials)
    partial = folder / PARTIAL_FILE
    done: list[dict[str, Any]] = []
    if partial.exists():
        wanted = {_trial_key(t) for t in todo}
        done = [r for r in parse_trials_csv(partial.read_text()) if _key(r) in wanted]
        echo(f"{partial}: {len(done)} of {len(todo)} trials already run")
    finished = {_key(r) for r in done}
    left = [t for t in todo if _trial_key(t) not in finished]
    for start in range(0, len(left), CHUNK):
        done += run_trials(left[start : start + CHUNK], workers, echo)
        write_text_atomic(partial, trials_csv(done))
    order = {_trial_key(t): i for i, t in enumerate(todo)}
    records = sorted(done, key=lambda r: order[_key(r)])
    for r in records:
        r["controller"] = folder.name
    text = trials_csv(records)
    with atomic_file(folder / TRIALS_FILE) as tmp:
        tmp.write_bytes(gzip.compress(text.encode(), mtime=0))
    # from the text as kept, so that the summary is what a reader of the file recomputes
    rows = summarise(parse_trials_csv(text))
    write_text_atomic(folder / SUMMARY_FILE, json.dumps(rows, indent=1) + "\n")
    partial.unlink(missing_ok=True)
    return rows


def read_challenge_trials(folder: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The trial records :func:`benchmark_selected` kept in ``folder``."""
    path = Path(folder) / TRIALS_FILE
    with gzip.open(path, "rt") as f:
        return parse_trials_csv(f.read())


def read_challenge_summary(folder: str | os.PathLike[str]) -> list[dict[str, Any]] | None:
    """The summary rows kept in ``folder``, or None before its challenge trials have run."""
    path = Path(folder) / SUMMARY_FILE
    return json.loads(path.read_text()) if path.exists() else None


#: The settings each run's line shows: (label, challenge, direction, value).
SHOWN = (
    ("flat", "flat", "", 0.0),
    ("10 N fwd", "push", "forward", 10.0),
    ("10 N bwd", "push", "backward", 10.0),
    ("10 N left", "push", "left", 10.0),
    ("10 N right", "push", "right", 10.0),
    ("obstacle 0.6 cm", "obstacle", "", 0.6),
    ("slope 6°", "slope", "", 6.0),
)
#: The comparison's goal for one seed: a flat-ground success rate of at least this ...
GOAL_FLAT = 0.9
#: ... and at least this share of 10 N pushes recovered in every direction.
GOAL_PUSH = 0.5
PUSH_DIRECTIONS_SHOWN = ("forward", "backward", "left", "right")


def _rate(rows: list[dict[str, Any]], challenge: str, direction: str, value: float) -> dict:
    for row in rows:
        if (row["challenge"], row["direction"], float(row["value"])) == (
            challenge,
            direction,
            value,
        ):
            return row
    raise KeyError(f"no {challenge} {direction} {value} row in the challenge summary")


def seed_figures(rows: list[dict[str, Any]]) -> dict[str, float]:
    """One seed's figures from its summary rows: the success rate of every :data:`SHOWN`
    setting, ``flat x (m)`` (the mean flat-ground distance), ``worst 10 N`` (the lowest of the
    four 10 N push directions) and ``goal`` (1.0 when flat >= :data:`GOAL_FLAT` and worst 10 N
    >= :data:`GOAL_PUSH`, else 0.0)."""
    out = {label: _rate(rows, *setting)["success_rate"] for label, *setting in SHOWN}
    out["worst 10 N"] = min(
        _rate(rows, "push", d, 10.0)["success_rate"] for d in PUSH_DIRECTIONS_SHOWN
    )
    out["goal"] = float(out["flat"] >= GOAL_FLAT and out["worst 10 N"] >= GOAL_PUSH)
    out["flat x (m)"] = _rate(rows, "flat", "", 0.0)["distance_mean"]
    return out


NOT_KEPT = "its selected policy was not kept with its records"
#: The per-learner table's columns: keys of :func:`seed_figures`.
LEARNER_COLUMNS = ("flat", "worst 10 N", "obstacle 0.6 cm", "slope 6°", "flat x (m)")


def seed_figures_by_algo(
    runs: Sequence[Path], figures: Callable[[list[dict[str, Any]]], Any] = seed_figures
) -> dict[str, list[Any]]:
    """Per learner, ``figures`` (:func:`seed_figures`) of each run of ``runs`` with its
    challenge trials."""
    summaries = [(r, read_challenge_summary(r)) for r in runs]
    return _by_algo([(r, rows) for r, rows in summaries if rows is not None], figures)


def _by_algo(
    kept: Sequence[tuple[Path, list[dict[str, Any]]]],
    figures: Callable[[list[dict[str, Any]]], Any] = seed_figures,
) -> dict[str, list[Any]]:
    """Per learner (its run's config.json), ``figures`` (:func:`seed_figures`) of each (run,
    summary rows)."""
    by_algo: dict[str, list[Any]] = {}
    for folder, rows in kept:
        algo = json.loads((folder / "config.json").read_text())["algo"]
        by_algo.setdefault(algo, []).append(figures(rows))
    return by_algo


def learner_table(by_algo: dict[str, list[dict[str, float]]], algos: Sequence[str]) -> list[str]:
    """One row per learner of ``algos`` in ``by_algo`` (:func:`seed_figures_by_algo`): its
    seeds, the mean ± sd over seeds of each :data:`LEARNER_COLUMNS` figure, and the seeds that
    meet the goal."""
    lines = [
        "| learner | seeds | " + " | ".join(LEARNER_COLUMNS) + " | goal met |",
        "|---|---|" + "---|" * (len(LEARNER_COLUMNS) + 1),
    ]
    for algo in [a for a in algos if a in by_algo]:
        seeds = by_algo[algo]
        cells = [mean_sd([s[k] for s in seeds], 2) for k in LEARNER_COLUMNS]
        met = int(sum(s["goal"] for s in seeds))
        lines.append(f"| {algo} | {len(seeds)} | {' | '.join(cells)} | {met} of {len(seeds)} |")
    return lines


def headline_rates(rows: list[dict[str, Any]]) -> list[list[float | None]]:
    """The success rates of summary ``rows`` at each :data:`~rewdecomp.studies.aida.challenges.
    HEADLINE` column's settings (sideward: left and right pooled; None where a setting was not
    run)."""
    rates = {(r["challenge"], r["direction"], float(r["value"])): r["success_rate"] for r in rows}
    return [[rates.get((ch, d, v)) for d, v in settings] for *_, ch, settings in HEADLINE]


def _headline_cell(values: Sequence[float | None], spread: bool) -> str:
    """Over seeds: the mean (``spread``: ± sd) of the values present, "-" for none."""
    present = [v for v in values if v is not None]
    if not present:
        return "-"
    return mean_sd(present, 2) if spread else f"{sum(present) / len(present):.2f}"


def learner_headline(
    runs: Sequence[Path],
    algos: Sequence[str],
    reference: dict[str, list[dict[str, Any]]] | None = None,
    spread: bool = False,
) -> list[str]:
    """The benchmark's headline settings (:data:`~rewdecomp.studies.aida.challenges.HEADLINE`),
    one row per ``reference`` controller (its summary rows, e.g. the ZMP walker's) and per
    learner of ``algos`` with challenge trials among ``runs``: its seeds and the mean success
    rate over them (``spread``: mean ± sd; "-" for a setting none of its seeds ran)."""
    per_algo = seed_figures_by_algo(runs, headline_rates)
    lines = [
        "| controller | seeds | " + " | ".join(h[0] for h in HEADLINE) + " |",
        "|---|---|" + "---|" * len(HEADLINE),
    ]
    table = [(name, "-", [headline_rates(rows)]) for name, rows in (reference or {}).items()]
    table += [(a, str(len(per_algo[a])), per_algo[a]) for a in algos if a in per_algo]
    for name, seeds, rates in table:
        cells = [
            " / ".join(
                _headline_cell([s[c][i] for s in rates], spread) for i in range(len(settings))
            )
            for c, (*_, settings) in enumerate(HEADLINE)
        ]
        lines.append(f"| {name} | {seeds} | {' | '.join(cells)} |")
    return lines


def challenge_lines(
    runs: Sequence[Path], algos: Sequence[str], pairs: Sequence[tuple[str, str]]
) -> list[str]:
    """The comparison's challenge tables for the runs of ``runs`` that have their challenge
    trials: one line per run (success rate [Wilson 95% interval over its trials] of each
    :data:`SHOWN` setting), one per learner (mean ± sd over seeds, the seeds that meet the
    goal) and, for each pair with two seeds or more on both sides, the difference of means of
    the flat and worst-10 N success rates and of the flat distance, with its bootstrap interval
    and the two-sided permutation p over seeds."""
    summaries = [(r, read_challenge_summary(r)) for r in runs]
    kept = [(r, rows) for r, rows in summaries if rows is not None]
    if not kept:
        return ["", "Challenge trials of the selected policies: none yet."]
    missing = [
        f"{r.name} ({'trials pending' if (r / 'selected.pt').exists() else NOT_KEPT})"
        for r, rows in summaries
        if rows is None
    ]
    trials = {row["trials"] for _, rows in kept for row in rows if row["direction"] != "sideward"}
    lines = [
        "",
        f"Challenge trials of the selected policies ({', '.join(map(str, sorted(trials)))} "
        "trials per setting, the benchmark's seeds; success as the benchmark counts it: no "
        "fall and a straight walk without flight phases, see README.md), success rate "
        "[95% interval over trials], and on flat ground the distance walked (mean ± sd, m) and "
        "the share of control steps with no foot down:",
        "",
        "| run | " + " | ".join(label for label, *_ in SHOWN) + " | flat: x (m) | flat: airborne |",
        "|---|" + "---|" * (len(SHOWN) + 2),
    ]
    for folder, rows in kept:
        cells = []
        for _, *setting in SHOWN:
            row = _rate(rows, *setting)
            cells.append(f"{row['success_rate']:.2f} [{row['ci_low']:.2f}, {row['ci_high']:.2f}]")
        flat = _rate(rows, "flat", "", 0.0)
        cells += [
            f"{flat['distance_mean']:.2f} ± {flat['distance_std']:.2f}",
            f"{flat['airborne_mean']:.1%}",
        ]
        lines.append(f"| {folder.name} | {' | '.join(cells)} |")
    by_algo = _by_algo(kept)
    if missing:
        lines += ["", f"Without challenge trials: {', '.join(missing)}."]
    lines += [
        "",
        f"Per learner over seeds (mean ± sd of the success rates; worst 10 N: the lowest of the "
        f"four directions; goal: flat >= {GOAL_FLAT:.2f} and every 10 N direction >= "
        f"{GOAL_PUSH:.2f}):",
        "",
        *learner_table(by_algo, algos),
    ]
    shown = comparable_pairs(pairs, by_algo)
    if shown:
        lines += [
            "",
            "Between learners over seeds (B − A of the success rates and of the flat-ground "
            "distance, its 95% bootstrap interval over seeds, and the two-sided permutation p "
            "with the smallest p the seed counts allow):",
            "",
            "| A | B | flat: B − A | interval | p (smallest) | worst 10 N: B − A | interval "
            "| p (smallest) | flat x: B − A (m) | interval | p (smallest) | seeds |",
            "|---|---|" + "---|" * 10,
        ]
        for a, b in shown:
            cells = []
            for key in ("flat", "worst 10 N", "flat x (m)"):
                xa = [s[key] for s in by_algo[a]]
                xb = [s[key] for s in by_algo[b]]
                cells += difference_cells(xa, xb, 2, interval=True)
            lines.append(
                f"| {a} | {b} | {' | '.join(cells)} | {len(by_algo[a])} / {len(by_algo[b])} |"
            )
        lines += power_lines(shown, by_algo, "worst 10 N")
    return lines


def power_lines(
    pairs: Sequence[tuple[str, str]], by_algo: Mapping[str, Sequence[Mapping[str, float]]], key: str
) -> list[str]:
    """What the seeds of each pair can see in ``key``: the pooled sd over seeds, the smallest
    difference the permutation test detects with 80% power at these seed counts, and the seeds
    per learner it would need to detect the observed difference (``rewdecomp.studies.power``;
    normal scores with the pooled sd). No lines when no pair's seeds spread."""
    rows = []
    for a, b in pairs:
        xa, xb = [s[key] for s in by_algo[a]], [s[key] for s in by_algo[b]]
        sd = pooled_sd(xa, xb)
        if sd == 0:
            continue
        diff = sum(xb) / len(xb) - sum(xa) / len(xa)
        detectable = detectable_difference(sd, len(xa), len(xb))
        rows.append(
            f"| {a} | {b} | {diff:+.2f} | {sd:.2f} | "
            + ("-" if math.isinf(detectable) else f"{detectable:.2f}")
            + f" | {len(xa)} / {len(xb)} | {seeds_cell(diff, sd, dash='-')} |"
        )
    if not rows:
        return []
    return [
        "",
        f"What these seeds can see in the {key} direction (the same permutation test at 5%, "
        "simulated on normal scores with the pair's pooled sd over seeds: the smallest "
        "difference it detects in 80% of such comparisons, and the seeds per learner it would "
        "need to detect the observed difference so often if that difference were the true one; "
        "`rewdecomp.studies.power`):",
        "",
        f"| A | B | {key}: B − A | pooled sd | detectable (80% power) | seeds | "
        "seeds each to detect B − A |",
        "|---|---|---|---|---|---|---|",
        *rows,
    ]


#: The label of each :data:`~rewdecomp.studies.aida.gait_metrics.STRAIGHT_LIMITS` bound
#: broken, in the failure table.
LIMIT_LABELS = {
    "yaw_max_deg": "turned > {:g}°",
    "lateral_max_m": "off the line > {:g} m",
    "airborne": "airborne > {:.0%}",
}
#: Why a flat-ground trial is not a success: (label, test on its record), each of
#: :func:`rewdecomp.studies.aida.challenges.trial_success`'s conditions on its own: a fall,
#: too short a walk, and each straight-walk bound broken.
FLAT_FAILURES: tuple[tuple[str, Callable[[dict[str, Any]], bool]], ...] = (
    ("fell", lambda r: bool(r["fell"])),
    (f"< {MIN_DISTANCE['flat']:g} m", lambda r: r["distance"] < MIN_DISTANCE["flat"]),
    *(
        (LIMIT_LABELS[key].format(bound), lambda r, key=key, bound=bound: r[key] > bound)
        for key, bound in STRAIGHT_LIMITS.items()
    ),
)


def flat_failure_shares(records: list[dict[str, Any]]) -> dict[str, float]:
    """The share of ``records``' flat-ground trials that fail each :data:`FLAT_FAILURES`
    condition (a trial may fail several)."""
    flat = [r for r in records if r["challenge"] == "flat"]
    if not flat:
        raise ValueError("no flat-ground trials among the records")
    return {label: sum(test(r) for r in flat) / len(flat) for label, test in FLAT_FAILURES}


def flat_failure_lines(runs: Sequence[Path], algos: Sequence[str]) -> list[str]:
    """Per learner, the mean ± sd over seeds of the share of its selected policies' flat-ground
    trials failing each of success's conditions, for the runs with challenge trials."""
    by_algo: dict[str, list[dict[str, float]]] = {}
    for folder in runs:
        if (folder / TRIALS_FILE).exists():
            algo = json.loads((folder / "config.json").read_text())["algo"]
            shares = flat_failure_shares(read_challenge_trials(folder))
            by_algo.setdefault(algo, []).append(shares)
    if not by_algo:
        return []
    labels = [label for label, _ in FLAT_FAILURES]
    lines = [
        "",
        "Why the flat-ground trials fail: per learner, the share of its selected policies' "
        "flat trials that fail each condition of a success (a trial may fail several; mean ± "
        "sd over seeds):",
        "",
        "| learner | seeds | " + " | ".join(labels) + " |",
        "|---|---|" + "---|" * len(labels),
    ]
    for algo in [a for a in algos if a in by_algo]:
        seeds = by_algo[algo]
        cells = [mean_sd([s[k] for s in seeds], 2) for k in labels]
        lines.append(f"| {algo} | {len(seeds)} | {' | '.join(cells)} |")
    return lines
