import copy
import functools

import numpy as np
import pytest
import torch
from helpers import one_per_step_env, pendulum_env, small_config

from rewdecomp.algos import DDPG, HDPG, MHDDPG, ConfigError, OffPolicyConfig
from rewdecomp.algos.ddpg import update
from rewdecomp.losses import multihead_critic_loss
from rewdecomp.returns import return_bounds, td_targets


def fixed_batch(obs_dim, act_dim, k, b=64, seed=0):
    g = torch.Generator().manual_seed(seed)
    return {
        "obs": torch.randn(b, obs_dim, generator=g),
        "actions": torch.rand(b, act_dim, generator=g) * 2 - 1,
        "rewards": torch.randn(b, k, generator=g),
        "next_obs": torch.randn(b, obs_dim, generator=g),
        "terminated": (torch.rand(b, generator=g) < 0.2).float(),
    }


def test_presets_set_heads_and_weights():
    for cls, heads, weights in [
        (DDPG, "sum", "static"),
        (MHDDPG, "components", "static"),
        (HDPG, "components", "dynamic"),
    ]:
        agent = cls("Hopper-v5", small_config())
        assert (agent.config.heads, agent.config.weights) == (heads, weights)
        assert agent.critic.num_heads == (1 if heads == "sum" else 3)


def test_k1_update_equals_plain_ddpg_written_out():
    torch.manual_seed(0)
    agent = DDPG("Hopper-v5", small_config(fused_adam=False))
    batch = fixed_batch(agent.obs_dim, agent.act_dim, 1)
    gamma, tau = 0.99, 0.005
    # Plain DDPG, written out with copies of the same networks and optimisers.
    actor, critic = copy.deepcopy(agent.actor), copy.deepcopy(agent.critic)
    actor_t, critic_t = copy.deepcopy(agent.actor_target), copy.deepcopy(agent.critic_target)
    actor_opt = torch.optim.Adam(actor.parameters(), lr=agent.config.actor_lr)
    critic_opt = torch.optim.Adam(critic.parameters(), lr=agent.config.critic_lr)
    with torch.no_grad():
        y = batch["rewards"] + gamma * (1 - batch["terminated"]).unsqueeze(1) * critic_t(
            batch["next_obs"], actor_t(batch["next_obs"])
        )
    critic_loss = torch.nn.functional.mse_loss(critic(batch["obs"], batch["actions"]), y)
    critic_opt.zero_grad()
    critic_loss.backward()
    critic_opt.step()
    actor_loss = -critic(batch["obs"], actor(batch["obs"])).mean()
    actor_opt.zero_grad()
    actor_loss.backward()
    actor_opt.step()
    with torch.no_grad():
        for net, target in ((actor, actor_t), (critic, critic_t)):
            for p, tp in zip(net.parameters(), target.parameters()):
                tp.copy_(tau * p + (1 - tau) * tp)

    metrics = update(
        agent.nets,
        batch,
        torch.ones(1),
        gamma,
        tau,
    )
    torch.testing.assert_close(metrics["critic_loss"], critic_loss.detach())
    torch.testing.assert_close(metrics["actor_loss"], actor_loss.detach())
    for ours, ref in [
        (agent.actor, actor),
        (agent.critic, critic),
        (agent.actor_target, actor_t),
        (agent.critic_target, critic_t),
    ]:
        for p, q in zip(ours.parameters(), ref.parameters()):
            torch.testing.assert_close(p, q, rtol=1e-6, atol=1e-7)


def test_k_head_losses_and_targets():
    agent = MHDDPG("Hopper-v5", small_config())
    batch = fixed_batch(agent.obs_dim, agent.act_dim, 3)
    with torch.no_grad():
        next_q = agent.critic_target(batch["next_obs"], agent.actor_target(batch["next_obs"]))
        y = td_targets(batch["rewards"], next_q, batch["terminated"], 0.99)
        q = agent.critic(batch["obs"], batch["actions"])
    loss, per_head = multihead_critic_loss(q, y)
    manual = [((q[:, k] - y[:, k]) ** 2).mean() for k in range(3)]
    torch.testing.assert_close(per_head, torch.stack(manual))
    torch.testing.assert_close(loss, sum(manual))
    # The per-head targets sum to the target of the summed reward with the summed Q'.
    y_sum = td_targets(
        batch["rewards"].sum(1, keepdim=True),
        next_q.sum(1, keepdim=True),
        batch["terminated"],
        0.99,
    )
    torch.testing.assert_close(y.sum(1, keepdim=True), y_sum)
    metrics = update(
        agent.nets,
        batch,
        torch.ones(3),
        0.99,
        0.005,
    )
    torch.testing.assert_close(metrics["critic_loss"], loss)


def test_return_bounds_and_clamped_targets():
    low, high = torch.tensor([-1.0, 0.5, float("nan")]), torch.tensor([0.0, 2.0, float("nan")])
    g_min, g_max = return_bounds(low, high, 0.9)
    torch.testing.assert_close(g_min, torch.tensor([-10.0, 0.5, -float("inf")]))
    torch.testing.assert_close(g_max, torch.tensor([0.0, 20.0, float("inf")]))

    agent = MHDDPG("Hopper-v5", small_config())
    batch = fixed_batch(agent.obs_dim, agent.act_dim, 3)
    with torch.no_grad():  # a target critic far above any return its rewards allow
        agent.critic_target.heads.bias.fill_(1e3)
        next_q = agent.critic_target(batch["next_obs"], agent.actor_target(batch["next_obs"]))
        y = td_targets(batch["rewards"], next_q, batch["terminated"], 0.99)
        q = agent.critic(batch["obs"], batch["actions"])
    bounds = (torch.tensor([-5.0, -1.0, -2.0]), torch.tensor([5.0, 0.0, 50.0]))
    clamped, _ = multihead_critic_loss(q, torch.maximum(torch.minimum(y, bounds[1]), bounds[0]))
    plain, _ = multihead_critic_loss(q, y)
    nets = copy.deepcopy(agent.nets)
    metrics = update(nets, batch, torch.ones(3), 0.99, 0.005, target_bounds=bounds)
    torch.testing.assert_close(metrics["critic_loss"], clamped)
    assert plain > 10 * clamped


def test_target_clip_takes_each_heads_declared_bounds():
    cfg = small_config(target_clip=True)
    hdpg = HDPG(pendulum_env, cfg)
    low, high = hdpg.head_reward_bounds()
    horizon = 1 / (1 - cfg.gamma)
    expected_low = np.minimum(low, low * horizon)
    expected_high = np.maximum(high, high * horizon)
    np.testing.assert_allclose(hdpg.target_bounds[0].numpy(), expected_low, rtol=1e-6)
    np.testing.assert_allclose(hdpg.target_bounds[1].numpy(), expected_high, rtol=1e-6)
    ddpg = DDPG(pendulum_env, cfg)  # one head: the bounds of the sum
    assert ddpg.target_bounds[1].shape == (1,)
    np.testing.assert_allclose(ddpg.head_reward_bounds()[1], [high.sum()])
    normalized = HDPG(pendulum_env, small_config(reward_scale="normalized"))
    np.testing.assert_array_equal(normalized.head_reward_bounds()[1], np.ones(len(low)))
    assert normalized.target_bounds is None  # target_clip off: the paper's targets


def test_actor_gradient_does_not_touch_the_critic():
    agent = HDPG("Hopper-v5", small_config(fused_adam=False))
    batch = fixed_batch(agent.obs_dim, agent.act_dim, 3)
    ref = copy.deepcopy(agent.critic)
    with torch.no_grad():
        next_q = agent.critic_target(batch["next_obs"], agent.actor_target(batch["next_obs"]))
        y = td_targets(batch["rewards"], next_q, batch["terminated"], 0.99)
    multihead_critic_loss(ref(batch["obs"], batch["actions"]), y)[0].backward()
    update(agent.nets, batch, torch.tensor([1.0, 2.0, 0.5]), 0.99, 0.005)
    # After the actor's step the critic's gradients are still exactly the critic loss's.
    for p, q in zip(agent.critic.parameters(), ref.parameters()):
        torch.testing.assert_close(p.grad, q.grad)


def test_hdpg_weights_move_and_sum_to_k():
    agent = HDPG(pendulum_env, small_config(weight_period=2))
    agent.learn(800, progress=False)
    m = agent.weights
    assert agent.weight_scheduler.num_updates >= 2
    np.testing.assert_allclose(m.sum(), 3.0, rtol=1e-5)
    assert not np.allclose(m, 1.0)


def test_same_seed_same_result():
    runs = [HDPG("Hopper-v5", small_config(), seed=3).learn(700, progress=False) for _ in range(2)]
    assert runs[0].evaluations == runs[1].evaluations
    for p, q in zip(runs[0].actor.parameters(), runs[1].actor.parameters()):
        assert torch.equal(p, q)
    other = HDPG("Hopper-v5", small_config(), seed=4).learn(700, progress=False)
    assert other.evaluations != runs[0].evaluations


def test_obs_norm_and_frame_stack_and_ou_noise():
    agent = HDPG("Hopper-v5", small_config(obs_norm=True, frame_stack=3, noise="ou"), seed=0).learn(
        400, progress=False
    )
    assert agent.obs_dim == 3 * 11
    assert agent.obs_norm.count > 300
    assert agent.predict(np.zeros(33)).shape == (3,)


def test_aida_preset():
    cfg = OffPolicyConfig.preset("aida")
    assert cfg.actor_hidden == (128, 256)
    assert (cfg.critic_state_hidden, cfg.critic_action_hidden, cfg.critic_shared_hidden) == (
        (128,),
        (128,),
        (256,),
    )
    assert (cfg.actor_lr, cfg.critic_lr, cfg.batch_size) == (1e-5, 1e-4, 64)
    assert (cfg.noise, cfg.frame_stack, cfg.weight_period) == ("ou", 3, 20)


def test_config_overrides_and_errors(tmp_path):
    cfg = OffPolicyConfig().with_overrides(
        ["batch_size=64", "actor_hidden=[64,64]", "obs_norm=true"]
    )
    assert (cfg.batch_size, cfg.actor_hidden, cfg.obs_norm) == (64, (64, 64), True)
    f = tmp_path / "c.json"
    f.write_text('{"critic_lr": 0.0003, "env_kwargs": {"ctrl_cost_weight": 0.01}}')
    cfg = cfg.with_file(f)
    assert cfg.critic_lr == 3e-4
    assert cfg.env_kwargs == {"ctrl_cost_weight": 0.01}
    with pytest.raises(ConfigError, match="unknown OffPolicyConfig keys"):
        cfg.with_overrides(["batchsize=3"])
    with pytest.raises(ConfigError, match="set by the algorithm"):
        cfg.with_overrides(["heads=sum"])
    with pytest.raises(ConfigError, match="one of"):
        cfg.with_overrides(["noise=pink"])
    with pytest.raises(ConfigError, match="integer"):
        cfg.replace(batch_size=2.5)
    assert OffPolicyConfig.from_dict(cfg.to_dict()) == cfg


def test_env_object_needs_eval_env_and_a_decomposition():
    import gymnasium as gym

    import rewdecomp

    with pytest.raises(ConfigError, match="eval_env"):
        HDPG(rewdecomp.make("Hopper-v5"), small_config())
    with pytest.raises(ConfigError, match="no reward decomposition"):
        HDPG(gym.make("Hopper-v5"), small_config(), eval_env=gym.make("Hopper-v5"))
    agent = HDPG(rewdecomp.make("Hopper-v5"), small_config(), eval_env=rewdecomp.make("Hopper-v5"))
    assert agent.env_id == "Hopper-v5"


@pytest.mark.heavy
def test_hdpg_learns_pendulum():
    """HDPG on Pendulum-v1 with its three cost terms: random play scores about -1,200 to
    -1,500; a learned swing-up scores above -400 (typically -150)."""
    cfg = small_config(
        actor_hidden=(64, 64),
        critic_shared_hidden=(64, 64),
        batch_size=64,
        buffer_size=20_000,
        start_steps=1_000,
        eval_every=2_000,
        eval_episodes=5,
        weight_period=4,
        checkpoint_every=0,
    )
    agent = HDPG(pendulum_env, cfg, seed=0).learn(10_000, progress=False)
    assert agent.evaluations[0]["mean"] < -800
    assert agent.best_return > -400, agent.evaluations


@pytest.mark.parametrize("as_termination", [False, True])
def test_only_terminations_stop_the_bootstrap_in_the_buffer(as_termination):
    """Episodes of 20 steps: a time limit is stored as an ordinary transition (bootstrapped),
    a termination with terminated = 1. Storing ``terminated or truncated`` would fail this."""
    cfg = small_config(start_steps=1_000, eval_episodes=0, checkpoint_every=0)
    env = functools.partial(one_per_step_env, as_termination)
    agent = DDPG(env, cfg, seed=0).learn(100, progress=False)
    assert agent.num_episodes == 5
    stored = agent.buffer.terminated[: len(agent.buffer)]
    ends = torch.zeros(100)
    ends[19::20] = 1.0
    torch.testing.assert_close(stored, ends if as_termination else torch.zeros(100))


@pytest.mark.slow
def test_q_approaches_one_over_one_minus_gamma_only_with_bootstrapped_truncation():
    gamma = 0.9
    cfg = small_config(
        gamma=gamma,
        tau=0.05,  # targets follow within ~1 / (tau (1 - gamma)) = 200 updates
        start_steps=200,
        critic_lr=1e-3,
        eval_episodes=0,
        checkpoint_every=0,
        buffer_size=5_000,
    )
    q = {}
    for as_termination in (False, True):
        env = functools.partial(one_per_step_env, as_termination)
        agent = MHDDPG(env, cfg, seed=0).learn(2_500, progress=False)
        with torch.no_grad():
            obs = torch.zeros(1, 1)
            q[as_termination] = agent.critic(obs, agent.actor(obs))[0].numpy()
    # Each component pays 0.5 per step forever: Q_k = 0.5 / (1 - gamma) = 5.
    np.testing.assert_allclose(q[False], [5.0, 5.0], rtol=0.1)
    assert np.all(q[True] < 4.0)  # the finite-horizon average instead
