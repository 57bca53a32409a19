"""The throughput table of docs/throughput.md is generated from the committed benchmark runs, and
its prose quotes them."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"

#: table row label -> (result file, our run, the run it is compared with).
ROWS = {
    "DDPG, 1 thread": ("offpolicy_throughput_1thread", "ddpg", "sb3_ddpg"),
    "HDPG vs our DDPG, same run": ("offpolicy_throughput_1thread", "hdpg", "ddpg"),
    "DDPG, 2 threads": ("offpolicy_throughput_2threads", "ddpg", "sb3_ddpg"),
    "TD3, 1 thread": ("td3_throughput_1thread", "td3", "sb3_td3"),
    "HDTD3 vs our TD3, same run": ("td3_throughput_1thread", "hdtd3", "td3"),
    "SAC, 1 thread": ("sac_throughput_1thread", "sac", "sb3_sac"),
    "HDSAC vs our SAC, same run": ("sac_throughput_1thread", "hdsac", "sac"),
    "PPO, 1 thread": ("onpolicy_throughput_1thread", "ppo", "sb3_ppo"),
    "HD-PPO vs our PPO, same run": ("onpolicy_throughput_1thread", "hdppo", "ppo"),
}


def result(name: str) -> dict:
    return json.loads((RESULTS / f"{name}.json").read_text())


def table_rows() -> dict[str, list[str]]:
    rows = {}
    for line in (ROOT / "docs" / "throughput.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        label = re.sub(r" \(`.*`\)$", "", cells[0])
        if label in ROWS:
            rows[label] = cells
    return rows


@pytest.mark.parametrize("label", list(ROWS))
def test_throughput_row_is_the_committed_run(label):
    name, ours, other = ROWS[label]
    cells = table_rows()[label]
    median = result(name)["median"]
    digits = 0 if median[ours] >= 1000 else 1
    assert cells[1] == f"{median[ours]:.{digits}f}"
    if "same run" not in label:
        assert cells[2] == f"{median[other]:.{digits}f}"
    ratio = result(name)["ratios"][f"{ours} / {other}"]
    assert cells[3].strip("*") == f"{ratio:.2f}x"


def per_round(name: str, ours: str, other: str) -> str:
    runs = result(name)["runs"]
    ratios = [a / b for a, b in zip(runs[ours], runs[other], strict=True)]
    return f"{min(ratios):.2f}-{max(ratios):.2f}x"


def test_the_table_is_generated_and_included(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    from readme_tables import throughput_table

    from rewdecomp.studies.aida.challenges import readme_with_tables

    assert (RESULTS / "throughput.md").read_text() == throughput_table(RESULTS)
    doc = ROOT / "docs" / "throughput.md"
    assert "<!-- table: results/throughput.md -->" in doc.read_text()
    assert doc.read_text() == readme_with_tables(doc.read_text(), doc.parent)


def test_ddpg_prose_quotes_the_committed_runs():
    text = " ".join((ROOT / "docs" / "throughput.md").read_text().split())
    one, two = "offpolicy_throughput_1thread", "offpolicy_throughput_2threads"
    r1 = result(one)["ratios"]
    r2 = result(two)["ratios"]
    assert (
        f"1.5x target: {r1['ddpg / sb3_ddpg']:.2f}x at one thread (per round "
        f"{per_round(one, 'ddpg', 'sb3_ddpg')}), {r2['ddpg / sb3_ddpg']:.2f}x at two" in text
    )
    assert f"{r1['hdpg / ddpg']:.2f}x of DDPG (per round {per_round(one, 'hdpg', 'ddpg')}," in text
    assert f"the two-thread row, {r2['hdpg / ddpg']:.2f}x," in text


def test_batched_seeds_table_is_the_committed_runs(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    from batched_seeds import seeds_table

    from rewdecomp.studies.aida.challenges import readme_with_tables

    assert (RESULTS / "batched_seeds_cpu.md").read_text() == seeds_table(RESULTS)
    doc = ROOT / "docs" / "algorithms.md"
    assert "<!-- table: results/batched_seeds_cpu.md -->" in doc.read_text()
    assert doc.read_text() == readme_with_tables(doc.read_text(), doc.parent)
    aida = result("batched_seeds_aida_cpu")["ratios"]["batched / alone"]
    hopper = result("batched_seeds_hopper_cpu")["ratios"]["batched / alone"]
    text = " ".join((ROOT / "docs" / "experiments.md").read_text().split())
    assert f"HDPG on AIDA {aida:.2f}x and on Hopper {hopper:.2f}x" in text


def test_ppo_prose_quotes_the_committed_run():
    text = " ".join((ROOT / "docs" / "throughput.md").read_text().split())
    name = "onpolicy_throughput_1thread"
    r = result(name)["ratios"]
    assert (
        f"PPO and HD-PPO run at {r['ppo / sb3_ppo']:.2f}x SB3's PPO at one thread (per round "
        f"{per_round(name, 'ppo', 'sb3_ppo')}; HD-PPO {r['hdppo / ppo']:.2f}x of our PPO)" in text
    )
    assert abs(r["ppo / sb3_ppo"] - r["hdppo / sb3_ppo"]) < 0.01  # "PPO and HD-PPO run at"


def test_the_before_after_table_is_generated_and_included(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    from readme_tables import BEFORE_AFTER, before_after_table

    from rewdecomp.studies.aida.challenges import readme_with_tables

    table = (RESULTS / "before_after.md").read_text()
    assert table == before_after_table(RESULTS)
    for name, *_ in BEFORE_AFTER:  # every committed run has its rows
        run = result(name)
        for key, value in run["ratios"].items():
            algo = key.split("-after")[0]
            clock = "cpu" if name.endswith("_cpu") else "wall"
            assert f"| {algo} | {clock} | {len(run['runs'][f'{algo}-before'])} |" in table
            assert f"| {value:.2f}x (" in table
    doc = ROOT / "docs" / "throughput.md"
    assert "<!-- table: results/before_after.md -->" in doc.read_text()
    assert doc.read_text() == readme_with_tables(doc.read_text(), doc.parent)
