import numpy as np
import pytest

from rewdecomp import DecompositionError, MinMaxNormalizer, minmax_normalize


def test_declared_bounds_map_linearly_and_clip():
    norm = MinMaxNormalizer(2, low=[-4.0, -0.003], high=[4.0, 0.0])
    r = np.array([[0.0, -0.0015], [4.0, 0.0], [-4.0, -0.003], [10.0, -1.0]])
    np.testing.assert_allclose(norm(r), [[0.5, 0.5], [1.0, 1.0], [0.0, 0.0], [1.0, 0.0]])


def test_minmax_normalize_is_the_paper_formula():
    r = np.array([0.3, -2.0])
    low, high = np.array([-1.0, -4.0]), np.array([1.0, 0.0])
    np.testing.assert_allclose(minmax_normalize(r, low, high), (r - low) / (high - low))


def test_running_minmax_tracks_seen_values():
    norm = MinMaxNormalizer(1)
    norm.update(np.array([[2.0], [6.0]]))
    np.testing.assert_allclose(norm(np.array([[2.0], [4.0], [6.0], [8.0]])), [[0], [0.5], [1], [1]])


def test_running_constant_is_one_half():
    norm = MinMaxNormalizer(1)
    norm.update(np.array([3.0]))
    assert norm(np.array([3.0]))[0] == 0.5


def test_mixed_declared_and_running():
    norm = MinMaxNormalizer(2, low=[0.0, None], high=[2.0, None])
    norm.update(np.array([[100.0, -1.0], [-100.0, 1.0]]))
    np.testing.assert_allclose(norm(np.array([1.0, 0.0])), [0.5, 0.5])  # declared ignores updates


def test_observe_equals_update_then_normalize_row_by_row():
    rng = np.random.default_rng(0)
    r = rng.normal(size=(50, 3))
    a = MinMaxNormalizer(3, low=[-1, None, None], high=[1, None, None])
    b = MinMaxNormalizer(3, low=[-1, None, None], high=[1, None, None])
    out_a = a.observe(r)
    out_b = []
    for row in r:
        b.update(row)
        out_b.append(b.normalize(row))
    np.testing.assert_allclose(out_a, np.array(out_b))
    assert np.all((out_a >= 0) & (out_a <= 1))


def test_normalize_before_any_value_is_a_clear_error():
    with pytest.raises(DecompositionError, match="no declared bounds"):
        MinMaxNormalizer(2, names=["a", "b"])(np.zeros(2))


@pytest.mark.parametrize(
    ("low", "high", "match"),
    [
        ([1.0], [0.0], "inverted"),
        ([0.0], [0.0], "inverted"),
        ([0.0], [np.inf], "finite"),
        ([0.0], [None], "both bounds"),
        ([0.0, 1.0], [1.0, 2.0], "1 components|entries"),
    ],
)
def test_bad_bounds_are_clear_errors(low, high, match):
    with pytest.raises(DecompositionError, match=match):
        MinMaxNormalizer(1, low=low, high=high)


def test_wrong_component_count_is_a_clear_error():
    with pytest.raises(DecompositionError, match="3 components"):
        MinMaxNormalizer(3).update(np.zeros((2, 2)))


def test_state_round_trip():
    a = MinMaxNormalizer(2, low=[0, None], high=[1, None])
    a.update(np.array([[0.5, -3.0], [0.2, 7.0]]))
    b = MinMaxNormalizer(2, low=[0, None], high=[1, None])
    b.load_state_dict(a.state_dict())
    x = np.array([0.4, 2.0])
    np.testing.assert_array_equal(a(x), b(x))
    with pytest.raises(DecompositionError, match="declares low bounds"):
        MinMaxNormalizer(2, low=[0, 0], high=[1, 1]).load_state_dict(a.state_dict())
