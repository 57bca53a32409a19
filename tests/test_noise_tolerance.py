"""Exploration-noise tolerance of AIDA's reference behaviours, and its committed table."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rewdecomp.studies.aida.noise_tolerance import (
    noise_tolerance,
    noisy_rollout,
    tolerance_markdown,
)

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "aida"


def test_without_noise_the_references_stand_and_walk():
    stand = noisy_rollout("stand", "gaussian", 0.0, seed=0)
    walk = noisy_rollout("zmp-tall", "ou", 0.0, seed=0)
    assert not stand["fell"] and stand["steps"] == 250 and abs(stand["x"]) < 0.02
    assert not walk["fell"] and walk["x"] > 1.0 and walk["return"] > stand["return"]


def test_gaussian_noise_of_a_fifth_topples_the_stand_pose():
    """0.14 rad of i.i.d. noise per joint and control step (sigma 0.2 at action scale 0.7)."""
    rows = noise_tolerance(("stand",), ("gaussian",), (0.0, 0.2), seeds=range(3))
    assert [r["noise"] for r in rows] == ["none", "gaussian"]
    assert rows[0]["falls"] == 0 and rows[1]["falls"] == 3
    assert rows[1]["steps"] < 250 and rows[1]["return"] < rows[0]["return"]


def test_rollouts_are_seeded_and_inputs_checked():
    assert noisy_rollout("stand", "ou", 0.2, seed=4) == noisy_rollout("stand", "ou", 0.2, seed=4)
    with pytest.raises(ValueError, match="behaviour must be one of"):
        noisy_rollout("run", "ou", 0.1, seed=0)
    with pytest.raises(ValueError, match="noise must be one of"):
        noisy_rollout("stand", "pink", 0.1, seed=0)


@pytest.mark.heavy
def test_committed_table_is_generated_from_its_json():
    """The Markdown is the JSON's rows, and two of the rows are what the env gives today."""
    data = json.loads((RESULTS / "noise_tolerance.json").read_text())
    assert (RESULTS / "noise_tolerance.md").read_text() == tolerance_markdown(data["rows"])
    picked = [
        r
        for r in data["rows"]
        if r["behaviour"] == "stand" and r["noise"] == "gaussian" and r["sigma"] in (0.05, 0.1)
    ]
    assert len(picked) == 2
    fresh = noise_tolerance(("stand",), ("gaussian",), (0.05, 0.1), range(picked[0]["episodes"]))
    for old, new in zip(picked, fresh):
        assert old == pytest.approx(new)
