"""Seeds trained as one stacked network give each seed's own results (rewdecomp.algos.batched)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import torch

from rewdecomp.algos import HDPG, HDPPO, OnPolicyConfig
from rewdecomp.algos.batched import SACSeedBatch, SeedBatch, TD3SeedBatch, seed_folders
from rewdecomp.algos.batched_ppo import PPOSeedBatch, clip_grad_norm_per_agent
from rewdecomp.algos.ensemble import (
    EnsembleCritic,
    EnsembleLinear,
    EnsembleTwinCritic,
    stack_sequential,
)
from rewdecomp.algos.off_policy import OffPolicyConfig
from rewdecomp.networks import MultiHeadCritic, TwinMultiHeadCritic
from rewdecomp.training.config import ConfigError
from rewdecomp.training.registry import algorithm_class

SEEDS = (0, 1, 2)


def small_config(config_cls: type[OffPolicyConfig] = OffPolicyConfig, **overrides) -> Any:
    base = {
        "actor_hidden": (32, 32),
        "critic_state_hidden": (16,),
        "critic_action_hidden": (16,),
        "critic_shared_hidden": (32,),
        "batch_size": 32,
        "start_steps": 100,
        "buffer_size": 5_000,
        "eval_every": 150,
        "eval_episodes": 1,
        "checkpoint_every": 0,
        "obs_norm": True,
        "weight_period": 2,
        "log_every": 100,
    }
    return config_cls(**{**base, **overrides})


def params(agent) -> list[torch.Tensor]:
    names = ("actor", "critic", "actor_target", "critic_target")
    nets = [getattr(agent, n) for n in names if hasattr(agent, n)]  # SAC has no target actor
    extra = [agent.log_alpha.detach().clone()] if hasattr(agent, "log_alpha") else []
    return [p.detach().clone() for net in nets for p in net.parameters()] + extra


def assert_same_run(batched, alone) -> None:
    for p, q in zip(params(batched), params(alone)):
        torch.testing.assert_close(p, q, atol=2e-5, rtol=1e-4)
    assert batched.num_steps == alone.num_steps
    assert batched.num_updates == alone.num_updates
    assert batched.num_episodes == alone.num_episodes
    np.testing.assert_allclose(
        [e["mean"] for e in batched.evaluations],
        [e["mean"] for e in alone.evaluations],
        rtol=1e-3,
    )
    np.testing.assert_allclose(batched.weights, alone.weights, rtol=1e-6)


def test_ensemble_layers_equal_their_networks():
    torch.manual_seed(0)
    critics = [MultiHeadCritic(5, 2, 3, (4,), (4,), (8,)) for _ in range(3)]
    ens = EnsembleCritic(critics)
    obs, act = torch.randn(3, 7, 5), torch.randn(3, 7, 2)
    out = ens(obs, act)
    for i, c in enumerate(critics):
        torch.testing.assert_close(out[i], c(obs[i], act[i]))
    with pytest.raises(TypeError, match="only Linear"):
        stack_sequential([torch.nn.Sequential(torch.nn.LayerNorm(3))] * 2)
    assert EnsembleLinear([torch.nn.Linear(3, 2)] * 4).weight.shape == (4, 2, 3)
    twins = [TwinMultiHeadCritic(5, 2, 3, state_hidden=(4,), action_hidden=(4,)) for _ in range(3)]
    out = EnsembleTwinCritic(twins)(obs, act)
    assert out.shape == (2, 3, 7, 3)
    for i, c in enumerate(twins):
        torch.testing.assert_close(out[:, i], c(obs[i], act[i]))


@pytest.mark.parametrize(
    ("algo", "batch_cls"),
    [
        ("hdpg", SeedBatch),
        pytest.param("hdtd3", TD3SeedBatch, marks=pytest.mark.heavy),
        pytest.param("hdsac", SACSeedBatch, marks=pytest.mark.heavy),
    ],
)
def test_each_seed_equals_the_same_seed_trained_alone(tmp_path, algo, batch_cls):
    cls = algorithm_class(algo)
    cfg = small_config(cls.Config)
    batch = SeedBatch.create(algo, "Hopper-v5", cfg, SEEDS, logdir=tmp_path / "batch")
    assert type(batch) is batch_cls
    batch.learn(300, progress=False)
    for agent, seed in zip(batch.agents, SEEDS):
        alone = cls("Hopper-v5", cfg, seed=seed).learn(300, progress=False)
        assert_same_run(agent, alone)
        if algo == "hdtd3":  # the delayed actor's last loss, logged between its updates
            torch.testing.assert_close(agent._last_actor_loss, alone._last_actor_loss)
        assert (tmp_path / "batch" / f"seed-{seed}" / "checkpoint.pt").exists()
        assert (tmp_path / "batch" / f"seed-{seed}" / "metrics.json").exists()


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["mhddpg", "mhtd3", "sac"])
def test_resumed_batch_equals_resumed_single_runs(tmp_path, algo):
    """A killed batch leaves each seed's last checkpoint at its own episode end; resuming brings
    them to a common step and continues as each seed resumed alone would."""
    import shutil

    cls = algorithm_class(algo)
    cfg = small_config(cls.Config, checkpoint_every=60)
    batch = SeedBatch.create(algo, "Hopper-v5", cfg, SEEDS[:2], logdir=tmp_path / "b")
    batch.learn(200, progress=False)
    dirs = [tmp_path / "b" / f"seed-{s}" for s in SEEDS[:2]]
    for d in dirs:  # as if killed before the final checkpoints: the earlier ones remain
        shutil.copyfile(d / "checkpoint.prev.pt", d / "checkpoint.pt")
        shutil.copyfile(d / "checkpoint.prev.pt", tmp_path / f"{d.name}.pt")
    steps = [cls.load(d / "checkpoint.pt").num_steps for d in dirs]
    assert len(set(steps)) == 2  # different steps: the case to handle
    resumed = SeedBatch.resume(dirs)
    resumed.learn(300, progress=False)
    for agent, d in zip(resumed.agents, dirs):
        alone = cls.load(tmp_path / f"{d.name}.pt")
        alone.learn(300, progress=False)
        assert_same_run(agent, alone)


def test_a_batch_refuses_what_it_cannot_train(tmp_path):
    with pytest.raises(ConfigError, match="distinct"):
        SeedBatch.create("hdpg", "Hopper-v5", small_config(), [1, 1])
    with pytest.raises(ConfigError, match="DDPG family"):
        SeedBatch.create("ppo", "Hopper-v5", small_config(), [0, 1])
    a = HDPG("Hopper-v5", small_config(), seed=0)
    b = HDPG("Hopper-v5", small_config(gamma=0.9), seed=1)
    with pytest.raises(ConfigError, match=r"\['gamma'\] differ"):
        SeedBatch([a, b])
    with pytest.raises(FileNotFoundError, match="no run to resume"):
        SeedBatch.resume([tmp_path / "nothing"])
    td3 = algorithm_class("td3")
    td3_agents = [td3("Hopper-v5", small_config(td3.Config), seed=s) for s in (0, 1)]
    with pytest.raises(ConfigError, match="use TD3SeedBatch"):
        SeedBatch(td3_agents)
    with pytest.raises(ConfigError, match="SAC family"):
        SeedBatch.create("hdppo", "Hopper-v5", small_config(), [0, 1])


# ------------------------------------------------------------------ the PPO family
def small_ppo(**overrides) -> OnPolicyConfig:
    base = {
        "num_envs": 2,
        "steps_per_collect": 128,
        "repeats": 2,
        "minibatch_size": 32,
        "eval_every": 256,
        "eval_episodes": 1,
        "checkpoint_every": 0,
        "actor_hidden": (16, 16),
        "critic_hidden": (16, 16),
        "weight_period": 2,
    }
    return OnPolicyConfig(**{**base, **overrides})


def ppo_params(agent) -> list[torch.Tensor]:
    return [p.detach().clone() for net in (agent.policy, agent.value) for p in net.parameters()]


def test_clip_grad_norm_per_agent_equals_torch_per_agent():
    g = torch.Generator().manual_seed(0)
    stacked = [torch.nn.Parameter(torch.zeros(3, 4, 5)), torch.nn.Parameter(torch.zeros(3, 4))]
    for p in stacked:
        p.grad = torch.randn(p.shape, generator=g) * torch.tensor([0.01, 1.0, 10.0]).view(
            -1, *([1] * (p.ndim - 1))
        )
    alone = [[torch.nn.Parameter(p[i].detach().clone()) for p in stacked] for i in range(3)]
    for i, params in enumerate(alone):
        for q, p in zip(params, stacked):
            q.grad = p.grad[i].clone()
        torch.nn.utils.clip_grad_norm_(params, 0.5)
    clip_grad_norm_per_agent(stacked, 0.5)
    for i, params in enumerate(alone):
        for q, p in zip(params, stacked):
            torch.testing.assert_close(p.grad[i], q.grad)


@pytest.mark.parametrize("algo", ["ppo", "hdppo"])
def test_each_ppo_seed_equals_the_same_seed_trained_alone(tmp_path, algo):
    cfg = small_ppo(adv_norm=True, ent_coef=0.01)
    batch = PPOSeedBatch.create(algo, "Hopper-v5", cfg, SEEDS, logdir=tmp_path / "batch")
    batch.learn(512, progress=False)
    cls = type(batch.agents[0])
    for agent, seed in zip(batch.agents, SEEDS):
        alone = cls("Hopper-v5", cfg, seed=seed).learn(512, progress=False)
        for p, q in zip(ppo_params(agent), ppo_params(alone)):
            torch.testing.assert_close(p, q, atol=2e-5, rtol=1e-4)
        assert agent.num_steps == alone.num_steps and agent.num_updates == alone.num_updates
        assert agent.num_episodes == alone.num_episodes
        np.testing.assert_allclose(
            [e["mean"] for e in agent.evaluations],
            [e["mean"] for e in alone.evaluations],
            rtol=1e-3,
        )
        np.testing.assert_allclose(agent.weights, alone.weights, rtol=1e-6)
        np.testing.assert_allclose(agent.ret_norm.var, alone.ret_norm.var, rtol=1e-4)
        assert (tmp_path / "batch" / f"seed-{seed}" / "checkpoint.pt").exists()


def test_a_resumed_ppo_batch_continues_each_seed(tmp_path):
    cfg = small_ppo(checkpoint_every=128)
    PPOSeedBatch.create("hdppo", "Hopper-v5", cfg, SEEDS[:2], logdir=tmp_path).learn(
        256, progress=False
    )
    batch = PPOSeedBatch.resume(seed_folders(tmp_path, SEEDS[:2]))
    assert [a.num_steps for a in batch.agents] == [256, 256]
    batch.learn(512, progress=False)
    for agent, seed in zip(batch.agents, SEEDS[:2]):
        alone = HDPPO("Hopper-v5", cfg, seed=seed, logdir=tmp_path / f"alone-{seed}")
        alone.learn(256, progress=False)
        alone = HDPPO.load(tmp_path / f"alone-{seed}" / "checkpoint.pt")
        alone.learn(512, progress=False)
        for p, q in zip(ppo_params(agent), ppo_params(alone)):
            torch.testing.assert_close(p, q, atol=2e-5, rtol=1e-4)


def test_a_ppo_batch_refuses_what_it_cannot_train():
    with pytest.raises(ConfigError, match="PPO family"):
        PPOSeedBatch.create("hdpg", "Hopper-v5", small_config(), [0, 1])
    with pytest.raises(ConfigError, match=r"\['gamma'\] differ"):
        PPOSeedBatch(
            [
                HDPPO("Hopper-v5", small_ppo(), seed=0),
                HDPPO("Hopper-v5", small_ppo(gamma=0.9), seed=1),
            ]
        )
