import numpy as np
import pytest
import torch
from helpers import pendulum_env, small_config

from rewdecomp.algos import HDPG
from rewdecomp.algos.demos import (
    behaviour_clone,
    collect_demonstrations,
    keep_demonstrations,
    pretrain_critic,
)
from rewdecomp.losses import bc_regularised_actor_loss
from rewdecomp.training.config import ConfigError


def test_demonstrations_fill_the_buffer_and_cloning_copies_the_controller():
    agent = HDPG(pendulum_env, small_config(), seed=0)
    resets = []

    def controller(env):  # a fixed torque of +1 N m (half the range)
        return np.array([1.0])

    demos = collect_demonstrations(agent, controller, 450, reset=resets.append, seed=3)
    assert len(agent.buffer) == 450 and agent.num_steps == 0
    assert demos["episodes"] == 2 and len(resets) == 3  # Pendulum truncates at 200 steps
    np.testing.assert_allclose(agent.buffer.actions[:450].numpy(), 0.5)
    assert agent.buffer.rewards[:450].shape == (450, 3)

    history = behaviour_clone(agent, demos["obs"], demos["actions"], epochs=30, lr=3e-3)
    assert history[-1] < 0.1 * history[0]
    out = agent.predict(demos["obs"][:50])
    np.testing.assert_allclose(out, 1.0, atol=0.15)
    for p, q in zip(agent.actor.parameters(), agent.actor_target.parameters()):
        torch.testing.assert_close(p, q)

    actor_before = [p.clone() for p in agent.actor.parameters()]
    critic_before = [p.clone() for p in agent.critic.parameters()]
    loss = pretrain_critic(agent, 50)
    assert np.isfinite(loss)
    assert all(torch.equal(a, b) for a, b in zip(actor_before, agent.actor.parameters()))
    assert any(not torch.equal(a, b) for a, b in zip(critic_before, agent.critic.parameters()))
    agent.learn(300, progress=False)  # training goes on from there
    assert agent.num_steps == 300


def test_bc_regularised_actor_loss_formula():
    q = torch.tensor([[1.0, -3.0], [2.0, 0.0]])
    w = torch.tensor([0.5, 1.5])
    mixed = q @ w  # [-4, 1]
    pred, demo = torch.tensor([[0.2, 0.1]]), torch.tensor([[0.0, 0.3]])
    expected = -mixed.mean() / mixed.abs().mean() + 2.0 * (0.04 + 0.04)
    got = bc_regularised_actor_loss(q, w, pred, demo, 2.0)
    torch.testing.assert_close(got, expected)


def test_bc_weight_keeps_the_actor_near_the_demonstrations_and_is_saved(tmp_path):
    cfg = small_config(bc_weight=5.0, start_steps=0, checkpoint_every=0)
    agent = HDPG(pendulum_env, cfg, seed=1)
    with pytest.raises(ConfigError, match="needs demonstrations"):
        agent.learn(100, progress=False)

    agent = HDPG(pendulum_env, cfg, seed=1)
    demos = collect_demonstrations(agent, lambda env: np.array([-1.0]), 300)
    keep_demonstrations(agent, demos["obs"], demos["actions"])
    behaviour_clone(agent, demos["obs"], demos["actions"], epochs=20, lr=3e-3)
    agent.learn(600, progress=False)
    np.testing.assert_allclose(agent.predict(demos["obs"][:50]), -1.0, atol=0.3)
    path = agent.save(tmp_path / "ckpt.pt")
    again = HDPG.load(path, env=pendulum_env)
    torch.testing.assert_close(again.demos["actions"], agent.demos["actions"])
    small = agent.save(tmp_path / "small.pt", include_buffer=False)
    assert HDPG.load(small, env=pendulum_env).demos is None
