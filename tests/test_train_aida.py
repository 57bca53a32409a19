"""examples/train_aida.py end to end on a tiny budget, and reward_scale='normalized'."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from helpers import TINY_AIDA, load_example, pendulum_env, small_config

import rewdecomp
from rewdecomp.algos import DDPG, HDPG
from rewdecomp.errors import TrainingStoppedError
from rewdecomp.studies.aida.gait_metrics import STRAIGHT_LIMITS
from rewdecomp.training.checkpoint import load_checkpoint
from rewdecomp.training.config import ConfigError
from rewdecomp.training.curves import (
    component_rise,
    curve_summary,
    moving_average,
    plot_component_comparison,
    read_scalars,
    rise_markdown,
)

train_aida = load_example("train_aida")

TINY = TINY_AIDA


@pytest.mark.heavy
def test_train_aida_trains_resumes_and_reports(tmp_path, capsys):
    out = tmp_path / "run"
    export = tmp_path / "checkpoints" / "aida.pt"
    assert train_aida.main([*TINY, "--out", str(out), "--export", str(export)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["steps"] == 400
    policy = load_checkpoint(export)
    assert policy["algo"] == "hdpg"
    assert policy["env_id"] == "rewdecomp/AidaWalk-v2"  # the straight-walking variant, its preset:
    assert policy["config"]["reward_scale"] == "raw"
    assert policy["config"]["obs_norm"] is True
    assert policy["config"]["frame_stack"] == 3
    assert policy["config"]["env_kwargs"]["action_scale"] == 0.5
    assert policy["config"]["env_kwargs"]["sole_scale"] == [1.5, 1.0]  # the benchmark robot
    assert policy["algo_state"]["buffer"] is None
    assert export.stat().st_size < 3_000_000

    walk = json.loads((out / "walk.json").read_text())
    assert walk["episodes"] == 2 and len(walk["trials"]) == 2
    assert walk["straight_walks"] == sum(t["success"] for t in walk["trials"])
    assert walk["distance_mean_m"] == pytest.approx(
        np.mean([t["distance"] for t in walk["trials"]])
    )
    assert (out / "components.png").stat().st_size > 10_000
    rise = json.loads((out / "rise.json").read_text())
    assert set(rise) == {"gait", "step", "torque", "height", "orientation", "fall"}
    names = ["gait", "step", "torque", "height", "orientation", "fall"]
    curves = read_scalars(out, [f"train/component_return/{n}" for n in names])
    assert all(len(c) >= 1 for c in curves.values())
    assert not (out / "critic.json").exists()  # no training log yet at 400 steps
    summary_curves = json.loads((out / "curves.json").read_text())
    assert list(summary_curves) == names
    assert summary_curves["fall"]["episode"][-1] == len(curves["train/component_return/fall"])

    assert train_aida.main([*TINY, "--out", str(out), "--steps", "600"]) == 0
    captured = capsys.readouterr()
    assert "resuming" in captured.err
    assert json.loads(captured.out)["steps"] == 600

    code = train_aida.main([*TINY, "--out", str(out), "--steps", "800", "--com-offset", "0.0"])
    assert code == 2
    assert "other settings" in capsys.readouterr().err
    assert load_checkpoint(out / "checkpoint.pt")["counters"]["num_steps"] == 600


@pytest.mark.heavy
def test_train_aida_batches_td3_seeds_and_refuses_ppo_seeds(tmp_path, capsys):
    out = tmp_path / "td3"
    args = [*TINY, "--algo", "hdtd3", "--seeds", "0", "1", "--steps", "300", "--out", str(out)]
    assert train_aida.main([*args, "--set", "log_every=100"]) == 0
    summaries = json.loads(capsys.readouterr().out)
    assert [s["steps"] for s in summaries] == [300, 300]
    names = ["gait", "step", "torque", "height", "orientation", "fall"]
    for seed in (0, 1):
        assert load_checkpoint(out / f"seed-{seed}" / "policy.pt")["algo"] == "hdtd3"
        critic = json.loads((out / f"seed-{seed}" / "critic.json").read_text())
        assert list(critic) == names and critic["fall"]["bounds"] == [-5000.0, 0.0]
        assert len(critic["fall"]["q"]) == len(critic["fall"]["step"]) >= 1
        assert critic["fall"]["step"][-1] == 300
    ppo = [*TINY, "--algo", "hdppo", "--seeds", "0", "1", "--out", str(tmp_path / "ppo")]
    assert train_aida.main(ppo) == 2
    assert "SAC families" in capsys.readouterr().err


def test_train_aida_trains_the_ppo_family_with_its_aida_preset(tmp_path, capsys):
    out = tmp_path / "ppo"
    tiny = ["--set", "num_envs=2", "steps_per_collect=64", "minibatch_size=32", "repeats=1"]
    args = [*TINY, "--algo", "hdppo", "--out", str(out), *tiny]
    assert train_aida.main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["algo"] == "hdppo" and summary["steps"] >= 400
    policy = load_checkpoint(out / "policy.pt")
    assert policy["config"]["frame_stack"] == 3
    assert policy["config"]["reward_scale"] == "raw"
    assert policy["config"]["weights"] == "dynamic"
    assert policy["config"]["log_std_init"] == -1.6
    assert len(json.loads((out / "walk.json").read_text())["trials"]) == 2

    v0 = [*TINY, "--algo", "hdppo", "--env", "rewdecomp/AidaWalk-v0", "--out", str(tmp_path)]
    assert train_aida.main(v0) == 2
    assert "no 'aida' preset" in capsys.readouterr().err


def test_normalized_rewards_reach_the_heads_in_unit_range():
    hd = HDPG(pendulum_env, small_config(reward_scale="normalized", start_steps=300), seed=0)
    hd.learn(300, progress=False)
    r = hd.buffer.rewards[: len(hd.buffer)].numpy()
    assert r.shape[1] == 3 and r.min() >= 0.0 and r.max() <= 1.0
    assert r.std(axis=0).min() > 0.0
    dd = DDPG(pendulum_env, small_config(reward_scale="normalized", start_steps=300), seed=0)
    dd.learn(300, progress=False)
    summed = dd.buffer.rewards[: len(dd.buffer)].numpy()
    np.testing.assert_allclose(summed[:, 0], r.sum(axis=1), rtol=1e-5)


def test_normalized_rewards_need_declared_bounds():
    cost = rewdecomp.Decomposition([rewdecomp.Component("cost", remainder=True)])

    def env():
        return rewdecomp.make("Pendulum-v1", decomposition=cost)

    with pytest.raises(ConfigError, match="declared bounds"):
        HDPG(env, small_config(reward_scale="normalized"))


def test_component_rise_finds_the_episode_each_component_rises(tmp_path):
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(str(tmp_path))
    for ep in range(400):  # "a" steps up from 0 to 10 at episode 200; "b" only falls
        writer.add_scalar("train/component_return/a", 0.0 if ep < 200 else 10.0, 25 * ep)
        writer.add_scalar("train/component_return/b", -float(ep), 25 * ep)
    writer.close()
    rise = component_rise(tmp_path, ["a", "b"], window=10, fraction=0.5)
    assert rise["a"]["start"] == 0.0 and rise["a"]["best"] == 10.0
    assert rise["a"]["episode"] == 205 and rise["a"]["step"] == 25 * 204  # the average crosses 5
    assert rise["b"]["episode"] is None and rise["b"]["episodes"] == 400
    table = rise_markdown({"run": rise})
    assert "ep 205 (5,100 steps): 0.00 → 10.00" in table and "never" in table
    with pytest.raises(ValueError, match="no train/component_return/c"):
        component_rise(tmp_path, ["c"])


def test_moving_average():
    np.testing.assert_allclose(moving_average(np.array([1.0, 3.0, 5.0, 7.0]), 2), [1, 2, 4, 6])


def test_read_scalars_names_a_missing_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="no run folder"):
        read_scalars(tmp_path / "nope", ["eval/return"])


@pytest.mark.parametrize("name", ["aida_hdpg_scratch", "aida_hdpg_zmp_start", "aida_zmp_clone"])
def test_committed_aida_policies_load_and_keep_their_balance(name):
    from helpers import ROOT

    from rewdecomp.studies.aida.challenges import Trial, run_trial

    path = ROOT / "examples" / "checkpoints" / f"{name}.pt"
    policy = load_checkpoint(path)
    assert policy["algo"] == "hdpg" and policy["algo_state"]["buffer"] is None
    record = run_trial(Trial(str(path), "push", 6.0, "left", 0))  # 8 s with a push
    assert record["time"] > 3.0  # still up when the push comes


def test_committed_hdsac_policy_walks_from_scratch_but_turns():
    """examples/checkpoints/aida_hdsac_v1.pt, HD-SAC trained from scratch on AidaWalk-v1
    (docs/results/aida/README.md): in a flat-ground trial it walks over a metre without a fall,
    turning by more than the straight-walking limit, so the trial is no success."""
    from helpers import ROOT

    from rewdecomp.algos.sac import SACConfig
    from rewdecomp.studies.aida.challenges import Trial, run_trial

    path = ROOT / "examples" / "checkpoints" / "aida_hdsac_v1.pt"
    policy = load_checkpoint(path)
    assert policy["algo"] == "hdsac" and policy["algo_state"]["buffer"] is None
    assert policy["env_id"] == "rewdecomp/AidaWalk-v1"
    preset = SACConfig.preset("aida-walk").to_dict()
    assert {k: policy["config"][k] for k in ("actor_lr", "critic_lr", "reward_scale")} == {
        k: preset[k] for k in ("actor_lr", "critic_lr", "reward_scale")
    }
    record = run_trial(Trial(str(path), "flat", 0.0, "", 3))
    assert not record["fell"] and record["distance"] > 1.0
    assert record["yaw_max_deg"] > STRAIGHT_LIMITS["yaw_max_deg"] and not record["success"]


@pytest.mark.parametrize(
    ("name", "steps"),
    [
        ("aida_hdpg_clip_v1", 300_000),
        ("aida_hdpg_clip_v1_selected", 325_000),
        ("aida_hdpg_clip_v1_wide", 775_000),
    ],
)
def test_committed_hdpg_policy_with_clamped_targets_moves_forward_turning_and_hopping(name, steps):
    """examples/checkpoints/aida_hdpg_clip_v1.pt, HDPG with target_clip trained from scratch on
    AidaWalk-v1 for 300k steps, ``_selected``, the same run's policy at 325k steps that
    examples/select_policy.py chose, and ``_wide``, the same seed continued at lower rates and
    then on wider CoM offsets to 775k (docs/results/aida/README.md): in a flat-ground trial each
    moves 1.5 m forward without a fall, turning and hopping beyond the straight-walking limits,
    so the trial is no success."""
    from helpers import ROOT

    from rewdecomp.studies.aida.challenges import Trial, run_trial

    path = ROOT / "examples" / "checkpoints" / f"{name}.pt"
    policy = load_checkpoint(path)
    assert policy["counters"]["num_steps"] == steps
    assert policy["algo"] == "hdpg" and policy["algo_state"]["buffer"] is None
    assert policy["config"]["target_clip"] is True and policy["config"]["weights"] == "dynamic"
    record = run_trial(Trial(str(path), "flat", 0.0, "", 0))
    assert not record["fell"] and record["distance"] > 1.5
    assert record["yaw_max_deg"] > STRAIGHT_LIMITS["yaw_max_deg"]
    assert record["airborne"] > STRAIGHT_LIMITS["airborne"] and not record["success"]


def test_committed_hdpg_policy_trained_on_18_cm_soles_moves_forward_there_turning():
    """examples/checkpoints/aida_hdpg_clip_v1_18x7_selected.pt: HDPG with target_clip trained
    from scratch on v1 and the 18 x 7 cm robot (train_aida.py --sole-length 1.5), the policy
    examples/select_policy.py chose at 775k steps (the committed selection.json names its hash);
    the harness runs it on the benchmark robot, its own, where it moves over a metre forward
    without a fall, turning and hopping: no straight walk."""
    import hashlib

    from helpers import ROOT

    from rewdecomp.studies.aida.challenges import Controller, Trial, resolve_controller, run_trial

    path = ROOT / "examples" / "checkpoints" / "aida_hdpg_clip_v1_18x7_selected.pt"
    policy = load_checkpoint(path)
    assert policy["counters"]["num_steps"] == 775_000
    assert policy["config"]["env_kwargs"]["sole_scale"] == [1.5, 1.0]
    assert policy["config"]["target_clip"] is True and policy["config"]["weights"] == "dynamic"
    run = ROOT / "docs" / "results" / "aida" / "training" / "v1_hdpg_g05_clip_18x7"
    selected = json.loads((run / "selection.json").read_text())["selected"]
    assert selected["step"] == 775_000
    assert selected["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert resolve_controller(str(path)) == str(path)  # the benchmark robot
    env = Controller(str(path)).make_env({"duration": 1.0})
    assert env.unwrapped.sole_scale == (1.5, 1.0)
    env.close()
    record = run_trial(Trial(str(path), "flat", 0.0, "", 0))
    assert not record["fell"] and record["distance"] > 1.0
    assert record["yaw_max_deg"] > STRAIGHT_LIMITS["yaw_max_deg"] and not record["success"]


def test_curve_summary_samples_the_moving_average():
    ret = np.arange(1000, dtype=np.float64)
    data = {"train/component_return/a": np.stack([ret * 10, ret], axis=1)}
    out = curve_summary(data, ["a"], window=10, points=50)["a"]
    assert len(out["episode"]) == 50
    assert out["episode"][0] == 1 and out["episode"][-1] == 1000
    i = out["episode"].index(1000)
    assert out["average"][i] == pytest.approx(np.mean(ret[-10:]))
    assert out["step"][i] == 9990
    assert curve_summary(data, ["a"], points=5000)["a"]["episode"] == list(range(1, 1001))
    with pytest.raises(ValueError, match="train/component_return/b"):
        curve_summary(data, ["b"])


def test_comparison_figure_overlays_runs_and_checks_components(tmp_path):
    a = {"x": {"episode": [1, 2], "step": [10, 20], "average": [0.0, 1.0]}}
    b = {"x": {"episode": [1, 3], "step": [10, 30], "average": [0.5, 0.7]}}
    path = plot_component_comparison({"A": a, "B": b}, tmp_path / "cmp.png", x="step")
    assert path.stat().st_size > 5_000
    with pytest.raises(ValueError, match="components"):
        plot_component_comparison({"A": a, "B": {"y": a["x"]}}, tmp_path / "bad.png")
    with pytest.raises(ValueError, match="episode"):
        plot_component_comparison({"A": a}, tmp_path / "bad.png", x="time")


def test_training_report_compare_cli(tmp_path, capsys):
    from rewdecomp.studies.aida import training_report

    committed = "docs/results/aida/training"
    runs = [f"{committed}/v1_hdsac", f"{committed}/v1_hdsac_seed1"]
    fig = tmp_path / "cmp.png"
    assert training_report.main(["--compare", *runs, "--figure", str(fig)]) == 0
    assert fig.stat().st_size > 20_000
    with pytest.raises(SystemExit):
        training_report.main(["--compare", str(tmp_path), "--figure", str(fig)])
    assert "curves.json is missing" in capsys.readouterr().err


def test_committed_curves_agree_with_the_runs_records():
    from rewdecomp.studies.aida.training_report import run_row, v1_runs

    for folder in v1_runs("docs/results/aida"):
        curves = json.loads((folder / "curves.json").read_text())
        assert list(curves) == ["gait", "step", "torque", "height", "orientation", "fall"]
        if (folder / "rise.json").is_file():
            rise = json.loads((folder / "rise.json").read_text())
            for name, c in curves.items():
                assert c["episode"][-1] == rise[name]["episodes"], (folder, name)
                full = [v for e, v in zip(c["episode"], c["average"]) if e >= 100]
                assert max(full) <= rise[name]["best"] + 1e-4, (folder, name)
        else:  # older runs: at most the episodes their metrics counted
            assert curves["fall"]["episode"][-1] <= run_row(folder)["episodes"], folder


def _fake_run(folder, algo, seed, steps, best, falls, distance):
    folder.mkdir(parents=True)
    settings = {"actor_lr": 3e-4, "critic_lr": 3e-4, "noise": "gaussian", "noise_sigma": 0.05}
    (folder / "config.json").write_text(
        json.dumps({"algo": algo, "env": "rewdecomp/AidaWalk-v1", "seed": seed, "config": settings})
    )
    (folder / "metrics.json").write_text(
        json.dumps(
            {"num_steps": steps, "num_episodes": 9, "best_return": best, "final_return": best}
        )
    )
    (folder / "walk.json").write_text(
        json.dumps(
            {"episodes": 10, "falls": falls, "distance_mean_m": distance, "distance_max_m": 1.0}
        )
    )


def test_algorithm_table_groups_seeds_at_equal_budgets(tmp_path):
    from rewdecomp.studies.aida.training_report import algorithm_table, budget

    assert budget(300_861) == 300_000 and budget(150_597) == 150_000
    assert budget(225_635) == 225_000
    _fake_run(tmp_path / "a0", "hdpg", 0, 300_861, -30.0, 5, 0.3)
    _fake_run(tmp_path / "a1", "hdpg", 1, 300_104, -10.0, 1, 0.5)
    _fake_run(tmp_path / "b0", "ddpg", 0, 300_000, -55.0, 1, 0.0)
    _fake_run(tmp_path / "c0", "hdpg", 2, 150_000, -1.0, 0, 9.0)  # another budget
    table = algorithm_table(sorted(tmp_path.iterdir())).splitlines()
    assert len(table) == 5
    hdpg150, ddpg, hdpg300 = table[2], table[3], table[4]  # by settings, budget, algo
    assert ddpg.startswith("| ddpg |") and "| 0 | -55.0 | 1 of 10 | 0.00 | b0 |" in ddpg
    assert "| 150,000 | 2 |" in hdpg150
    # mean ± sample sd over seeds 0 and 1: -20 ± 14.1, 0.40 ± 0.14; falls summed
    assert "| 300,000 | 0, 1 | -20.0 ± 14.1 | 6 of 20 | 0.40 ± 0.14 | a0, a1 |" in hdpg300


def test_critic_summary_flags_values_outside_the_return_bounds():
    from rewdecomp.training.curves import critic_summary

    steps = np.arange(1, 11) * 1000.0
    data = {
        "q/fall": np.stack([steps, np.linspace(-10, 8, 10)], axis=1),  # leaves (-5000, 0]
        "q/step": np.stack([steps, np.full(10, 3.0)], axis=1),
    }
    out = critic_summary(data, ["fall", "step"], ([-5000.0, -np.inf], [0.0, np.inf]), points=5)
    assert out["fall"]["bounds"] == [-5000.0, 0.0] and out["step"]["bounds"] == [None, None]
    assert out["fall"]["outside"] == 0.4 and out["step"]["outside"] == 0.0
    assert out["fall"]["final"] == 8.0 and len(out["fall"]["q"]) == 5
    with pytest.raises(ValueError, match="q/torque"):
        critic_summary(data, ["torque"], ([0.0], [1.0]))


@pytest.mark.heavy
def test_train_aida_on_other_soles_and_the_harness_runs_it_there(tmp_path, capsys):
    """--sole-length / --sole-width train on the sole study's robots (docs/zmp.md); the
    harness then runs the policy on the soles it was trained on and names them, unless the
    name asks for others."""
    from rewdecomp.studies.aida.challenges import Controller, display_name, resolve_controller

    export = tmp_path / "sole.pt"
    args = [*TINY, "--walk-episodes", "0", "--sole-length", "1.5", "--sole-width", "1.2"]
    assert train_aida.main([*args, "--out", str(tmp_path / "run"), "--export", str(export)]) == 0
    capsys.readouterr()
    assert load_checkpoint(export)["config"]["env_kwargs"]["sole_scale"] == [1.5, 1.2]
    spec = resolve_controller(str(export))
    assert spec == f"{export}@sole_width=1.2"  # the length is the benchmark robot's
    assert display_name(spec) == "sole@sole_width=1.2"
    for name, soles in ((str(export), (1.5, 1.2)), (f"{export}@sole_length=1", (1.0, 1.0))):
        env = Controller(name).make_env({"duration": 1.0})
        assert env.unwrapped.sole_scale == soles
        half = env.unwrapped.model.geom("left_foot_geom").size[:2]
        assert half == pytest.approx([0.06 * soles[0], 0.035 * soles[1]])
        env.close()
    assert resolve_controller(f"{export}@sole_length=1") == f"{export}@sole_length=1"
    assert resolve_controller("zmp") == "zmp"
    committed = Path(__file__).resolve().parents[1] / "examples/checkpoints/aida_hdsac_v1.pt"
    assert resolve_controller(str(committed)) == f"{committed}@sole_length=1"  # 12 x 7 cm


def test_keep_records_copies_a_runs_small_files_and_writes_its_weights(tmp_path, capsys):
    from torch.utils.tensorboard import SummaryWriter

    keep = load_example("aida_keep_records")
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"components": ["gait", "fall"]}))
    (run / "metrics.json").write_text("{}")
    (run / "checkpoint.pt").write_bytes(b"big")
    with SummaryWriter(str(run)) as writer:
        for step, (g, f) in enumerate([(1.0, 1.0), (0.8, 1.2), (0.9, 1.1)]):
            writer.add_scalar("weights/gait", g, step)
            writer.add_scalar("weights/fall", f, step)
    dest = tmp_path / "kept"
    assert keep.main([str(run), str(dest)]) == 0
    assert sorted(p.name for p in dest.iterdir()) == ["config.json", "metrics.json", "weights.json"]
    weights = json.loads((dest / "weights.json").read_text())
    assert weights["gait"]["min"] == pytest.approx(0.8) and weights["fall"]["max"] == pytest.approx(
        1.2
    )
    assert keep.main([str(tmp_path / "nothing"), str(dest)]) == 2
    # the selected policy travels with the records, checked against the selection's hash
    (run / "selected.pt").write_bytes(b"policy")
    digest = hashlib.sha256(b"policy").hexdigest()
    (run / "selection.json").write_text(json.dumps({"selected": {"sha256": digest}}))
    assert keep.main([str(run), str(dest)]) == 0
    assert (dest / "selected.pt").read_bytes() == b"policy"
    (run / "selected.pt").write_bytes(b"another policy")
    assert keep.main([str(run), str(dest)]) == 2
    assert "is not the policy" in capsys.readouterr().err
    assert (dest / "selected.pt").read_bytes() == b"policy"


def test_a_stop_signal_is_one_line_and_its_exit_status(monkeypatch, capsys, tmp_path):
    def stopped(agent, out, args):
        raise TrainingStoppedError(15, 997, out)

    monkeypatch.setattr(train_aida, "train_and_report", stopped)
    assert train_aida.main([*TINY, "--out", str(tmp_path / "run")]) == 143
    err = capsys.readouterr().err.strip().splitlines()
    # train_aida.py has no --resume: rerunning it with the same --out continues the run
    assert err[-1] == (
        f"train_aida.py: stopped by SIGTERM at step 997; the same command continues "
        f"{tmp_path / 'run'}"
    )
    assert "Traceback" not in "\n".join(err)


def test_demos_from_the_closed_loop_walker_are_recorded_and_cloned(tmp_path):
    out = tmp_path / "run"
    argv = [
        "--steps", "1", "--start-steps", "0", "--eval-every", "0", "--checkpoint-every", "0",
        "--walk-episodes", "0", "--action-scale", "1.3", "--duration", "2", "--no-progress",
        "--demos", "100", "--demo-walker", "zmp", "--demo-noise", "0", "--bc-epochs", "3",
        "--critic-pretrain", "2", "--out", str(out),
    ]  # fmt: skip
    assert train_aida.main(argv) == 0
    record = json.loads((out / "demos.json").read_text())
    assert record["walker"] == "zmp" and record["steps"] == 100
    assert record["falls"] == 0  # the baseline's 2 s walks stay up in stand ± 1.3 rad
    assert record["episodes"] == 2  # 50 control steps each
    assert record["bc_loss_last"] < record["bc_loss_first"]


def test_under_pushes_in_training_the_walker_still_demonstrates_unpushed(tmp_path, monkeypatch):
    from rewdecomp.envs.aida import AidaWalkEnv
    from rewdecomp.envs.push_training import RandomPushes

    drawn = []
    draw = RandomPushes.draw
    monkeypatch.setattr(RandomPushes, "draw", lambda s, rng: drawn.append(1) or draw(s, rng))
    resets = []
    reset = AidaWalkEnv.reset
    monkeypatch.setattr(
        AidaWalkEnv, "reset", lambda s, **kw: resets.append(s.random_pushes) or reset(s, **kw)
    )
    out = tmp_path / "run"
    argv = [
        "--steps", "60", "--start-steps", "0", "--eval-every", "0", "--checkpoint-every", "0",
        "--walk-episodes", "0", "--action-scale", "1.3", "--duration", "1", "--no-progress",
        "--demos", "50", "--demo-walker", "zmp", "--demo-noise", "0", "--bc-epochs", "1",
        "--critic-pretrain", "1", "--train-pushes", '{"window": [0.1, 0.5]}', "--out", str(out),
    ]  # fmt: skip
    assert train_aida.main(argv) == 0
    assert json.loads((out / "demos.json").read_text())["falls"] == 0
    demo_resets = 3  # two 25-step episodes: the first reset and one after each
    assert resets[:demo_resets] == [None] * demo_resets
    assert all(r is not None for r in resets[demo_resets:]) and len(drawn) >= 2
    # a trial of the trained policy (the harness's, the selection's) has only the trial's pushes
    from rewdecomp.studies.aida.challenges import Controller, Trial, trial_env_kwargs

    policy = Controller(str(out / "policy.pt"))
    assert policy.agent.config.env_kwargs["random_pushes"] is not None
    push = Trial(str(out / "policy.pt"), "push", 10.0, "left", 3)
    env = policy.make_env(trial_env_kwargs(push)[0])
    assert env.unwrapped.random_pushes is None
    env.reset(seed=3)
    assert [tuple(f) for _, f, _ in env.unwrapped.pushes] == [(0.0, 10.0, 0.0)]


def test_demo_walker_names_the_harness_walkers():
    with pytest.raises(SystemExit):
        train_aida.build_parser().parse_args(["--demo-walker", "zmp-fast"])
