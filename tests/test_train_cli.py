import json

import pytest

from rewdecomp import cli


def _tags(logdir):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(logdir))
    acc.Reload()
    return set(acc.Tags()["scalars"]), acc


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    logdir = tmp_path_factory.mktemp("run")
    code = cli.main(
        [
            "train",
            "--algo",
            "hdpg",
            "--env",
            "Hopper-v5",
            "--steps",
            "800",
            "--seed",
            "2",
            "--logdir",
            str(logdir),
            "--no-progress",
            "--set",
            "actor_hidden=[32,32]",
            "critic_shared_hidden=[32,32]",
            "batch_size=32",
            "start_steps=200",
            "eval_every=400",
            "eval_episodes=2",
            "log_every=100",
            "weight_period=3",
        ]
    )
    assert code == 0
    return logdir


def test_tensorboard_tags_are_named_by_component(trained):
    tags, acc = _tags(trained)
    names = ("forward", "ctrl", "healthy")
    expected = {
        "train/episode_return",
        "train/episode_length",
        "eval/return",
        "eval/best_return",
        "losses/critic",
        "losses/actor",
        "perf/steps_per_second",
        *(f"train/component_return/{n}" for n in names),
        *(f"eval/component_return/{n}" for n in names),
        *(f"q/{n}" for n in names),
        *(f"weights/{n}" for n in names),
        *(f"losses/critic_head/{n}" for n in names),
    }
    assert expected <= tags, expected - tags
    weights = [e.value for e in acc.Scalars("weights/forward")]
    assert len(weights) == 8
    assert "config" in str(acc.Tags()["tensors"])


def test_metrics_file_has_best_and_final(trained):
    m = json.loads((trained / "metrics.json").read_text())
    assert [e["step"] for e in m["evaluations"]] == [400, 800]
    assert m["best_return"] == max(e["mean"] for e in m["evaluations"])
    assert m["final_return"] == m["evaluations"][-1]["mean"]
    assert set(m["final_components"]) == {"forward", "ctrl", "healthy"}
    assert m["versions"]["torch"]


def test_eval_prints_mean_and_components(trained, capsys):
    assert cli.main(["eval", str(trained / "checkpoint.pt"), "--episodes", "2"]) == 0
    out = capsys.readouterr().out
    assert "2 deterministic episodes" in out
    for name in ("return", "forward", "ctrl", "healthy"):
        assert name in out
    assert cli.main(["eval", str(trained / "checkpoint.pt"), "--episodes", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    total = sum(report["components"].values())
    assert total == pytest.approx(report["return_mean"], rel=1e-6)


@pytest.mark.heavy
def test_eval_renders_a_gif(trained, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    gif = tmp_path / "episode.gif"
    try:
        code = cli.main(
            ["eval", str(trained / "checkpoint.pt"), "--episodes", "1", "--video", str(gif)]
        )
    except Exception as exc:  # no EGL on this machine
        pytest.skip(f"offscreen rendering unavailable: {exc}")
    assert code == 0
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames > 5
        assert im.size == (480, 360)


def test_cli_errors(capsys, tmp_path):
    assert (
        cli.main(
            [
                "train",
                "--algo",
                "hdpg",
                "--env",
                "Hopper-v5",
                "--steps",
                "10",
                "--logdir",
                str(tmp_path),
                "--set",
                "heads=sum",
            ]
        )
        == 2
    )
    assert "set by the algorithm" in capsys.readouterr().err
    assert cli.main(["eval", str(tmp_path / "nothing.pt")]) == 2
    assert "no checkpoint" in capsys.readouterr().err


def test_train_and_eval_ppo_from_the_cli(tmp_path, capsys):
    args = [
        "train",
        "--algo",
        "hdppo",
        "--env",
        "Hopper-v5",
        "--steps",
        "512",
        "--logdir",
        str(tmp_path),
        "--no-progress",
        "--set",
        "num_envs=2",
        "steps_per_collect=256",
        "repeats=1",
        "eval_every=256",
        "eval_episodes=1",
    ]
    assert cli.main(args) == 0
    assert "hdppo Hopper-v5 seed 0: 512 steps" in capsys.readouterr().out
    assert cli.main(["eval", str(tmp_path / "checkpoint.pt"), "--episodes", "1"]) == 0
    assert "hdppo on Hopper-v5" in capsys.readouterr().out
    assert (
        cli.main(
            [
                "train",
                "--algo",
                "ppo",
                "--env",
                "Hopper-v5",
                "--steps",
                "10",
                "--logdir",
                str(tmp_path / "x"),
                "--preset",
                "aida",
            ]
        )
        == 2
    )
    assert "unknown preset 'aida'" in capsys.readouterr().err


SMALL = [
    "actor_hidden=[16,16]",
    "critic_shared_hidden=[16,16]",
    "batch_size=32",
    "buffer_size=5000",
    "start_steps=100",
    "eval_every=200",
    "eval_episodes=1",
    "checkpoint_every=100",
]


def _train_args(logdir, steps, *extra):
    return [
        "train", "--algo", "hdpg", "--env", "Hopper-v5", "--steps", str(steps), "--logdir",
        str(logdir), "--no-progress", *extra, "--set", *SMALL,
    ]  # fmt: skip


def test_a_resume_that_asks_for_no_more_steps_writes_nothing(tmp_path, capsys):
    assert cli.main(_train_args(tmp_path, 600)) == 0
    files = ("checkpoint.pt", "checkpoint.prev.pt", "metrics.json", "config.json")
    before = {name: (tmp_path / name).read_bytes() for name in files}
    capsys.readouterr()
    assert cli.main(_train_args(tmp_path, 300, "--resume")) == 2
    err = capsys.readouterr().err
    assert "already has 600 steps" in err and "not 300" in err
    assert cli.main(_train_args(tmp_path, 600, "--resume")) == 0
    assert "nothing to train" in capsys.readouterr().out
    assert {name: (tmp_path / name).read_bytes() for name in files} == before


def test_the_api_refuses_fewer_steps_than_taken_and_writes_nothing(tmp_path):
    from rewdecomp.algos import HDPG, OffPolicyConfig
    from rewdecomp.training.config import ConfigError

    agent = HDPG("Hopper-v5", OffPolicyConfig().with_overrides(SMALL), logdir=tmp_path)
    agent.learn(300, progress=False)
    before = (tmp_path / "checkpoint.pt").read_bytes()
    with pytest.raises(ConfigError, match="already taken 300 env steps"):
        agent.learn(200, progress=False)
    assert agent.learn(300, progress=False).num_steps == 300
    assert (tmp_path / "checkpoint.pt").read_bytes() == before


def test_a_budget_below_start_steps_warns_and_the_summary_says_so(tmp_path, capsys):
    args = _train_args(tmp_path, 300)
    args[args.index("start_steps=100")] = "start_steps=25000"
    assert cli.main(args) == 0
    captured = capsys.readouterr()
    assert "rewdecomp: warning: hdpg Hopper-v5: learn(300) makes no gradient update" in captured.err
    assert "start_steps=25,000" in captured.err
    assert "300 steps, 0 updates" in captured.out
    assert "no gradient update was made" in captured.out


def test_envs_into_a_closed_pipe_ends_quietly(tmp_path):
    import os
    import subprocess
    import sys

    from helpers import ROOT

    err = tmp_path / "err.txt"
    shell = f"'{sys.executable}' -m rewdecomp.cli envs 2>'{err}' | head -n 1"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(["bash", "-c", shell], cwd=tmp_path, env=env, capture_output=True)
    assert out.stdout.decode().strip() == "Ant-v5"
    assert err.read_text() == ""


def test_train_continue_from_a_checkpoint(trained, tmp_path, capsys):
    fine = tmp_path / "fine"
    args = ["train", "--continue-from", str(trained / "checkpoint.pt"), "--steps", "1000"]
    args += ["--logdir", str(fine), "--no-progress", "--set", "actor_lr=1e-5", "noise_sigma=0.05"]
    assert cli.main(args) == 0
    captured = capsys.readouterr()
    assert "continuing" in captured.err and "1,000 steps" in captured.out
    config = json.loads((fine / "config.json").read_text())
    assert config["env"] == "Hopper-v5" and config["config"]["actor_hidden"] == [32, 32]
    assert config["continued_from"]["changed"]["noise_sigma"] == [0.1, 0.05]
    assert cli.main(args) == 2  # the folder holds a run now: --resume
    assert "--resume" in capsys.readouterr().err
    assert cli.main([*args, "--resume"]) == 0
    assert "nothing to train" in capsys.readouterr().out
    assert cli.main([*args, "--algo", "ddpg"]) == 2
    assert "drop --algo" in capsys.readouterr().err
    assert cli.main(["train", "--steps", "10"]) == 2
    assert "--algo and --env required" in capsys.readouterr().err
