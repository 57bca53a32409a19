import json

import pytest

from rewdecomp.control.challenges import (
    Trial,
    run_challenges,
    run_trial,
    trials_for,
    wilson_interval,
)


def test_wilson_interval():
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4)
    assert hi == pytest.approx(0.7634, abs=1e-4)
    assert wilson_interval(0, 3)[0] == 0.0
    assert wilson_interval(3, 3)[1] == 1.0


def test_trial_grid():
    trials = trials_for("zmp", ["push", "obstacle", "slope"], 2)
    assert len(trials) == (4 * 5 + 5 + 5) * 2
    with pytest.raises(ValueError, match="unknown challenge"):
        trials_for("zmp", ["stairs"], 1)


def test_push_topples_the_standing_robot_and_zmp_climbs_a_gentle_slope():
    assert not run_trial(Trial("stand", "push", 14.0, "forward", 0))["success"]
    record = run_trial(Trial("zmp", "slope", 3.0, "", 0))
    assert record["success"]
    assert record["distance"] > 0.9


def test_trials_are_deterministic():
    t = Trial("zmp", "obstacle", 0.6, "", 1)
    assert run_trial(t) == run_trial(t)


def test_run_challenges_writes_tables_and_plots(tmp_path):
    records = run_challenges(["stand"], ["slope"], 1, tmp_path, workers=2, echo=lambda _: None)
    assert len(records) == 5
    rows = json.loads((tmp_path / "summary.json").read_text())
    assert {r["value"] for r in rows} == {3.0, 6.0, 9.0, 12.0, 15.0}
    assert "success rate" in (tmp_path / "summary.md").read_text()
    assert (tmp_path / "success_slope.png").stat().st_size > 5_000
