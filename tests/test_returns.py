import pytest
import torch

from rewdecomp import gae, td_targets

GAMMA, LAM = 0.99, 0.95


def random_rollout(T=64, B=4, K=3, seed=0):
    g = torch.Generator().manual_seed(seed)
    r = torch.randn(T, B, K, generator=g, dtype=torch.float64)
    v = torch.randn(T, B, K, generator=g, dtype=torch.float64)
    nv = torch.randn(T, B, K, generator=g, dtype=torch.float64)
    term = torch.rand(T, B, generator=g) < 0.05
    trunc = (torch.rand(T, B, generator=g) < 0.05) & ~term
    return r, v, nv, term, trunc


def scalar_gae_reference(r, v, nv, term, trunc, gamma, lam):
    """A plain scalar GAE written out, for one env: r, v, nv of shape (T,)."""
    T = r.shape[0]
    adv = [0.0] * T
    last = 0.0
    for t in reversed(range(T)):
        nonterminal = 0.0 if term[t] else 1.0
        cut = 0.0 if (term[t] or trunc[t]) else 1.0
        delta = r[t] + gamma * nonterminal * nv[t] - v[t]
        last = delta + gamma * lam * cut * last
        adv[t] = last
    return torch.tensor(adv, dtype=torch.float64)


def test_k_component_gae_equals_k_scalar_gaes():
    r, v, nv, term, trunc = random_rollout()
    adv, ret = gae(r, v, nv, term, trunc, GAMMA, LAM)
    for b in range(r.shape[1]):
        for k in range(r.shape[2]):
            ref = scalar_gae_reference(
                r[:, b, k], v[:, b, k], nv[:, b, k], term[:, b], trunc[:, b], GAMMA, LAM
            )
            torch.testing.assert_close(adv[:, b, k], ref)
    torch.testing.assert_close(ret, adv + v)


def test_sum_over_components_is_the_scalar_gae_of_summed_reward_and_value():
    r, v, nv, term, trunc = random_rollout(seed=1)
    adv, _ = gae(r, v, nv, term, trunc, GAMMA, LAM)
    adv_sum, _ = gae(
        r.sum(-1, keepdim=True),
        v.sum(-1, keepdim=True),
        nv.sum(-1, keepdim=True),
        term,
        trunc,
        GAMMA,
        LAM,
    )
    torch.testing.assert_close(adv.sum(-1, keepdim=True), adv_sum)


def test_closed_form_constant_value_lambda_one():
    # Reward 1 per step, V = c everywhere, no episode end:
    # A_t = (1 - g^(T-t)) / (1 - g) + g^(T-t) c - c.
    T, c, g = 10, 2.5, 0.9
    r = torch.ones(T, 1, dtype=torch.float64)
    v = torch.full((T, 1), c, dtype=torch.float64)
    no = torch.zeros(T, dtype=torch.bool)
    adv, _ = gae(r, v, v.clone(), no, no, g, 1.0)
    n = torch.arange(T, 0, -1, dtype=torch.float64)
    expected = (1 - g**n) / (1 - g) + g**n * c - c
    torch.testing.assert_close(adv[:, 0], expected)


def test_lambda_zero_is_the_one_step_td_error():
    r, v, nv, term, trunc = random_rollout(seed=2)
    adv, _ = gae(r, v, nv, term, trunc, GAMMA, 0.0)
    expected = r + GAMMA * (~term).double().unsqueeze(-1) * nv - v
    torch.testing.assert_close(adv, expected)


def test_termination_versus_truncation():
    # Three steps, the episode ends after step 1; step 2 belongs to the next episode.
    r = torch.tensor([[1.0], [1.0], [1.0]], dtype=torch.float64)
    v = torch.tensor([[0.5], [0.5], [0.5]], dtype=torch.float64)
    nv = torch.tensor([[0.5], [4.0], [0.5]], dtype=torch.float64)  # 4.0: value of the final obs
    end = torch.tensor([False, True, False])
    no = torch.zeros(3, dtype=torch.bool)
    adv_term, _ = gae(r, v, nv, end, no, 1.0, 1.0)
    adv_trunc, _ = gae(r, v, nv, no, end, 1.0, 1.0)
    # Terminated: no bootstrap, recursion cut.
    assert adv_term[1, 0].item() == pytest.approx(1.0 - 0.5)
    # Truncated: bootstrap from the final observation's value, recursion still cut.
    assert adv_trunc[1, 0].item() == pytest.approx(1.0 + 4.0 - 0.5)
    assert adv_term[2, 0].item() == adv_trunc[2, 0].item() == pytest.approx(1.0 + 0.5 - 0.5)
    assert adv_term[0, 0].item() == pytest.approx(1.0 + 0.5 - 0.5 + 0.5)
    assert adv_trunc[0, 0].item() == pytest.approx(1.0 + 0.5 - 0.5 + 4.5)


def test_gae_shape_errors():
    r, v, nv, term, trunc = random_rollout()
    with pytest.raises(ValueError, match="same shape"):
        gae(r, v[:, :, :2], nv, term, trunc, GAMMA, LAM)
    with pytest.raises(ValueError, match=r"\(T, \*B\)"):
        gae(r, v, nv, term[:, :2], trunc, GAMMA, LAM)


def test_td_targets_per_head_and_summed():
    g = torch.Generator().manual_seed(3)
    r = torch.randn(32, 3, generator=g, dtype=torch.float64)
    next_q = torch.randn(32, 3, generator=g, dtype=torch.float64)
    term = torch.rand(32, generator=g) < 0.3
    y = td_targets(r, next_q, term, GAMMA)
    expected = r + GAMMA * (~term).double().unsqueeze(1) * next_q
    torch.testing.assert_close(y, expected)
    y_sum = td_targets(r.sum(1, keepdim=True), next_q.sum(1, keepdim=True), term, GAMMA)
    torch.testing.assert_close(y.sum(1, keepdim=True), y_sum)
    torch.testing.assert_close(y[term], r[term])  # terminal: no bootstrap
    with pytest.raises(ValueError, match="differ"):
        td_targets(r, next_q[:, :2], term, GAMMA)
