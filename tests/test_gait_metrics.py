"""Straight walking: the gait metrics of a trial, their limits, and the harness scoring real
turning and sidestepping walks as failures."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rewdecomp.control.zmp import CLOSED_LOOP_GAIT, ZMPWalker
from rewdecomp.studies.aida.challenges import Controller, Trial, run_trial, trial_success
from rewdecomp.studies.aida.gait_metrics import (
    METRIC_KEYS,
    STRAIGHT_LIMITS,
    airborne_fraction,
    heading_deviation,
    single_support_alternations,
    start_frame_offsets,
    straight_walk,
)


def test_heading_deviation_wraps_across_pi():
    yaw = np.array([3.1, -3.1, 0.0])
    np.testing.assert_allclose(heading_deviation(yaw, 3.1), [0.0, 2 * math.pi - 6.2, 3.1])


def test_progress_and_lateral_are_in_the_start_heading_frame():
    xy = np.array([[1.0, 1.0], [2.0, 2.0], [1.0, 2.0]])
    progress, lateral = start_frame_offsets(xy, math.pi / 4)
    np.testing.assert_allclose(progress, [0.0, math.sqrt(2), math.sqrt(0.5)])
    np.testing.assert_allclose(lateral, [0.0, 0.0, math.sqrt(0.5)], atol=1e-12)


def test_cadence_counts_stance_changes_between_single_supports():
    L, R, D, F = [True, False], [False, True], [True, True], [False, False]
    assert single_support_alternations([L, D, R, D, L]) == 2
    assert single_support_alternations([L, D, L, D, L]) == 0  # the same foot: no step
    assert single_support_alternations([L, F, R]) == 1  # a hop from one foot to the other
    assert single_support_alternations([D, D]) == 0
    assert airborne_fraction([L, F, F, D]) == 0.5


def test_straight_walk_applies_every_limit_and_refuses_records_without_metrics():
    ok = {"yaw_max_deg": 19.0, "lateral_max_m": 0.29, "airborne": 0.019}
    assert straight_walk(ok)
    for key, bound in STRAIGHT_LIMITS.items():
        assert not straight_walk({**ok, key: bound * 1.01})
    with pytest.raises(KeyError, match="rerun its trials"):
        straight_walk({"distance": 1.5})
    record = {"challenge": "flat", "fell": False, "distance": 2.0, **ok}
    assert trial_success(record)
    assert not trial_success({**record, "yaw_max_deg": 55.0})  # turned: not a straight walk


def test_the_zmp_walker_walks_straight_on_the_benchmark_robot():
    record = run_trial(Trial("zmp", "flat", 0.0, "", 1000))
    assert set(METRIC_KEYS) <= set(record)
    assert record["success"] and record["distance"] > 1.0
    assert record["yaw_max_deg"] < 10 and record["lateral_max_m"] < 0.15
    assert record["airborne"] <= 0.01 and 1.5 < record["cadence_hz"] < 2.2
    assert record["progress_m"] == pytest.approx(record["distance"], abs=0.05)


class _Turning(Controller):
    """The baseline ZMP walker with a yaw torque on the pelvis: the robot turns as it walks."""

    def reset(self, env) -> None:
        super().reset(env)
        u = env.unwrapped
        u.data.xfrc_applied[u.pelvis, 5] = 0.3


class _Sidestepping(Controller):
    """The baseline ZMP walker placing each footstep 1.5 cm further left."""

    def reset(self, env) -> None:
        params = dataclasses.replace(CLOSED_LOOP_GAIT, lateral_step=0.015)
        self.walker = ZMPWalker.closed_loop(params=params, sole_scale=env.unwrapped.sole_scale)
        self.walker.reset(env.unwrapped.dt)


def test_turning_and_sidestepping_walks_are_not_successes():
    """Both walk more than a metre without a fall, as a pelvis-x score would accept; the
    harness refuses them on the heading and on the lateral drift."""
    trial = Trial("zmp", "flat", 0.0, "", 1000)
    turning = run_trial(trial, _Turning("zmp"))
    assert not turning["fell"] and turning["distance"] > 1.0
    assert turning["yaw_max_deg"] > STRAIGHT_LIMITS["yaw_max_deg"]
    assert turning["airborne"] <= STRAIGHT_LIMITS["airborne"]
    assert not turning["success"]
    sidestep = run_trial(trial, _Sidestepping("zmp"))
    assert not sidestep["fell"] and sidestep["distance"] > 1.0
    assert sidestep["yaw_max_deg"] < STRAIGHT_LIMITS["yaw_max_deg"]
    assert sidestep["lateral_max_m"] > STRAIGHT_LIMITS["lateral_max_m"]
    assert not sidestep["success"]
