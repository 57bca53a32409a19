"""A user's own env (examples/point_mass.py) and MO-Gymnasium envs, from the API and the command
line: training, checkpoints that record how to rebuild the env, reloading, evaluation."""

import json
import os
import subprocess
import sys

import pytest
import torch
from helpers import ROOT, assert_same_next_rollout, small_ppo

import rewdecomp
from rewdecomp import cli
from rewdecomp.algos import DDPG, HDPG, HDPPO, OffPolicyConfig, OnPolicyAgent
from rewdecomp.envs.recipe import EnvRecipe
from rewdecomp.errors import CheckpointError, EnvError
from rewdecomp.training.agent import Agent
from rewdecomp.training.checkpoint import load_checkpoint

EXAMPLES = ROOT / "examples"
TINY = [
    "start_steps=100",
    "batch_size=32",
    "buffer_size=2000",
    "eval_every=200",
    "eval_episodes=1",
    "actor_hidden=[16,16]",
    "critic_shared_hidden=[16,16]",
]


@pytest.fixture
def point_mass(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    import point_mass

    return point_mass


def tiny() -> OffPolicyConfig:
    return OffPolicyConfig().with_overrides(TINY)


def test_point_mass_decomposition_sums_and_stays_in_its_bounds(point_mass):
    env = rewdecomp.make("PointMass-v0")
    env.reset(seed=0)
    low, high = env.decomposition.low, env.decomposition.high
    for _ in range(200):
        _, _, _, truncated, info = env.step(env.action_space.sample())
        vec = info[rewdecomp.INFO_KEY]
        assert (low <= vec).all() and (vec <= high).all(), vec
        if truncated:
            env.reset()


def test_a_user_env_with_episode_state_resumes_its_ppo_episodes_exactly(point_mass, tmp_path):
    agent = HDPPO(point_mass.make_env, small_ppo(), seed=4)
    agent.learn(256, progress=False)  # 64 steps per env: the 50-step episodes are mid-way
    snaps = load_checkpoint(agent.save(tmp_path / "pm.pt"))["algo_state"]["envs"]
    assert snaps is not None and "physics" not in snaps["envs"][0]
    assert set(snaps["envs"][0]["episode"]) == {"pos", "vel"}
    loaded = HDPPO.load(tmp_path / "pm.pt")
    loaded._start_envs()
    assert (loaded._obs == agent._obs).all()
    assert_same_next_rollout(agent, loaded)


def test_an_importable_factory_is_recorded_and_rebuilt(point_mass, tmp_path):
    agent = HDPG(point_mass.make_env, tiny(), seed=1).learn(200, progress=False)
    assert agent.env_recipe == EnvRecipe(factory="point_mass:make_env")
    assert agent.env_id == "point_mass:make_env"
    loaded = HDPG.load(agent.save(tmp_path / "f.pt"))
    obs = torch.zeros(3, 4).numpy()
    assert (loaded.predict(obs) == agent.predict(obs)).all()
    assert loaded.component_names == ("progress", "ctrl", "goal")


def test_a_lambda_factory_is_named_by_its_env_and_load_asks_for_env(point_mass, tmp_path):
    agent = DDPG(lambda: rewdecomp.make("PointMass-v0"), tiny(), seed=2).learn(150, progress=False)
    assert agent.env_id == "PointMass-v0"  # not "<lambda>"
    path = agent.save(tmp_path / "l.pt")
    assert load_checkpoint(path)["env_recipe"] is None
    with pytest.raises(CheckpointError, match=r"DDPG\.load\(path, env="):
        DDPG.load(path)
    loaded = DDPG.load(path, env=point_mass.make_env)
    assert loaded.num_steps == 150


def test_load_refuses_another_algorithms_checkpoint(point_mass, tmp_path):
    path = DDPG("PointMass-v0", tiny()).save(tmp_path / "ddpg.pt")
    with pytest.raises(CheckpointError, match=r"holds a DDPG checkpoint, not HDPG.*DDPG\.load"):
        HDPG.load(path)
    with pytest.raises(CheckpointError, match="not a OnPolicyAgent"):
        OnPolicyAgent.load(path)
    assert type(Agent.load(path)) is DDPG


def test_env_kwargs_cannot_go_to_a_factory(point_mass):
    with pytest.raises(rewdecomp.training.config.ConfigError, match="cannot be passed"):
        HDPG(point_mass.make_env, tiny().replace(env_kwargs={"max_episode_steps": 10}))


def test_unknown_modules_and_ids_are_clear_errors():
    with pytest.raises(EnvError, match=r"cannot import module 'no_such_pkg\.envs'"):
        rewdecomp.make("no_such_pkg.envs:Thing-v0")
    with pytest.raises(EnvError, match="cannot make 'NoSuchEnv-v0'"):
        rewdecomp.make("NoSuchEnv-v0")
    with pytest.raises(EnvError, match="import path of the form"):
        rewdecomp.make("Hopper-v5", decomposition="not a path")


def _run(args: list[str], cwd) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "rewdecomp.cli", *args]
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.heavy
def test_cli_trains_and_evaluates_a_user_env_by_module_path(tmp_path):
    """From the folder of the user's module, as docs/extending.md shows; eval runs in a new
    process, which imports the module again from the checkpoint's recipe."""
    logdir = tmp_path / "run"
    train = [
        "train", "--algo", "hdpg", "--env", "point_mass:PointMass-v0", "--steps", "300",
        "--logdir", str(logdir), "--no-progress", "--threads", "1", "--set", *TINY,
    ]  # fmt: skip
    res = _run(train, EXAMPLES)
    assert res.returncode == 0, res.stderr
    assert "hdpg point_mass:PointMass-v0 seed 0: 300 steps, 201 updates" in res.stdout
    recipe = load_checkpoint(logdir / "checkpoint.pt")["env_recipe"]
    assert recipe == {"id": "point_mass:PointMass-v0", "decomposition": None, "factory": None}
    res = _run(["eval", str(logdir / "checkpoint.pt"), "--episodes", "2", "--json"], EXAMPLES)
    assert res.returncode == 0, res.stderr
    assert set(json.loads(res.stdout)["components"]) == {"progress", "ctrl", "goal"}
    elsewhere = _run(["eval", str(logdir / "checkpoint.pt"), "--episodes", "1"], tmp_path)
    assert elsewhere.returncode == 2
    assert "cannot import module 'point_mass'" in elsewhere.stderr
    assert "Traceback" not in elsewhere.stderr


def test_cli_takes_a_decomposition_by_import_path(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys, "path", list(sys.path))  # the CLI adds the current folder
    monkeypatch.chdir(EXAMPLES)
    logdir = tmp_path / "two"
    args = [
        "train", "--algo", "mhddpg", "--env", "PointMass-v0", "--decomposition",
        "point_mass:MOVE_AND_REST", "--steps", "200", "--logdir", str(logdir), "--no-progress",
        "--set", *TINY,
    ]  # fmt: skip
    assert cli.main(args) == 0
    state = load_checkpoint(logdir / "checkpoint.pt")
    assert state["component_names"] == ["progress", "rest"]
    assert state["env_recipe"]["decomposition"] == "point_mass:MOVE_AND_REST"
    capsys.readouterr()
    assert cli.main(["eval", str(logdir / "checkpoint.pt"), "--episodes", "1"]) == 0
    assert "rest" in capsys.readouterr().out
    resume = [*args[:6], "point_mass:DECOMP", *args[7:], "--resume"]
    resume[resume.index("200")] = "400"
    assert cli.main(resume) == 2
    assert "--resume with other env" in capsys.readouterr().err


def test_cli_trains_and_evaluates_an_mo_gymnasium_env(tmp_path, capsys):
    pytest.importorskip("mo_gymnasium")
    args = [
        "train", "--algo", "hdppo", "--env", "mo-hopper-v5", "--steps", "128", "--logdir",
        str(tmp_path), "--no-progress", "--set", "num_envs=2", "steps_per_collect=64",
        "minibatch_size=32", "repeats=1", "eval_every=128", "eval_episodes=1",
    ]  # fmt: skip
    assert cli.main(args) == 0
    assert "hdppo mo-hopper-v5 seed 0: 128 steps" in capsys.readouterr().out
    assert cli.main(["eval", str(tmp_path / "checkpoint.pt"), "--episodes", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert list(report["components"]) == ["r0", "r1", "r2"]
    assert sum(report["components"].values()) == pytest.approx(report["return_mean"], rel=1e-6)
    assert type(Agent.load(tmp_path / "checkpoint.pt")) is HDPPO
