import json
from pathlib import Path

import pytest

from rewdecomp.studies.aida import seed_challenges
from rewdecomp.studies.aida.challenges import (
    CHALLENGES,
    run_trial,
    summarise,
    trial_success,
    trials_csv,
    trials_for,
)
from rewdecomp.studies.aida.seed_challenges import (
    PARTIAL_FILE,
    SUMMARY_FILE,
    TRIALS_FILE,
    benchmark_selected,
    challenge_lines,
    read_challenge_summary,
    read_challenge_trials,
)

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "aida"


@pytest.fixture
def in_process(monkeypatch):
    """Run the trials in this process and record which were asked for."""
    asked = []

    def run(todo, workers=None, echo=print):
        asked.extend(todo)
        return [run_trial(t) for t in todo]

    monkeypatch.setattr(seed_challenges, "run_trials", run)
    return asked


def test_benchmark_selected_keeps_every_trial_and_its_summary(tmp_path, in_process):
    folder = tmp_path / "v2_hdpg_s9"
    folder.mkdir()
    rows = benchmark_selected(folder, 2, challenges=["flat"], controller="stand", echo=str)
    records = read_challenge_trials(folder)
    assert [r["seed"] for r in records] == [0, 1]
    assert {r["controller"] for r in records} == {"v2_hdpg_s9"}
    assert rows == summarise(records) == read_challenge_summary(folder)
    assert rows[0]["trials"] == 2 and rows[0]["success_rate"] == 0.0  # standing is no walk
    assert not (folder / PARTIAL_FILE).exists()
    first = (folder / TRIALS_FILE).read_bytes()
    benchmark_selected(folder, 2, challenges=["flat"], controller="stand", echo=str)
    assert (folder / TRIALS_FILE).read_bytes() == first  # no timestamp in the gzip header


def test_benchmark_selected_resumes_from_its_partial_file(tmp_path, in_process):
    folder = tmp_path / "v2_mhddpg_s9"
    folder.mkdir()
    first = run_trial(trials_for("stand", ["flat"], 1)[0])
    (folder / PARTIAL_FILE).write_text(trials_csv([first]))
    benchmark_selected(folder, 2, challenges=["flat"], controller="stand", echo=str)
    assert [t.seed for t in in_process] == [1]
    records = read_challenge_trials(folder)
    assert [r["seed"] for r in records] == [0, 1]
    assert records[0]["distance"] == pytest.approx(first["distance"])


def test_benchmark_selected_names_a_missing_policy(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"selected\.pt not found.*aida_keep_records"):
        benchmark_selected(tmp_path, 1)
    assert not (tmp_path / SUMMARY_FILE).exists()


def _summary(flat, pushes, obstacle=0.0, slope=0.0, trials=100):
    rows = [{"challenge": "flat", "direction": "", "value": 0.0, "success_rate": flat}]
    for d, rate in zip(("forward", "backward", "left", "right"), pushes, strict=True):
        rows.append({"challenge": "push", "direction": d, "value": 10.0, "success_rate": rate})
    rows.append({"challenge": "obstacle", "direction": "", "value": 0.6, "success_rate": obstacle})
    rows.append({"challenge": "slope", "direction": "", "value": 6.0, "success_rate": slope})
    for row in rows:
        row.update(trials=trials, ci_low=0.0, ci_high=1.0)
    rows[0].update(distance_mean=0.5, distance_std=0.25, airborne_mean=0.031)
    # the pooled sideward rows count both directions' trials
    rows.append({**rows[3], "direction": "sideward", "trials": 2 * trials})
    return rows


def _run(root, algo, seed, summary):
    folder = root / f"v2_{algo}_s{seed}"
    folder.mkdir()
    (folder / "config.json").write_text(json.dumps({"algo": algo, "seed": seed}))
    (folder / SUMMARY_FILE).write_text(json.dumps(summary))
    return folder


def test_challenge_lines_report_runs_learners_goal_and_tests(tmp_path):
    runs = [
        _run(tmp_path, "mhddpg", 0, _summary(0.2, [0.1, 0.2, 0.3, 0.4])),
        _run(tmp_path, "mhddpg", 1, _summary(0.4, [0.1, 0.1, 0.1, 0.1])),
        _run(tmp_path, "hdpg", 0, _summary(0.95, [0.5, 0.6, 0.7, 0.8], obstacle=0.5)),
        _run(tmp_path, "hdpg", 1, _summary(0.85, [0.9, 0.9, 0.9, 0.9])),
        tmp_path / "v2_ddpg_s0",  # no challenge trials: left out of the tables, named
        tmp_path / "v2_ddpg_s1",
    ]
    (tmp_path / "v2_ddpg_s1").mkdir()
    (tmp_path / "v2_ddpg_s1" / "selected.pt").write_bytes(b"policy")
    text = "\n".join(challenge_lines(runs, ["ddpg", "mhddpg", "hdpg"], [("mhddpg", "hdpg")]))
    assert "(100 trials per setting" in text
    assert "| v2_hdpg_s0 | 0.95 [0.00, 1.00] | 0.50 [0.00, 1.00] |" in text
    assert "| 0.00 [0.00, 1.00] | 0.50 ± 0.25 | 3.1% |" in text
    assert text.count("| v2_") == 4
    assert (
        "Without challenge trials: v2_ddpg_s0 (its selected policy was not kept with its "
        "records), v2_ddpg_s1 (trials pending)." in text
    )
    # hdpg seed 0 meets the goal (flat 0.95, worst push 0.50); seed 1's flat 0.85 does not
    hdpg = "| hdpg | 2 | 0.90 ± 0.07 | 0.70 ± 0.28 | 0.25 ± 0.35 | 0.00 ± 0.00 | 0.50 ± 0.00 |"
    assert f"{hdpg} 1 of 2 |" in text
    assert "| mhddpg | 2 | 0.30 ± 0.14 | 0.10 ± 0.00 |" in text
    assert "| ddpg |" not in text
    # two seeds a side: the bootstrap's extremes each have a chance of 1/16 or 1/4, inside 95%
    between = (
        "| mhddpg | hdpg | +0.60 | [+0.45, +0.75] | 0.33 (0.33) | +0.60 | [+0.40, +0.80] "
        "| 0.33 (0.33) | +0.00 | [+0.00, +0.00] | 1.00 (0.33) | 2 / 2 |"
    )
    assert between in text
    # 2 against 2 seeds cannot reach p 0.05 (smallest 0.33): nothing is detectable; a true
    # +0.60 at the pooled sd 0.20 (3 sd) needs 4 seeds each (power 0.83)
    assert "| mhddpg | hdpg | +0.60 | 0.20 | - | 2 / 2 | 4 |" in text
    assert challenge_lines(runs[4:5], ["ddpg"], []) == [
        "",
        "Challenge trials of the selected policies: none yet.",
    ]


def test_challenge_lines_name_a_missing_setting(tmp_path):
    summary = [r for r in _summary(1.0, [1, 1, 1, 1]) if r["challenge"] != "slope"]
    run = _run(tmp_path, "hdpg", 0, summary)
    with pytest.raises(KeyError, match="no slope"):
        challenge_lines([run], ["hdpg"], [])


def _committed():
    return [p for p in sorted((RESULTS / "training").glob("v2_*")) if (p / SUMMARY_FILE).exists()]


@pytest.mark.parametrize("folder", _committed(), ids=lambda p: p.name)
def test_committed_challenge_summaries_are_what_their_trials_give(folder):
    records = read_challenge_trials(folder)
    assert {r["controller"] for r in records} == {folder.name}
    wanted = {(t.challenge, t.value, t.direction, t.seed) for t in trials_for("x", CHALLENGES, 100)}
    assert {(r["challenge"], r["value"], r["direction"], r["seed"]) for r in records} == wanted
    assert len(records) == len(wanted)
    assert read_challenge_summary(folder) == summarise(records)
    # every stored success is the harness's rule applied to the record again
    assert [r["success"] for r in records] == [trial_success(r) for r in records]


def _flat(**over):
    record = {
        "challenge": "flat",
        "fell": False,
        "distance": 1.2,
        "yaw_max_deg": 5.0,
        "lateral_max_m": 0.05,
        "airborne": 0.0,
    }
    return {**record, **over}


def test_flat_failure_shares_count_each_condition_on_its_own():
    records = [
        _flat(),
        _flat(fell=True, distance=0.4),
        _flat(yaw_max_deg=25.0, airborne=0.05),
        _flat(lateral_max_m=0.31),
        {**_flat(fell=True), "challenge": "push"},  # not a flat trial
    ]
    assert seed_challenges.flat_failure_shares(records) == {
        "fell": 0.25,
        "< 1 m": 0.25,
        "turned > 20°": 0.25,
        "off the line > 0.3 m": 0.25,
        "airborne > 2%": 0.25,
    }
    # a trial failing none of the conditions is exactly a flat success
    assert trial_success({**_flat(), "success": True}) is True
    with pytest.raises(ValueError, match="no flat-ground trials"):
        seed_challenges.flat_failure_shares(records[4:])


def test_flat_failure_lines_follow_the_committed_trials():
    runs = _committed()
    text = "\n".join(seed_challenges.flat_failure_lines(runs, ["ddpg", "mhddpg", "hdpg"]))
    assert text in (RESULTS / "v2_runs.md").read_text()
    ddpg = [r for r in runs if "_ddpg_" in r.name]
    shares = [seed_challenges.flat_failure_shares(read_challenge_trials(r)) for r in ddpg]
    mean = sum(s["airborne > 2%"] for s in shares) / len(shares)
    assert f"| ddpg | {len(ddpg)} | " in text and f"{mean:.2f} ± " in text


def test_the_readme_spans_every_mujoco_version_the_trainings_used():
    import re

    opening = " ".join((RESULTS / "README.md").read_text().split("\n\n")[1].split())
    low, high = re.search(r"MuJoCo (\d+\.\d+\.\d+) to (\d+\.\d+\.\d+)", opening).groups()

    def key(version: str) -> tuple[int, ...]:
        return tuple(int(x) for x in version.split("."))

    used = {
        json.loads(m.read_text()).get("versions", {}).get("mujoco")
        for m in RESULTS.glob("training/*/metrics.json")
    } - {None}
    assert used
    assert all(key(low) <= key(v) <= key(high) for v in used), (sorted(used), low, high)
