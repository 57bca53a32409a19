"""HD-TD3 and HD-SAC: with K = 1 one update is textbook TD3 / SAC, the K-head losses are sums of
scalar losses, the twin choice picks what it says, and both learn Pendulum."""

import copy
import math

import pytest
import torch
from helpers import SMALL_OFF_POLICY, pendulum_env
from torch.distributions import Normal, TanhTransform, TransformedDistribution

from rewdecomp.algos import HDSAC, HDTD3, MHSAC, MHTD3, SAC, TD3, SACConfig, TD3Config
from rewdecomp.algos import sac as sac_module
from rewdecomp.algos import td3 as td3_module
from rewdecomp.losses import clipped_twin
from rewdecomp.networks import squashed_log_prob
from rewdecomp.returns import soft_next_values, td_targets

SMALL = {**SMALL_OFF_POLICY, "fused_adam": False}


def fixed_batch(obs_dim, act_dim, k, b=64, seed=0):
    g = torch.Generator().manual_seed(seed)
    return {
        "obs": torch.randn(b, obs_dim, generator=g),
        "actions": torch.rand(b, act_dim, generator=g) * 2 - 1,
        "rewards": torch.randn(b, k, generator=g),
        "next_obs": torch.randn(b, obs_dim, generator=g),
        "terminated": (torch.rand(b, generator=g) < 0.2).float(),
    }


def assert_same_params(a: torch.nn.Module, b: torch.nn.Module) -> None:
    for p, q in zip(a.parameters(), b.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=1e-6, atol=1e-7)


def soft_update_(target: torch.nn.Module, source: torch.nn.Module, tau: float) -> None:
    with torch.no_grad():
        for tp, p in zip(target.parameters(), source.parameters()):
            tp.copy_(tau * p + (1 - tau) * tp)


# ------------------------------------------------------------------ the twin choice
def test_clipped_twin_picks_what_it_says():
    q = torch.tensor(
        [
            [[1.0, 5.0], [0.0, 0.0], [2.0, 2.0]],  # twin 1
            [[2.0, 1.0], [1.0, -3.0], [2.0, 2.0]],  # twin 2
        ]
    )  # (2, B=3, K=2)
    m = torch.tensor([1.0, 1.0])
    # weighted: sample 0 -> twin 2 (3 < 6), sample 1 -> twin 2 (-2 < 0), sample 2 tie -> twin 1
    torch.testing.assert_close(
        clipped_twin(q, m, "weighted"), torch.tensor([[2.0, 1.0], [1.0, -3.0], [2.0, 2.0]])
    )
    # The weights decide: with m = (1, 0) sample 0 keeps twin 1 (1 < 2).
    torch.testing.assert_close(clipped_twin(q, torch.tensor([1.0, 0.0]), "weighted")[0], q[0, 0])
    torch.testing.assert_close(
        clipped_twin(q, m, "per_head"), torch.tensor([[1.0, 1.0], [0.0, -3.0], [2.0, 2.0]])
    )
    one = torch.randn(2, 50, 1)
    for choice in ("weighted", "per_head"):
        torch.testing.assert_close(
            clipped_twin(one, torch.ones(1), choice), torch.min(one[0], one[1])
        )


def test_the_spread_entropy_bonus_gives_sac_soft_value_of_the_mixed_reward():
    g = torch.Generator().manual_seed(0)
    next_q, logp = torch.randn(16, 3, generator=g), torch.randn(16, generator=g)
    alpha, m = torch.tensor(0.3), torch.tensor([0.5, 1.7, 0.8])
    v = soft_next_values(next_q, logp, alpha, m)
    torch.testing.assert_close(v @ m, next_q @ m - alpha * logp)
    v1 = soft_next_values(next_q[:, :1], logp, alpha, torch.ones(1))
    torch.testing.assert_close(v1[:, 0], next_q[:, 0] - alpha * logp)


def test_squashed_log_prob_is_the_tanh_gaussian_density():
    g = torch.Generator().manual_seed(1)
    mu, log_std = torch.randn(64, 3, generator=g), torch.randn(64, 3, generator=g) * 0.5
    u = mu + log_std.exp() * torch.randn(64, 3, generator=g)
    ref = TransformedDistribution(Normal(mu, log_std.exp()), TanhTransform())
    torch.testing.assert_close(
        squashed_log_prob(u, mu, log_std), ref.log_prob(torch.tanh(u)).sum(-1), rtol=1e-4, atol=1e-4
    )


# ------------------------------------------------------------------ TD3
@pytest.mark.parametrize("update_actor", [True, False])
def test_k1_td3_update_equals_textbook_td3(update_actor):
    torch.manual_seed(0)
    agent = TD3("Hopper-v5", TD3Config(**SMALL))
    cfg = agent.config
    batch = fixed_batch(agent.obs_dim, agent.act_dim, 1)
    actor, actor_t = copy.deepcopy(agent.actor), copy.deepcopy(agent.actor_target)
    q1, q2 = copy.deepcopy(agent.critic.q1), copy.deepcopy(agent.critic.q2)
    q1_t, q2_t = copy.deepcopy(agent.critic_target.q1), copy.deepcopy(agent.critic_target.q2)
    actor_opt = torch.optim.Adam(actor.parameters(), lr=cfg.actor_lr)
    critic_opt = torch.optim.Adam([*q1.parameters(), *q2.parameters()], lr=cfg.critic_lr)
    gen = torch.Generator().manual_seed(7)
    with torch.no_grad():
        a_t = actor_t(batch["next_obs"])
        noise = (torch.randn(a_t.shape, generator=gen) * cfg.policy_noise).clamp(
            -cfg.noise_clip, cfg.noise_clip
        )
        a_next = (a_t + noise).clamp(-1, 1)
        target_q = torch.min(q1_t(batch["next_obs"], a_next), q2_t(batch["next_obs"], a_next))
        y = batch["rewards"] + cfg.gamma * (1 - batch["terminated"]).unsqueeze(1) * target_q
    mse = torch.nn.functional.mse_loss
    critic_loss = mse(q1(batch["obs"], batch["actions"]), y) + mse(
        q2(batch["obs"], batch["actions"]), y
    )
    critic_opt.zero_grad()
    critic_loss.backward()
    critic_opt.step()
    if update_actor:
        actor_loss = -q1(batch["obs"], actor(batch["obs"])).mean()
        actor_opt.zero_grad()
        actor_loss.backward()
        actor_opt.step()
        for target, net in ((actor_t, actor), (q1_t, q1), (q2_t, q2)):
            soft_update_(target, net, cfg.tau)

    metrics = td3_module.update(
        agent.nets,
        batch,
        torch.ones(1),
        cfg,
        update_actor,
        torch.Generator().manual_seed(7),
    )
    torch.testing.assert_close(metrics["critic_loss"], critic_loss.detach())
    if update_actor:
        torch.testing.assert_close(metrics["actor_loss"], actor_loss.detach())
    else:
        assert "actor_loss" not in metrics
    for ours, ref in [
        (agent.actor, actor),
        (agent.actor_target, actor_t),
        (agent.critic.q1, q1),
        (agent.critic.q2, q2),
        (agent.critic_target.q1, q1_t),
        (agent.critic_target.q2, q2_t),
    ]:
        assert_same_params(ours, ref)


def test_td3_delays_the_actor_and_the_targets():
    agent = TD3(pendulum_env, TD3Config(**SMALL, policy_delay=3))
    agent.learn(240, progress=False)  # start_steps 200: updates 1..40
    assert agent.num_updates == 41
    actor = copy.deepcopy(agent.actor.state_dict())
    target = copy.deepcopy(agent.critic_target.state_dict())
    agent.learn(241, progress=False)  # update 42: a multiple of 3, the actor moves
    assert any(not torch.equal(actor[k], v) for k, v in agent.actor.state_dict().items())
    actor = copy.deepcopy(agent.actor.state_dict())
    target = copy.deepcopy(agent.critic_target.state_dict())
    agent.learn(242, progress=False)  # update 43: critics only
    assert all(torch.equal(actor[k], v) for k, v in agent.actor.state_dict().items())
    assert all(torch.equal(target[k], v) for k, v in agent.critic_target.state_dict().items())


@pytest.mark.parametrize("choice", ["weighted", "per_head"])
def test_k_head_td3_critic_loss_is_the_sum_of_k_scalar_losses(choice):
    agent = MHTD3("Hopper-v5", TD3Config(**SMALL, twin_target=choice))
    cfg = agent.config
    batch = fixed_batch(agent.obs_dim, agent.act_dim, 3)
    m = torch.tensor([1.0, 2.0, 0.5])
    with torch.no_grad():
        a_next = td3_module.smoothed_target_actions(
            agent.actor_target,
            batch["next_obs"],
            cfg.policy_noise,
            cfg.noise_clip,
            torch.Generator().manual_seed(3),
        )
        next_q = clipped_twin(agent.critic_target(batch["next_obs"], a_next), m, choice)
        y = td_targets(batch["rewards"], next_q, batch["terminated"], cfg.gamma)
        q = agent.critic(batch["obs"], batch["actions"])
    scalar = [((q[j, :, k] - y[:, k]) ** 2).mean() for j in range(2) for k in range(3)]
    metrics = td3_module.update(agent.nets, batch, m, cfg, False, torch.Generator().manual_seed(3))
    torch.testing.assert_close(metrics["critic_loss"], sum(scalar))
    assert metrics["critic_loss_per_head"].shape == (3,)


# ------------------------------------------------------------------ SAC
def test_k1_sac_update_equals_textbook_sac():
    torch.manual_seed(0)
    agent = SAC("Hopper-v5", SACConfig(**SMALL))
    cfg = agent.config
    batch = fixed_batch(agent.obs_dim, agent.act_dim, 1)
    actor = copy.deepcopy(agent.actor)
    q1, q2 = copy.deepcopy(agent.critic.q1), copy.deepcopy(agent.critic.q2)
    q1_t, q2_t = copy.deepcopy(agent.critic_target.q1), copy.deepcopy(agent.critic_target.q2)
    log_alpha = torch.tensor(math.log(cfg.alpha), requires_grad=True)
    actor_opt = torch.optim.Adam(actor.parameters(), lr=cfg.actor_lr)
    critic_opt = torch.optim.Adam([*q1.parameters(), *q2.parameters()], lr=cfg.critic_lr)
    alpha_opt = torch.optim.Adam([log_alpha], lr=cfg.alpha_lr)
    target_entropy = -agent.act_dim
    gen = torch.Generator().manual_seed(11)

    def sample(obs):
        out = actor.net(obs)
        mu, log_std = out[:, : agent.act_dim], out[:, agent.act_dim :].clamp(-20, 2)
        dist = TransformedDistribution(Normal(mu, log_std.exp()), TanhTransform())
        u = mu + log_std.exp() * torch.randn(mu.shape, generator=gen)
        a = torch.tanh(u)
        return a, dist.log_prob(a).sum(-1)

    alpha = log_alpha.detach().exp()
    with torch.no_grad():
        a_next, logp_next = sample(batch["next_obs"])
        target_q = torch.min(q1_t(batch["next_obs"], a_next), q2_t(batch["next_obs"], a_next))
        v = target_q - alpha * logp_next.unsqueeze(1)
        y = batch["rewards"] + cfg.gamma * (1 - batch["terminated"]).unsqueeze(1) * v
    mse = torch.nn.functional.mse_loss
    critic_loss = mse(q1(batch["obs"], batch["actions"]), y) + mse(
        q2(batch["obs"], batch["actions"]), y
    )
    critic_opt.zero_grad()
    critic_loss.backward()
    critic_opt.step()
    a, logp = sample(batch["obs"])
    q_pi = torch.min(q1(batch["obs"], a), q2(batch["obs"], a))
    actor_loss = (alpha * logp - q_pi.squeeze(1)).mean()
    actor_opt.zero_grad()
    actor_loss.backward()
    actor_opt.step()
    alpha_loss = -(log_alpha * (logp.detach() + target_entropy)).mean()
    alpha_opt.zero_grad()
    alpha_loss.backward()
    alpha_opt.step()
    soft_update_(q1_t, q1, cfg.tau)
    soft_update_(q2_t, q2, cfg.tau)

    metrics = sac_module.update(
        agent.nets,
        batch,
        torch.ones(1),
        cfg.gamma,
        cfg.tau,
        cfg.twin_target,
        agent.target_entropy,
        torch.Generator().manual_seed(11),
    )
    tol = {"rtol": 1e-5, "atol": 1e-5}
    torch.testing.assert_close(metrics["critic_loss"], critic_loss.detach(), **tol)
    torch.testing.assert_close(metrics["actor_loss"], actor_loss.detach(), **tol)
    torch.testing.assert_close(metrics["alpha_loss"], alpha_loss.detach(), **tol)
    torch.testing.assert_close(agent.log_alpha.detach(), log_alpha.detach(), **tol)
    for ours, ref in [
        (agent.actor, actor),
        (agent.critic.q1, q1),
        (agent.critic.q2, q2),
        (agent.critic_target.q1, q1_t),
        (agent.critic_target.q2, q2_t),
    ]:
        for p, q in zip(ours.parameters(), ref.parameters(), strict=True):
            torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)


def test_k_head_sac_critic_loss_is_the_sum_of_k_scalar_losses():
    agent = MHSAC("Hopper-v5", SACConfig(**SMALL))
    cfg = agent.config
    batch = fixed_batch(agent.obs_dim, agent.act_dim, 3)
    m = torch.tensor([1.0, 2.0, 0.5])
    with torch.no_grad():
        alpha = agent.log_alpha.exp()
        a_next, logp = agent.actor.sample(batch["next_obs"], torch.Generator().manual_seed(5))
        next_q = clipped_twin(agent.critic_target(batch["next_obs"], a_next), m, "weighted")
        y = td_targets(
            batch["rewards"],
            soft_next_values(next_q, logp, alpha, m),
            batch["terminated"],
            cfg.gamma,
        )
        q = agent.critic(batch["obs"], batch["actions"])
    scalar = [((q[j, :, k] - y[:, k]) ** 2).mean() for j in range(2) for k in range(3)]
    metrics = sac_module.update(
        agent.nets,
        batch,
        m,
        cfg.gamma,
        cfg.tau,
        "weighted",
        agent.target_entropy,
        torch.Generator().manual_seed(5),
    )
    torch.testing.assert_close(metrics["critic_loss"], sum(scalar))


def test_fixed_alpha_stays_fixed():
    agent = SAC(pendulum_env, SACConfig(**SMALL, auto_alpha=False, alpha=0.05))
    agent.learn(260, progress=False)
    assert agent.alpha == pytest.approx(0.05)
    assert "alpha_opt" not in agent._saved_modules()


# ------------------------------------------------------------------ checkpoints and resume
# Exact SIGKILL-resume: tests/test_checkpoints.py::test_sigkill_and_resume_equals_uninterrupted


@pytest.mark.parametrize("cls", [TD3, SAC])
def test_loading_another_learners_checkpoint_is_refused(cls, tmp_path):
    agent = cls(pendulum_env, cls.Config(**SMALL), logdir=tmp_path).learn(300, progress=False)
    other = HDSAC if cls is TD3 else HDTD3
    with pytest.raises(Exception, match=r"algorithm|another"):
        other.load(tmp_path / "checkpoint.pt", env=pendulum_env)
    assert agent.num_steps == 300


# ------------------------------------------------------------------ learning
@pytest.mark.heavy
@pytest.mark.parametrize("cls", [SAC, HDSAC])
def test_sac_learns_pendulum(cls):
    cfg = SACConfig(
        actor_hidden=(64, 64),
        critic_shared_hidden=(64, 64),
        batch_size=128,
        start_steps=1_000,
        eval_every=5_000,
        eval_episodes=5,
        checkpoint_every=0,
        log_every=1_000,
        weight_period=5,
        actor_lr=1e-3,
        critic_lr=1e-3,
    )
    agent = cls(pendulum_env, cfg, seed=0, threads=1).learn(5_000, progress=False)
    final = agent.evaluations[-1]["mean"]
    # A random policy scores about -1,200 on Pendulum; a swung-up pendulum about -150 to -400.
    assert final > -500, final
