"""The Stable-Baselines3 peer runs land in the grid's result format and in its report."""

import json

import pytest
from helpers import load_example

from rewdecomp.experiments.report import write_report

pytest.importorskip("stable_baselines3")


def test_sb3_runs_are_grid_records_in_the_report(tmp_path, monkeypatch, capsys):
    example = load_example("sb3_baseline")
    args = ["--algos", "td3", "sac", "--seeds", "0", "--steps", "600", "--eval-every", "300"]
    args += ["--eval-episodes", "1", "--out", str(tmp_path)]
    monkeypatch.setattr("sys.argv", ["sb3_baseline.py", *args])
    example.main()
    assert "Hopper-v5/sb3-td3/seed0 step 300 of 600: test return" in capsys.readouterr().out
    for algo in ("td3", "sac"):
        record = json.loads(
            (tmp_path / "runs" / "Hopper-v5" / f"sb3-{algo}" / "seed0" / "result.json").read_text()
        )
        assert record["status"] == "done" and record["num_steps"] == 600
        assert [e["step"] for e in record["evaluations"]] == [300, 600]
        assert set(record["final_components"]) == {"forward", "ctrl", "healthy"}
    table = write_report(tmp_path)["markdown"].read_text()
    assert "| SB3 TD3 |" in table and "| SB3 SAC |" in table
