import json
from pathlib import Path

import pytest

from rewdecomp.studies.mujoco_table import weights_band
from rewdecomp.studies.mujoco_table.weights_band import run_record, weights_markdown

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"


def fake_run(folder: Path, weights: str = "dynamic", seed: int = 0, sharpness: float = 1.0):
    """A finished run folder: its result.json and a real TensorBoard file of m_k."""
    from torch.utils.tensorboard import SummaryWriter

    folder.mkdir(parents=True)
    result = {
        "env": "Hopper-v5",
        "algo": "hdppo" if weights == "dynamic" else "ppo",
        "seed": seed,
        "num_steps": 3000,
        "components": ["forward", "healthy"],
        "config": {"weights": weights, "weight_sharpness": sharpness},
    }
    (folder / "result.json").write_text(json.dumps(result))
    writer = SummaryWriter(str(folder))
    for step, (f, h) in enumerate([(1.0, 1.0), (1.0, 1.0), (0.8, 1.2), (0.9, 1.1)]):
        writer.add_scalar("weights/forward", f, step * 1000)
        writer.add_scalar("weights/healthy", h, step * 1000)
    writer.close()
    return folder


def test_a_runs_band_starts_at_its_first_recomputation(tmp_path):
    record = run_record(fake_run(tmp_path / "run"))
    assert record["env"] == "Hopper-v5" and record["seed"] == 0 and record["steps"] == 3000
    assert record["components"]["forward"] == {"min": 0.8, "max": 0.9, "final": 0.9}
    assert record["components"]["healthy"] == {"min": 1.1, "max": 1.2, "final": 1.1}


def test_the_table_spans_the_seeds_beside_the_forms_bound(tmp_path):
    records = [run_record(fake_run(tmp_path / f"s{s}", seed=s)) for s in (0, 1)]
    records[1]["components"]["forward"] = {"min": 0.7, "max": 1.05, "final": 1.0}
    text = weights_markdown(records)
    # K = 2 and beta = 1: [2 / (1 + S), 2 S / (S + 1)] with S = 1 + e^(1/4)
    assert (
        "| Hopper-v5 | HD-PPO | 0, 1 | forward | 0.70-1.05 | 0.95 ± 0.07 | [0.61, 1.39] |" in text
    )
    records[1]["sharpness"] = 2.0
    with pytest.raises(ValueError, match="different components or sharpness"):
        weights_markdown(records)


def test_constant_weights_or_a_missing_result_are_refused(tmp_path):
    with pytest.raises(ValueError, match="ppo has constant weights"):
        run_record(fake_run(tmp_path / "ppo", weights="static"))
    with pytest.raises(FileNotFoundError, match=r"no result\.json"):
        run_record(tmp_path)


def test_the_command_writes_the_records_and_their_table(tmp_path):
    runs = [str(fake_run(tmp_path / f"s{s}", seed=s)) for s in (1, 0)]
    assert weights_band.main([*runs, "--out", str(tmp_path / "band")]) == 0
    records = json.loads((tmp_path / "band.json").read_text())
    assert [r["seed"] for r in records] == [0, 1]
    assert (tmp_path / "band.md").read_text() == weights_markdown(records)


def test_kept_records_stay_beside_fresh_ones_and_a_fresh_run_replaces_its_own(tmp_path):
    assert (
        weights_band.main([str(fake_run(tmp_path / "s1", seed=1)), "--out", str(tmp_path / "a")])
        == 0
    )
    kept = json.loads((tmp_path / "a.json").read_text())
    kept[0]["components"]["forward"]["final"] = 5.0
    stale = [dict(kept[0], seed=0), kept[0]]
    (tmp_path / "a.json").write_text(json.dumps(stale))
    fresh = str(fake_run(tmp_path / "s0", seed=0))
    argv = [fresh, "--keep", str(tmp_path / "a.json"), "--out", str(tmp_path / "b")]
    assert weights_band.main(argv) == 0
    records = json.loads((tmp_path / "b.json").read_text())
    assert [r["seed"] for r in records] == [0, 1]
    assert records[0]["components"]["forward"]["final"] == pytest.approx(0.9)
    assert records[1]["components"]["forward"]["final"] == 5.0
    assert (tmp_path / "b.md").read_text() == weights_markdown(records)


def test_a_keep_file_that_is_not_a_weights_json_is_refused(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('[{"env": "Hopper-v5"}]')
    with pytest.raises(ValueError, match="expected a list of records with the keys"):
        weights_band.read_records(bad)
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not a readable weights JSON"):
        weights_band.read_records(bad)


def test_the_committed_table_is_what_its_records_give():
    records = json.loads((RESULTS / "paper_ppo_weights.json").read_text())
    assert (RESULTS / "paper_ppo_weights.md").read_text() == weights_markdown(records)
    assert {r["env"] for r in records} == {"Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"}


def test_the_results_readme_quotes_the_committed_table():
    import re

    readme = (RESULTS / "README.md").read_text()
    start = readme.index("## `paper_ppo_weights.md`")
    section = readme[start : readme.find("\n## ", start + 1)]
    section = section[section.index("In plain words") :]
    table = (RESULTS / "paper_ppo_weights.md").read_text()
    quoted = re.findall(r"\d+\.\d+", section)
    assert len(quoted) > 10
    for figure in quoted:
        assert figure in table, figure
