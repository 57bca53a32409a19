"""A run continued from another's checkpoint with new learning rates or noise
(``OffPolicyAgent.continue_from``, ``train_aida.py --continue-from``)."""

import pytest
import torch
from helpers import SMALL_OFF_POLICY, TINY_AIDA, load_example, pendulum_env

from rewdecomp.algos import HDPG, HDSAC, HDTD3
from rewdecomp.algos.off_policy import OffPolicyAgent, continued_run
from rewdecomp.errors import ConfigError
from rewdecomp.training.checkpoint import load_checkpoint

train_aida = load_example("train_aida")


def _params(agent) -> list[torch.Tensor]:
    return [p.detach().clone() for _, m in sorted(agent._saved_modules().items()) if
            isinstance(m, torch.nn.Module) for p in m.parameters()]  # fmt: skip


def _source(tmp_path, cls=HDPG, steps=500):
    config = cls.Config(**SMALL_OFF_POLICY)
    agent = cls(pendulum_env, config, seed=4, logdir=tmp_path / "source")
    agent.learn(steps, progress=False)
    return agent, tmp_path / "source" / "checkpoint.pt"


@pytest.mark.parametrize(
    "cls",
    [
        HDPG,
        pytest.param(HDTD3, marks=pytest.mark.heavy),
        pytest.param(HDSAC, marks=pytest.mark.heavy),
    ],
)
def test_continuing_without_changes_equals_resuming(tmp_path, cls):
    _, ckpt = _source(tmp_path, cls)
    resumed = cls.load(ckpt, env=pendulum_env)
    resumed.learn(800, progress=False)
    continued = OffPolicyAgent.continue_from(ckpt, tmp_path / "next", env=pendulum_env)
    assert type(continued) is cls
    continued.learn(800, progress=False)
    for a, b in zip(_params(resumed), _params(continued), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert continued.continued_from["changed"] == {}


def test_new_rates_and_noise_apply_and_the_source_is_untouched(tmp_path):
    source, ckpt = _source(tmp_path)
    before = ckpt.read_bytes()
    agent = OffPolicyAgent.continue_from(
        ckpt,
        tmp_path / "next",
        {"actor_lr": "1e-4", "critic_lr": 2e-5, "noise_sigma": 0.02},
        pendulum_env,
    )
    assert agent.nets.actor_opt.param_groups[0]["lr"] == 1e-4
    assert agent.nets.critic_opt.param_groups[0]["lr"] == 2e-5
    assert agent.config.noise_sigma == 0.02 and agent.config.actor_hidden == (32, 32)
    # the optimiser moments, buffer, counters and weights are the source's
    assert agent.num_steps == source.num_steps == 500
    assert len(agent.buffer) == len(source.buffer)
    torch.testing.assert_close(
        agent.nets.actor_opt.state_dict()["state"][0]["exp_avg"],
        source.nets.actor_opt.state_dict()["state"][0]["exp_avg"],
    )
    assert (agent.weights == source.weights).all()
    agent.learn(700, progress=False)
    assert ckpt.read_bytes() == before
    saved = load_checkpoint(tmp_path / "next" / "checkpoint.pt")
    assert saved["continued_from"] == {
        "checkpoint": str(ckpt),
        "step": 500,
        "changed": {
            "actor_lr": [1e-3, 1e-4],
            "critic_lr": [1e-3, 2e-5],
            "noise_sigma": [0.1, 0.02],
        },
        "source": None,
    }
    # a resumed continued run keeps the new rates (they are in its optimisers' state)
    again, resumed = continued_run(
        ckpt,
        tmp_path / "next",
        {"actor_lr": "1e-4", "critic_lr": 2e-5, "noise_sigma": 0.02},
        pendulum_env,
    )
    assert resumed and again.num_steps == 700
    assert again.nets.actor_opt.param_groups[0]["lr"] == 1e-4


def test_what_is_learned_with_cannot_change(tmp_path):
    _, ckpt = _source(tmp_path, steps=300)
    with pytest.raises(ConfigError, match=r"cannot change \['actor_hidden'\].*actor_lr"):
        OffPolicyAgent.continue_from(ckpt, tmp_path / "n", {"actor_hidden": (64, 64)}, pendulum_env)
    with pytest.raises(ConfigError, match=r"no settings \['actor_rate'\]"):
        OffPolicyAgent.continue_from(ckpt, tmp_path / "n", {"actor_rate": 1e-4}, pendulum_env)
    with pytest.raises(ConfigError, match="alpha_lr"):  # HDPG has no temperature
        OffPolicyAgent.continue_from(ckpt, tmp_path / "n", {"alpha_lr": 1e-4}, pendulum_env)


def test_a_folder_continuing_another_source_or_settings_is_refused(tmp_path):
    _, ckpt = _source(tmp_path, steps=300)
    agent, resumed = continued_run(ckpt, tmp_path / "next", {"tau": 0.01}, pendulum_env)
    assert not resumed
    agent.learn(400, progress=False)
    with pytest.raises(ConfigError, match=r"other settings .*tau"):
        continued_run(ckpt, tmp_path / "next", {"tau": 0.02}, pendulum_env)
    other = tmp_path / "source" / "checkpoint.prev.pt"
    with pytest.raises(
        ConfigError, match=r"continues .*checkpoint\.pt, not .*checkpoint\.prev\.pt"
    ):
        continued_run(other, tmp_path / "next", {"tau": 0.01}, pendulum_env)


@pytest.mark.heavy
def test_train_aida_continue_from(tmp_path, capsys):
    tiny = [*TINY_AIDA, "--walk-episodes", "0"]
    first = tmp_path / "first"
    assert train_aida.main([*tiny, "--out", str(first)]) == 0
    ckpt = first / "checkpoint.pt"
    fine = ["--continue-from", str(ckpt), "--steps", "600"]
    fine += ["--set", "actor_lr=3e-6", "env.com_offset=0.025", "env.mass_scale=[0.9, 1.1]"]
    fine += ['env.loop_faults={"latency": 1, "gyro_noise": 0.02}', "env.random_pushes=benchmark"]
    fine += ["--walk-episodes", "0", "--no-progress"]
    assert train_aida.main([*fine, "--out", str(tmp_path / "fine")]) == 0
    assert "continuing" in capsys.readouterr().err
    saved = load_checkpoint(tmp_path / "fine" / "checkpoint.pt")
    assert saved["counters"]["num_steps"] == 600
    assert saved["config"]["actor_lr"] == 3e-6
    # the settings not named are the source's, whatever train_aida's defaults are
    assert saved["config"]["env_kwargs"]["action_scale"] == 0.5
    assert saved["config"]["env_kwargs"]["com_offset"] == 0.025
    assert saved["continued_from"]["changed"]["env.com_offset"] == [0.015, 0.025]
    assert saved["continued_from"]["changed"]["env.mass_scale"] == [None, [0.9, 1.1]]
    faults = saved["config"]["env_kwargs"]["loop_faults"]
    assert faults["latency"] == 1 and faults["gyro_noise"] == 0.02 and faults["drop_rate"] == 0
    assert saved["config"]["env_kwargs"]["random_pushes"]["force"] == [6.0, 14.0]
    fine[3] = "800"
    assert train_aida.main([*fine, "--out", str(tmp_path / "fine")]) == 0
    assert "resuming" in capsys.readouterr().err
    bad = [*fine, "--set", "actor_hidden=[8]", "--out", str(tmp_path / "bad")]
    assert train_aida.main(bad) == 2
    assert "cannot change ['actor_hidden']" in capsys.readouterr().err
    # what actions, observations and rewards mean stays the source's; values are checked JSON
    refusals = {
        "env.action_scale=0.3": "cannot change ['env.action_scale']",
        "env.com_offset=wide": "env.com_offset='wide' is not a JSON value",
        "env.mass_scale=[1.1, 0.9]": "env.mass_scale=[1.1, 0.9]: expected null or a range",
        "env.com_offset=-0.01": "env.com_offset=-0.01: expected a distance",
        'env.loop_faults={"latency": -1}': "latency must be a whole number of periods",
        'env.loop_faults={"delay": 1}': "unknown loop_faults keys ['delay']",
        "env.loop_faults=1": "env.loop_faults=1: expected null or an object",
        'env.random_pushes={"force": [9, 3]}': "force must be (low, high) N",
    }
    for setting, message in refusals.items():
        bad[-3] = setting
        assert train_aida.main(bad) == 2
        assert message in capsys.readouterr().err


@pytest.mark.heavy
def test_train_aida_continues_another_algorithm_without_algo(tmp_path):
    """--continue-from takes the checkpoint's algorithm: a SAC-only setting is accepted without
    --algo (whose default, hdpg, has none)."""
    tiny = [*TINY_AIDA, "--walk-episodes", "0"]
    first = tmp_path / "sac"
    assert train_aida.main([*tiny, "--algo", "hdsac", "--out", str(first)]) == 0
    fine = ["--continue-from", str(first / "checkpoint.pt"), "--steps", "600", "--no-progress"]
    fine += ["--walk-episodes", "0", "--set", "alpha_lr=1e-4", "--out", str(tmp_path / "fine")]
    assert train_aida.main(fine) == 0
    saved = load_checkpoint(tmp_path / "fine" / "checkpoint.pt")
    assert saved["algo"] == "hdsac" and saved["config"]["alpha_lr"] == 1e-4
