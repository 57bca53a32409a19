"""The written-out PPO step equals autograd's (rewdecomp.algos.on_policy.ppo_update)."""

from __future__ import annotations

import copy

import pytest
import torch

from rewdecomp.algos.on_policy import GaussianPolicy, OnPolicyConfig, orthogonal_init, ppo_update
from rewdecomp.algos.ppo_lean import LeanPPOStep
from rewdecomp.networks import MultiHeadValue


def nets(k: int, seed: int = 0):
    torch.manual_seed(seed)
    policy = GaussianPolicy(11, 3, (64, 64), -0.5)
    value = MultiHeadValue(11, k, hidden=(64, 64), activation=torch.nn.Tanh)
    orthogonal_init(policy.mu, last_gain=0.01)
    orthogonal_init(value)
    return policy, value


def batch(k: int, n: int = 64, seed: int = 1) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    obs = torch.randn(n, 11, generator=g)
    return {
        "obs": obs,
        "actions": torch.randn(n, 3, generator=g),
        # old log-probs spread so that many ratios fall outside [1 - eps, 1 + eps]
        "log_prob": torch.randn(n, generator=g) * 0.3 - 3.0,
        "advantage": torch.randn(n, generator=g),
        "returns": torch.randn(n, k, generator=g),
    }


@pytest.mark.parametrize("k", [1, 3])
@pytest.mark.parametrize(("adv_norm", "ent_coef"), [(False, 0.0), (True, 0.01)])
def test_lean_steps_equal_autograd_steps(k, adv_norm, ent_coef):
    cfg = OnPolicyConfig(adv_norm=adv_norm, ent_coef=ent_coef)
    p1, v1 = nets(k)
    p2, v2 = copy.deepcopy(p1), copy.deepcopy(v1)
    o1 = cfg.adam([*p1.parameters(), *v1.parameters()], cfg.lr)
    o2 = cfg.adam([*p2.parameters(), *v2.parameters()], cfg.lr)
    lean = LeanPPOStep(p2, v2, o2, cfg)
    for step in range(20):
        b = batch(k, seed=step)
        ref = ppo_update(p1, v1, o1, b, cfg)
        got = lean(b)
        for r, g in zip(ref, got, strict=True):
            torch.testing.assert_close(g, r, rtol=1e-5, atol=1e-6)
        for a, c in zip(o1.param_groups[0]["params"], o2.param_groups[0]["params"], strict=True):
            torch.testing.assert_close(c.grad, a.grad, rtol=1e-4, atol=1e-7)
            torch.testing.assert_close(c, a, rtol=1e-5, atol=1e-6)


def test_the_clip_and_the_ties_of_the_surrogate_follow_autograd():
    """Ratios exactly 1 (old log-probs of the current policy: surr1 == surr2) and at the clip
    bounds, where torch's min and clamp have their own gradient rules."""
    cfg = OnPolicyConfig()
    p1, v1 = nets(2)
    p2, v2 = copy.deepcopy(p1), copy.deepcopy(v1)
    o1 = torch.optim.SGD([*p1.parameters(), *v1.parameters()], lr=0.1)
    o2 = torch.optim.SGD([*p2.parameters(), *v2.parameters()], lr=0.1)
    b = batch(2)
    with torch.no_grad():
        b["log_prob"] = p1.log_prob_of(p1(b["obs"]), b["actions"])
    ppo_update(p1, v1, o1, b, cfg)
    LeanPPOStep(p2, v2, o2, cfg)(b)
    for a, c in zip(o1.param_groups[0]["params"], o2.param_groups[0]["params"], strict=True):
        torch.testing.assert_close(c.grad, a.grad, rtol=1e-4, atol=1e-7)


def test_other_networks_take_the_autograd_step():
    policy, value = nets(1)
    value.trunk = torch.nn.Sequential(torch.nn.Linear(11, 8), torch.nn.ReLU())
    assert not LeanPPOStep.supported(policy, value)
    with pytest.raises(ValueError, match="tanh MLPs"):
        LeanPPOStep(policy, value, torch.optim.Adam(policy.parameters()), OnPolicyConfig())
