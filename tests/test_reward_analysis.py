"""The AIDA reward analysis: what each variant pays for, and the committed tables."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rewdecomp.algos.off_policy import OffPolicyConfig
from rewdecomp.studies.aida.challenges import readme_with_tables
from rewdecomp.studies.aida.reward_analysis import (
    ANALYSED_BEHAVIOURS,
    DEVIATING_BEHAVIOURS,
    REFERENCE_BEHAVIOURS,
    component_returns,
    markdown_from_results,
    ordering_margins,
    reference_returns,
    summary_markdown,
)

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "aida"


@pytest.fixture(scope="module")
def v0_rows():
    return reference_returns("rewdecomp/AidaWalk-v0")


@pytest.fixture(scope="module")
def v1_rows():
    return reference_returns("rewdecomp/AidaWalk-v1")


@pytest.fixture(scope="module")
def deviating_rows():
    """v1, v2 and v3 on every analysed behaviour, the turning and sidestepping walks included."""
    return {
        v: reference_returns(f"rewdecomp/AidaWalk-{v}", behaviours=ANALYSED_BEHAVIOURS)
        for v in ("v1", "v2", "v3")
    }


def test_the_deviating_walks_turn_and_sidestep(deviating_rows):
    by = {r["behaviour"]: r for r in deviating_rows["v2"]}
    for b in DEVIATING_BEHAVIOURS:
        assert not by[b.name]["fell"] and by[b.name]["x"] > 1.0
    assert by["zmp-6cm-turning"]["yaw_max_deg"] > 10 > by["zmp-6cm"]["yaw_max_deg"]
    assert by["zmp-6cm-sidestep"]["lateral_max_m"] > 0.2 > by["zmp-6cm-wide"]["lateral_max_m"]


@pytest.mark.parametrize("variant", ["v2", "v3"])
def test_v2_and_v3_rank_straight_walking_first_in_the_scale_their_preset_trains(
    deviating_rows, variant
):
    """In raw returns, over 10 s and discounted from the start: each straight ZMP walk beats
    the same gait turning or sidestepping, which still beats standing, which beats falling. On
    v1 the same deviations cost under 1 (a pelvis-x step reward hardly sees them); on v2 and
    v3 over 3, several times that."""
    m2 = ordering_margins(deviating_rows[variant], "raw")
    m1 = ordering_margins(deviating_rows["v1"], "raw")
    for other in ("zmp-6cm-turning", "zmp-6cm-sidestep"):
        assert m2[f"straight_minus_{other}"] > 3.0
        assert m1[f"straight_minus_{other}"] < 1.0
    assert m2["deviating_minus_stand"] > 5.0
    assert m2["walk_minus_stand"] > 0.0 and m2["stand_minus_fall"] > 40.0
    discounted = {r["behaviour"]: r["raw_discounted"] for r in deviating_rows[variant]}
    for straight, other in (("zmp-6cm", "zmp-6cm-turning"), ("zmp-6cm-wide", "zmp-6cm-sidestep")):
        assert discounted[straight] > discounted[other] > discounted["stand"]
    assert discounted["stand"] > discounted["fall"]


def test_component_returns_in_both_scales():
    vec = np.array([[0.0, -1.0], [1.0, 0.0]])
    out = component_returns(vec, np.array([-1.0, -1.0]), np.array([1.0, 0.0]), gamma=0.5)
    np.testing.assert_allclose(out["raw"], [0.5, -1.0])
    np.testing.assert_allclose(out["normalized"], [0.5 + 0.5 * 1.0, 0.0 + 0.5 * 1.0])


def test_the_reference_behaviours_do_what_they_say(v1_rows):
    by = {r["behaviour"]: r for r in v1_rows}
    assert [r["behaviour"] for r in v1_rows] == [b.name for b in REFERENCE_BEHAVIOURS]
    assert not by["stand"]["fell"] and abs(by["stand"]["x"]) < 0.02
    assert by["fall"]["fell"] and by["fall"]["steps"] < 20
    walks = [by[n]["x"] for n in ("zmp-4cm", "zmp-6cm", "zmp-9cm")]
    assert walks == sorted(walks) and walks[0] > 0.6
    assert not any(by[n]["fell"] for n in ("zmp-4cm", "zmp-6cm", "zmp-9cm"))


def test_v1_pays_most_for_walking_in_the_scale_its_preset_trains(v1_rows):
    """v1 is trained with the aida-walk preset: the heads learn raw components. There every ZMP
    walk beats standing, the baseline's 6 cm gait by over 10, and standing beats falling by 40."""
    assert OffPolicyConfig.preset("aida-walk").reward_scale == "raw"
    m = ordering_margins(v1_rows, "raw")
    assert m["walk_minus_stand"] > 0.0
    assert m["stand_minus_fall"] > 40.0
    by = {r["behaviour"]: r["raw_sum"] for r in v1_rows}
    assert by["zmp-6cm"] - by["stand"] > 10.0
    assert by["zmp-9cm"] - by["zmp-6cm"] > 10.0  # faster walking pays more
    discounted = {r["behaviour"]: r["raw_discounted"] for r in v1_rows}
    assert discounted["zmp-6cm"] > discounted["stand"] > discounted["fall"]


def test_v0_documents_todays_ordering(v0_rows, v1_rows):
    """The paper's reward as written pays more for standing than for any ZMP walk, raw and
    normalised; min-max normalisation ranks standing first on v1 too (why v1's preset is raw)."""
    for scale in ("raw", "normalized"):
        assert ordering_margins(v0_rows, scale)["walk_minus_stand"] < 0.0
        assert ordering_margins(v0_rows, scale)["stand_minus_fall"] > 0.0
    assert ordering_margins(v1_rows, "normalized")["walk_minus_stand"] < 0.0


@pytest.mark.heavy
def test_committed_tables_match_fresh_rollouts():
    """docs/results/aida/reward_analysis.md is generated from the JSON, and the JSON's figures
    are what the envs give today."""
    results = json.loads((RESULTS / "reward_analysis.json").read_text())
    assert (RESULTS / "reward_analysis.md").read_text() == markdown_from_results(results)
    assert (RESULTS / "reward_summary.md").read_text() == summary_markdown(results)
    aida_md = RESULTS.parents[1] / "aida.md"
    assert aida_md.read_text() == readme_with_tables(aida_md.read_text(), aida_md.parent)
    for res in results.values():
        assert [r["behaviour"] for r in res["rows"]] == [b.name for b in ANALYSED_BEHAVIOURS]
        fresh = reference_returns(res["env_id"], res["env_kwargs"], ANALYSED_BEHAVIOURS)
        for old, new in zip(res["rows"], fresh):
            assert old["behaviour"] == new["behaviour"]
            assert old["steps"] == new["steps"]
            assert old["raw_sum"] == pytest.approx(new["raw_sum"], abs=1e-6)
            assert old["normalized_sum"] == pytest.approx(new["normalized_sum"], abs=1e-6)
