"""The committed deployment table (docs/results/deploy) is what its trial records give, covers
every committed AIDA policy, and docs/deploy.md includes it."""

from __future__ import annotations

import json
from pathlib import Path

from rewdecomp.studies.aida.challenges import read_trials_csv, readme_with_tables, trial_success
from rewdecomp.studies.aida.deploy_report import SETTINGS, deploy_markdown

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs/results/deploy"


def test_the_table_is_generated_from_the_trials_and_timings():
    records = read_trials_csv(RESULTS / "trials.csv")
    latency = json.loads((RESULTS / "latency.json").read_text())
    assert (RESULTS / "table.md").read_text() == deploy_markdown(records, latency)
    doc = ROOT / "docs/deploy.md"
    assert "<!-- table: results/deploy/table.md -->" in doc.read_text()
    assert doc.read_text() == readme_with_tables(doc.read_text(), doc.parent)


def test_every_committed_policy_has_every_cell_and_stored_success_is_recomputed():
    records = read_trials_csv(RESULTS / "trials.csv")
    committed = {p.stem for p in (ROOT / "examples/checkpoints").glob("aida_*.pt")}
    assert {r["policy"] for r in records} == committed
    latency = json.loads((RESULTS / "latency.json").read_text())
    assert set(latency) == committed
    for policy in committed:
        mine = [r for r in records if r["policy"] == policy]
        assert {r["setting"] for r in mine} == set(SETTINGS)
        assert len(mine) == len(SETTINGS) * 5 * 20  # flat and four push directions, 20 each
        for r in mine:
            assert r["success"] == trial_success(r), (policy, r["setting"], r["seed"])
