import gymnasium as gym
import mujoco
import numpy as np
import pytest

import rewdecomp  # noqa: F401
from rewdecomp.control import GaitParams, ZMPWalker, leg_ik, preview_gains, solve_dare
from rewdecomp.control import zmp_feedback as fb
from rewdecomp.envs.aida import AidaWalkEnv
from rewdecomp.studies.aida.challenges import Trial, run_trial


def test_dare_solves_the_riccati_equation():
    """No scipy needed: the residual of the equation, and the scalar case's closed form."""
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.0], [0.1]])
    Q, R = np.eye(2), np.array([[0.5]])
    P = solve_dare(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    np.testing.assert_allclose(A.T @ P @ A - A.T @ P @ B @ K + Q, P, rtol=1e-9, atol=1e-9)
    a, b, q, r = 1.1, 0.5, 2.0, 0.3
    lin = r * (1 - a * a) - q * b * b
    closed = (-lin + np.sqrt(lin * lin + 4 * b * b * q * r)) / (2 * b * b)
    got = solve_dare(np.array([[a]]), np.array([[b]]), np.array([[q]]), np.array([[r]]))
    np.testing.assert_allclose(got[0, 0], closed, rtol=1e-9)


def test_preview_control_tracks_the_zmp_reference_in_the_model():
    walker = ZMPWalker()
    walker.reset(0.04)
    zmp = []
    for _ in range(600):
        walker._advance()
        zmp.append((walker.gains.C @ walker.state)[0])
    err = np.array(zmp) - walker.ref[1:601]
    rms = np.sqrt((err**2).mean(axis=0))
    assert np.all(rms < 0.005), rms


def test_preview_gains_decay():
    gains = preview_gains(0.227, 0.01, 100)
    assert abs(gains.Gp[-1]) < 0.01 * np.abs(gains.Gp).max()


def test_leg_ik_puts_the_sole_where_asked():
    env = AidaWalkEnv()
    env.reset(seed=0)
    m, d = env.model, env.data
    targets = {"left": np.array([0.03, 0.05, -0.27]), "right": np.array([-0.02, -0.035, -0.25])}
    for side, y in (("left", 0.04), ("right", -0.04)):
        q = leg_ik(targets[side], np.array([0.0, y, -0.055]))
        offset = 0 if side == "left" else 5
        d.qpos[env.qadr[offset : offset + 5]] = q
    d.qpos[3:7] = [1, 0, 0, 0]
    mujoco.mj_forward(m, d)
    for side in ("left", "right"):
        foot = env.feet[0 if side == "left" else 1]
        sole = d.geom_xpos[foot] - d.geom_xmat[foot].reshape(3, 3) @ np.array([0, 0, 0.005])
        np.testing.assert_allclose(sole - d.xpos[env.pelvis], targets[side], atol=1e-6)
        np.testing.assert_allclose(d.geom_xmat[foot].reshape(3, 3), np.eye(3), atol=1e-6)  # flat


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_zmp_walker_walks_a_metre_in_10_s(seed):
    """The open-loop walker on the 12 x 7 cm robot it was tuned on (on the benchmark robot's
    longer soles it falls in some trials: docs/results/aida)."""
    env = gym.make("rewdecomp/AidaWalk-v0", duration=12, com_offset=0.01, sole_scale=1.0)
    env.reset(seed=seed)
    walker = ZMPWalker(GaitParams())
    walker.reset(env.unwrapped.dt)
    for _ in range(250):  # 10 s at 25 Hz
        _, _, terminated, _, info = env.step(walker.action(env))
        assert not terminated
    assert info["x_position"] >= 1.0


def test_dcm_and_its_prediction():
    w = fb.omega(0.227)
    assert w == pytest.approx(np.sqrt(9.81 / 0.227))
    np.testing.assert_allclose(fb.dcm(np.array([0.1, 0.0]), np.array([w, -w]), w), [1.1, -1.0])
    e = np.array([0.01, -0.02])
    np.testing.assert_allclose(fb.predicted_dcm_error(e, w, 0.2), e * np.exp(0.2 * w))
    np.testing.assert_allclose(fb.predicted_dcm_error(e, w, -1.0), e)


def test_step_adjustment_deadband_and_bounds():
    g = fb.FeedbackGains(deadband=0.02, horizon=0.1, step_x=(-0.05, 0.07))
    w = fb.omega(0.21)
    np.testing.assert_allclose(fb.step_adjustment(np.array([0.015, -0.02]), w, 0.3, g, (-1, 1)), 0)
    d = fb.step_adjustment(np.array([0.03, 0.03]), w, 0.3, g, (-1.0, 0.005))
    np.testing.assert_allclose(d, [0.01 * np.exp(0.1 * w), 0.005])  # horizon, lateral room
    assert fb.step_adjustment(np.array([0.5, 0.0]), w, 0.3, g, (-1, 1))[0] == 0.07


def test_landing_time_and_clock_rate():
    """tau* = min_i ln(reach_i / |e_i|) / omega; rate = clip(tau_plan / tau*, 1, max_rate)."""
    w = fb.omega(0.21)
    e, reach = np.array([0.01, -0.02]), np.array([0.08, 0.04])
    assert fb.landing_time(e, w, reach) == pytest.approx(min(np.log(8), np.log(2)) / w)
    assert fb.landing_time(np.array([0.01, 0.0]), w, reach) == pytest.approx(np.log(8) / w)
    assert fb.landing_time(np.zeros(2), w, reach) == np.inf
    assert fb.landing_time(np.array([0.1, 0.0]), w, reach) == 0.0  # out of reach already
    assert fb.clock_rate(0.3, 0.2, 2.5) == pytest.approx(1.5)
    assert fb.clock_rate(0.3, 0.05, 2.5) == 2.5
    assert fb.clock_rate(0.3, 1.0, 2.5) == 1.0
    assert fb.clock_rate(0.3, 0.0, 2.5) == 2.5


def test_deadband_and_error_bias():
    np.testing.assert_allclose(fb.deadband(np.array([0.03, -0.01]), 0.025), [0.005, 0.0])
    b, e = np.zeros(2), np.array([0.02, -0.04])
    np.testing.assert_allclose(fb.error_bias(b, e, 0.04, 1.0), 0.04 * e)
    for _ in range(500):  # 20 s: a constant error is all bias
        b = fb.error_bias(b, e, 0.04, 1.0)
    np.testing.assert_allclose(b, e, atol=1e-6)


def test_first_closed_loop_gains():
    g = fb.FeedbackGains.first()
    assert (g.touchdown, g.bias_time, g.max_rate) == (0.0, 0.0, 1.0)
    walker = ZMPWalker.first_closed_loop()
    assert walker.p.step_width == 0.08 and walker.feedback == g
    assert ZMPWalker.closed_loop().p.step_width == 0.13
    assert ZMPWalker.second_closed_loop().p.step_width == 0.11


def test_lowest_sole_points_of_the_stand_pose():
    env = AidaWalkEnv()
    env.reset(seed=0)
    est = fb.KinematicCoM()
    frame = env._frame()
    est.com_minus_soles(frame[:10], frame[10:14])
    low = est.lowest_sole_points()
    assert abs(low[0] - low[1]) < 1e-3  # both soles flat on the ground


def test_unpushed_walking_takes_no_early_landing():
    """On flat ground the early landing stays off: the walk is the one without it, action for
    action, and the plan clock keeps real time."""
    env = gym.make("rewdecomp/AidaWalk-v1", com_offset=0.01)
    obs, _ = env.reset(seed=1)
    walker = ZMPWalker.closed_loop()
    without = ZMPWalker.closed_loop(fb.FeedbackGains(touchdown=0.0))
    walker.reset(env.unwrapped.dt)
    without.reset(env.unwrapped.dt)
    for _ in range(250):
        a = walker.action(env, obs)
        np.testing.assert_array_equal(a, without.action(env, obs))
        obs, _, terminated, *_ = env.step(a)
        assert not terminated
    assert len(walker.touchdowns) >= 15
    assert all(abs(plan - real) < 1e-9 for _, plan, real in walker.touchdowns)


#: The harness's left 6 N push trial, seed 0: (start s, force N, duration s).
PUSH, PUSH_SEED = (3.652, [0.0, 6.0, 0.0], 0.2), 0


def test_pushed_swing_foot_lands_early():
    """A 6 N sideward push in a single support: the swing foot comes down before the plan's
    touchdown, the plan jumps to it, and the walker recovers."""
    env = gym.make("rewdecomp/AidaWalk-v1", com_offset=0.01, duration=8.0, pushes=[PUSH])
    obs, _ = env.reset(seed=PUSH_SEED)
    walker = ZMPWalker.closed_loop()
    walker.reset(env.unwrapped.dt)
    for _ in range(200):
        obs, _, terminated, *_ = env.step(walker.action(env, obs))
        assert not terminated
    before = [(p, r) for _, p, r in walker.touchdowns if r < PUSH[0]]
    assert all(abs(p - r) < 1e-9 for p, r in before)
    early = [p - r for _, p, r in walker.touchdowns if r >= PUSH[0]]
    assert max(early) > 0.04  # at least one control period early


def test_kinematic_com_matches_the_simulated_com():
    env = AidaWalkEnv()
    env.reset(seed=0)
    walker = ZMPWalker.closed_loop()
    walker.reset(env.dt)
    for _ in range(40):
        env.step(walker.action(env))
    d = env.data
    frame = env._frame()
    rel = walker.estimator.com_minus_soles(frame[:10], frame[10:14])
    for k, foot in enumerate(env.feet):
        sole = d.geom_xpos[foot] - d.geom_xmat[foot].reshape(3, 3)[:, 2] * 0.005
        np.testing.assert_allclose(rel[k], d.subtree_com[env.pelvis] - sole, atol=2e-3)


def test_feedback_with_zero_gains_is_the_open_loop_walker():
    env = gym.make("rewdecomp/AidaWalk-v1", com_offset=0.01)
    obs, _ = env.reset(seed=3)
    zero = fb.FeedbackGains(step_gain=0.0, com_gain=0.0, tilt_gain=(0.0, 0.0), touchdown=0.0)
    open_loop, closed = ZMPWalker(), ZMPWalker(feedback=zero)
    open_loop.reset(env.unwrapped.dt)
    closed.reset(env.unwrapped.dt)
    assert open_loop.feedback is None and open_loop.estimator is None
    for _ in range(100):
        a = open_loop.action(env, obs)
        np.testing.assert_array_equal(a, closed.action(env, obs))
        obs, *_ = env.step(a)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_closed_loop_walker_walks_a_metre_in_10_s(seed):
    env = gym.make("rewdecomp/AidaWalk-v1", duration=12, com_offset=0.01)
    obs, _ = env.reset(seed=seed)
    walker = ZMPWalker.closed_loop()
    walker.reset(env.unwrapped.dt)
    for _ in range(250):  # 10 s at 25 Hz
        obs, _, terminated, _, info = env.step(walker.action(env, obs))
        assert not terminated
    assert info["x_position"] >= 1.0


def test_closed_loop_walker_survives_a_push_the_open_loop_one_does_not():
    trial = Trial("zmp", "push", 10.0, "backward", 0)
    assert run_trial(trial)["success"]
    assert not run_trial(Trial("zmp-open", "push", 10.0, "backward", 0))["success"]


def test_closed_loop_on_wider_soles_keeps_the_clearance_between_the_feet():
    from rewdecomp.control.zmp import CLOSED_LOOP_GAIT, ZMPWalker
    from rewdecomp.control.zmp_feedback import FeedbackGains

    spec = ZMPWalker.closed_loop()
    assert spec.p.step_width == CLOSED_LOOP_GAIT.step_width
    assert spec.feedback.min_width == FeedbackGains().min_width
    wide = ZMPWalker.closed_loop(sole_scale=(2.0, 1.5))
    assert wide.p.step_width == pytest.approx(CLOSED_LOOP_GAIT.step_width + 0.035)
    assert wide.feedback.min_width == pytest.approx(FeedbackGains().min_width + 0.035)
    assert wide.estimator.model.geom("right_foot_geom").size[:2] == pytest.approx([0.12, 0.0525])
    longer = ZMPWalker.closed_loop(sole_scale=(2.0, 1.0))
    assert longer.p.step_width == CLOSED_LOOP_GAIT.step_width
