"""Every setting is validated when a config is built, by the API and the command line alike."""

import dataclasses

import pytest

from rewdecomp import cli
from rewdecomp.algos import (
    DDPG,
    HDPG,
    HDPPO,
    OffPolicyConfig,
    OnPolicyConfig,
    SACConfig,
    TD3Config,
)
from rewdecomp.training.config import ConfigError
from rewdecomp.training.settings_help import describe_settings, field_docs

BAD_OFF_POLICY = [
    ("actor_lr", -1.0, "> 0"),
    ("critic_lr", 0.0, "> 0"),
    ("actor_lr", float("nan"), "> 0"),
    ("gamma", 1.5, "[0, 1]"),
    ("tau", 1.5, "(0, 1]"),
    ("tau", 0.0, "(0, 1]"),
    ("weight_period", 0, ">= 1"),
    ("buffer_size", 0, ">= 1"),
    ("batch_size", 0, ">= 1"),
    ("start_steps", -1, ">= 0"),
    ("updates_per_step", 0, ">= 1"),
    ("frame_stack", 0, ">= 1"),
    ("eval_every", -5, ">= 0"),
    ("eval_episodes", -1, ">= 0"),
    ("checkpoint_every", -1, ">= 0"),
    ("noise_sigma", -0.1, ">= 0"),
    ("ou_dt", 0.0, "> 0"),
    ("bc_weight", -1.0, ">= 0"),
    ("log_every", 0, ">= 1"),
    ("actor_hidden", (64, 0), "each entry"),
]
BAD_TD3_SAC = [
    (TD3Config, "policy_noise", -0.2, ">= 0"),
    (TD3Config, "noise_clip", -1.0, ">= 0"),
    (TD3Config, "policy_delay", 0, ">= 1"),
    (TD3Config, "actor_lr", 0.0, "> 0"),
    (SACConfig, "alpha", 0.0, "> 0"),
    (SACConfig, "alpha_lr", -1.0, "> 0"),
    (SACConfig, "tau", 0.0, "(0, 1]"),
]
BAD_ON_POLICY = [
    ("lr", -3e-4, "> 0"),
    ("gae_lambda", 1.2, "[0, 1]"),
    ("clip", 0.0, "> 0"),
    ("num_envs", 0, ">= 1"),
    ("repeats", 0, ">= 1"),
    ("minibatch_size", 0, ">= 1"),
    ("max_grad_norm", -1.0, "> 0"),
    ("vf_coef", -0.5, ">= 0"),
    ("log_std_init", float("inf"), "finite"),
    ("critic_hidden", (0,), "each entry"),
]


@pytest.mark.parametrize(("key", "value", "allowed"), BAD_OFF_POLICY)
def test_off_policy_ranges(key, value, allowed):
    builders = (
        lambda: OffPolicyConfig(**{key: value}),
        lambda: OffPolicyConfig().replace(**{key: value}),
    )
    for build in builders:
        with pytest.raises(ConfigError) as err:
            build()
        assert f"OffPolicyConfig.{key} = {value!r}" in str(err.value)
        assert allowed in str(err.value)


@pytest.mark.parametrize(("cls", "key", "value", "allowed"), BAD_TD3_SAC)
def test_td3_and_sac_ranges(cls, key, value, allowed):
    with pytest.raises(ConfigError) as err:
        cls(**{key: value})
    assert f"{cls.__name__}.{key} = {value!r}" in str(err.value)
    assert allowed in str(err.value)


def test_td3_and_sac_refuse_each_others_settings():
    with pytest.raises(ConfigError, match="unknown SACConfig keys"):
        SACConfig().replace(noise_sigma=0.2)
    with pytest.raises(ConfigError, match="twin_target must be one of"):
        TD3Config(twin_target="mean")


@pytest.mark.parametrize(("key", "value", "allowed"), BAD_ON_POLICY)
def test_on_policy_ranges(key, value, allowed):
    with pytest.raises(ConfigError) as err:
        OnPolicyConfig(**{key: value})
    assert f"OnPolicyConfig.{key} = {value!r}" in str(err.value) and allowed in str(err.value)


def test_overrides_files_and_presets_are_validated(tmp_path):
    with pytest.raises(ConfigError, match=r"gamma = 1\.5"):
        OffPolicyConfig().with_overrides(["gamma=1.5"])
    bad = tmp_path / "bad.json"
    bad.write_text('{"tau": 2}')
    with pytest.raises(ConfigError, match=r"tau = 2\.0"):
        OffPolicyConfig().with_file(bad)
    with pytest.raises(ConfigError, match="must be an integer"):
        OffPolicyConfig(batch_size=True)
    assert OffPolicyConfig(actor_hidden=[64, 64]).actor_hidden == (64, 64)  # coerced as --set
    for name in OffPolicyConfig.PRESETS:
        OffPolicyConfig.preset(name)
    assert OffPolicyConfig.from_dict(OffPolicyConfig.preset("aida").to_dict()).frame_stack == 3


def test_contradictory_settings():
    with pytest.raises(ConfigError, match="weights='dynamic' would be ignored"):
        OffPolicyConfig(heads="sum", weights="dynamic")
    with pytest.raises(ConfigError, match=r"batch_size \(512\) exceeds buffer_size \(100\)"):
        OffPolicyConfig(batch_size=512, buffer_size=100)
    with pytest.raises(ConfigError, match="multiple of num_envs"):
        OnPolicyConfig(num_envs=3, steps_per_collect=256)
    with pytest.raises(ConfigError, match="exceeds steps_per_collect"):
        OnPolicyConfig(num_envs=2, steps_per_collect=64, minibatch_size=128)


def test_a_preset_never_overwrites_a_choice():
    with pytest.raises(ConfigError, match=r"DDPG fixes heads='sum'.*heads='components'"):
        DDPG("Hopper-v5", OffPolicyConfig(heads="components"))
    with pytest.raises(ConfigError, match="HDPPO fixes weights='dynamic'"):
        HDPPO("Hopper-v5", OnPolicyConfig(weights="static", num_envs=2, steps_per_collect=64))
    agent = HDPG("Hopper-v5", OffPolicyConfig(heads="components", buffer_size=1000))
    assert (agent.config.heads, agent.config.weights) == ("components", "dynamic")


@pytest.mark.parametrize("cls", [OffPolicyConfig, TD3Config, SACConfig, OnPolicyConfig])
def test_every_field_is_documented(cls):
    docs = field_docs(cls)
    missing = [f.name for f in dataclasses.fields(cls) if not docs.get(f.name)]
    assert missing == []
    text = describe_settings(cls)
    for f in dataclasses.fields(cls):
        assert f"  {f.name} = " in text


def test_train_help_lists_every_setting_with_its_doc_and_range(capsys):
    with pytest.raises(SystemExit) as done:
        cli.main(["train", "--help"])
    assert done.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    for cls in (OffPolicyConfig, TD3Config, SACConfig, OnPolicyConfig):
        assert f"{cls.__name__} (--algo" in out
        for name, doc in field_docs(cls).items():
            assert f"{name} = " in out and " ".join(doc.split()[:6]) in out, name
    assert "actor_lr = 0.001 (a number > 0)" in out


def test_cli_reports_a_bad_setting_without_a_traceback(tmp_path, capsys):
    base = ["train", "--env", "Hopper-v5", "--steps", "10", "--logdir", str(tmp_path)]
    for algo, item, expected in [
        ("hdpg", "actor_lr=-1", "OffPolicyConfig.actor_lr = -1.0: actor_lr must be a number > 0"),
        ("ddpg", "batch_size=0", "OffPolicyConfig.batch_size = 0"),
        ("hdppo", "gamma=1.5", "OnPolicyConfig.gamma = 1.5"),
    ]:
        assert cli.main([*base, "--algo", algo, "--set", item]) == 2
        err = capsys.readouterr().err
        assert expected in err and "Traceback" not in err
    assert not (tmp_path / "checkpoint.pt").exists()


@pytest.mark.parametrize("steps", ["0", "-5", "many"])
def test_cli_refuses_a_budget_that_is_not_positive(steps, tmp_path, capsys):
    args = ["train", "--algo", "hdpg", "--env", "Hopper-v5", "--logdir", str(tmp_path)]
    with pytest.raises(SystemExit) as done:
        cli.main([*args, "--steps", steps])
    assert done.value.code == 2
    assert "--steps: expected an integer >= 1" in capsys.readouterr().err
    assert not tmp_path.joinpath("checkpoint.pt").exists()


def test_api_refuses_a_budget_that_is_not_positive():
    agent = HDPG("Hopper-v5", OffPolicyConfig(buffer_size=1000))
    for steps in (0, -5):
        with pytest.raises(ConfigError, match="total_steps must be >= 1"):
            agent.learn(steps)
    with pytest.raises(ConfigError, match="must be an integer"):
        agent.learn(1e3)


def test_the_api_sets_torch_threads():
    import torch

    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)  # the suite runs on one thread (conftest): start elsewhere
        HDPG("Hopper-v5", OffPolicyConfig(buffer_size=1000), threads=1)
        assert torch.get_num_threads() == 1
        with pytest.raises(ConfigError, match="threads must be an integer >= 1"):
            HDPG("Hopper-v5", OffPolicyConfig(buffer_size=1000), threads=0)
    finally:
        torch.set_num_threads(before)
