import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from rewdecomp.studies.aida.challenges import (
    PUSH_WINDOW,
    Trial,
    comparison_markdown,
    merge_trials,
    paper_markdown,
    read_trials_csv,
    readme_with_tables,
    record_video,
    run_challenges,
    run_trial,
    summarise,
    summary_markdown,
    trial_success,
    trials_for,
    wilson_interval,
    write_report,
)
from rewdecomp.studies.aida.training_report import (
    algorithm_table,
    critic_table,
    rise_table,
    run_settings,
    selection_table,
    settings_text,
    training_markdown,
    v1_runs,
)


def test_wilson_interval():
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4)
    assert hi == pytest.approx(0.7634, abs=1e-4)
    assert wilson_interval(0, 3)[0] == 0.0
    assert wilson_interval(3, 3)[1] == 1.0


def test_trial_grid():
    trials = trials_for("zmp", ["push", "obstacle", "slope"], 2)
    assert len(trials) == (4 * 5 + 5 + 5) * 2
    assert [t.challenge for t in trials_for("stand", ["flat"], 3)] == ["flat"] * 3
    with pytest.raises(ValueError, match="unknown challenge"):
        trials_for("zmp", ["stairs"], 1)


def test_push_topples_the_standing_robot_and_zmp_climbs_a_gentle_slope():
    assert not run_trial(Trial("stand", "push", 14.0, "forward", 0))["success"]
    record = run_trial(Trial("zmp", "slope", 3.0, "", 0))
    assert record["success"]
    assert record["distance"] > 0.9


def test_flat_walk_records_the_distance_and_summary_averages_it():
    zmp = run_trial(Trial("zmp", "flat", 0.0, "", 0))
    stand = run_trial(Trial("stand", "flat", 0.0, "", 0))
    assert zmp["success"] and zmp["distance"] > 1.0
    assert not stand["fell"] and abs(stand["distance"]) < 0.05
    assert not stand["success"]  # standing still is not walking
    rows = summarise([zmp, stand])
    assert [r["controller"] for r in rows] == ["zmp", "stand"]
    assert rows[0]["distance_mean"] == pytest.approx(zmp["distance"])
    assert "| zmp | flat |" in summary_markdown(rows)


@pytest.mark.heavy
def test_record_video_writes_a_gif(tmp_path, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    try:
        record = record_video(Trial("stand", "flat", 0.0, "", 0), tmp_path / "s.gif", 64, 48)
    except Exception as exc:  # no EGL on this machine
        pytest.skip(f"offscreen rendering unavailable: {exc}")
    from PIL import Image

    with Image.open(record["video"]) as im:
        assert im.size == (64, 48)
        total_ms = 0
        for i in range(im.n_frames):  # Pillow merges identical frames, adding their durations
            im.seek(i)
            total_ms += im.info["duration"]
    assert total_ms == pytest.approx(251 * 40, rel=0.01)  # the first frame + one per 0.04 s


def test_trials_are_deterministic():
    t = Trial("zmp", "obstacle", 0.6, "", 1)
    assert run_trial(t) == run_trial(t)


@pytest.mark.heavy
def test_run_challenges_writes_tables_and_plots(tmp_path):
    records = run_challenges(["stand"], ["slope"], 1, tmp_path, workers=2, echo=lambda _: None)
    assert len(records) == 5
    rows = json.loads((tmp_path / "summary.json").read_text())
    assert {r["value"] for r in rows} == {3.0, 6.0, 9.0, 12.0, 15.0}
    assert "success rate" in (tmp_path / "summary.md").read_text()
    assert (tmp_path / "success_slope.png").stat().st_size > 5_000
    assert (tmp_path / "trials.csv").read_text().splitlines()[0].startswith("controller,")


@pytest.mark.heavy
def test_merged_report_compares_controllers_side_by_side(tmp_path):
    for c in ("zmp", "stand"):
        records = [run_trial(Trial(c, "slope", 3.0, "", s)) for s in range(2)]
        records.append(run_trial(Trial(c, "flat", 0.0, "", 0)))
        write_report(records, tmp_path / c)
    merged = merge_trials([tmp_path / "zmp", tmp_path / "stand"])
    assert len(merged) == 6
    rows = write_report(merged, tmp_path / "both")
    assert len(rows) == 4
    table = (tmp_path / "both" / "comparison.md").read_text().splitlines()
    assert table[0] == "| challenge | setting | zmp | stand |"
    assert table[2].startswith("| slope | 3 deg | 1.00 [")
    assert "| 0.00 [" in table[2]  # standing on the slope is no success
    assert table[3].startswith("| flat | - |") and table[3].count(" m |") == 2
    assert len((tmp_path / "both" / "trials.csv").read_text().splitlines()) == 7
    zmp_only = (tmp_path / "both" / "comparison_zmp.md").read_text().splitlines()
    assert zmp_only[0] == "| challenge | setting | zmp |"
    assert not (tmp_path / "stand" / "comparison_zmp.md").exists()
    with pytest.raises(FileNotFoundError, match=r"trials\.json not found"):
        merge_trials([tmp_path / "missing"])
    (tmp_path / "csv").mkdir()
    (tmp_path / "csv" / "trials.csv").write_text((tmp_path / "both" / "trials.csv").read_text())
    assert merge_trials([tmp_path / "csv"]) == merged  # the CSV reads back typed


#: A straight walk's gait metrics, for records made up by the tests.
STRAIGHT = {
    "yaw_final_deg": 2.0,
    "yaw_max_deg": 5.0,
    "lateral_final_m": 0.02,
    "lateral_max_m": 0.05,
    "progress_m": 1.0,
    "airborne": 0.0,
    "cadence_hz": 1.8,
}


def _record(challenge, fell=False, distance=1.0, **extra):
    base = {"controller": "c", "challenge": challenge, "direction": "", "value": 1.0, "seed": 0}
    return {**base, "fell": fell, "distance": distance, **STRAIGHT, **extra}


def test_success_is_walking_not_surviving():
    assert trial_success(_record("flat", distance=1.05))
    assert not trial_success(_record("flat", distance=0.9))
    assert not trial_success(_record("flat", fell=True, distance=1.5))
    assert trial_success(_record("obstacle", distance=0.6))
    assert not trial_success(_record("obstacle", distance=0.02))
    assert not trial_success(_record("slope", distance=0.3))
    walk = {"speed_before": 0.1}
    assert trial_success(_record("push", **walk, speed_after=0.06))
    assert not trial_success(_record("push", **walk, speed_after=0.04))
    assert not trial_success(_record("push", speed_before=0.0, speed_after=0.0))  # stood still
    assert not trial_success(_record("push", fell=True))


def test_pushes_cover_a_whole_gait_cycle_and_sideward_pools_left_and_right():
    times = [run_trial(Trial("stand", "push", 6.0, "left", s))["t_push"] for s in range(6)]
    assert all(PUSH_WINDOW[0] <= t < PUSH_WINDOW[1] for t in times)
    assert PUSH_WINDOW[1] - PUSH_WINDOW[0] >= 1.0  # the ZMP walker's two 0.5 s steps
    recs = [
        _record("push", direction=d, speed_before=0.1, speed_after=a)
        for d, a in (("left", 0.1), ("right", 0.0), ("right", 0.1))
    ]
    rows = {r["direction"]: r for r in summarise(recs)}
    assert rows["left"]["trials"] == 1 and rows["right"]["trials"] == 2
    assert rows["sideward"]["trials"] == 3
    assert rows["sideward"]["success_rate"] == pytest.approx(2 / 3)


def test_docs_include_generated_tables(tmp_path):
    (tmp_path / "t.md").write_text("| a |\n")
    text = "intro\n<!-- table: t.md -->\nstale\n<!-- end table -->\nrest\n"
    assert readme_with_tables(text, tmp_path) == (
        "intro\n<!-- table: t.md -->\n| a |\n<!-- end table -->\nrest\n"
    )
    assert "0.38, 0.38, 0.24" in paper_markdown()


def test_settings_text_tells_the_families_apart():
    replay = {"actor_lr": 1e-4, "noise": "gaussian", "noise_sigma": 0.1}
    assert settings_text(replay) == "actor lr 0.0001, gaussian σ 0.1"
    replay["critic_lr"] = 3e-4
    assert settings_text(replay) == "actor lr 0.0001, critic lr 0.0003, gaussian σ 0.1"
    replay["target_clip"] = True
    assert settings_text(replay).endswith("σ 0.1, targets clamped to the return ranges")
    sac = {"actor_lr": 3e-4, "critic_lr": 1e-3, "auto_alpha": True}
    assert settings_text(sac) == "actor lr 0.0003, critic lr 0.001, automatic α"
    ppo = {"lr": 3e-4, "gamma": 0.99, "gae_lambda": 0.95, "num_envs": 8, "log_std_init": -1.6}
    assert settings_text(ppo) == "lr 0.0003, γ 0.99, λ 0.95, 8 envs, initial σ 0.20"
    source = {"checkpoint": "runs/aida-a/checkpoint-325951.pt", "step": 325_951}
    row = {"settings": replay, "continued_from": source}
    assert run_settings(row).endswith("18 x 7 cm soles; continued from step 325,951 of aida-a")
    assert run_settings({"settings": replay}) == settings_text(replay) + ", 18 x 7 cm soles"
    # every run names its robot's soles
    row = {"settings": sac, "sole_scale": [1.5, 1.0]}
    assert run_settings(row) == "actor lr 0.0003, critic lr 0.001, automatic α, 18 x 7 cm soles"
    assert run_settings({"settings": sac, "sole_scale": 1.0}) == (
        settings_text(sac) + ", 12 x 7 cm soles"
    )


def test_the_rise_table_leaves_out_continued_runs(tmp_path):
    rise = {"fall": {"start": -50.0, "best": -10.0, "episode": 40, "step": 4000, "episodes": 90}}
    for name, config in [("scratch", {}), ("fine", {"continued_from": {"step": 5}})]:
        (tmp_path / name).mkdir()
        (tmp_path / name / "rise.json").write_text(json.dumps(rise))
        (tmp_path / name / "config.json").write_text(json.dumps(config))
    table = rise_table([tmp_path / "scratch", tmp_path / "fine"])
    assert "| scratch |" in table and "fine" not in table


RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "aida"
#: The committed challenge results: the benchmark robot's and the 12 x 7 cm variant's.
TRIAL_FOLDERS = ("benchmark", "sole_12x7")


@pytest.mark.parametrize("name", TRIAL_FOLDERS)
def test_committed_trials_score_as_the_harness_scores_today(name):
    """Every committed trial carries the gait metrics, and its stored success is what
    trial_success gives its record now (straight walking included); the folder's tables are
    what its trials give."""
    from rewdecomp.studies.aida.challenges import gait_markdown, headline_markdown

    folder = RESULTS / name
    records = read_trials_csv(folder / "trials.csv")
    assert records
    stale = [r for r in records if r["success"] != trial_success(r)]
    assert not stale, stale[:3]
    rows = summarise(records)
    assert (folder / "comparison.md").read_text() == comparison_markdown(rows)
    assert (folder / "summary.md").read_text() == summary_markdown(rows)
    assert (folder / "gait.md").read_text() == gait_markdown(records)
    assert (folder / "headline.md").read_text() == headline_markdown(rows)
    assert (folder / "paper.md").read_text() == paper_markdown()


def test_committed_training_tables_match_their_runs():
    """docs/results/aida/README.md includes the generated tables, and they are what the
    committed run records give."""
    folder = RESULTS
    assert (folder / "training_v1.md").read_text() == training_markdown(v1_runs(folder))
    assert (folder / "rise_v1.md").read_text() == rise_table(v1_runs(folder))
    assert (folder / "algorithms_v1.md").read_text() == algorithm_table(v1_runs(folder))
    assert (folder / "critic_v1.md").read_text() == critic_table(v1_runs(folder))
    assert (folder / "selection_v1.md").read_text() == selection_table(v1_runs(folder))
    readme = (folder / "README.md").read_text()
    for table in ("benchmark/comparison.md", "benchmark/gait.md", "sole_12x7/gait.md"):
        assert f"<!-- table: {table} -->" in readme
    assert readme == readme_with_tables(readme, folder)
    zmp_md = folder.parents[1] / "zmp.md"
    assert zmp_md.read_text() == readme_with_tables(zmp_md.read_text(), zmp_md.parent)
    top = folder.parents[2] / "README.md"  # the project README's AIDA tables
    assert "<!-- table: docs/results/aida/zmp_v3_push_headline.md -->" in top.read_text()
    assert top.read_text() == readme_with_tables(top.read_text(), top.parent)


@pytest.mark.parametrize("walker", ["zmp-step", "zmp-tall"])
def test_zmp_walker_names_and_the_earlier_closed_loops_reproduce_their_committed_trials(walker):
    """The first and second closed loops give their committed flat-ground trials on the
    12 x 7 cm robot (three checked each), gait metrics included."""
    from rewdecomp.control.zmp import WALKERS
    from rewdecomp.studies.aida.challenges import CLASSICAL, ZMP_WALKERS
    from rewdecomp.studies.aida.gait_metrics import METRIC_KEYS

    assert set(WALKERS) == set(ZMP_WALKERS) and set(CLASSICAL) == {*ZMP_WALKERS, "stand"}
    name = f"{walker}@sole_length=1"
    committed = read_trials_csv(RESULTS / "sole_12x7" / "trials.csv")
    old = {r["seed"]: r for r in committed if r["controller"] == name and r["challenge"] == "flat"}
    for seed in (0, 1, 2):
        record = run_trial(Trial(name, "flat", 0.0, "", seed))
        assert record["fell"] == old[seed]["fell"] and record["success"] == old[seed]["success"]
        assert record["distance"] == pytest.approx(old[seed]["distance"], abs=1e-9)
        for key in METRIC_KEYS:
            assert record[key] == pytest.approx(old[seed][key], abs=1e-9)


def test_trial_com_offsets_are_the_ones_the_trials_draw():
    from rewdecomp.studies.aida.challenges import Controller, trial_env_kwargs
    from rewdecomp.studies.aida.failures import trial_com_offset

    offsets = np.array([trial_com_offset("flat", 0.0, "", s) for s in range(40)])
    assert np.abs(offsets).max() <= 0.01 and np.abs(offsets).max() > 0.008
    assert len({tuple(o) for o in offsets}) == 40
    # a policy's trial env draws the same offset (the harness's com_offset wins over its own)
    policy = str(Path(__file__).resolve().parents[1] / "examples/checkpoints/aida_hdpg_clip_v1.pt")
    kwargs, _ = trial_env_kwargs(Trial(policy, "push", 10.0, "forward", 3))
    env = Controller(policy).make_env(kwargs)
    env.reset(seed=3)
    assert np.allclose(
        trial_com_offset("push", 10.0, "forward", 3), env.unwrapped.pelvis_com_offset()
    )


def test_success_by_com_offset_bins_each_axis():
    from rewdecomp.studies.aida.failures import (
        com_offset_markdown,
        success_by_com_offset,
        trial_com_offset,
    )

    records = [
        {"controller": "a", "challenge": "flat", "value": 0.0, "direction": "", "seed": s,
         "success": trial_com_offset("flat", 0.0, "", s)[0] <= 0.005}
        for s in range(30)
    ]  # fmt: skip
    rows = success_by_com_offset(records)
    x = rows[0]
    assert x["axis"] == "x" and sum(x["trials"]) == 30 and x["success_rate"][2] == 0.0
    assert x["success_rate"][0] == x["success_rate"][1] == 1.0
    assert "| a | x | 1.00 (" in com_offset_markdown(rows)
    with pytest.raises(ValueError, match="no trials of 'b'"):
        success_by_com_offset(records, ["b"])


def test_robot_options_in_a_controller_name():
    """``NAME@sole_length=L,sole_width=W``: the env's soles and the walker's estimator are
    scaled; the table names keep the options; bad options say what is wrong."""
    from rewdecomp.studies.aida.challenges import Controller, display_name, parse_controller

    assert parse_controller("zmp") == ("zmp", {})
    assert parse_controller("zmp@sole_length=1.5,sole_width=1.2") == (
        "zmp",
        {"sole_length": 1.5, "sole_width": 1.2},
    )
    assert display_name("runs/x/final.pt@sole_length=2") == "final@sole_length=2"
    assert display_name("zmp@sole_length=1.5") == "zmp@sole_length=1.5"
    with pytest.raises(ValueError, match="sole_length, sole_width"):
        parse_controller("zmp@mass=2")
    with pytest.raises(ValueError, match="must be a number"):
        parse_controller("zmp@sole_length=long")
    with pytest.raises(ValueError, match="names no controller"):
        parse_controller("@sole_length=2")
    ctrl = Controller("zmp@sole_length=2")
    env = ctrl.make_env({"duration": 1.0})
    env.reset(seed=0)
    ctrl.reset(env)
    u = env.unwrapped
    assert u.sole_scale == (2.0, 1.0)
    est = ctrl.walker.estimator.model
    for model in (u.model, est):
        assert model.geom("left_foot_geom").size[:2] == pytest.approx([0.12, 0.035])
    env.close()
    record = run_trial(Trial("zmp@sole_length=2", "flat", 0.0, "", 0))
    assert record["controller"] == "zmp@sole_length=2" and record["time"] > 1.0


def test_a_name_without_robot_options_is_the_benchmark_robot():
    """``zmp`` runs on the benchmark robot's 18 x 7 cm soles and ``zmp@sole_length=1`` on the
    12 x 7 cm variant; a policy trained on the variant is named with it (robot_suffix), one
    trained on the benchmark robot is not."""
    from helpers import ROOT

    from rewdecomp.studies.aida.challenges import (
        Controller,
        resolve_controller,
        robot_suffix,
        sole_scale,
    )

    assert sole_scale({}) == (1.5, 1.0) and sole_scale({"sole_length": 1.0}) == (1.0, 1.0)
    assert robot_suffix((1.5, 1.0)) == "" and robot_suffix((1.0, 1.0)) == "@sole_length=1"
    assert robot_suffix((2.0, 1.5)) == "@sole_length=2,sole_width=1.5"
    for name, scales in (("zmp", (1.5, 1.0)), ("zmp@sole_length=1", (1.0, 1.0))):
        env = Controller(name).make_env({"duration": 1.0})
        assert env.unwrapped.sole_scale == scales
        env.close()
    ckpt = ROOT / "examples" / "checkpoints"
    small = str(ckpt / "aida_hdsac_v1.pt")  # trained on 12 x 7 cm soles
    assert resolve_controller(small) == small + "@sole_length=1"
    assert resolve_controller(small + "@sole_length=1.5") == small + "@sole_length=1.5"
    bench = str(ckpt / "aida_hdpg_clip_v1_18x7_selected.pt")
    assert resolve_controller(bench) == bench


def test_robots_table_has_one_line_per_controller_and_robot(tmp_path):
    from rewdecomp.studies.aida.challenges import robots_markdown

    def record(controller, challenge, value, direction, success):
        return {
            "controller": controller,
            "challenge": challenge,
            "value": value,
            "direction": direction,
            "seed": 0,
            "fell": not success,
            "distance": 1.2 if success else 0.1,
            "speed_before": 0.12,
            "speed_after": 0.12 if success else 0.0,
            **STRAIGHT,
        }

    records = [
        record("zmp", "push", 10.0, "forward", False),
        record("zmp", "push", 10.0, "left", True),
        record("zmp", "push", 10.0, "right", False),
        record("zmp@sole_length=1.5,sole_width=1.5", "push", 10.0, "backward", True),
        record("zmp@sole_length=1.5,sole_width=1.5", "flat", 0.0, "", True),
    ]
    lines = robots_markdown(summarise(records)).splitlines()
    assert lines[0].startswith("| soles (cm) | controller | flat | 10 N fwd / bwd / side |")
    assert lines[2] == "| 18 x 7 | zmp | - | 0.00 / - / 0.50 |"
    assert lines[3] == "| 18 x 10.5 | zmp | 1.00 | - / 1.00 / - |"
    write_report(records, tmp_path)
    assert (tmp_path / "robots.md").read_text() == "\n".join(lines) + "\n"
    write_report(records[:3], tmp_path / "plain")
    assert not (tmp_path / "plain" / "robots.md").exists()


def test_plot_styles_tell_every_controller_apart():
    from rewdecomp.studies.aida.challenges import line_styles

    styles = line_styles(40)
    assert len(set(styles)) == 40
    # Up to ten controllers keep matplotlib's default look (the committed plots').
    assert styles[:10] == [(f"C{i}", "o", "-") for i in range(10)]
    assert styles[10] == ("C0", "s", "--")


def test_v2_report_lists_the_paper_deviations_and_the_landed_runs(tmp_path):
    from rewdecomp.studies.aida.training_report import paper_deviations, runs_markdown

    text = runs_markdown(tmp_path)
    assert "| hdpg | actor_lr | 1e-05 | 0.0003 |" in text
    assert "| hdpg | noise | ou | gaussian |" in text
    assert "| mhddpg | target_clip | False | True |" in text
    assert "| hdsac | env (the reward) | rewdecomp/AidaWalk-v0 | rewdecomp/AidaWalk-v2 |" in text
    assert not any(key == "noise" for key, *_ in paper_deviations("hdsac", {}, "x"))
    assert text.rstrip().endswith("(none yet)")
    run = tmp_path / "training" / "v2_hdpg_s3"
    run.mkdir(parents=True)
    (run / "config.json").write_text(json.dumps({"algo": "hdpg", "seed": 3}))
    (run / "metrics.json").write_text(json.dumps({"num_steps": 800_120, "num_episodes": 5_001}))
    band = {
        "gait": {"min": 0.81, "max": 1.02, "final": 0.9},
        "fall": {"min": 0.95, "max": 1.17, "final": 1.1},
    }
    (run / "weights.json").write_text(json.dumps(band))
    best = {"step": 775_000, "success_rate": 0.9, "confirm_success_rate": 0.86}
    (run / "selection.json").write_text(json.dumps({"selected": best}))
    row = "| v2_hdpg_s3 | hdpg | 3 | 800,120 | 5,001 | 0.81-1.17 | 775k (0.86 of its selection"
    assert row in runs_markdown(tmp_path)


def _v2_run(root, algo, seed, returns, straight, distance):
    run = root / "training" / f"v2_{algo}_s{seed}"
    run.mkdir(parents=True)
    (run / "config.json").write_text(json.dumps({"algo": algo, "seed": seed}))
    evaluations = [{"step": 25_000 * (i + 1), "mean": r} for i, r in enumerate(returns)]
    metrics = {"num_steps": 800_000, "num_episodes": 5_000, "evaluations": evaluations}
    (run / "metrics.json").write_text(json.dumps(metrics))
    chosen = {"step": 775_000, "success_rate": max(straight), "distance_mean": 9.0}
    chosen["confirm_distance_mean"] = distance
    policies = [{"step": 25_000 * (i + 1), "success_rate": x} for i, x in enumerate(straight)]
    (run / "selection.json").write_text(json.dumps({"selected": chosen, "policies": policies}))


def test_v2_report_compares_the_learners_over_seeds(tmp_path):
    from rewdecomp.studies.aida.training_report import runs_markdown

    # late return: the mean of the last four evaluations (the first one is left out)
    _v2_run(tmp_path, "mhddpg", 0, [-90, -10, -10, -10, -10], [0.0, 0.1], 0.5)
    _v2_run(tmp_path, "mhddpg", 1, [-90, -20, -20, -20, -20], [0.2, 0.0], 0.7)
    _v2_run(tmp_path, "hdpg", 0, [-90, 10, 10, 10, 10], [0.92, 0.5], 1.5)
    text = runs_markdown(tmp_path)
    assert "| mhddpg | 2 | -15.0 ± 7.1 | 0 of 2 | 0.60 ± 0.14 |" in text
    assert "| hdpg | 1 | 10.0 | 1 of 1 | 1.50 |" in text
    assert "not yet two seeds on both sides" in text
    _v2_run(tmp_path, "hdpg", 1, [-90, 20, 20, 20, 20], [0.1], 1.7)
    text = runs_markdown(tmp_path)
    # 2 seeds against 2: 6 splits, the observed one and its mirror the most extreme
    row = "| mhddpg | hdpg | +30.0 | [+20.0, +40.0] | 0.33 (0.33) | +1.00 | [+0.80, +1.20] | 0.33"
    assert f"{row} (0.33) | 2 / 2 |" in text
    assert "| ddpg |" not in text.split("Between learners")[-1]


def test_v3_report_holds_the_v3_runs_only_and_is_written_once_they_land(tmp_path):
    from rewdecomp.studies.aida.training_report import main, runs_markdown

    _v2_run(tmp_path, "hdpg", 0, [-90, 10, 10, 10, 10], [0.92, 0.5], 1.5)
    main([str(tmp_path)])
    assert (tmp_path / "v2_runs.md").exists() and not (tmp_path / "v3_runs.md").exists()
    v3 = tmp_path / "training" / "v3_hdsac_s0"
    (tmp_path / "training" / "v2_hdpg_s0").rename(v3)
    (v3 / "config.json").write_text(json.dumps({"algo": "hdsac", "seed": 0}))
    text = runs_markdown(tmp_path, "v3")
    assert "on `rewdecomp/AidaWalk-v3`" in text and "records under `training/v3_*`" in text
    assert "| hdsac | env (the reward) | rewdecomp/AidaWalk-v0 | rewdecomp/AidaWalk-v3 |" in text
    assert "| v3_hdsac_s0 | hdsac | 0 |" in text and "](v3_curves.png)" in text
    assert "v3_hdsac_s0" not in runs_markdown(tmp_path, "v2")
    main([str(tmp_path)])
    assert (tmp_path / "v3_runs.md").read_text() == text
    assert (tmp_path / "v3_curves.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("reward", ["v2", "v3"])
def test_committed_comparison_report_is_what_its_runs_give(reward):
    from rewdecomp.studies.aida.training_report import report_name, runs_markdown

    assert (RESULTS / report_name(reward)).read_text() == runs_markdown(RESULTS, reward)


def test_v2_report_says_when_the_components_rose_and_whether_balance_came_first(tmp_path):
    from rewdecomp.studies.aida.training_report import v2_rise_lines

    def rise(fall, gait):
        per = {"start": -1.0, "best": 1.0, "step": 100, "episodes": 10}
        return {"fall": {**per, "episode": fall}, "gait": {**per, "episode": gait}}

    runs = []
    for seed, (fall, gait) in enumerate([(5, 9), (9, 5), (5, None)]):
        run = tmp_path / f"v2_hdpg_s{seed}"
        run.mkdir()
        (run / "config.json").write_text(json.dumps({"algo": "hdpg", "seed": seed}))
        (run / "rise.json").write_text(json.dumps(rise(fall, gait)))
        runs.append(run)
    assert v2_rise_lines([tmp_path / "none"]) == []
    text = "\n".join(v2_rise_lines(runs))
    assert "| run | fall | gait |" in text
    assert "| v2_hdpg_s1 | ep 9 (100 steps): -1.00 → 1.00 | ep 5 (100 steps)" in text
    assert "| v2_hdpg_s2 | ep 5 (100 steps): -1.00 → 1.00 | never: " in text
    # fall first in seeds 0 and 2 (gait never rose in 2); gait first in seed 1
    assert "- hdpg: 2 of 3" in text


def test_v2_report_gives_the_band_each_weight_moved_in_over_seeds(tmp_path):
    from rewdecomp.studies.aida.training_report import v2_weight_lines

    runs = []
    for algo, seed, gait in [("hdpg", 0, (0.8, 0.9, 0.85)), ("hdpg", 1, (0.7, 0.95, 0.75))]:
        run = tmp_path / f"v2_{algo}_s{seed}"
        run.mkdir()
        (run / "config.json").write_text(json.dumps({"algo": algo, "seed": seed}))
        low, high, final = gait
        weights = {
            "gait": {"min": low, "max": high, "final": final},
            "fall": {"min": 2 - high, "max": 2 - low, "final": 2 - final},
        }
        (run / "weights.json").write_text(json.dumps(weights))
        runs.append(run)
    constant = tmp_path / "v2_mhddpg_s0"
    constant.mkdir()
    (constant / "config.json").write_text(json.dumps({"algo": "mhddpg", "seed": 0}))
    one = {"min": 1.0, "max": 1.0, "final": 1.0}
    (constant / "weights.json").write_text(json.dumps({"gait": one, "fall": one}))
    text = "\n".join(v2_weight_lines([*runs, constant]))
    assert "bounds m_k to [0.61, 1.39] for 2 components" in text
    assert "| hdpg | 2 | gait | 0.70-0.95 | 0.80 ± 0.07 |" in text
    assert "| hdpg | 2 | fall | 1.05-1.30 | 1.20 ± 0.07 |" in text
    assert "mhddpg" not in text  # its weights never move
    assert v2_weight_lines([constant]) == []


def test_zmp_start_report_states_its_settings_and_is_written_once_its_runs_land(tmp_path):
    from rewdecomp.studies.aida.comparison import Protocol, standard_protocol, train_argv
    from rewdecomp.studies.aida.training_report import main
    from rewdecomp.studies.aida.zmp_start_report import main as zmp_main
    from rewdecomp.studies.aida.zmp_start_report import start_rows, zmp_start_markdown

    _v2_run(tmp_path, "hdpg", 0, [-90, 10, 10, 10, 10], [0.92, 0.5], 1.5)
    main([str(tmp_path)])
    assert zmp_main([str(tmp_path)]) == 0 and not (tmp_path / "zmp_v3_runs.md").exists()
    # each stated change is one the driver makes: the train commands differ by exactly these
    zmp = train_argv(standard_protocol("v3", start="zmp"), "hdpg", 0, Path("r"))
    scratch = train_argv(Protocol(reward="v3"), "hdpg", 0, Path("r"))
    from helpers import load_example

    train_aida = load_example("train_aida")
    a, b = (train_aida.build_parser().parse_args(x[1:]) for x in (zmp, scratch))
    changed = {k for k in vars(a) if getattr(a, k) != getattr(b, k)} - {"set"}
    assert changed == {"steps", "action_scale", "demos", "demo_walker", "demo_noise"} | {
        "bc_epochs",
        "start_steps",
    }  # fmt: skip (critic_pretrain: train_aida's default)
    rows = {key: (theirs, ours) for key, theirs, ours in start_rows()}
    assert rows["steps"] == (f"{b.steps:,}", f"{a.steps:,}")
    assert rows["start"][0] == f"{b.start_steps:,} steps of random actions"
    assert f"{a.demos:,} steps of the closed-loop walker (`{a.demo_walker}`" in rows["start"][1]
    assert rows["action_scale"] == (
        f"stand pose ± {b.action_scale:g} rad",
        f"± {a.action_scale:g} rad",
    )
    assert rows["bc_weight"] == ("0", "10.0") and set(a.set) - set(b.set) == {"bc_weight=10.0"}
    run = tmp_path / "training" / "zmp_v3_hdpg_s0"
    (tmp_path / "training" / "v2_hdpg_s0").rename(run)
    demos = {"episodes": 200, "falls": 0, "bc_loss_first": 0.066, "bc_loss_last": 0.0012}
    (run / "demos.json").write_text(json.dumps(demos))
    main([str(tmp_path)])
    zmp_main([str(tmp_path)])
    text = (tmp_path / "zmp_v3_runs.md").read_text()
    assert text == zmp_start_markdown(tmp_path, "v3")
    assert "| zmp_v3_hdpg_s0 | hdpg | 0 |" in text and "| hdpg | 1 | 10.0 | 1 of 1 | 1.50 |" in text
    assert "zmp_v3_hdpg_s0: 200 demonstration episodes, 0 falls" in text
    assert "zmp_v3_hdpg_s0" not in (tmp_path / "v2_runs.md").read_text()
    assert not (tmp_path / "v3_runs.md").exists()


def _summary(run, flat, push, obstacle):
    """A challenges.json of one run: ``flat``, every 10 N direction ``push``, ``obstacle``."""
    from rewdecomp.studies.aida.seed_challenges import SHOWN

    rates = {"flat": flat, "push": push, "obstacle": obstacle, "slope": 0.5}
    rows = [
        {
            "challenge": challenge,
            "direction": direction,
            "value": value,
            "trials": 100,
            "success_rate": rates[challenge],
            "ci_low": 0.0,
            "ci_high": 1.0,
            "distance_mean": 1.1,
            "distance_std": 0.01,
            "airborne_mean": 0.001,
        }
        for _, challenge, direction, value in SHOWN
    ]
    (run / "challenges.json").write_text(json.dumps(rows))


def test_push_selection_report_sets_each_runs_picks_side_by_side(tmp_path):
    from rewdecomp.studies.aida.zmp_start_report import main as zmp_main
    from rewdecomp.studies.aida.zmp_start_report import start_rows, zmp_start_markdown

    _v2_run(tmp_path, "hdpg", 0, [-90, 10, 10, 10, 10], [0.92, 0.5], 1.5)
    flat = tmp_path / "training" / "zmp_v3_hdpg_s0"
    (tmp_path / "training" / "v2_hdpg_s0").rename(flat)
    push = tmp_path / "training" / "zmp_v3_push_hdpg_s0"
    shutil.copytree(flat, push)
    selection = json.loads((push / "selection.json").read_text())
    selection["selected"] |= {"step": 125_000, "confirm_push_worst": 0.62}
    (push / "selection.json").write_text(json.dumps(selection))
    _summary(flat, 1.0, 0.2, 0.7)
    _summary(push, 0.99, 0.55, 0.8)
    assert zmp_main([str(tmp_path)]) == 0
    text = (tmp_path / "zmp_v3_push_runs.md").read_text()
    assert text == zmp_start_markdown(tmp_path, "v3", "push")
    assert "--start zmp --select push`" in text and "--criterion push`" in text
    assert "records under `training/zmp_v3_push_*`" in text
    assert "| hdpg_s0 | 775k | 0.20 | 1.00 | 0.70 | 125k | 0.55 | 0.99 | 0.80 | 0.62 |" in text
    assert "| selection | flat-ground success (a straight walk) |" in text
    assert "seeds 1250-1274" in dict((k, o) for k, _, o in start_rows("push"))["selection"]
    # the flat report holds the flat selection's run only
    assert "zmp_v3_push_hdpg_s0" not in (tmp_path / "zmp_v3_runs.md").read_text()
    assert "selection" not in dict((k, o) for k, _, o in start_rows())


def test_a_sharpness_arm_report_sets_hdpg_beside_the_constant_weight_runs(tmp_path):
    from rewdecomp.studies.aida.zmp_start_report import Arm, landed_arms
    from rewdecomp.studies.aida.zmp_start_report import main as zmp_main

    _v2_run(tmp_path, "mhddpg", 0, [-90, 10, 10, 10, 10], [0.92, 0.5], 1.5)
    _v2_run(tmp_path, "hdpg", 0, [-90, 10, 10, 10, 10], [0.92, 0.5], 1.5)
    training = tmp_path / "training"
    (training / "v2_mhddpg_s0").rename(training / "zmp_v3_mhddpg_s0")
    (training / "v2_hdpg_s0").rename(training / "zmp_v3_b4_hdpg_s0")
    assert landed_arms(tmp_path, "v3") == [Arm(sharpness=4.0)]
    assert zmp_main([str(tmp_path)]) == 0
    sharp = (tmp_path / "zmp_v3_b4_runs.md").read_text()
    assert "--start zmp --sharpness 4`" in sharp
    assert "| weight_sharpness | 1 (the paper's m_k) | 4 (HDPG; MHDDPG has none) |" in sharp
    assert "| zmp_v3_b4_hdpg_s0 | hdpg |" in sharp and "| zmp_v3_mhddpg_s0 | mhddpg |" in sharp
    paper = (tmp_path / "zmp_v3_runs.md").read_text()
    assert "zmp_v3_b4_hdpg_s0" not in paper and "weight_sharpness" not in paper


def test_a_pushes_arm_report_sets_each_learner_beside_its_runs_without_the_pushes(tmp_path):
    from rewdecomp.studies.aida.zmp_start_report import Arm, landed_arms, start_rows
    from rewdecomp.studies.aida.zmp_start_report import main as zmp_main

    training = tmp_path / "training"
    cases = [("zmp_v3", 0, 0.2), ("zmp_v3", 1, 0.3), ("zmp_v3_pt", 0, 0.6), ("zmp_v3_pt", 1, 0.7)]
    for name, seed, push in cases:
        _v2_run(tmp_path, "hdpg", seed, [-90, 10, 10, 10, 10], [0.92, 0.5], 1.5)
        run = training / f"{name}_hdpg_s{seed}"
        (training / f"v2_hdpg_s{seed}").rename(run)
        _summary(run, 1.0, push, 0.8)
    _v2_run(tmp_path, "mhddpg", 0, [-90, 10, 10, 10, 10], [0.92, 0.5], 1.5)
    (training / "v2_mhddpg_s0").rename(training / "zmp_v3_mhddpg_s0")
    assert landed_arms(tmp_path, "v3") == [Arm(pushes=True)]
    assert zmp_main([str(tmp_path)]) == 0
    pushed = (tmp_path / "zmp_v3_pt_runs.md").read_text()
    assert "--start zmp --train-pushes`" in pushed
    rows = dict((k, o) for k, _, o in start_rows(arm=Arm(pushes=True)))
    assert rows["pushes in training"].startswith("1 per episode (100% of episodes), 6-14 N")
    assert "| pushes in training | none (the pelvis CoM randomised only) |" in pushed
    # its own runs only (no constant-weight learners' runs beside them), then the comparison
    assert "zmp_v3_mhddpg_s0" not in pushed and "| zmp_v3_pt_hdpg_s1 | hdpg |" in pushed
    assert "| hdpg (pushes in training) | 2 | 1.00 ± 0.00 | 0.65 ± 0.07 |" in pushed
    assert "| hdpg | 2 | 1.00 ± 0.00 | 0.25 ± 0.07 |" in pushed
    assert "| hdpg_s0 | 0.20 | 0.60 | 1.00 | 1.00 |" in pushed  # the same seed without, with
    assert "| hdpg_s1 | 0.30 | 0.70 | 1.00 | 1.00 |" in pushed
    # 2 seeds against 2: 6 splits, the observed one and its mirror the most extreme
    row = "| hdpg | +0.00 | [+0.00, +0.00] | 1.00 (0.33) | +0.40 | [+0.30, +0.50] | 0.33 (0.33)"
    assert f"{row} | 2 / 2 |" in pushed
    paper = (tmp_path / "zmp_v3_runs.md").read_text()
    assert "zmp_v3_pt_hdpg_s0" not in paper and "pushes in training" not in paper


def test_committed_zmp_start_report_is_what_its_runs_give():
    from rewdecomp.studies.aida.training_report import report_name
    from rewdecomp.studies.aida.zmp_start_report import (
        headline_markdown,
        label,
        summary_markdown,
        zmp_start_markdown,
    )

    assert (RESULTS / "zmp_v3_runs.md").read_text() == zmp_start_markdown(RESULTS, "v3")
    push = RESULTS / "zmp_v3_push_runs.md"
    assert push.read_text() == zmp_start_markdown(RESULTS, "v3", "push")
    for select in ("flat", "push"):  # the README's table, the report's per-learner lines
        summary = (RESULTS / f"{label('v3', select)}_summary.md").read_text()
        assert summary == summary_markdown(RESULTS, "v3", select)
        assert summary in (RESULTS / report_name(label("v3", select))).read_text()
        headline = (RESULTS / f"{label('v3', select)}_headline.md").read_text()
        assert headline == headline_markdown(RESULTS, "v3", select)


def test_every_committed_arm_report_is_what_its_runs_give():
    from rewdecomp.studies.aida.push_selection import CRITERIA
    from rewdecomp.studies.aida.seed_challenges import comparison_runs
    from rewdecomp.studies.aida.training_report import report_name
    from rewdecomp.studies.aida.zmp_start_report import (
        headline_markdown,
        label,
        landed_arms,
        summary_markdown,
        zmp_start_markdown,
    )

    arms = landed_arms(RESULTS, "v3")
    assert arms  # the sharpness arm at least
    for arm in arms:
        for select in CRITERIA:
            name = label("v3", select, arm)
            if not comparison_runs(RESULTS, name):
                assert not (RESULTS / report_name(name)).exists(), name
                continue
            assert (RESULTS / report_name(name)).read_text() == zmp_start_markdown(
                RESULTS, "v3", select, arm
            )
            summary = (RESULTS / f"{name}_summary.md").read_text()
            assert summary == summary_markdown(RESULTS, "v3", select, arm)
            headline = (RESULTS / f"{name}_headline.md").read_text()
            assert headline == headline_markdown(RESULTS, "v3", select, arm)


def _full_summary(run, rates):
    """A challenges.json of one run with every HEADLINE setting: ``rates[challenge]``, pushes
    by direction (``rates["push"][direction]``), sideward the mean of left and right."""
    from rewdecomp.studies.aida.challenges import HEADLINE

    rows = []
    for *_, challenge, settings in HEADLINE:
        for direction, value in settings:
            if challenge == "push":
                sides = ("left", "right") if direction == "sideward" else (direction,)
                rate = sum(rates["push"][d] for d in sides) / len(sides)
            else:
                rate = rates[challenge]
            rows.append(
                {"challenge": challenge, "direction": direction, "value": value}
                | {"trials": 100, "success_rate": rate}
            )
    (run / "challenges.json").write_text(json.dumps(rows))
    return rows


def test_the_headline_table_sets_each_learners_mean_beside_the_zmp_walker(tmp_path):
    from rewdecomp.studies.aida.zmp_start_report import headline_markdown, teacher_rows

    push = {"forward": 0.2, "backward": 0.6, "left": 0.4, "right": 0.6}
    training = tmp_path / "training"
    for algo, seed, flat in (("hdpg", 0, 1.0), ("hdpg", 1, 0.8), ("mhddpg", 0, 0.9)):
        run = training / f"zmp_v3_push_{algo}_s{seed}"
        run.mkdir(parents=True)
        (run / "config.json").write_text(json.dumps({"algo": algo, "seed": seed}))
        rates = {"flat": flat, "push": push, "obstacle": 0.7, "slope": 0.3}
        _full_summary(run, rates)
    assert teacher_rows(tmp_path) == {}  # no benchmark yet: the learners alone
    text = headline_markdown(tmp_path, "v3", "push")
    assert "zmp walker" not in text
    assert "| hdpg | 2 | 0.90 | 0.20 / 0.60 / 0.50 | 0.20 / 0.60 / 0.50 | 0.70 / 0.70 |" in text
    assert "| mhddpg | 1 | 0.90 |" in text
    bench = tmp_path / "benchmark"
    bench.mkdir()
    teacher = _full_summary(bench, {"flat": 1.0, "push": push, "obstacle": 0.9, "slope": 1.0})
    other = [r | {"controller": "stand"} for r in teacher]
    rows = [r | {"controller": "zmp"} for r in teacher] + other
    (bench / "summary.json").write_text(json.dumps(rows))
    text = headline_markdown(tmp_path, "v3", "push")
    lines = text.splitlines()
    assert lines[2].startswith("| zmp walker | - | 1.00 | 0.20 / 0.60 / 0.50 |")
    assert "stand" not in text and len(lines) == 5
