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
