"""What the README and docs/aida.md state of the runs started from the ZMP walker is what their
committed records and generated report hold."""

import json
import re
from pathlib import Path

from rewdecomp.studies.aida.seed_challenges import comparison_runs

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results" / "aida"


def landed() -> dict[str, list[Path]]:
    by_algo: dict[str, list[Path]] = {}
    for run in comparison_runs(RESULTS, "zmp_v3"):
        algo = json.loads((run / "config.json").read_text())["algo"]
        by_algo.setdefault(algo, []).append(run)
    return by_algo


def paragraph(text: str, start: str) -> str:
    i = text.index(start)
    return text[i : text.index("\n\n", i)]


def test_the_seed_counts_stated_are_the_landed_records():
    by_algo = landed()
    assert set(by_algo) == {"hdpg", "mhddpg"}
    counts = f"seeds landed: HDPG {len(by_algo['hdpg'])}, MHDDPG {len(by_algo['mhddpg'])}"
    readme = " ".join((ROOT / "README.md").read_text().split())
    aida = " ".join((ROOT / "docs" / "aida.md").read_text().split())
    assert counts in readme and counts in aida


def test_every_landed_policy_walks_straight_in_every_flat_trial_as_the_readme_says():
    for runs in landed().values():
        for run in runs:
            rows = json.loads((run / "challenges.json").read_text())
            flat = next(r for r in rows if r["challenge"] == "flat")
            assert (flat["trials"], flat["success_rate"]) == (100, 1.0), run.name


def test_the_docs_paragraph_quotes_the_report_and_the_teachers_table():
    text = (ROOT / "docs" / "aida.md").read_text()
    para = paragraph(text, "From the closed-loop ZMP walker's demonstrations instead")
    sources = (RESULTS / "zmp_v3_runs.md").read_text()
    sources += (RESULTS / "benchmark" / "headline.md").read_text()
    quoted = re.findall(r"\d+\.\d+", para)
    assert len(quoted) >= 10
    for figure in quoted:
        assert figure in sources, figure
