"""Per-step fast paths equal the general code they stand in for, to the last bit."""

from __future__ import annotations

import numpy as np
import torch

from rewdecomp.algos.buffer import ReplayBuffer
from rewdecomp.algos.obs_norm import ObsNormalizer


def merge(norm: ObsNormalizer, obs: np.ndarray) -> None:
    """The batch update (Chan et al.'s parallel variance merge) applied to any batch size."""
    x = np.asarray(obs, dtype=np.float64).reshape(-1, norm.mean.shape[0])
    n_b = x.shape[0]
    mean_b, var_b = x.mean(axis=0), x.var(axis=0)
    n = norm.count + n_b
    delta = mean_b - norm.mean
    m2 = norm.var * norm.count + var_b * n_b + delta**2 * norm.count * n_b / n
    norm.mean = norm.mean + delta * n_b / n
    norm.var = m2 / n
    norm.count = n


def test_one_observation_updates_as_the_batch_merge_does():
    rng = np.random.default_rng(0)
    fast, ref = ObsNormalizer(23, True), ObsNormalizer(23, True)
    for i in range(3000):
        obs = rng.normal(3.0, 5.0, 23) * rng.choice([1e-3, 1.0, 1e3])
        if i % 7 == 0:
            obs = obs.astype(np.float32)
        batch = rng.normal(size=(1 + i % 3, 23)) if i % 11 == 0 else obs
        fast.update(batch)
        merge(ref, batch)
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
