"""LeanSyncVectorEnv steps as Gymnasium's SyncVectorEnv (same-step autoreset) does, to the bit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rewdecomp
from rewdecomp.envs import step_reward_vectors
from rewdecomp.envs.vector import LeanSyncVectorEnv


@pytest.mark.parametrize("env_id", ["Hopper-v5", "HalfCheetah-v5"])
def test_lean_vector_env_steps_as_gymnasiums(env_id):
    fns = [lambda: rewdecomp.make(env_id, max_episode_steps=60)] * 4
    ref = gym.vector.SyncVectorEnv(fns, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    lean = LeanSyncVectorEnv(fns)
    a, _ = ref.reset(seed=[3, 4, 5, 6])
    b, _ = lean.reset(seed=[3, 4, 5, 6])
    assert np.array_equal(a, b)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(300):
        act = rng.uniform(-1, 1, size=(4, *ref.single_action_space.shape))
        o1, r1, te1, tr1, i1 = ref.step(act)
        o2, r2, te2, tr2, i2 = lean.step(act)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
        assert np.array_equal(te1, te2) and np.array_equal(tr1, tr2)
        assert np.array_equal(step_reward_vectors(i1), step_reward_vectors(i2))
        for i in np.flatnonzero(te1 | tr1):
            assert np.array_equal(i1["final_obs"][i], i2["final_obs"][i])
            ends += 1
    assert ends > 10  # truncations and (Hopper) terminations both seen
    assert lean.observation_space == ref.observation_space
    assert lean.action_space == ref.action_space
    ref.close()
    lean.close()


def test_ppo_trains_the_same_on_either_vector_env(monkeypatch):
    from rewdecomp.algos import HDPPO, OnPolicyConfig, on_policy

    cfg = OnPolicyConfig(
        num_envs=2,
        steps_per_collect=128,
        minibatch_size=32,
        repeats=2,
        eval_every=0,
        eval_episodes=0,
        checkpoint_every=0,
    )
    lean = HDPPO("Hopper-v5", cfg, seed=1).learn(512, progress=False)
    assert isinstance(lean.envs, LeanSyncVectorEnv)
    monkeypatch.setattr(on_policy, "lean_supported", lambda env: False)
    ref = HDPPO("Hopper-v5", cfg, seed=1).learn(512, progress=False)
    assert isinstance(ref.envs, gym.vector.SyncVectorEnv)
    for p, q in zip(lean.policy.parameters(), ref.policy.parameters(), strict=True):
        assert np.array_equal(p.detach().numpy(), q.detach().numpy())
    assert np.array_equal(lean.weights, ref.weights)
