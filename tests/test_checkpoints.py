import json
import os
import subprocess

import numpy as np
import pytest
import torch
from helpers import ROOT, kill_once_checkpointed, pendulum_env, small_config, train_cmd

from rewdecomp.algos import DDPG, HDPG, MHDDPG
from rewdecomp.training.agent import Agent, NonFiniteLossError, resume_mismatch
from rewdecomp.training.checkpoint import (
    CheckpointError,
    load_checkpoint,
    previous_path,
    save_checkpoint,
)


def test_save_load_round_trip_gives_identical_actions(tmp_path):
    agent = HDPG("Hopper-v5", small_config(obs_norm=True), seed=1).learn(600, progress=False)
    path = agent.save(tmp_path / "a.pt")
    loaded = Agent.load(path)
    assert type(loaded) is HDPG
    obs = np.random.default_rng(0).normal(size=(16, agent.obs_dim))
    np.testing.assert_array_equal(agent.predict(obs), loaded.predict(obs))
    np.testing.assert_array_equal(agent.weights, loaded.weights)
    assert loaded.num_steps == 600
    assert len(loaded.buffer) == len(agent.buffer)
    small = agent.save(tmp_path / "small.pt", include_buffer=False)
    assert small.stat().st_size < path.stat().st_size
    assert load_checkpoint(small)["algo_state"]["buffer"] is None
    np.testing.assert_array_equal(Agent.load(small).predict(obs), agent.predict(obs))


def test_checkpoint_loads_with_weights_only(tmp_path):
    agent = MHDDPG("Hopper-v5", small_config()).learn(300, progress=False)
    path = agent.save(tmp_path / "c.pt")
    state = torch.load(path, weights_only=True)
    assert state["algo"] == "mhddpg"
    assert state["format"] == "rewdecomp-checkpoint"


def test_truncated_checkpoint_is_a_clear_error_and_previous_is_kept(tmp_path):
    path = tmp_path / "checkpoint.pt"
    save_checkpoint({"n": 1}, path)
    save_checkpoint({"n": 2}, path)
    assert load_checkpoint(previous_path(path))["n"] == 1
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match=r"truncated or corrupt.*previous checkpoint"):
        load_checkpoint(path)
    assert load_checkpoint(previous_path(path))["n"] == 1


def test_garbage_and_foreign_files_are_refused(tmp_path):
    garbage = tmp_path / "g.pt"
    garbage.write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        load_checkpoint(garbage)
    foreign = tmp_path / "f.pt"
    torch.save({"model": torch.zeros(2)}, foreign)
    with pytest.raises(CheckpointError, match="not a rewdecomp checkpoint"):
        load_checkpoint(foreign)
    pickled = tmp_path / "p.pt"
    torch.save({"format": "rewdecomp-checkpoint", "obj": object()}, pickled)
    with pytest.raises(CheckpointError, match="refuses to unpickle"):
        load_checkpoint(pickled)
    with pytest.raises(CheckpointError, match="no checkpoint"):
        load_checkpoint(tmp_path / "missing.pt")


def test_non_finite_loss_stops_and_keeps_the_last_checkpoint(tmp_path):
    agent = HDPG("Hopper-v5", small_config(), logdir=tmp_path).learn(500, progress=False)
    ckpt = tmp_path / "checkpoint.pt"
    before = ckpt.read_bytes()
    with torch.no_grad():
        agent.critic.heads.weight.fill_(float("inf"))
    with pytest.raises(NonFiniteLossError, match=r"non-finite loss at step 50\d"):
        agent.learn(1_000, progress=False)
    assert ckpt.read_bytes() == before


def _train_cmd(logdir, steps=2_400, resume=False, algo="hdpg"):
    overrides = [
        "actor_hidden=[32,32]",
        "critic_shared_hidden=[32,32]",
        "batch_size=32",
        "buffer_size=5000",
        "start_steps=300",
        "eval_every=600",
        "eval_episodes=2",
        "checkpoint_every=200",
        "log_every=100",
        "weight_period=3",
    ]
    return train_cmd(algo, logdir, steps, 5, overrides, resume)


@pytest.mark.heavy
@pytest.mark.parametrize("algo", ["hdpg", "hdtd3", "hdsac"])
def test_sigkill_and_resume_equals_uninterrupted(tmp_path, algo):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    full, killed = tmp_path / "full", tmp_path / "killed"
    subprocess.run(_train_cmd(full, algo=algo), check=True, env=env, capture_output=True)

    ckpt = killed / "checkpoint.pt"
    killed_at = kill_once_checkpointed(_train_cmd(killed, algo=algo), ckpt, 1_000, env)
    assert 1_000 <= killed_at < 2_400
    out = subprocess.run(
        _train_cmd(killed, resume=True, algo=algo),
        check=True,
        env=env,
        capture_output=True,
        text=True,
    )
    assert f"resuming {killed} at step {killed_at:,}" in out.stderr

    a = json.loads((full / "metrics.json").read_text())
    b = json.loads((killed / "metrics.json").read_text())
    assert a["evaluations"] == b["evaluations"]
    assert a["best_return"] == b["best_return"]
    assert a["num_updates"] == b["num_updates"]
    sa, sb = load_checkpoint(full / "checkpoint.pt"), load_checkpoint(ckpt)
    for name, module in sa["algo_state"]["modules"].items():
        if name.endswith("_opt"):
            continue
        for key, tensor in module.items():
            assert torch.equal(tensor, sb["algo_state"]["modules"][name][key]), (name, key)
    np.testing.assert_array_equal(
        sa["algo_state"]["weights"]["weights"], sb["algo_state"]["weights"]["weights"]
    )


@pytest.mark.heavy
def test_resume_refuses_other_settings_and_fresh_run_refuses_existing(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run(_train_cmd(tmp_path, steps=400), check=True, env=env, capture_output=True)
    again = subprocess.run(_train_cmd(tmp_path, steps=400), env=env, capture_output=True, text=True)
    assert again.returncode == 2
    assert "already holds a run" in again.stderr
    other = _train_cmd(tmp_path, steps=600, resume=True)
    other[other.index("batch_size=32")] = "batch_size=64"
    res = subprocess.run(other, env=env, capture_output=True, text=True)
    assert res.returncode == 2
    assert "batch_size" in res.stderr


@pytest.mark.heavy
def test_corrupt_checkpoint_on_resume_is_a_clear_cli_error(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run(_train_cmd(tmp_path, steps=700), check=True, env=env, capture_output=True)
    ckpt = tmp_path / "checkpoint.pt"
    prev_bytes = previous_path(ckpt).read_bytes()
    ckpt.write_bytes(ckpt.read_bytes()[:1000])
    res = subprocess.run(
        _train_cmd(tmp_path, steps=900, resume=True), env=env, capture_output=True, text=True
    )
    assert res.returncode == 2
    assert "truncated or corrupt" in res.stderr
    assert previous_path(ckpt).read_bytes() == prev_bytes


@pytest.mark.parametrize("cls", [DDPG, MHDDPG, HDPG])
def test_resume_mismatch_applies_the_algorithm_preset(cls):
    agent = cls(pendulum_env, small_config(), seed=3)
    assert resume_mismatch(agent, small_config(), agent.env_id, 3) == ""
    why = resume_mismatch(agent, small_config(batch_size=64), "Hopper-v5", 4)
    assert "batch_size" in why and "Hopper-v5" in why and "seed 3 vs 4" in why


def test_atomic_file_keeps_the_suffix_and_the_old_file_on_error(tmp_path):
    from rewdecomp.training.checkpoint import atomic_file

    target = tmp_path / "plot.png"
    with atomic_file(target) as tmp:
        assert tmp.suffix == ".png" and tmp.parent == tmp_path
        tmp.write_bytes(b"first")
    assert target.read_bytes() == b"first"

    def failing_writer():
        with atomic_file(target) as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("writer failed")

    with pytest.raises(RuntimeError, match="writer failed"):
        failing_writer()
    assert target.read_bytes() == b"first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plot.png"]


def test_save_figure_writes_a_png_closes_the_figure_and_keeps_the_old_one_on_error(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rewdecomp.training.curves import save_figure

    target = tmp_path / "curve.png"
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    assert save_figure(fig, str(target), dpi=50) == target
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plt.fignum_exists(fig.number)
    first = target.read_bytes()
    fig, _ = plt.subplots()
    with pytest.raises(TypeError):
        save_figure(fig, target, no_such_option=1)
    assert target.read_bytes() == first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curve.png"]


@pytest.mark.parametrize("algo", ["hdpg", "hdsac", "hdppo"])
def test_stochastic_predict_leaves_the_training_streams_alone(algo):
    from rewdecomp.training.agent import algorithm_class

    cls = algorithm_class(algo)
    tiny = {"hdppo": {"num_envs": 2, "steps_per_collect": 64, "minibatch_size": 32}}
    cfg = cls.Config(**tiny.get(algo, {"batch_size": 8, "start_steps": 16}))
    agent, twin = cls(pendulum_env, cfg, seed=3), cls(pendulum_env, cfg, seed=3)
    obs = np.random.default_rng(0).normal(size=(64, agent.obs_dim))
    sampled = agent.predict(obs, deterministic=False)
    assert np.abs(sampled - agent.predict(obs)).max() > 1e-3
    assert np.all((sampled >= agent.act_low) & (sampled <= agent.act_high))
    assert torch.equal(agent.torch_gen.get_state(), twin.torch_gen.get_state())
    agent.learn(128, progress=False)
    twin.learn(128, progress=False)
    np.testing.assert_array_equal(agent.predict(obs), twin.predict(obs))


def test_best_policy_is_kept_at_its_best_evaluation(tmp_path):
    """best.pt: the policy of the best test evaluation so far, without the replay buffer."""
    agent = DDPG(pendulum_env, small_config(eval_every=200), seed=0, logdir=tmp_path)
    agent.learn(1200, progress=False)
    best = max(agent.evaluations, key=lambda e: e["mean"])
    state = load_checkpoint(tmp_path / "best.pt")
    assert state["algo_state"]["buffer"] is None
    assert state["counters"]["num_steps"] == best["step"]
    assert state["best_return"] == pytest.approx(best["mean"]) == pytest.approx(agent.best_return)
    assert Agent.load(tmp_path / "best.pt", env=pendulum_env).predict(np.zeros(3)).shape == (1,)


def test_aida_checkpoints_from_before_the_benchmark_robot_keep_their_soles(tmp_path):
    """Checkpoints saved by rewdecomp 0.1 on an AIDA env without a sole_scale were trained on
    the 12 x 7 cm soles, the default then: loading and continuing them keeps those soles,
    though the env's default is now the benchmark robot's 18 x 7 cm."""
    from pathlib import Path

    from rewdecomp.training.agent import Agent
    from rewdecomp.training.loading import saved_config_dict

    old = Agent.load(Path(__file__).parents[1] / "examples/checkpoints/aida_hdsac_v1.pt")
    assert old.config.env_kwargs["sole_scale"] == [1.0, 1.0]
    assert old.build_env().unwrapped.sole_scale == (1.0, 1.0)
    state = {"env_id": "rewdecomp/AidaWalk-v2", "config": {"env_kwargs": {}}}
    new = {**state, "versions": {"rewdecomp": "0.2.0"}}
    assert saved_config_dict(new)["env_kwargs"] == {}  # today's default: the benchmark robot
    before = {**state, "versions": {"rewdecomp": "0.1.0"}}
    assert saved_config_dict(before)["env_kwargs"] == {"sole_scale": [1.0, 1.0]}
    kept = {**before, "config": {"env_kwargs": {"sole_scale": [2.0, 1.0]}}}
    assert saved_config_dict(kept)["env_kwargs"] == {"sole_scale": [2.0, 1.0]}
    hopper = {
        "env_id": "Hopper-v5",
        "config": {"env_kwargs": {}},
        "versions": {"rewdecomp": "0.1.0"},
    }
    assert saved_config_dict(hopper)["env_kwargs"] == {}
