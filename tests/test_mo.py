import gymnasium as gym
import numpy as np
import pytest

from rewdecomp import INFO_KEY, DecompositionError, DynamicWeights, from_vector_reward
from rewdecomp.envs import component_names


class TwoObjectiveEnv(gym.Env):
    """A tiny MO-Gymnasium-style env: step returns a reward vector of shape (2,)."""

    observation_space = gym.spaces.Box(-1, 1, (1,))
    action_space = gym.spaces.Box(-1, 1, (1,))
    reward_space = gym.spaces.Box(np.array([0.0, -1.0]), np.array([1.0, 0.0]), dtype=np.float64)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        a = float(np.asarray(action)[0])
        reward = np.array([abs(a), -(a**2)], dtype=np.float32)
        return np.zeros(1, np.float32), reward, False, self.t >= 5, {}


def test_vector_reward_adapter_scalarises_and_exposes_components():
    env = from_vector_reward(TwoObjectiveEnv(), names=["speed", "energy"], weights=[2.0, 1.0])
    assert env.component_names == ("speed", "energy")
    np.testing.assert_allclose(env.decomposition.low, [0.0, -1.0])
    np.testing.assert_allclose(env.decomposition.high, [2.0, 0.0])
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.array([0.5]))
    assert isinstance(reward, float)
    np.testing.assert_allclose(info[INFO_KEY], [1.0, -0.25])
    assert reward == pytest.approx(0.75)


def test_vector_reward_adapter_in_a_vector_env():
    envs = gym.vector.SyncVectorEnv([lambda: from_vector_reward(TwoObjectiveEnv())] * 3)
    assert component_names(envs) == ("r0", "r1")
    envs.reset(seed=0)
    dw = DynamicWeights(2, period=3)
    for _ in range(12):
        _, reward, term, trunc, info = envs.step(envs.action_space.sample())
        np.testing.assert_allclose(info[INFO_KEY].sum(1), reward, rtol=1e-6)
        dw.observe(info[INFO_KEY], term | trunc)
    assert dw.num_updates >= 1


def test_vector_reward_adapter_errors():
    with pytest.raises(DecompositionError, match="3 names"):
        from_vector_reward(TwoObjectiveEnv(), names=["a", "b", "c"])
    with pytest.raises(DecompositionError, match="reward_space"):
        from_vector_reward(gym.make("Pendulum-v1"))


def test_real_mo_gymnasium_env():
    mo_gym = pytest.importorskip("mo_gymnasium")
    env = from_vector_reward(mo_gym.make("mo-hopper-v5"), names=["forward", "jump", "energy"])
    env.reset(seed=0)
    for _ in range(20):
        _, reward, term, trunc, info = env.step(env.action_space.sample())
        assert info[INFO_KEY].shape == (3,)
        assert info[INFO_KEY].sum() == pytest.approx(reward, rel=1e-6)
        if term or trunc:
            env.reset()
