"""The hand-written DDPG-family update equals the autograd one to the last bit."""

from __future__ import annotations

import copy

import pytest
import torch
from helpers import pendulum_env, small_config
from torch import nn

from rewdecomp.algos import DDPG, HDPG
from rewdecomp.algos.ddpg import Actor, ActorCritic, DDPGAgent, update
from rewdecomp.algos.lean import LeanNets, dense_layers, lean_update
from rewdecomp.networks import MultiHeadCritic
from rewdecomp.training.config import ConfigError

OBS, ACT = 7, 3


def networks(sizes: tuple, heads: int, fused: bool, seed: int = 0) -> ActorCritic:
    torch.manual_seed(seed)
    actor = Actor(OBS, ACT, (24, 16))
    critic = MultiHeadCritic(OBS, ACT, heads, *sizes)
    extra = {"fused": True} if fused else {}
    return ActorCritic(
        actor,
        critic,
        copy.deepcopy(actor).requires_grad_(False),
        copy.deepcopy(critic).requires_grad_(False),
        torch.optim.Adam(actor.parameters(), lr=1e-3, **extra),
        torch.optim.Adam(critic.parameters(), lr=3e-3, **extra),
    )


def copied(nets: ActorCritic) -> ActorCritic:
    c = copy.deepcopy(nets)
    return ActorCritic(
        c.actor, c.critic, c.actor_target, c.critic_target, c.actor_opt, c.critic_opt
    )


def batch(size: int, heads: int, g: torch.Generator) -> dict[str, torch.Tensor]:
    return {
        "obs": torch.randn(size, OBS, generator=g),
        "next_obs": torch.randn(size, OBS, generator=g),
        "actions": torch.rand(size, ACT, generator=g) * 2 - 1,
        "rewards": torch.randn(size, heads, generator=g),
        "terminated": (torch.rand(size, generator=g) < 0.2).float(),
    }


def all_tensors(nets: ActorCritic) -> list[torch.Tensor]:
    return (
        nets.actor_params
        + nets.critic_params
        + nets.actor_target_params
        + nets.critic_target_params
        + [
            t
            for opt in (nets.actor_opt, nets.critic_opt)
            for s in opt.state.values()
            for t in s.values()
        ]
    )


@pytest.mark.parametrize(
    "sizes",
    [((16,), (8,), (32,)), ((), (), (32, 32)), ((16,), (), (20,)), ((), (8,), ())],
    ids=["aida", "tianshou", "state-branch", "action-branch"],
)
@pytest.mark.parametrize("fused", [True, False], ids=["fused", "unfused"])
@pytest.mark.parametrize("heads", [1, 3])
def test_lean_update_equals_autograd_update_bit_for_bit(sizes, fused, heads):
    ref = networks(sizes, heads, fused)
    other = copied(ref)
    lean = LeanNets.of(other)
    weights = torch.linspace(0.5, 2.0, heads)
    bounds = (-torch.arange(1.0, heads + 1), torch.arange(1.0, heads + 1) / 2)
    g = torch.Generator().manual_seed(1)
    for i in range(12):
        b = batch(64 if i % 2 else 10, heads, g)
        clip = bounds if i % 3 else None
        expected = update(ref, b, weights, 0.99, 0.01, target_bounds=clip)
        got = lean_update(lean, b, weights, 0.99, 0.01, clip)
        assert expected.keys() == got.keys()
        for key in expected:
            assert torch.equal(expected[key], got[key]), key
    for p, q in zip(all_tensors(ref), all_tensors(other), strict=True):
        assert torch.equal(p, q)


def test_agents_learn_the_same_parameters_with_either_update():
    """A whole HDPG run (env steps, replay, weights) through lean_update and through the
    autograd update gives identical networks."""

    class LeanHDPG(HDPG):
        update_path = "lean"

    class AutogradHDPG(HDPG):
        update_path = "autograd"

    cfg = small_config(start_steps=200, batch_size=32)
    runs = [
        cls(pendulum_env, cfg, seed=2).learn(600, progress=False)
        for cls in (LeanHDPG, AutogradHDPG)
    ]
    lean, ref = runs
    assert lean.num_updates == ref.num_updates > 0
    for name in ("actor", "critic", "actor_target", "critic_target"):
        for p, q in zip(getattr(lean, name).parameters(), getattr(ref, name).parameters()):
            assert torch.equal(p, q), name


def test_only_the_behaviour_cloning_loss_takes_the_autograd_update(monkeypatch):
    calls: list[str] = []
    monkeypatch.setattr("rewdecomp.algos.ddpg.update", lambda *a, **k: calls.append("autograd"))
    agent = DDPG(pendulum_env, small_config(start_steps=40, batch_size=16))
    agent.learn(60, progress=False)
    assert calls == []
    assert isinstance(agent, DDPGAgent) and agent.num_updates > 0


def test_unsupported_layers_are_named():
    with pytest.raises(TypeError, match="Tanh"):
        dense_layers(nn.Sequential(nn.Linear(2, 3), nn.Tanh()))
    with pytest.raises(TypeError, match="bias"):
        dense_layers(nn.Linear(2, 3, bias=False))


def test_an_unknown_update_path_is_refused():
    class Odd(HDPG):
        update_path = "fused"

    with pytest.raises(ConfigError, match=r"update_path is one of native, lean, autograd.*'fused'"):
        Odd(pendulum_env, small_config())
