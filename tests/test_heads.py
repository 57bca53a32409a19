import numpy as np
import pytest

from rewdecomp import DynamicWeights, StaticWeights
from rewdecomp.algos import HDPG, OffPolicyConfig
from rewdecomp.decomposition import Component, Decomposition
from rewdecomp.errors import ConfigError
from rewdecomp.training.heads import Heads

PARTS = Decomposition(
    [
        Component("forward", info_key="a", low=-1.0, high=3.0),
        Component("energy", info_key="b", low=-2.0, high=0.0),
    ]
)


def heads(**settings):
    return Heads(OffPolicyConfig(**settings), PARTS, "Toy-v0")


def test_one_head_per_component_sees_the_raw_vector():
    h = heads(heads="components", reward_scale="raw", weights="static")
    assert h.names == ("forward", "energy") and len(h) == 2
    vec = np.array([[2.0, -1.0], [0.5, -2.0]])
    np.testing.assert_array_equal(h.rewards(vec), vec)
    np.testing.assert_array_equal(h.weights, [1.0, 1.0])
    assert isinstance(h.scheduler, StaticWeights)
    low, high = h.reward_bounds()
    np.testing.assert_array_equal(low, [-1.0, -2.0])
    np.testing.assert_array_equal(high, [3.0, 0.0])


def test_a_summed_head_sees_the_normalised_sum():
    h = heads(heads="sum", reward_scale="normalized", weights="static")
    assert h.names == ("total",) and len(h) == 1
    # (2 - -1) / 4 + (-1 - -2) / 2 = 0.75 + 0.5
    np.testing.assert_allclose(h.rewards(np.array([2.0, -1.0])), [1.25])
    np.testing.assert_array_equal(h.weights, [1.0])
    np.testing.assert_array_equal(h.reward_bounds()[1], [2.0])


def test_dynamic_weights_move_with_what_they_observe():
    h = heads(heads="components", reward_scale="raw", weights="dynamic", weight_period=1)
    changed = [h.observe(np.array([r, -0.1]), done=True) for r in (2.5, 2.9)]
    assert isinstance(h.scheduler, DynamicWeights)
    assert any(changed)
    assert h.weights.sum() == pytest.approx(2.0)
    assert not np.allclose(h.weights, 1.0)


def test_normalised_rewards_need_every_bound():
    open_ended = Decomposition([Component("forward", info_key="a"), Component("b", info_key="b")])
    with pytest.raises(ConfigError, match=r"declared bounds.*\['forward', 'b'\] of Toy-v0"):
        Heads(OffPolicyConfig(reward_scale="normalized"), open_ended, "Toy-v0")


def test_an_agent_reads_its_heads():
    from helpers import pendulum_env, small_config

    agent = HDPG(pendulum_env, small_config())
    assert agent.head_names is agent.heads.names
    assert agent.weight_scheduler is agent.heads.scheduler
    np.testing.assert_array_equal(agent.weights, agent.heads.weights)
