import numpy as np
import pytest

from rewdecomp import Component, Decomposition, DecompositionError


def test_sources_and_scale():
    d = Decomposition(
        [
            Component("a", info_key="ra"),
            Component("b", fn=lambda o, a, no, info: float(np.sum(a)), scale=-2.0),
            Component("c", info_key="vec", index=1),
            Component("rest", remainder=True),
        ]
    )
    vec = d.compute(None, np.array([1.0, 2.0]), None, {"ra": 0.5, "vec": [7.0, 8.0]}, reward=10.0)
    np.testing.assert_allclose(vec, [0.5, -6.0, 8.0, 10.0 - 0.5 + 6.0 - 8.0])
    assert d.names == ("a", "b", "c", "rest")
    assert d.needs_reward


def test_missing_info_key_lists_the_keys_present():
    d = Decomposition([Component("forward", info_key="reward_forward")])
    with pytest.raises(DecompositionError) as err:
        d.compute(None, None, None, {"x_velocity": 1.0, "x_position": 0.0})
    msg = str(err.value)
    assert "'forward'" in msg and "reward_forward" in msg
    assert "['x_position', 'x_velocity']" in msg


def test_remainder_needs_reward():
    d = Decomposition([Component("rest", remainder=True)])
    with pytest.raises(DecompositionError, match="needs reward="):
        d.compute(None, None, None, {})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"name": "x"}, "exactly one source"),
        ({"name": "x", "info_key": "k", "remainder": True}, "exactly one source"),
        ({"name": "", "info_key": "k"}, "non-empty"),
        ({"name": "x", "info_key": "k", "low": 1.0, "high": -1.0}, "inverted"),
        ({"name": "x", "info_key": "k", "low": 1.0}, "both bounds"),
        ({"name": "x", "fn": len, "index": 0}, "index= needs info_key="),
    ],
)
def test_bad_components(kwargs, match):
    with pytest.raises(DecompositionError, match=match):
        Component(**kwargs)


def test_bad_decompositions():
    with pytest.raises(DecompositionError, match="at least one"):
        Decomposition([])
    with pytest.raises(DecompositionError, match="unique"):
        Decomposition([Component("a", info_key="x"), Component("a", info_key="y")])
    with pytest.raises(DecompositionError, match="at most one remainder"):
        Decomposition([Component("a", remainder=True), Component("b", remainder=True)])


def test_non_scalar_component_is_refused():
    d = Decomposition([Component("a", info_key="x")])
    with pytest.raises(DecompositionError, match="scalar per step"):
        d.compute(None, None, None, {"x": np.zeros(3)})


def test_from_info_keys_and_bounds_arrays():
    d = Decomposition.from_info_keys(
        {"forward": "reward_forward", "ctrl": "reward_ctrl"}, bounds={"ctrl": (-1.0, 0.0)}
    )
    np.testing.assert_array_equal(d.low, [np.nan, -1.0])
    np.testing.assert_array_equal(d.high, [np.nan, 0.0])
    norm = d.normalizer()
    assert list(norm.declared) == [False, True]
    with pytest.raises(DecompositionError, match="unknown components"):
        Decomposition.from_info_keys({"a": "x"}, bounds={"b": (0.0, 1.0)})
