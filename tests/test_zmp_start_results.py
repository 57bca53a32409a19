"""What the README and docs/aida.md state of the runs started from the ZMP walker is what their
committed records and generated report hold."""

import json
import re
from pathlib import Path

from rewdecomp.studies.aida.seed_challenges import comparison_runs

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results" / "aida"


def landed(label: str = "zmp_v3") -> dict[str, list[Path]]:
    by_algo: dict[str, list[Path]] = {}
    for run in comparison_runs(RESULTS, label):
        algo = json.loads((run / "config.json").read_text())["algo"]
        by_algo.setdefault(algo, []).append(run)
    return by_algo


def paragraph(text: str, start: str) -> str:
    i = text.index(start)
    return text[i : text.index("\n\n", i)]


def assert_quotes(para: str, sources: str, at_least: int) -> None:
    """``para`` quotes at least ``at_least`` decimal figures, each found in ``sources``."""
    quoted = re.findall(r"\d+\.\d+", para)
    assert len(quoted) >= at_least
    for figure in quoted:
        assert figure in sources, figure


def seed_counts(by_algo: dict[str, list[Path]]) -> str:
    """The docs' count of landed seeds per learner, in the comparison's order: "seeds landed:
    DDPG 1, MHDDPG 5, HDPG 5"."""
    from rewdecomp.studies.aida.training_report import ZMP_START_ALGOS

    assert set(by_algo) <= set(ZMP_START_ALGOS)
    cells = [f"{a.upper()} {len(by_algo[a])}" for a in ZMP_START_ALGOS if a in by_algo]
    return "seeds landed: " + ", ".join(cells)


def test_the_seed_counts_stated_are_the_landed_records():
    by_algo = landed()
    assert {"hdpg", "mhddpg"} <= set(by_algo)
    counts = seed_counts(by_algo)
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
    assert_quotes(para, sources, at_least=10)


PUSH_PARAGRAPH = "Chosen by the push selection instead"


def test_the_push_selections_seed_counts_and_figures_are_its_reports():
    by_algo = landed("zmp_v3_push")
    counts = f"push selection, {seed_counts(by_algo)}"
    readme = " ".join((ROOT / "README.md").read_text().split())
    aida = " ".join((ROOT / "docs" / "aida.md").read_text().split())
    assert counts in readme and counts in aida
    para = paragraph((ROOT / "docs" / "aida.md").read_text(), PUSH_PARAGRAPH)
    sources = (RESULTS / "zmp_v3_push_runs.md").read_text()
    sources += (RESULTS / "zmp_v3_runs.md").read_text()  # the flat selection's, compared
    sources += (RESULTS / "benchmark" / "headline.md").read_text()  # the teacher's
    assert_quotes(para, sources, at_least=6)
    # each push-selected run is a landed run of the flat selection, chosen from the same policies
    flat = {p.name.removeprefix("zmp_v3_") for runs in landed().values() for p in runs}
    for runs in by_algo.values():
        for run in runs:
            assert run.name.removeprefix("zmp_v3_push_") in flat, run.name
            selection = json.loads((run / "selection.json").read_text())
            assert selection["push"]["first_seed"] >= 1250 and selection["gate"] == 0.9


SHARP_PARAGRAPH = "With the weights' sharpness at 4"


def test_the_sharpness_arms_figures_are_its_reports():
    runs = landed("zmp_v3_b4")
    if not runs:  # the arm has not landed: the docs say nothing of its results
        assert SHARP_PARAGRAPH not in (ROOT / "docs" / "aida.md").read_text()
        return
    para = paragraph((ROOT / "docs" / "aida.md").read_text(), SHARP_PARAGRAPH)
    counts = f"flat selection, seeds landed: HDPG {len(runs['hdpg'])}"
    assert counts in " ".join(para.split())
    push = landed("zmp_v3_b4_push")
    if push:
        counts = f"push selection, seeds landed: HDPG {len(push['hdpg'])}"
        assert counts in " ".join(para.split())
    reports = (
        "zmp_v3_b4_runs.md",
        "zmp_v3_runs.md",
        "zmp_v3_b4_push_runs.md",
        "zmp_v3_push_runs.md",
    )
    sources = "".join((RESULTS / r).read_text() for r in reports if (RESULTS / r).exists())
    assert_quotes(para, sources, at_least=4)


PUSHES_PARAGRAPH = "With random pushes in training"


def test_the_pushes_arms_seed_counts_and_figures_are_its_reports():
    runs = landed("zmp_v3_pt_push")
    text = (ROOT / "docs" / "aida.md").read_text()
    if not runs:  # the arm has not landed: the docs say nothing of its results
        assert PUSHES_PARAGRAPH not in text
        return
    para = paragraph(text, PUSHES_PARAGRAPH)
    assert f"push selection, {seed_counts(runs)}" in " ".join(para.split())
    source = (RESULTS / "zmp_v3_pt_push_runs.md").read_text()
    assert_quotes(para, source, at_least=5)


README_PUSHES = "Trained under random pushes as well"


def test_the_readme_states_the_pushes_arm_as_its_summary_holds_it():
    runs = landed("zmp_v3_pt_push")
    readme = (ROOT / "README.md").read_text()
    if not runs:
        assert README_PUSHES not in readme
        return
    para = " ".join(paragraph(readme, README_PUSHES).split())
    assert f"push selection, {seed_counts(runs)}" in para
    summary = (RESULTS / "zmp_v3_pt_push_summary.md").read_text()
    sources = summary + (RESULTS / "zmp_v3_push_summary.md").read_text()  # the arm without
    assert_quotes(para, sources, at_least=3)
    hdpg = next(line for line in summary.splitlines() if line.startswith("| hdpg |"))
    met = hdpg.rstrip(" |").rsplit("| ", 1)[1]  # "3 of 4"
    assert f"{met} seeds meet the goal" in para
