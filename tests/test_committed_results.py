"""The MuJoCo tables committed under docs/results are what their committed run records give."""

import json
import re
from pathlib import Path

import pytest

from rewdecomp.studies.mujoco_table.report import (
    METRICS,
    comparison_table,
    iqm_table,
    markdown_table,
    pooled_sections,
    seed_table,
)

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
FOLDERS = sorted(p.parent for p in RESULTS.glob("*/runs.json"))


@pytest.mark.parametrize("folder", FOLDERS, ids=[f.name for f in FOLDERS])
def test_committed_table_matches_its_runs(folder):
    records = json.loads((folder / "runs.json").read_text())
    table = (folder / "table.md").read_text()
    for metric in METRICS:
        assert markdown_table(records, metric) in table, metric
        # The IQM's bootstrap is seeded, so it is reproducible from the same records.
        assert iqm_table(records, metric) in table, metric
        assert comparison_table(records, metric) in table, metric
    assert seed_table(records) in table
    pooled = pooled_sections(records)
    assert "\n".join(pooled) in table
    assert ("## Over the envs at once" in table) == bool(pooled)


def test_there_are_committed_tables():
    assert FOLDERS, "no docs/results/*/runs.json found"


PAPER = sorted(RESULTS.glob("paper-*"))


@pytest.mark.parametrize("folder", PAPER, ids=lambda p: p.name)
def test_the_paper_budget_prose_quotes_its_table(folder):
    """Every decimal figure that docs/results/README.md's section on a paper-budget folder
    quotes is one of that folder's generated table's."""
    readme = (RESULTS / "README.md").read_text()
    start = readme.index(f"## `{folder.name}/`")
    section = readme[start : readme.find("\n## ", start + 1)]
    table = (folder / "table.md").read_text()
    quoted = re.findall(r"\d[\d,]*\.\d", section)
    assert quoted, "the section quotes no figure"
    for figure in quoted:
        assert figure.replace(",", "") in table.replace(",", ""), figure


def test_the_results_readme_names_every_mujoco_version_the_runs_used():
    """docs/results/README.md's opening says which MuJoCo each folder's runs used."""
    from fnmatch import fnmatch

    opening = " ".join((RESULTS / "README.md").read_text().split("\n\n")[1].split())
    said = {
        version: re.findall(r"`([^`]+)`", folders)
        for version, folders in re.findall(r"(\d+\.\d+\.\d+) for ((?:`[^`]+`(?: and )?)+)", opening)
    }
    assert said, opening
    for runs in sorted(RESULTS.glob("*/runs.json")):
        used = {r["versions"]["mujoco"] for r in json.loads(runs.read_text()) if "versions" in r}
        for version in used:
            patterns = said.get(version, [])
            assert any(fnmatch(runs.parent.name, p) for p in patterns), (runs.parent.name, version)


ACROSS_ENVS = {
    "paper_ppo_across_envs.md": (
        [f"paper-ppo-{env}-v5" for env in ("hopper", "walker2d", "halfcheetah")],
        [("ppo", "hdppo"), ("ppo", "mhppo"), ("mhppo", "hdppo")],
    ),
    "quick_across_envs.md": (
        ["quick-hopper-v5", "quick-walker2d-halfcheetah-v5"],
        [("ddpg", "mhddpg"), ("mhddpg", "hdpg"), ("ddpg", "hdpg"), ("ppo", "hdppo")],
    ),
}


@pytest.mark.parametrize("name", sorted(ACROSS_ENVS))
def test_the_across_envs_files_are_what_their_runs_give(name):
    from rewdecomp.studies.mujoco_table.across_envs import across_envs_markdown, read_runs

    folders, pairs = ACROSS_ENVS[name]
    runs = read_runs([RESULTS / f for f in folders])
    committed = (RESULTS / name).read_text()
    generated = across_envs_markdown(runs, pairs)
    assert committed.startswith(generated)
    figure = re.fullmatch(
        r"\n!\[performance profiles[^]]*\]\(([^)]+)\)\n", committed[len(generated) :]
    )
    assert figure and (RESULTS / figure.group(1)).is_file(), "its --figure"


@pytest.mark.parametrize("name", sorted(ACROSS_ENVS))
def test_the_across_envs_prose_quotes_its_file(name):
    readme = (RESULTS / "README.md").read_text()
    start = readme.index(f"## `{name}`")
    section = readme[start : readme.find("\n## ", start + 1)]
    section = section[section.index("In plain words") :]
    table = (RESULTS / name).read_text()
    quoted = re.findall(r"-?\d+\.\d+", section)
    assert len(quoted) > 5
    for figure in quoted:
        assert figure.lstrip("-") in table.replace(",", ""), figure
