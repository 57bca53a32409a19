"""reward_vector(info): the one reader of a step's reward vector, for one env and a vector env."""

from __future__ import annotations

import numpy as np
import pytest

import rewdecomp
from rewdecomp import DecompositionError, reward_vector
from rewdecomp.envs import make_vec, step_reward_vectors


def test_reward_vector_reads_one_env_and_a_vector_env_alike():
    env = rewdecomp.make("Hopper-v5")
    env.reset(seed=0)
    *_, info = env.step(env.action_space.sample())
    assert reward_vector(info).shape == (3,)
    np.testing.assert_array_equal(reward_vector(info), info[rewdecomp.INFO_KEY])
    envs = make_vec("Hopper-v5", 2)
    envs.reset(seed=0)
    *_, info = envs.step(envs.action_space.sample())
    assert reward_vector(info).shape == (2, 3)
    assert step_reward_vectors(info).tolist() == reward_vector(info).tolist()
    envs.close()


def test_reward_vector_takes_a_finished_envs_row_from_final_info():
    info = {
        rewdecomp.INFO_KEY: np.zeros((2, 2)),
        "final_info": {rewdecomp.INFO_KEY: np.array([[0.0, 0.0], [1.5, -0.5]])},
        "_final_info": np.array([False, True]),
    }
    assert reward_vector(info).tolist() == [[0.0, 0.0], [1.5, -0.5]]
    assert info[rewdecomp.INFO_KEY].tolist() == [[0.0, 0.0], [0.0, 0.0]]  # left as it was


def test_reward_vector_names_the_missing_key():
    expected = r"no 'reward_vector'.*keys: x_position.*RewardVector"
    with pytest.raises(DecompositionError, match=expected):
        reward_vector({"x_position": 0.1})
