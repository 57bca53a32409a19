import math

import numpy as np
import pytest

from rewdecomp.studies.mujoco_table.report import permutation_p
from rewdecomp.studies.power import (
    detectable_difference,
    permutation_power,
    pooled_sd,
    seeds_to_detect,
    smallest_p,
    split_matrix,
)


def test_split_matrix_enumerates_every_split_or_draws_seeded_ones():
    every = split_matrix(6, 3, max_exact=100, reps=10)
    assert every.shape == (20, 6) and (every.sum(axis=1) == 3).all()
    assert len({tuple(row) for row in every}) == 20
    drawn = split_matrix(20, 10, max_exact=100, reps=50, seed=3)
    assert drawn.shape == (50, 20) and (drawn.sum(axis=1) == 10).all()
    assert (drawn == split_matrix(20, 10, max_exact=100, reps=50, seed=3)).all()


def test_the_simulated_test_holds_its_size_and_gains_power_with_the_shift():
    # no difference: it rejects in about 5% of comparisons (exactly 5% or under for 5 v 5:
    # p takes steps of 2/252)
    assert permutation_power(0.0, 5, 5, reps=4_000) == pytest.approx(0.05, abs=0.015)
    powers = [permutation_power(shift, 5, 5) for shift in (0.0, 1.0, 2.0, 3.0)]
    assert powers == sorted(powers) and powers[-1] > 0.95
    assert permutation_power(5.0, 3, 3) == 0.0  # smallest p 0.10: never at 5%
    assert permutation_power(1.0, 5, 5) == permutation_power(1.0, 5, 5)  # seeded


def test_the_simulated_power_is_the_share_of_permutation_ps_at_or_under_alpha():
    # the same draws through permutation_p, one comparison at a time
    scores = np.random.default_rng(8).standard_normal((200, 10))
    scores[:, 5:] += 1.2
    rejected = [permutation_p(row[:5], row[5:])[0] <= 0.05 for row in scores]
    assert permutation_power(1.2, 5, 5, reps=200, seed=7) == pytest.approx(np.mean(rejected))
    assert smallest_p(5, 5) == permutation_p([0] * 5, [1] * 5)[1] == pytest.approx(2 / 252)
    assert smallest_p(3, 4) == pytest.approx(1 / 35)


def test_detectable_difference_approaches_the_normal_formula_with_many_seeds():
    # with 20 seeds each the permutation test is close to a z test:
    # (z_0.975 + z_0.8) sd sqrt(2 / n) = 2.80 sqrt(0.1) sd = 0.89 sd
    assert detectable_difference(1.0, 20, 20) == pytest.approx(0.885, rel=0.08)
    five = detectable_difference(0.1, 5, 5)
    assert 0.17 < five < 0.23  # about 2 sd at 5 seeds each: t's heavier tails, coarse p
    assert detectable_difference(2.0, 5, 5) == pytest.approx(20 * five, rel=0.02)  # scale
    assert math.isinf(detectable_difference(1.0, 3, 3))


def test_seeds_to_detect_is_the_first_count_with_enough_power():
    n = seeds_to_detect(0.1, 0.1)  # 1 sd: about 16 a side by the normal formula
    assert 14 <= n <= 20
    assert permutation_power(1.0, n, n) >= 0.8 > permutation_power(1.0, n - 1, n - 1)
    assert seeds_to_detect(-0.1, 0.1) == n  # two-sided
    assert seeds_to_detect(0.0, 0.1) is None and seeds_to_detect(0.1, 0.0) is None
    assert seeds_to_detect(0.01, 0.2) is None  # more than MOST_SEEDS


def test_pooled_sd():
    assert pooled_sd([1.0, 3.0], [2.0, 2.0]) == pytest.approx(1.0)
    assert pooled_sd([0.0, 0.0, 0.0], [1.0, 1.0]) == 0.0
