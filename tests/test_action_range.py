"""The ZMP walkers' joint excursions against the comparison's action range (docs/aida.md)."""

import json
from pathlib import Path

import pytest

from rewdecomp.studies.aida.action_range import (
    joint_excursions,
    largest_excursion,
    markdown_from_results,
)
from rewdecomp.studies.aida.training_report import V2_ACTION_SCALE

RESULTS = Path(__file__).parent.parent / "docs" / "results" / "aida" / "action_range.json"


def committed() -> dict:
    return json.loads(RESULTS.read_text())


def test_the_committed_table_is_generated_from_its_results():
    assert RESULTS.with_suffix(".md").read_text() == markdown_from_results(committed())


@pytest.mark.parametrize("walker", ["zmp", "zmp-open"])
def test_the_committed_excursions_are_what_the_walkers_command(walker):
    stored = next(r for r in committed()["walkers"] if r["walker"] == walker)
    fresh = joint_excursions(walker, stored["seconds"], stored["seed"])
    assert fresh["fell"] == stored["fell"] is False
    assert fresh["distance_m"] == pytest.approx(stored["distance_m"], abs=1e-6)
    assert fresh["low"] == pytest.approx(stored["low"], abs=1e-6)
    assert fresh["high"] == pytest.approx(stored["high"], abs=1e-6)


def test_only_the_open_loop_plan_fits_the_comparison_range():
    results = committed()
    assert results["action_scale"] == V2_ACTION_SCALE
    fits = {r["walker"] for r in results["walkers"] if largest_excursion(r) <= V2_ACTION_SCALE}
    assert fits == {"zmp-open"}
    baseline = next(r for r in results["walkers"] if r["walker"] == "zmp")
    assert 1.2 < largest_excursion(baseline) < 1.3  # stand ± 1.3 rad holds the baseline's gait


def test_an_unknown_walker_is_refused():
    with pytest.raises(ValueError, match="unknown ZMP walker 'zmp-fast'; expected one of zmp,"):
        joint_excursions("zmp-fast", 0.1)
