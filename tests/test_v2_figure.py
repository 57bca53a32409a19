"""The comparison's figure reads the committed records and is written where v2_runs.md shows it."""

import json
import re
from pathlib import Path

import pytest

from rewdecomp.studies.aida.seed_challenges import comparison_runs
from rewdecomp.studies.aida.training_report import (
    V2_ALGOS,
    V2_FIGURE,
    v2_distances,
    write_comparison_figure,
)
from rewdecomp.studies.aida.v2_figure import mean_curve, plot_v2_comparison, v2_curves

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "aida"


def test_figure_data_are_the_committed_records():
    runs = comparison_runs(RESULTS)
    curves = v2_curves(runs, V2_ALGOS)
    assert list(curves) == [a for a in V2_ALGOS if a in curves]
    for folder in runs:
        config = json.loads((folder / "config.json").read_text())
        evaluations = json.loads((folder / "metrics.json").read_text())["evaluations"]
        steps, returns = curves[config["algo"]][config["seed"]]
        assert steps == [e["step"] for e in evaluations]
        assert returns == [e["mean"] for e in evaluations]
    # the right panel's means are the per-learner distances v2_runs.md states
    text = (RESULTS / "v2_runs.md").read_text()
    for algo, per_seed in v2_distances(runs).items():
        mean = sum(per_seed.values()) / len(per_seed)
        row = re.search(rf"^\| {algo} \| {len(per_seed)} \| [^|]+\| [^|]+\| ([-\d.]+)", text, re.M)
        assert row is not None, algo
        assert float(row.group(1)) == pytest.approx(mean, abs=0.005)
    assert f"]({V2_FIGURE})" in text
    assert (RESULTS / V2_FIGURE).stat().st_size > 20_000


def test_mean_curve_uses_the_steps_every_seed_reached():
    steps, mean = mean_curve({0: ([1, 2, 3], [1.0, 2.0, 3.0]), 1: ([1, 2], [3.0, 4.0])})
    assert steps.tolist() == [1, 2]
    assert mean.tolist() == [2.0, 3.0]


def test_plot_writes_a_png_and_refuses_nothing(tmp_path):
    curves = {
        "hdpg": {0: ([25_000, 50_000], [-80.0, -60.0]), 1: ([25_000, 50_000], [-70.0, -50.0])}
    }
    path = plot_v2_comparison(curves, {"hdpg": {0: 1.2, 1: 0.4}}, tmp_path / "f.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png"]
    with pytest.raises(ValueError, match="no run with evaluations"):
        plot_v2_comparison({}, {}, tmp_path / "g.png")
    assert write_comparison_figure(tmp_path) is None
    assert not (tmp_path / V2_FIGURE).exists()
