import copy
import functools
import json
import os
import subprocess

import numpy as np
import pytest
import torch
from helpers import (
    ROOT,
    assert_same_next_rollout,
    kill_once_checkpointed,
    one_per_step_env,
    pendulum_env,
    small_ppo,
    train_cmd,
)

import rewdecomp
from rewdecomp.algos import HDPPO, MHPPO, PPO, ConfigError, OnPolicyConfig
from rewdecomp.algos.on_policy import ppo_update
from rewdecomp.errors import RewdecompWarning
from rewdecomp.training.agent import Agent
from rewdecomp.training.checkpoint import load_checkpoint


def test_presets():
    for cls, heads, weights in [
        (PPO, "sum", "static"),
        (MHPPO, "components", "static"),
        (HDPPO, "components", "dynamic"),
    ]:
        agent = cls("Hopper-v5", small_ppo())
        assert (agent.config.heads, agent.config.weights) == (heads, weights)
        assert agent.value.num_heads == (1 if heads == "sum" else 3)


def test_k1_loss_equals_plain_ppo_written_out():
    agent = PPO("Hopper-v5", small_ppo())
    cfg = agent.config.replace(ent_coef=0.01)
    g = torch.Generator().manual_seed(0)
    b = 64
    batch = {
        "obs": torch.randn(b, agent.obs_dim, generator=g),
        "actions": torch.randn(b, agent.act_dim, generator=g),
        "log_prob": torch.randn(b, generator=g) - 3.0,
        "advantage": torch.randn(b, generator=g),
        "returns": torch.randn(b, 1, generator=g),
    }
    policy, value = copy.deepcopy(agent.policy), copy.deepcopy(agent.value)
    opt = torch.optim.Adam([*policy.parameters(), *value.parameters()], lr=cfg.lr)
    # Plain PPO, written out.
    mu = policy(batch["obs"])
    std = policy.log_std.exp()
    logp = torch.distributions.Normal(mu, std).log_prob(batch["actions"]).sum(-1)
    ratio = torch.exp(logp - batch["log_prob"])
    a = batch["advantage"]
    surr = torch.min(ratio * a, torch.clamp(ratio, 1 - cfg.clip, 1 + cfg.clip) * a)
    v_loss = ((value(batch["obs"]).squeeze(-1) - batch["returns"].squeeze(-1)) ** 2).mean()
    entropy = torch.distributions.Normal(mu, std).entropy().sum(-1).mean()
    loss = -surr.mean() + cfg.vf_coef * v_loss - cfg.ent_coef * entropy
    opt.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_([*policy.parameters(), *value.parameters()], cfg.max_grad_norm)
    opt.step()

    policy_loss, value_loss = ppo_update(agent.policy, agent.value, agent.optimizer, batch, cfg)
    torch.testing.assert_close(policy_loss, -surr.mean().detach())
    torch.testing.assert_close(value_loss, v_loss.detach())
    for ours, ref in [(agent.policy, policy), (agent.value, value)]:
        for p, q in zip(ours.parameters(), ref.parameters()):
            torch.testing.assert_close(p, q)


def test_hybrid_advantage_weights_per_component_gae():
    agent = HDPPO("Hopper-v5", small_ppo())
    agent._start_envs()
    roll = agent._collect()
    adv, _, adv_k = agent._advantages(roll)
    assert adv_k.shape == (64, 4, 3)
    torch.testing.assert_close(
        adv, (adv_k * torch.as_tensor(agent.weights, dtype=torch.float32)).sum(-1)
    )


def test_same_seed_same_result():
    runs = [HDPPO("Hopper-v5", small_ppo(), seed=1).learn(768, progress=False) for _ in range(2)]
    assert runs[0].evaluations == runs[1].evaluations
    for p, q in zip(runs[0].policy.parameters(), runs[1].policy.parameters()):
        assert torch.equal(p, q)


def test_save_load_identical_actions(tmp_path):
    agent = HDPPO("Hopper-v5", small_ppo(), seed=2).learn(512, progress=False)
    loaded = Agent.load(agent.save(tmp_path / "p.pt"))
    assert type(loaded) is HDPPO
    obs = np.random.default_rng(0).normal(size=(8, agent.obs_dim))
    np.testing.assert_array_equal(agent.predict(obs), loaded.predict(obs))
    np.testing.assert_array_equal(agent.obs_norm.mean, loaded.obs_norm.mean)


def test_async_vector_env_runs_and_its_checkpoints_say_they_are_inexact(tmp_path):
    cfg = small_ppo(vectorization="async", num_envs=2, steps_per_collect=128)
    agent = HDPPO("Hopper-v5", cfg, logdir=tmp_path)
    with pytest.warns(RewdecompWarning, match="a resumed run starts new episodes"):
        agent.learn(256, progress=False)
    assert agent.num_steps == 256
    agent.envs.close()
    state = load_checkpoint(tmp_path / "checkpoint.pt")["algo_state"]
    assert state["envs"] is None and "async" in state["envs_inexact"]
    with pytest.warns(RewdecompWarning, match="holds no env state"):
        HDPPO.load(tmp_path / "checkpoint.pt").envs.close()


def test_bad_settings():
    with pytest.raises(ConfigError, match="multiple of num_envs"):
        HDPPO("Hopper-v5", small_ppo(steps_per_collect=250))
    with pytest.raises(ConfigError, match="not an env object"):
        HDPPO(rewdecomp.make("Hopper-v5"), small_ppo(), eval_env=rewdecomp.make("Hopper-v5"))


def test_identical_seeded_runs_write_identical_rng_states(tmp_path):
    states = []
    for name in ("a", "b"):
        agent = HDPPO("Hopper-v5", small_ppo(), seed=7).learn(256, progress=False)
        states.append(load_checkpoint(agent.save(tmp_path / f"{name}.pt"))["rng"])
    assert states[0]["env"] is None  # the PPO family never steps agent.env
    assert states[0]["numpy"] == states[1]["numpy"]
    assert torch.equal(states[0]["torch"]["cpu"], states[1]["torch"]["cpu"])
    assert torch.equal(states[0]["torch_gen"], states[1]["torch_gen"])


def test_frame_stacked_checkpoints_hold_the_frames_and_resume_them(tmp_path):
    agent = HDPPO("Hopper-v5", small_ppo(frame_stack=3), seed=3).learn(256, progress=False)
    path = agent.save(tmp_path / "fs.pt")
    snaps = load_checkpoint(path)["algo_state"]["envs"]
    assert snaps is not None and len(snaps["envs"]) == 4
    frames = snaps["envs"][0]["wrappers"][1]["frames"]  # Flatten, FrameStack, RewardVector, ...
    assert len(frames) == 3 and frames[0].shape == (11,)
    loaded = HDPPO.load(path)
    loaded._start_envs()
    np.testing.assert_array_equal(loaded._obs, agent._obs)
    for mine, theirs in zip(agent.envs.envs, loaded.envs.envs):
        inner = [np.asarray(f) for f in mine.env.obs_queue]
        np.testing.assert_array_equal(inner, [np.asarray(f) for f in theirs.env.obs_queue])
    assert_same_next_rollout(agent, loaded)


@pytest.mark.heavy
def test_hdppo_learns_pendulum():
    """HD-PPO on Pendulum-v1 with its three cost terms: random play scores about -1,200;
    a learned swing-up scores above -400 (typically about -170)."""
    cfg = OnPolicyConfig(
        num_envs=8,
        steps_per_collect=2048,
        minibatch_size=256,
        repeats=10,
        gamma=0.9,
        lr=1e-3,
        eval_every=10_000,
        eval_episodes=5,
        log_std_init=0.0,
        weight_period=8,
        checkpoint_every=0,
    )
    agent = HDPPO(pendulum_env, cfg, seed=0).learn(60_000, progress=False)
    assert agent.evaluations[0]["mean"] < -700
    assert agent.best_return > -400, agent.evaluations


@pytest.mark.slow
def test_value_approaches_one_over_one_minus_gamma_only_with_bootstrapped_truncation():
    gamma = 0.9
    cfg = small_ppo(
        gamma=gamma,
        lr=1e-3,
        repeats=10,
        steps_per_collect=512,
        eval_every=0,
        eval_episodes=0,
        checkpoint_every=0,
        obs_norm=False,
        lr_decay=False,
    )
    values = {}
    for as_termination in (False, True):
        agent = HDPPO(functools.partial(one_per_step_env, as_termination), cfg, seed=0)
        agent.learn(40_000, progress=False)
        with torch.no_grad():
            v = agent.value(torch.zeros(1, 1)) * agent._value_scale()
        values[as_termination] = v[0].numpy()
    # Each component pays 0.5 per step forever: V_k = 0.5 / (1 - gamma) = 5.
    np.testing.assert_allclose(values[False], [5.0, 5.0], rtol=0.05)
    # Treating the time limit as termination learns the finite-horizon average instead.
    assert np.all(values[True] < 4.0)


def _cmd(logdir, steps, resume=False):
    overrides = [
        "frame_stack=3",
        "num_envs=4",
        "steps_per_collect=256",
        "repeats=2",
        "eval_every=512",
        "eval_episodes=2",
        "checkpoint_every=256",
        "actor_hidden=[32,32]",
        "critic_hidden=[32,32]",
        "weight_period=3",
    ]
    return train_cmd("hdppo", logdir, steps, 4, overrides, resume)


@pytest.mark.heavy
def test_sigkill_and_resume_equals_uninterrupted(tmp_path):
    """With 3-frame stacking: the checkpoints hold every env's frames (and physics)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    full, killed = tmp_path / "full", tmp_path / "killed"
    subprocess.run(_cmd(full, 3_072), check=True, env=env, capture_output=True)
    ckpt = killed / "checkpoint.pt"
    at = kill_once_checkpointed(_cmd(killed, 3_072), ckpt, 1_024, env)
    assert 1_024 <= at < 3_072
    subprocess.run(_cmd(killed, 3_072, resume=True), check=True, env=env, capture_output=True)
    a = json.loads((full / "metrics.json").read_text())
    b = json.loads((killed / "metrics.json").read_text())
    assert a["evaluations"] == b["evaluations"]
    sa, sb = load_checkpoint(full / "checkpoint.pt"), load_checkpoint(ckpt)
    for key, tensor in sa["algo_state"]["policy"].items():
        assert torch.equal(tensor, sb["algo_state"]["policy"][key]), key


def test_tensorboard_tags(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    HDPPO("Hopper-v5", small_ppo(), logdir=tmp_path).learn(512, progress=False)
    acc = EventAccumulator(str(tmp_path))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    names = ("forward", "ctrl", "healthy")
    expected = {
        "losses/policy",
        "losses/value",
        "losses/approx_kl",
        "losses/clip_fraction",
        "train/episode_return",
        "eval/return",
        "eval/best_return",
        *(f"losses/explained_variance/{n}" for n in names),
        *(f"losses/value_head/{n}" for n in names),
        *(f"value/{n}" for n in names),
        *(f"weights/{n}" for n in names),
        *(f"train/component_return/{n}" for n in names),
    }
    assert expected <= tags, expected - tags
