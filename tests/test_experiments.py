import csv
import dataclasses
import io
import json
import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest
from helpers import ROOT, alive, kill_once_checkpointed, load_example

from rewdecomp.studies.mujoco_table import (
    BUDGETS,
    RunSpec,
    iqm,
    iqm_ci,
    make_grid,
    run_grid,
    write_report,
)
from rewdecomp.studies.mujoco_table.grid import Progress, batch_groups, read_result
from rewdecomp.studies.mujoco_table.merge import import_results
from rewdecomp.studies.mujoco_table.report import (
    algorithm_families,
    comparison_pairs,
    comparison_table,
    curve_panels,
    latex_table,
    markdown_table,
    multihead_algos,
    permutation_p,
    plot_components,
    plot_learning_curves,
    steps_label,
    welch_t,
)

SMOKE = BUDGETS["smoke"]


def test_iqm_on_hand_made_scores():
    assert iqm([1, 2, 3, 4]) == pytest.approx(2.5)
    assert iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(4.5)  # the middle four
    assert iqm([5.0]) == 5.0
    assert iqm([0, 10, 20]) == pytest.approx(10.0)
    m, lo, hi = iqm_ci(np.array([1.0, 2, 3, 4, 5, 6, 7, 8]), reps=500)
    assert lo <= m <= hi
    assert lo < hi
    assert iqm_ci(np.array([3.0, 3.0, 3.0])) == (3.0, 3.0, 3.0)


def test_differences_between_methods_on_hand_made_scores():
    # Fully separated groups of three: 2 of the 20 splits are as extreme (this one and its mirror).
    assert permutation_p([0, 1, 2], [3, 4, 5]) == (pytest.approx(0.1), pytest.approx(0.1))
    assert permutation_p([0, 1, 2], [0, 1, 2])[0] == pytest.approx(1.0)
    # The 6 splits of [0, 1, 2, 4] into pairs differ by 2.5, 1.5, 0.5, 0.5, 1.5, 2.5.
    assert permutation_p([0, 1], [2, 4])[0] == pytest.approx(2 / 6)
    assert permutation_p([0, 2], [1, 4])[0] == pytest.approx(4 / 6)
    assert welch_t([0, 1, 2], [3, 4, 5]) == pytest.approx(3 / np.sqrt(2 / 3))
    assert np.isnan(welch_t([1, 1], [2, 2]))
    # Beyond max_exact the splits are sampled; the p stays close to the exact one.
    a, b = np.arange(6.0), np.arange(6.0) + 2.5
    exact = permutation_p(a, b)[0]
    assert permutation_p(a, b, max_exact=10, reps=20_000)[0] == pytest.approx(exact, abs=0.02)

    algos = ["ddpg", "hdpg", "ppo", "hdppo", "td3", "hdtd3", "sb3-td3", "sb3-sac"]
    assert comparison_pairs(algos) == [
        ("ddpg", "hdpg"),
        ("ppo", "hdppo"),
        ("td3", "hdtd3"),
        ("td3", "sb3-td3"),
    ]
    runs = [
        {"algo": algo, "env": "Hopper-v5", "seed": s, "status": "done", "best_return": v}
        for algo, vals in (("td3", [0, 1, 2]), ("hdtd3", [3, 4, 5]), ("sac", [9]))
        for s, v in enumerate(vals)
    ]
    table = comparison_table(runs)
    # three seeds each cannot reach 5% (nothing detectable); a true gap of 3 pooled sd would
    # need 4 seeds each
    assert "| Hopper-v5 | HDTD3 − TD3 | 3.0 | 3.67 | 0.10 (0.10) | 3 / 3 | — | 4 |" in table
    assert "SAC" not in table  # one run has no spread: no row
    assert comparison_table(runs[:3]) == ""


def test_grid_and_budgets():
    specs = make_grid(BUDGETS["paper"], ["ddpg", "ppo"], ["Hopper-v4"])
    assert len(specs) == 20
    assert {s.steps for s in specs} == {1_000_000}
    assert specs[0].folder("out").as_posix() == "out/runs/Hopper-v4/ddpg/seed0"
    assert "eval_episodes=10" in specs[0].overrides


def test_td3_and_sac_join_the_grid_with_settings_their_configs_accept():
    from rewdecomp.training.registry import algorithm_class

    algos = ["td3", "hdtd3", "sac", "hdsac"]
    for budget in BUDGETS.values():
        for spec in make_grid(budget, algos, ["Hopper-v5"], seeds=[0]):
            assert spec.steps == budget.off_policy_steps
            algorithm_class(spec.algo).Config().with_overrides(spec.overrides)


@pytest.fixture(scope="module")
def smoke_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke")
    specs = make_grid(SMOKE, envs=["Hopper-v5"])
    specs.append(RunSpec("hdpg", "NoSuchEnv-v0", 0, 100))  # fails, must not stop the others
    lines: list[str] = []
    records = run_grid(specs, out, workers=2, echo=lines.append)
    return out, specs, records, lines


@pytest.mark.heavy
def test_smoke_grid_runs_locally_and_records_failures(smoke_out):
    out, specs, records, lines = smoke_out
    assert len(records) == 6
    status = {r["key"]: r["status"] for r in records}
    assert status.pop("NoSuchEnv-v0/hdpg/seed0") == "failed"
    assert set(status.values()) == {"done"}
    failed = read_result(specs[-1].folder(out))
    assert "NoSuchEnv-v0" in failed["error"]
    assert "traceback" in failed
    done = read_result(specs[0].folder(out))
    assert done["best_return"] is not None
    assert done["versions"]["gymnasium"]
    assert done["wall_time_s"] > 0
    assert any("1 failed" in line for line in lines)


@pytest.mark.heavy
def test_rerun_skips_finished_runs(smoke_out):
    out, specs, _, _ = smoke_out
    lines: list[str] = []
    records = run_grid(specs[:-1], out, workers=2, echo=lines.append)
    assert records == []
    assert "5/5 done (5 earlier)" in lines[0]


@pytest.mark.heavy
def test_report_files(smoke_out):
    out, *_ = smoke_out
    paths = write_report(out)
    table = paths["markdown"].read_text()
    assert "HD-PPO" in table and "3263.5 ± 367.8" in table  # the paper's figure beside ours
    assert "interquartile mean" in table
    per_seed = table.split("## Per seed")[1].split("##")[0]
    assert per_seed.count("| Hopper-v5 |") == 5  # every finished run, not the failed one
    assert "NoSuchEnv-v0/hdpg/seed0" in table  # failed runs are listed
    assert "\\begin{tabular}" in paths["latex_best_return"].read_text()
    rows = list(csv.DictReader(io.StringIO(paths["csv"].read_text())))
    assert len(rows) == 6
    assert {r["status"] for r in rows} == {"done", "failed"}
    assert len(json.loads(paths["json"].read_text())) == 6
    for key in ("learning_curves", "components_Hopper-v5"):
        assert paths[key].stat().st_size > 10_000


def test_component_curves_show_every_multihead_algorithm(tmp_path):
    def record(algo, heads, seed=0):
        evals = [{"step": s, "mean": 1.0, "components": [s, -s, 1.0]} for s in (0, 5, 10)]
        config = {} if heads is None else {"config": {"heads": heads}}
        return {
            "algo": algo,
            "env": "Hopper-v5",
            "seed": seed,
            "status": "done",
            "components": ["forward", "ctrl", "healthy"],
            "evaluations": evals,
            **config,
        }

    records = [
        record("sb3-td3", None),
        record("td3", "sum"),
        record("hdsac", "components"),
        record("hdtd3", "components"),
        record("hdtd3", "components", seed=1),
    ]
    assert multihead_algos(records, "Hopper-v5") == ["hdtd3", "hdsac"]
    assert multihead_algos(records, "Walker2d-v5") == []
    path = plot_components(records, "Hopper-v5", tmp_path / "c.png")
    assert path is not None and path.stat().st_size > 10_000
    assert plot_components(records[:2], "Hopper-v5", tmp_path / "none.png") is None
    unevaluated = [{**records[2], "evaluations": []}]
    assert plot_components(unevaluated, "Hopper-v5", tmp_path / "none.png") is None
    assert not (tmp_path / "none.png").exists()


@pytest.mark.heavy
def test_imported_results_are_skipped_by_the_grid_and_counted_by_the_report(smoke_out, tmp_path):
    out, specs, _, _ = smoke_out
    source = write_report(out)["json"]
    here = tmp_path / "here"
    summary = import_results(source, here)
    assert sorted(summary.imported) == sorted(s.key for s in specs[:-1])
    assert summary.skipped == [("NoSuchEnv-v0/hdpg/seed0", "its status is 'failed', not 'done'")]
    assert "traceback" not in read_result(specs[0].folder(here))
    lines: list[str] = []
    assert run_grid(specs[:-1], here, workers=1, echo=lines.append) == []
    assert "5/5 done (5 earlier)" in lines[0]
    theirs = json.loads(source.read_text())
    ours = json.loads(write_report(here)["json"].read_text())
    assert ours == [r for r in theirs if r["status"] == "done"]
    again = import_results(source, here)
    assert again.imported == [] and len(again.present) == 5


@pytest.mark.heavy
def test_import_keeps_what_the_folder_holds(smoke_out, tmp_path):
    out, specs, _, _ = smoke_out
    source = write_report(out)["json"]
    mine, running, broken = (s.folder(tmp_path) for s in specs[:3])
    mine.mkdir(parents=True)
    (mine / "result.json").write_text(json.dumps({"key": specs[0].key, "status": "done"}))
    running.mkdir(parents=True)
    (running / "checkpoint.pt").write_bytes(b"partial")
    broken.mkdir(parents=True)
    (broken / "result.json").write_text("{")
    summary = import_results(source, tmp_path)
    kept = dict(summary.kept)
    assert "holds another result" in kept[specs[0].key]
    assert "run in progress" in kept[specs[1].key]
    assert "not valid JSON" in kept[specs[2].key]
    assert len(summary.imported) == 2
    assert json.loads((mine / "result.json").read_text()) == {"key": specs[0].key, "status": "done"}
    assert (running / "checkpoint.pt").read_bytes() == b"partial"
    assert (broken / "result.json").read_text() == "{"
    assert any("kept the local" in line for line in summary.lines(source))


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{", "not valid JSON"),
        ('{"runs": []}', "holds a JSON dict; a report's runs.json is a list"),
        ("[3]", "record 0 is 3, expected an object"),
        ('[{"algo": "td3"}]', "record 0 has no 'env'"),
        (
            '[{"algo": "td3", "env": "Hopper-v5", "seed": "0", "steps": 5, "status": "done", '
            '"key": "Hopper-v5/td3/seed0"}]',
            "'seed' is '0', expected an integer",
        ),
        (
            '[{"algo": "td3", "env": "Hopper-v5", "seed": 1, "steps": 5, "status": "done", '
            '"key": "Hopper-v5/td3/seed0"}]',
            "does not match its env, algo and seed",
        ),
        (
            '[{"algo": "td3", "env": "..", "seed": 0, "steps": 5, "status": "done", '
            '"key": "../td3/seed0"}]',
            "not a relative run folder",
        ),
    ],
)
def test_import_names_what_is_wrong_with_a_file(tmp_path, content, message):
    from rewdecomp.training.config import ConfigError

    source = tmp_path / "runs.json"
    source.write_text(content)
    with pytest.raises(ConfigError, match=re.escape(message)):
        import_results(source, tmp_path / "out")
    with pytest.raises(ConfigError, match="no such file"):
        import_results(tmp_path / "missing.json", tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.mark.heavy
def test_mujoco_table_imports_results_before_it_trains(smoke_out, tmp_path, capsys):
    out, *_ = smoke_out
    source = write_report(out)["json"]
    table = load_example("mujoco_table")
    args = ["--budget", "smoke", "--envs", "Hopper-v5", "--out", str(tmp_path), "--workers", "1"]
    assert table.main([*args, "--import-results", str(source)]) == 0
    printed = capsys.readouterr().out
    assert f"{source}: 5 run(s) imported, 0 already here" in printed
    assert "5/5 done (5 earlier)" in printed
    assert "5 runs done, 0 failed" in (tmp_path / "table.md").read_text()
    assert table.main([*args, "--report-only", "--title", "Hopper study"]) == 0
    assert (tmp_path / "table.md").read_text().startswith("# Hopper study\n")
    bad = tmp_path / "bad.json"
    bad.write_text("[]]")
    assert table.main([*args, "--import-results", str(bad)]) == 2
    assert "not valid JSON" in capsys.readouterr().err


@pytest.mark.heavy
def test_a_folder_holding_runs_with_other_settings_is_refused_before_training(smoke_out):
    from rewdecomp.training.config import ConfigError

    out, specs, _, _ = smoke_out
    before = read_result(specs[0].folder(out))
    other = [dataclasses.replace(s, overrides=(*s.overrides, "eval_episodes=3")) for s in specs]
    with pytest.raises(ConfigError, match=r"other settings.*'eval_episodes': \(2, 3\)"):
        run_grid(other[:-1], out, workers=1, echo=lambda _: None)
    assert read_result(specs[0].folder(out)) == before  # nothing saved is touched


def test_mujoco_table_variants_and_overrides_that_do_not_fit(tmp_path, capsys):
    table = load_example("mujoco_table")
    budget = table.variant(BUDGETS["medium"], 100_000, ["twin_target=per_head"])
    specs = make_grid(budget, ["hdtd3"], ["Hopper-v5"])
    assert {s.steps for s in specs} == {100_000}
    assert all(s.overrides[-1] == "twin_target=per_head" for s in specs)
    assert "100,000 steps per run, with twin_target=per_head" in budget.description
    assert table.variant(BUDGETS["medium"], None, []) is BUDGETS["medium"]
    args = ["--budget", "smoke", "--envs", "Hopper-v5", "--out", str(tmp_path)]
    assert table.main([*args, "--algos", "ddpg", "hdtd3", "--set", "twin_target=per_head"]) == 2
    err = capsys.readouterr().err
    assert "ddpg: unknown" in err and "twin_target" in err
    assert not (tmp_path / "runs").exists()


@pytest.mark.heavy
def test_interrupted_run_resumes_from_its_checkpoint(tmp_path):
    spec = RunSpec("ddpg", "Hopper-v5", 3, 3_000, SMOKE.overrides("ddpg"))
    code = (
        "import sys; from rewdecomp.studies.mujoco_table import run_grid, RunSpec; "
        f"run_grid([RunSpec(*{('ddpg', 'Hopper-v5', 3, 3_000)!r}, {spec.overrides!r})], "
        f"{str(tmp_path)!r}, workers=1)"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    workers: list[int] = []
    at = kill_once_checkpointed(
        [sys.executable, "-c", code], spec.folder(tmp_path) / "checkpoint.pt", 1_000, env, workers
    )
    assert at < 3_000
    assert workers  # the pool's worker (and multiprocessing's resource tracker)
    deadline = time.time() + 20
    while time.time() < deadline and any(alive(pid) for pid in workers):
        time.sleep(0.1)
    assert not [pid for pid in workers if alive(pid)], "worker processes outlived the driver"
    assert read_result(spec.folder(tmp_path)) is None
    subprocess.run([sys.executable, "-c", code], check=True, env=env, capture_output=True)
    result = read_result(spec.folder(tmp_path))
    assert result["status"] == "done"
    assert result["resumed_from_step"] == at
    assert result["num_steps"] == 3_000


def test_tables_from_hand_made_results():
    results = [
        {
            "algo": a,
            "env": "Hopper-v5",
            "seed": s,
            "status": "done",
            "best_return": v,
            "final_return": v - 1,
        }
        for a, vals in {"ddpg": [10.0, 20.0], "hdpg": [30.0, 50.0]}.items()
        for s, v in enumerate(vals)
    ]
    md = markdown_table(results)
    assert "| DDPG | 15.0 ± 5.0 (n=2) | 3476.5 ± 98.0 |" in md
    assert "| HDPG | 40.0 ± 10.0 (n=2) | 3600.4 ± 30.5 |" in md
    assert "40.0 $\\pm$ 10.0" in latex_table(results)


def test_cells_can_name_their_budget():
    results = [
        {
            "algo": "ppo",
            "env": "Hopper-v5",
            "seed": s,
            "status": "done",
            "steps": 1_000_000,
            "best_return": v,
        }
        for s, v in enumerate([10.0, 20.0])
    ] + [
        {
            "algo": "ddpg",
            "env": "Hopper-v5",
            "seed": s,
            "status": "done",
            "steps": n,
            "best_return": 1.0,
        }
        for s, n in enumerate([60_000, 300_000])
    ]
    md = markdown_table(results, steps_in_cells=True)
    assert "| PPO | 15.0 ± 5.0 (n=2, 1M) |" in md
    assert "| DDPG | 1.0 ± 0.0 (n=2, 60k / 300k) |" in md, "a cell of mixed budgets names both"
    assert "(n=2) |" in markdown_table(results)
    assert [steps_label(n) for n in (60_000, 1_500_000, 12_345)] == ["60k", "1.5M", "12,345"]


def test_td3_and_sac_rows_carry_tianshous_published_figures():
    results = [
        {"algo": a, "env": "Hopper-v5", "seed": 0, "status": "done", "best_return": 1.0}
        for a in ("td3", "hdtd3", "sac", "sb3-sac")
    ]
    md = markdown_table(results)
    assert "| TD3 | 1.0 ± 0.0 (n=1) | 3472.2 ± 116.8 (tianshou) |" in md
    assert "| SAC | 1.0 ± 0.0 (n=1) | 3542.2 ± 51.5 (tianshou) |" in md
    assert "| HDTD3 | 1.0 ± 0.0 (n=1) | — |" in md
    assert "| SB3 SAC | 1.0 ± 0.0 (n=1) | — |" in md
    assert "3472.2 $\\pm$ 116.8$^\\dagger$" in latex_table(results)


@pytest.mark.heavy
def test_smoke_grid_on_a_local_ray_instance(tmp_path):
    pytest.importorskip("ray")
    specs = make_grid(SMOKE, algos=["hdpg", "hdppo"], envs=["Hopper-v5"])
    records = run_grid(specs, tmp_path, workers=2, ray_address="local", echo=lambda _: None)
    assert sorted(r["status"] for r in records) == ["done", "done"]
    for spec in specs:
        result = read_result(spec.folder(tmp_path))
        assert result["status"] == "done"
        assert (spec.folder(tmp_path) / "metrics.json").exists()


@pytest.mark.heavy
def test_batched_seeds_on_a_local_ray_instance(tmp_path):
    pytest.importorskip("ray")
    specs = make_grid(SMOKE, algos=["hdpg", "hdppo"], envs=["Hopper-v5"], seeds=[0, 1])
    records = run_grid(
        specs, tmp_path, workers=2, ray_address="local", echo=lambda _: None, batch_seeds=2
    )
    assert sorted(r["status"] for r in records) == ["done"] * 4
    assert all(r["batch_seeds"] == [0, 1] for r in records)
    for spec in specs:
        assert read_result(spec.folder(tmp_path))["status"] == "done"


#: Off-policy runs small enough to train in seconds.
SMALL = (
    "start_steps=200",
    "batch_size=32",
    "actor_hidden=[32,32]",
    "critic_shared_hidden=[32,32]",
    "buffer_size=5000",
    "eval_every=300",
    "eval_episodes=1",
)


def test_batch_groups_hold_seeds_of_one_run():
    specs = [RunSpec("ddpg", "Hopper-v5", s, 400, SMALL) for s in (0, 1)]
    groups = batch_groups([*specs, RunSpec("ppo", "Hopper-v5", 0, 100)], 2)
    assert [[g.algo for g in group] for group in groups] == [["ddpg", "ddpg"], ["ppo"]]
    others = [RunSpec(a, "Hopper-v5", s, 100) for a in ("hdtd3", "sac") for s in (0, 1)]
    assert [[g.algo for g in group] for group in batch_groups(others, 2)] == [
        ["hdtd3", "hdtd3"],
        ["sac", "sac"],
    ]


@pytest.mark.parametrize(
    "algo",
    [
        pytest.param("ddpg", marks=pytest.mark.heavy),
        pytest.param("hdtd3", marks=pytest.mark.heavy),
        pytest.param("hdsac", marks=pytest.mark.heavy),
    ],
)
def test_batched_seeds_in_the_grid_equal_runs_alone(tmp_path, algo):
    """--batch-seeds: two seeds as one stacked network (each family with its own seed batch)
    give each seed's own result, and a rerun skips them."""
    specs = [RunSpec(algo, "Hopper-v5", s, 400, SMALL) for s in (0, 1)]
    batched = run_grid(specs, tmp_path / "b", workers=1, echo=lambda _: None, batch_seeds=2)
    alone = {r["key"]: r for r in run_grid(specs, tmp_path / "a", workers=1, echo=lambda _: None)}
    assert len(batched) == 2
    for r in batched:
        assert r["status"] == "done" and r["batch_seeds"] == [0, 1] and "unbatched" not in r
        assert r["best_return"] == pytest.approx(alone[r["key"]]["best_return"], rel=1e-3)
    assert run_grid(specs, tmp_path / "b", echo=lambda _: None, batch_seeds=2) == []


@pytest.mark.heavy
def test_a_group_that_cannot_batch_says_why(tmp_path):
    """Runs of a group resumed at different points train one by one, and their results say so."""
    small = ("start_steps=100", "batch_size=16", "eval_every=200", "eval_episodes=1")
    specs = [RunSpec("ddpg", "Hopper-v5", s, 300, small) for s in (0, 1)]
    run_grid(specs[:1], tmp_path, workers=1, echo=lambda _: None)
    longer = [dataclasses.replace(s, steps=400) for s in specs]
    records = run_grid(longer, tmp_path, workers=1, echo=lambda _: None, batch_seeds=2)
    assert [r["status"] for r in records] == ["done", "done"]
    assert all("only some runs of the group have checkpoints" in r["unbatched"] for r in records)


def test_progress_counts_the_steps_the_run_folders_record(tmp_path):
    specs = [RunSpec("ddpg", "Hopper-v5", s, 1000) for s in (0, 1)]
    first = specs[0].folder(tmp_path)
    first.mkdir(parents=True)
    (first / "metrics.json").write_text(json.dumps({"num_steps": 200}))
    progress = Progress(2, 0, 2, print, specs, str(tmp_path))
    assert progress.steps_line().startswith("steps: 200 of 2,000 (10%) at the last checkpoints")
    (first / "metrics.json").write_text(json.dumps({"num_steps": 600}))
    line = progress.steps_line()
    assert "600 of 2,000 (30%)" in line and f"moving: {specs[0].key} 600;" in line
    assert "left ~? " not in line and "none since" in progress.steps_line()


def test_time_left_follows_the_recent_rate_not_the_fast_start(tmp_path):
    spec = RunSpec("ddpg", "Hopper-v5", 0, 1_000_000)
    folder = spec.folder(tmp_path)
    folder.mkdir(parents=True)
    now = [0.0]
    progress = Progress(1, 0, 1, print, [spec], str(tmp_path), clock=lambda: now[0])
    # 100k steps in the first 10 minutes (random actions), then 10k per 10 minutes.
    for minute, steps in [
        (10, 100_000),
        (20, 110_000),
        (30, 120_000),
        (40, 130_000),
        (50, 140_000),
        (60, 150_000),
    ]:
        now[0] = 60.0 * minute
        (folder / "metrics.json").write_text(json.dumps({"num_steps": steps}))
        line = progress.steps_line()
    # The last half hour ran 30k steps: the 850k left take 850 min (the session's average,
    # 150k an hour, would say 340).
    assert line.endswith("left ~850 min"), line
    assert progress.samples[0] == (1800.0, 120_000)


@pytest.mark.heavy
def test_the_grid_reports_steps_between_finished_runs(tmp_path):
    small = ("start_steps=100", "batch_size=16", "eval_every=500", "checkpoint_every=200")
    lines = []
    run_grid(
        [RunSpec("ddpg", "Hopper-v5", 0, 1500, small)],
        tmp_path,
        workers=1,
        echo=lines.append,
        status_every=0.2,
    )
    steps = [line for line in lines if line.startswith("steps: ")]
    assert steps and all(" of 1,500 (" in line for line in steps)


def test_learning_curves_split_by_family_when_crowded(tmp_path):
    algos = ["td3", "hdtd3", "sac", "hdsac", "sb3-sac", "sb3-td3"]
    assert algorithm_families(algos) == [["td3", "hdtd3", "sb3-td3"], ["sac", "hdsac", "sb3-sac"]]
    evals = [{"step": s, "mean": float(s), "components": [1.0]} for s in (0, 5)]

    def record(algo, env):
        return {"algo": algo, "env": env, "seed": 0, "status": "done", "evaluations": evals}

    crowded = [record(a, "Hopper-v5") for a in algos] + [record("td3", "Walker2d-v5")]
    assert curve_panels(crowded) == [
        [("Hopper-v5", ["td3", "hdtd3", "sb3-td3"]), ("Hopper-v5", ["sac", "hdsac", "sb3-sac"])],
        [("Walker2d-v5", ["td3"])],
    ]
    few = [record(a, e) for a in ("ddpg", "hdpg", "ppo") for e in ("Hopper-v5", "Walker2d-v5")]
    assert curve_panels(few) == [
        [("Hopper-v5", ["ddpg", "hdpg", "ppo"]), ("Walker2d-v5", ["ddpg", "hdpg", "ppo"])]
    ]
    for records in (crowded, few):
        path = plot_learning_curves(records, tmp_path / "curves.png")
        assert path.stat().st_size > 10_000


def test_a_pool_worker_whose_run_stopped_starts_nothing_more(tmp_path, monkeypatch):
    """A local pool hands a worker its next group before the current one ends (it cannot be
    cancelled then); once a run in that worker stopped on a signal, the next group is left to
    do instead of training until a second signal."""
    from rewdecomp.studies.mujoco_table import grid
    from rewdecomp.training.stopping import clear_stop, request_stop

    spec = RunSpec("ddpg", "Hopper-v5", 3, 3_000, SMOKE.overrides("ddpg"))
    monkeypatch.setattr(grid, "_IN_POOL_WORKER", True)
    request_stop()  # what the worker's stopped run left recorded
    try:
        assert grid.run_group([spec], str(tmp_path)) == []
    finally:
        clear_stop()
    assert not spec.folder(str(tmp_path)).exists()
    # the same worker before any stop trains
    monkeypatch.setattr(grid, "run_one", lambda s, out, threads=1: {"status": "done"})
    assert grid.run_group([spec], str(tmp_path)) == [{"status": "done"}]


def test_mean_difference_ci_brackets_the_difference_and_regenerates():
    from rewdecomp.studies.mujoco_table.report import mean_difference_ci

    rng = np.random.default_rng(1)
    a, b = rng.normal(0.0, 1.0, 8), rng.normal(3.0, 1.0, 8)
    low, high = mean_difference_ci(a, b)
    assert low < b.mean() - a.mean() < high
    assert low > 1.0 and high < 5.0
    assert mean_difference_ci(a, b) == (low, high)  # seeded
    # two seeds a side: the extremes are resampled 1 in 16 times, inside a 95% interval
    assert mean_difference_ci([-10, -20], [10, 20]) == (20.0, 40.0)
    assert mean_difference_ci([1.0, 1.0], [1.0, 1.0]) == (0.0, 0.0)
