"""Per-step fast paths equal the general code they stand in for, to the last bit."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rewdecomp.algos.buffer import ReplayBuffer
from rewdecomp.algos.obs_norm import ObsNormalizer
from rewdecomp.normalization import MinMaxNormalizer
from rewdecomp.weights import DynamicWeights


def test_one_observation_updates_as_the_batch_merge_does():
    rng = np.random.default_rng(0)
    fast, ref = ObsNormalizer(23, True), ObsNormalizer(23, True)
    for i in range(3000):
        obs = rng.normal(3.0, 5.0, 23) * rng.choice([1e-3, 1.0, 1e3])
        if i % 7 == 0:
            obs = obs.astype(np.float32)
        batch = rng.normal(size=(1 + i % 3, 23)) if i % 11 == 0 else obs
        fast.update(batch)
        ref._merge(np.asarray(batch, dtype=np.float64).reshape(-1, 23))  # the batch path
        np.testing.assert_array_equal(fast.mean, ref.mean)
        np.testing.assert_array_equal(fast.var, ref.var)
    assert fast.count == ref.count


def test_buffer_writes_through_numpy_views_as_torch_copies_would():
    rng = np.random.default_rng(1)
    buf = ReplayBuffer(50, obs_dim=4, act_dim=2, num_rewards=3)
    expected = {f: torch.zeros_like(getattr(buf, f)) for f in buf._FIELDS}
    for i in range(120):
        obs, act = rng.normal(size=4) * 1e3, rng.uniform(-1, 1, 2)
        rew, nxt = rng.normal(size=3) / 7, rng.normal(size=4).astype(np.float32)
        buf.add(obs, act, rew, nxt, i % 5 == 0)
        j = i % 50
        for f, v in zip(buf._FIELDS[:4], (obs, act, rew, nxt)):
            expected[f][j] = torch.from_numpy(np.asarray(v, dtype=np.float32))
        expected["terminated"][j] = float(i % 5 == 0)
    for f in buf._FIELDS:
        assert torch.equal(getattr(buf, f), expected[f]), f
    state = buf.state_dict()
    other = ReplayBuffer(50, obs_dim=4, act_dim=2, num_rewards=3)
    other.load_state_dict(state)
    other.add(np.ones(4), np.ones(2), np.ones(3), np.ones(4), True)
    assert torch.equal(other.obs[other.pos - 1], torch.ones(4))


@pytest.mark.parametrize("declared", [False, True], ids=["running", "half-declared"])
def test_one_step_of_the_dynamic_weights_equals_a_one_row_batch(declared):
    rng = np.random.default_rng(2)
    k = 4

    def scheduler() -> DynamicWeights:
        low = [-1.0, None, 0.0, None] if declared else None
        high = [1.0, None, 2.0, None] if declared else None
        return DynamicWeights(k, period=3, normalizer=MinMaxNormalizer(k, low, high))

    fast, ref = scheduler(), scheduler()
    for step in range(400):
        r = rng.normal(size=k) * rng.choice([0.1, 1.0, 10.0])
        if step % 9 == 0:
            r[1] = 5.0  # a repeated value: running ranges that stay flat for a while
        done = bool(rng.random() < 0.15)
        args = () if step % 13 == 0 and not done else (done,)
        changed = fast.observe(r, *args)  # the one-step path
        assert changed == ref.observe(r[None], np.array([done]))  # the batch path
        np.testing.assert_array_equal(fast.weights, ref.weights)
        np.testing.assert_array_equal(fast._mean, ref._mean)
        np.testing.assert_array_equal(fast._m2, ref._m2)
        assert (fast.window_steps, fast.window_episodes, fast.num_updates) == (
            ref.window_steps,
            ref.window_episodes,
            ref.num_updates,
        )
        for a, b in ((fast.normalizer, ref.normalizer),):
            np.testing.assert_array_equal(a.running_min, b.running_min)
            np.testing.assert_array_equal(a.running_max, b.running_max)
    assert fast.num_updates > 10
