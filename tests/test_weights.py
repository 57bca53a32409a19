import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rewdecomp import DecompositionError, DynamicWeights, MinMaxNormalizer, StaticWeights
from rewdecomp.weights import priority_weights


def unit_normalizer(k: int) -> MinMaxNormalizer:
    """Bounds (0, 1): normalisation is the identity on [0, 1]."""
    return MinMaxNormalizer(k, low=[0.0] * k, high=[1.0] * k)


def test_priority_weights_hand_computed_std_reading():
    # mu = (0.5, 0.2), Var = (0.04, 0.01): scores 0.5 + e^0.04 and 0.2 + e^0.01.
    m = priority_weights(np.array([0.5, 0.2]), np.array([0.04, 0.01]), sigma="std")
    np.testing.assert_allclose(m, [1.1202389412511446, 0.8797610587488554], rtol=1e-12)


def test_priority_weights_hand_computed_variance_reading():
    # sigma is the variance itself, squared in the exponent: e^(0.04^2), e^(0.01^2).
    m = priority_weights(np.array([0.5, 0.2]), np.array([0.04, 0.01]), sigma="variance")
    np.testing.assert_allclose(m, [1.1115968213364271, 0.8884031786635729], rtol=1e-12)


def test_priority_weights_rejects_unknown_reading():
    with pytest.raises(ValueError, match="sigma"):
        priority_weights(np.ones(2), np.zeros(2), sigma="stdev")


@given(
    st.lists(st.floats(0, 1), min_size=1, max_size=8).flatmap(
        lambda mu: st.tuples(
            st.just(mu), st.lists(st.floats(0, 0.25), min_size=len(mu), max_size=len(mu))
        )
    ),
    st.sampled_from(["std", "variance"]),
)
def test_priority_weights_sum_to_k_and_are_positive(mu_var, sigma):
    mu, var = (np.array(x) for x in mu_var)
    m = priority_weights(mu, var, sigma)
    assert m.shape == mu.shape
    assert np.all(m > 0)
    np.testing.assert_allclose(m.sum(), len(mu), rtol=1e-12)


def test_dynamic_weights_from_steps_hand_computed():
    dw = DynamicWeights(2, period=2, normalizer=unit_normalizer(2))
    # Episode 1: two steps; episode 2: two steps. Component 0 takes 0, 1, 0.5, 0.5 (mean 0.5,
    # population variance 0.125), component 1 is always 0.2 (variance 0).
    assert not dw.observe([0.0, 0.2], False)
    assert not dw.observe([1.0, 0.2], True)
    assert not dw.observe([0.5, 0.2], False)
    np.testing.assert_array_equal(dw.weights, [1.0, 1.0])
    assert dw.observe([0.5, 0.2], True)
    np.testing.assert_allclose(dw.weights, [1.152885900701021, 0.8471140992989789], rtol=1e-12)
    assert dw.num_updates == 1 and dw.window_steps == 0


def test_weights_start_equal_and_sum_to_k():
    dw = DynamicWeights(3, period=1)
    np.testing.assert_array_equal(dw.weights, np.ones(3))
    rng = np.random.default_rng(0)
    for _ in range(50):
        dw.observe(rng.normal(size=3) * [1, 10, 100], rng.random() < 0.3)
        np.testing.assert_allclose(dw.weights.sum(), 3.0, rtol=1e-12)
    assert dw.num_updates > 5


def test_constant_normalised_rewards_give_equal_weights():
    dw = DynamicWeights(4, period=3, normalizer=unit_normalizer(4))
    for t in range(30):
        dw.observe(np.full(4, 0.7), t % 5 == 4)
    assert dw.num_updates == 2
    np.testing.assert_allclose(dw.weights, np.ones(4), rtol=1e-12)


def test_constant_raw_rewards_with_running_minmax_give_equal_weights():
    # Each component constant at its own level: running min/max maps each to 0.5.
    dw = DynamicWeights(3, period=2)
    for t in range(20):
        dw.observe(np.array([-3.0, 0.001, 50.0]), t % 4 == 3)
    assert dw.num_updates == 2
    np.testing.assert_allclose(dw.weights, np.ones(3), rtol=1e-12)


def test_update_cadence_every_t_episodes():
    t_period = 5
    dw = DynamicWeights(2, period=t_period, normalizer=unit_normalizer(2))
    rng = np.random.default_rng(1)
    episodes = 0
    for _ in range(400):
        done = rng.random() < 0.2
        changed = dw.observe(rng.random(2), done)
        episodes += done
        assert changed == (done and episodes % t_period == 0)
        assert dw.num_updates == episodes // t_period
        assert dw.window_episodes == episodes % t_period


def test_window_is_the_steps_since_the_last_update():
    dw = DynamicWeights(1, period=1, normalizer=unit_normalizer(1))
    dw.observe([0.9], True)
    dw.observe([0.1], False)
    dw.observe([0.3], True)
    # Second window holds 0.1 and 0.3 only: mean 0.2, variance 0.01.
    np.testing.assert_allclose(dw.weights, [1.0])  # K = 1 is always 1
    dw2 = DynamicWeights(2, period=1, normalizer=unit_normalizer(2))
    dw2.observe([0.9, 0.0], True)
    dw2.observe([0.1, 0.0], False)
    dw2.observe([0.3, 0.0], True)
    expected = priority_weights(np.array([0.2, 0.0]), np.array([0.01, 0.0]))
    np.testing.assert_allclose(dw2.weights, expected, rtol=1e-12)


@pytest.mark.parametrize("bounded", [True, False])
@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n_envs=st.integers(1, 6), period=st.integers(1, 4))
def test_batch_of_envs_equals_steps_fed_one_by_one(bounded, seed, n_envs, period):
    rng = np.random.default_rng(seed)
    steps = 40
    rewards = rng.normal(size=(steps, n_envs, 3)) * [1.0, 0.01, 5.0]
    dones = rng.random((steps, n_envs)) < 0.25

    def make():
        norm = (
            MinMaxNormalizer(3, low=[-3, -0.03, -15], high=[3, 0.03, 15])
            if bounded
            else MinMaxNormalizer(3)
        )
        return DynamicWeights(3, period=period, normalizer=norm)

    batched, single = make(), make()
    for t in range(steps):
        changed_b = batched.observe(rewards[t], dones[t])
        changed_s = [single.observe(rewards[t, i], dones[t, i]) for i in range(n_envs)]
        assert changed_b == any(changed_s)
        np.testing.assert_allclose(batched.weights, single.weights, rtol=1e-10)
        assert batched.num_updates == single.num_updates
        assert batched.window_steps == single.window_steps
        np.testing.assert_allclose(batched.window_mean, single.window_mean, atol=1e-12)
        np.testing.assert_allclose(batched.window_var, single.window_var, atol=1e-12)


def test_state_round_trip_continues_identically():
    rng = np.random.default_rng(2)
    rewards = rng.normal(size=(200, 2, 3))
    dones = rng.random((200, 2)) < 0.1
    a = DynamicWeights(3, period=3)
    for t in range(100):
        a.observe(rewards[t], dones[t])
    state = a.state_dict()
    b = DynamicWeights(3, period=3)
    b.load_state_dict(state)
    for t in range(100, 200):
        a.observe(rewards[t], dones[t])
        b.observe(rewards[t], dones[t])
        np.testing.assert_array_equal(a.weights, b.weights)
    assert a.num_updates == b.num_updates > 0
    # The state holds only numbers, strings and arrays: storable without pickle.
    flat = [*state.values(), *state["normalizer"].values()]
    assert all(isinstance(v, (int, float, str, np.ndarray, dict)) for v in flat)


def test_state_with_other_component_count_is_refused():
    state = DynamicWeights(3).state_dict()
    with pytest.raises(DecompositionError, match="3 components"):
        DynamicWeights(4).load_state_dict(state)


def test_component_count_mismatch_is_a_clear_error():
    dw = DynamicWeights(3, names=["forward", "ctrl", "healthy"])
    with pytest.raises(
        DecompositionError, match=r"K=3 components \['forward', 'ctrl', 'healthy'\]"
    ):
        dw.observe(np.zeros(4), False)
    with pytest.raises(DecompositionError, match="one per env"):
        dw.observe(np.zeros((2, 3)), [True, False, False])


def test_non_finite_rewards_are_refused():
    with pytest.raises(DecompositionError, match="finite"):
        DynamicWeights(2).observe([np.nan, 0.0], False)


def test_static_weights():
    sw = StaticWeights(3)
    np.testing.assert_array_equal(sw.weights, np.ones(3))
    assert not sw.observe(np.ones((4, 3)), np.ones(4, bool))
    sw2 = StaticWeights(3, [0.5, 1, 1.5])
    sw2.load_state_dict(sw.state_dict())
    np.testing.assert_array_equal(sw2.weights, np.ones(3))
    with pytest.raises(DecompositionError, match="expected 3 weights"):
        StaticWeights(3, [1, 1])


def test_weights_importable_without_torch_or_gymnasium():
    code = textwrap.dedent(
        """
        import sys
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split('.')[0] in ('torch', 'gymnasium', 'mujoco'):
                    raise ImportError('blocked ' + name)
        sys.meta_path.insert(0, Block())
        import numpy as np
        from rewdecomp import DynamicWeights, Decomposition, Component
        dw = DynamicWeights(2, period=1)
        dw.observe(np.array([[0.0, 1.0], [1.0, 1.0]]), np.array([False, True]))
        assert abs(dw.weights.sum() - 2) < 1e-12
        print('ok')
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_the_paper_form_bounds_m_k_and_sharpness_widens_the_band():
    """docs/equations.md: with scores in [1, 1 + e^0.25] the paper's m_k stays within
    [K / (1 + (K - 1) t), K t / (t + K - 1)], t = 1 + e^0.25, for K = 6 [0.48, 1.88];
    weight_sharpness beta raises the scores to beta first (1: the paper's form)."""
    import math

    from rewdecomp.weights import DynamicWeights, priority_weights

    top = 1 + math.exp(0.25)
    extreme_mu, extreme_var = np.eye(6)[0], np.eye(6)[0] * 0.25
    m = priority_weights(extreme_mu, extreme_var)
    assert m[0] == pytest.approx(6 * top / (top + 5)) and m[0] == pytest.approx(1.8814, abs=1e-4)
    low = priority_weights(1 - extreme_mu, 0.25 - extreme_var)[0]
    assert low == pytest.approx(6 / (1 + 5 * top)) and low == pytest.approx(0.4831, abs=1e-4)
    rng = np.random.default_rng(0)
    for _ in range(200):  # any statistics of [0, 1] rewards stay inside the band
        w = priority_weights(rng.uniform(0, 1, 6), rng.uniform(0, 0.25, 6))
        assert w.min() >= low - 1e-12 and w.max() <= m[0] + 1e-12
    sharp = priority_weights(extreme_mu, extreme_var, sharpness=2.0)
    assert sharp[0] == pytest.approx(6 * top**2 / (top**2 + 5)) and sharp.sum() == pytest.approx(6)
    assert np.array_equal(priority_weights(extreme_mu, extreme_var, sharpness=1.0), m)
    with pytest.raises(ValueError, match="sharpness must be a positive number"):
        priority_weights(extreme_mu, extreme_var, sharpness=0.0)
    dw = DynamicWeights(2, period=1, sharpness=3.0)
    dw.observe(np.array([0.0, 1.0]), False)
    dw.observe(np.array([1.0, 1.0]), True)
    again = DynamicWeights(2, period=1)
    again.load_state_dict(dw.state_dict())
    assert again.sharpness == 3.0 and np.array_equal(again.weights, dw.weights)


@pytest.mark.parametrize(("k", "beta"), [(6, 1.0), (3, 1.0), (6, 2.0), (2, 0.5)])
def test_weight_bounds_are_the_extremes_priority_weights_reach(k, beta):
    from rewdecomp.weights import weight_bounds

    low, high = weight_bounds(k, beta)
    bottom = priority_weights(
        np.r_[0.0, np.ones(k - 1)], np.r_[0.0, np.full(k - 1, 0.25)], "std", beta
    )
    top = priority_weights(np.r_[1.0, np.zeros(k - 1)], np.r_[0.25, np.zeros(k - 1)], "std", beta)
    assert bottom[0] == pytest.approx(low) and top[0] == pytest.approx(high)
    rng = np.random.default_rng(0)
    mean = rng.uniform(0, 1, (2000, k))
    var = rng.uniform(0, 1, (2000, k)) * mean * (1 - mean)  # a [0, 1] variable's bound
    m = priority_weights(mean, var, "std", beta)
    assert low - 1e-12 <= m.min() and m.max() <= high + 1e-12
    assert weight_bounds(6) == pytest.approx((0.48, 1.88), abs=0.005)


def test_weight_bounds_name_a_bad_component_count():
    from rewdecomp.weights import weight_bounds

    with pytest.raises(ValueError, match="num_components must be at least 1, got 0"):
        weight_bounds(0)
