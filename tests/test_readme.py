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


def test_every_doc_the_readme_links_exists():
    import re

    for target in re.findall(r"\]\(((?:docs/)[^)#]+)\)", README.read_text()):
        assert (ROOT / target).exists(), target
