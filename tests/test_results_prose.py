"""The figures that the prose quotes about the Hopper-v5 300k comparison are what its committed
runs give: every "mean ± std", every per-seed triple, every "t …, permutation p …" and the count
of finished runs, in docs/results/README.md and docs/td3_sac.md."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from rewdecomp.studies.mujoco_table.report import METRICS, comparison_table

ROOT = Path(__file__).resolve().parents[1]
MEDIUM = ROOT / "docs" / "results" / "medium-hopper-v5"
NUMBER = r"\d{1,3}(?:,\d{3})*"


def _records() -> list[dict]:
    return [r for r in json.loads((MEDIUM / "runs.json").read_text()) if r["status"] == "done"]


def _scores(metric: str) -> dict[str, np.ndarray]:
    by_algo: dict[str, list[tuple[int, float]]] = {}
    for r in _records():
        by_algo.setdefault(r["algo"], []).append((r["seed"], float(r[metric])))
    return {a: np.array([v for _, v in sorted(runs)]) for a, runs in by_algo.items()}


def _passages() -> dict[str, str]:
    results = (ROOT / "docs" / "results" / "README.md").read_text()
    start = results.index("## `medium-hopper-v5/`")
    td3_sac = (ROOT / "docs" / "td3_sac.md").read_text()
    bullet = td3_sac.index("- Hopper-v5 at 300k steps")
    return {
        "docs/results/README.md": results[start : results.index("\n## ", start + 1)],
        "docs/td3_sac.md": re.split(r"\n(?:- |\n)", td3_sac[bullet:])[0],
    }


PASSAGES = _passages()


def _allowed_mean_stds() -> set[tuple[str, str]]:
    return {
        (f"{x.mean():,.0f}", f"{x.std():,.0f}")
        for metric in METRICS
        for x in _scores(metric).values()
        if len(x) > 1
    }


def _allowed_tests() -> set[tuple[str, str]]:
    """(Welch's t, permutation p) of every row of the report's own comparison tables."""
    rows = [
        row.split("|")
        for metric in METRICS
        for row in comparison_table(_records(), metric).splitlines()[2:]
    ]
    return {(cells[4].strip(), cells[5].split()[0]) for cells in rows}


@pytest.mark.parametrize("name", PASSAGES)
def test_quoted_means_and_spreads_are_the_runs(name):
    quoted = re.findall(rf"({NUMBER}) ± ({NUMBER})", PASSAGES[name])
    assert len(quoted) >= 4, f"{name}: the passage quoting the Hopper-v5 300k figures moved"
    stale = set(quoted) - _allowed_mean_stds()
    assert not stale, f"{name} quotes mean ± std not in medium-hopper-v5/runs.json: {stale}"


@pytest.mark.parametrize("name", PASSAGES)
def test_quoted_seed_triples_are_the_runs(name):
    allowed = {
        tuple(f"{v:,.0f}" for v in x)
        for metric in METRICS
        for x in _scores(metric).values()
        if len(x) == 3
    }
    quoted = re.findall(rf"\(({NUMBER}), ({NUMBER}), ({NUMBER})\)", PASSAGES[name])
    stale = set(quoted) - allowed
    assert not stale, f"{name} quotes per-seed returns not in runs.json: {stale}"


@pytest.mark.parametrize("name", PASSAGES)
def test_quoted_tests_are_the_runs(name):
    quoted = re.findall(r"t (-?\d+\.\d\d), permutation p (\d\.\d\d)", PASSAGES[name])
    stale = set(quoted) - _allowed_tests()
    assert not stale, f"{name} quotes a Welch t / permutation p the runs do not give: {stale}"


@pytest.mark.parametrize("name", PASSAGES)
def test_quoted_run_count_is_the_runs(name):
    for done, _ in re.findall(r"(\d+) of (?:the )?(\d+) runs", PASSAGES[name]):
        assert int(done) == len(_records()), f"{name}: {done} runs done, runs.json has more"


def test_the_checks_can_fail():
    assert _allowed_mean_stds() and _allowed_tests()
    assert ("9,999", "1") not in _allowed_mean_stds()
    assert ("9.99", "0.01") not in _allowed_tests()
