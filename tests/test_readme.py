"""The README stays short, and its result tables are generated from the committed runs."""

from __future__ import annotations

import sys
from pathlib import Path

from rewdecomp.studies.aida.challenges import readme_with_tables

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def test_the_readme_is_short_and_starts_with_the_two_commands():
    text = README.read_text()
    assert len(text.splitlines()) <= 150
    quickstart = text[text.index("## Quickstart") : text.index("## The core")]
    assert "make table" in quickstart and "make test" in quickstart


def test_the_mujoco_summary_is_generated_from_the_committed_runs(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    sys.modules.pop("readme_tables", None)
    from readme_tables import RESULTS, mujoco_summary

    assert (RESULTS / "mujoco_summary.md").read_text() == mujoco_summary(RESULTS)
    assert "<!-- table: docs/results/mujoco_summary.md -->" in README.read_text()
    assert README.read_text() == readme_with_tables(README.read_text(), README.parent)


def test_each_summary_family_shows_one_budget_with_enough_seeds(monkeypatch, tmp_path):
    import json

    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    sys.modules.pop("readme_tables", None)
    from readme_tables import mujoco_summary

    def runs(algo: str, steps: int, values: list[float], first: int = 0) -> list[dict]:
        return [
            {
                "algo": algo,
                "env": "Hopper-v5",
                "seed": first + s,
                "status": "done",
                "steps": steps,
                "best_return": v,
            }
            for s, v in enumerate(values)
        ]

    folders = {
        "quick-a": runs("ppo", 300_000, [1.0, 2.0, 3.0])
        + runs("hdppo", 300_000, [4.0, 5.0, 6.0])
        + runs("ddpg", 60_000, [5.0])
        + runs("hdpg", 60_000, [2.0, 4.0]),
        "paper-a": runs("ppo", 1_000_000, [10.0, 20.0])
        + runs("hdppo", 1_000_000, [7.0, 8.0, 9.0])
        + runs("mhppo", 1_000_000, [7.0])
        + runs("hdpg", 1_000_000, [3000.0]),
    }
    for name, records in folders.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "runs.json").write_text(json.dumps(records))
    summary = mujoco_summary(tmp_path)
    # PPO has two seeds at 1M: the family stays at 300k, where both methods have three
    assert "| PPO | 2.0 ± 0.8 (n=3, 300k) |" in summary
    assert "| HD-PPO | 5.0 ± 0.8 (n=3, 300k) |" in summary
    # one HDPG seed at 1M does not lift the DDPG family off the budget where all its methods ran
    assert "| DDPG | 5.0 ± 0.0 (n=1, 60k) |" in summary
    assert "| HDPG | 3.0 ± 1.0 (n=2, 60k) |" in summary
    assert "1M)" not in summary and "MH-PPO" not in summary

    (tmp_path / "paper-b").mkdir()
    (tmp_path / "paper-b" / "runs.json").write_text(json.dumps(runs("ppo", 1_000_000, [30.0], 2)))
    summary = mujoco_summary(tmp_path)
    assert "| PPO | 20.0 ± 8.2 (n=3, 1M) |" in summary
    assert "| HD-PPO | 8.0 ± 0.8 (n=3, 1M) |" in summary
    assert "300k)" not in summary


def test_every_doc_the_readme_links_exists():
    import re

    for target in re.findall(r"\]\(((?:docs/)[^)#]+)\)", README.read_text()):
        assert (ROOT / target).exists(), target
