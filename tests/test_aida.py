import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rewdecomp
from rewdecomp.envs.aida import (
    H0,
    AidaWalkEnv,
    StepByStepAidaWalkEnv,
    min_jerk_coeffs,
    min_jerk_eval,
)

ENV_ID = "rewdecomp/AidaWalk-v0"


def hold(env, targets, steps):
    action = env.unwrapped.targets_to_action(targets)
    for i in range(steps):
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return i, terminated, info
    return steps, False, info


@pytest.mark.heavy
def test_registered_and_check_env():
    env = gym.make(ENV_ID)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (23,)
    assert env.action_space.shape == (10,)
    stacked = gym.make(ENV_ID, frame_stack=3)
    obs, _ = stacked.reset(seed=0)
    assert obs.shape == (69,)
    np.testing.assert_array_equal(obs[:23], obs[46:])  # frames filled with the first at reset


def test_decomposition_through_make_sums_to_reward():
    env = rewdecomp.make(ENV_ID, wrapper_kwargs={"check_sum": "always"})
    assert env.decomposition.names == ("gait", "step", "torque", "height", "orientation", "fall")
    env.reset(seed=0)
    for _ in range(20):
        _, reward, *_, info = env.step(env.action_space.sample())
        assert info["reward_vector"].sum() == pytest.approx(reward)


def test_determinism_per_seed():
    def run(seed):
        env = gym.make(ENV_ID, com_offset=0.015)
        env.reset(seed=seed)
        env.action_space.seed(seed)
        return np.array([env.step(env.action_space.sample())[0] for _ in range(30)])

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def test_stand_pose_holds_10_s_on_flat_ground():
    env = gym.make(ENV_ID, duration=10.0)
    env.reset(seed=0)
    steps, fell, info = hold(env, env.unwrapped.stand, 10_000)
    assert not fell
    assert steps == 249  # truncated at 10 s (250 control steps)
    assert info["pelvis_height"] == pytest.approx(H0, abs=0.005)


def test_stand_pose_holds_on_a_9_degree_slope_with_ankle_compensation():
    env = gym.make(ENV_ID, slope_deg=9, slope_start=-0.5)
    env.reset(seed=0)
    targets = env.unwrapped.stand.copy()
    targets[[3, 8]] -= math.radians(9)  # toes up by the slope angle
    _, fell, _ = hold(env, targets, 250)
    assert not fell


@pytest.mark.parametrize("direction", [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)])
def test_push_topples_the_passive_standing_robot(direction):
    env = gym.make(ENV_ID, pushes=[(1.0, 14.0 * np.array(direction), 0.2)])
    env.reset(seed=0)
    steps, fell, info = hold(env, env.unwrapped.stand, 250)
    assert fell
    assert steps < 100
    assert info["reward_fall"] == -50.0


def test_components_match_their_formulas():
    env = AidaWalkEnv(control_hz=500)  # one physics step per control step
    env.reset(seed=0)
    before = env.data.xpos[env.pelvis, 0]
    info = env.step(env.action_space.sample())[4]
    roll, pitch, _ = env.rpy()
    assert info["reward_height"] == pytest.approx(-abs(env.pelvis_height() - H0))
    assert info["reward_orientation"] == pytest.approx(-(abs(roll) + abs(pitch)))
    assert info["reward_torque"] == pytest.approx(-0.001 * np.abs(env.data.actuator_force).sum())
    assert info["reward_step"] == pytest.approx(env.data.xpos[env.pelvis, 0] - before)
    assert info["reward_fall"] == 0.0
    # A hand-built tilted state: roll 0.2, pitch -0.1.
    q = np.zeros(4)
    mujoco.mju_euler2Quat(q, np.array([0.2, -0.1, 0.0]), "XYZ")  # extrinsic: roll, pitch, yaw
    env.data.qpos[3:7] = q
    mujoco.mj_forward(env.model, env.data)
    np.testing.assert_allclose(env.rpy()[:2], [0.2, -0.1], atol=1e-9)


def test_gait_reward_fires_once_per_single_to_double_transition(monkeypatch):
    env = AidaWalkEnv()
    env.reset(seed=0)
    on = env.foot_threshold[0] * 2
    script = []  # (left force, right force, pelvis x)
    x = 0.0
    for _ in range(2):  # four gaits: left swing, right swing, twice; 0.12 s of single support each
        script += [(on, on, x)]
        for _ in range(3):
            x += 0.01
            script += [(0.0, on, x)]
        script += [(on, on, x)]
        for _ in range(3):
            x += 0.01
            script += [(on, 0.0, x)]
    script += [(on, on, x)]
    script += [(0.0, on, x), (on, on, x)]  # too short a single support: no gait
    rewards = []
    for left, right, px in script:
        env.data.qpos[0] = px
        mujoco.mj_forward(env.model, env.data)
        monkeypatch.setattr(env, "_foot_forces", lambda lr=(left, right): np.array(lr))
        rewards.append(env._gait_event())
    fired = [r for r in rewards if r != 0.0]
    assert len(fired) == 4
    np.testing.assert_allclose(fired, [0.03] * 4, atol=1e-9)  # pelvis x moved since the last gait
    assert rewards[-1] == 0.0


def test_raw_components_stay_within_their_bounds():
    """Before a fall the torque, height, orientation and fall bounds are hard limits (the fall
    test triggers at |roll| or |pitch| > 0.785, so their sum stays below 1.57); the step's
    (0.5 m/s walking) and the gait's (a 15 cm gait) are estimates that a flailing robot exceeds.
    Values beyond a bound normalise to 0 or 1."""
    env = rewdecomp.make(ENV_ID)
    low, high = env.decomposition.low, env.decomposition.high
    hard = np.array([n not in ("step", "gait") for n in env.decomposition.names])
    norm = env.decomposition.normalizer()
    env.reset(seed=1)
    env.action_space.seed(1)
    for _ in range(200):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        vec = info["reward_vector"]
        if not terminated:
            assert np.all(vec[hard] >= low[hard] - 1e-9), vec
            assert np.all(vec[hard] <= high[hard] + 1e-9), vec
        x = norm(vec)
        assert np.all((x >= 0) & (x <= 1))
        if terminated or truncated:
            env.reset()


def test_com_randomisation_moves_the_simulated_com():
    base = AidaWalkEnv()
    base.reset(seed=2)
    moved = AidaWalkEnv(com_offset=0.02)
    moved.reset(seed=2)
    offset = moved.data.xipos[moved.pelvis] - moved.data.xpos[moved.pelvis]
    assert np.linalg.norm(offset) > 1e-3
    assert np.linalg.norm(moved.data.subtree_com[0] - base.data.subtree_com[0]) > 1e-4
    moved.reset(seed=3)
    assert not np.allclose(moved.data.xipos[moved.pelvis] - moved.data.xpos[moved.pelvis], offset)


def test_min_jerk_boundary_conditions():
    c = min_jerk_coeffs(np.array([0.0]), np.array([0.5]), np.array([1.0]), np.array([0.2]), 0.04)
    x0, v0, a0 = min_jerk_eval(c, 0.0)
    xf, vf, af = min_jerk_eval(c, 0.04)
    np.testing.assert_allclose([x0[0], v0[0], a0[0]], [0.0, 0.5, 1.0], atol=1e-9)
    np.testing.assert_allclose([xf[0], vf[0], af[0]], [0.2, 0.0, 0.0], atol=1e-9)


def test_action_zero_is_the_stand_pose_and_the_mapping_round_trips():
    env = AidaWalkEnv()
    np.testing.assert_allclose(env.action_to_targets(np.zeros(10)), env.stand)
    np.testing.assert_allclose(env.action_to_targets(-np.ones(10)), env.low)
    np.testing.assert_allclose(env.action_to_targets(np.ones(10)), env.high)
    rng = np.random.default_rng(0)
    a = rng.uniform(-1, 1, 10)
    np.testing.assert_allclose(env.targets_to_action(env.action_to_targets(a)), a, atol=1e-6)

    scaled = AidaWalkEnv(action_scale=0.5)
    np.testing.assert_allclose(scaled.action_to_targets(np.zeros(10)), scaled.stand)
    t = scaled.action_to_targets(np.full(10, 0.4))
    np.testing.assert_allclose(t, np.clip(scaled.stand + 0.2, scaled.low, scaled.high))
    small = rng.uniform(-0.3, 0.3, 10)  # within every joint's range around the stand pose
    np.testing.assert_allclose(
        scaled.targets_to_action(scaled.action_to_targets(small)), small, atol=1e-6
    )
    assert (scaled.action_to_targets(np.ones(10)) <= scaled.high).all()
    with pytest.raises(ValueError, match="action_scale"):
        AidaWalkEnv(action_scale=0.0)


def test_step_vmax_sets_the_step_bounds():
    step = AidaWalkEnv().decomposition.components[1]
    assert (step.name, step.low, step.high) == ("step", -0.02, 0.02)  # 0.5 m/s over 0.04 s
    slow = AidaWalkEnv(step_vmax=0.2, control_hz=50).decomposition.components[1]
    assert (slow.low, slow.high) == pytest.approx((-0.004, 0.004))  # 0.2 m/s over 0.02 s
    with pytest.raises(ValueError, match="step_vmax"):
        AidaWalkEnv(step_vmax=-1.0)


def test_min_jerk_ends_at_the_given_velocity():
    c = min_jerk_coeffs(
        np.array([0.0]), np.array([0.5]), np.array([1.0]), np.array([0.2]), 0.04, 3.0
    )
    xf, vf, af = min_jerk_eval(c, 0.04)
    np.testing.assert_allclose([xf[0], vf[0], af[0]], [0.2, 3.0, 0.0], atol=1e-9)


def test_vectorised_controls_equal_the_step_by_step_plan():
    """The env evaluates a control period's plan at all its physics steps in one product; the
    physics must match the original loop (one min_jerk_eval per physics step)."""
    rng = np.random.default_rng(3)
    kwargs = {"pushes": [(0.2, (3.0, 0.0, 0.0), 0.2)], "carry_velocity": True, "com_offset": 0.01}
    fast, ref = AidaWalkEnv(**kwargs), StepByStepAidaWalkEnv(**kwargs)
    fast.reset(seed=4)
    ref.reset(seed=4)
    for _ in range(40):
        action = rng.uniform(-0.3, 0.3, 10)
        obs_f, r_f, *_ = fast.step(action)
        obs_r, r_r, *_ = ref.step(action)
        np.testing.assert_allclose(fast.data.qpos, ref.data.qpos, atol=1e-8)
        np.testing.assert_allclose(fast.data.qvel, ref.data.qvel, atol=1e-6)
        np.testing.assert_allclose(obs_f, obs_r, atol=1e-6)
        assert r_f == pytest.approx(r_r, abs=1e-6)


def test_sole_scale_scales_the_soles_and_is_checked():
    from rewdecomp.envs.aida import AidaWalkEnv

    default = AidaWalkEnv(duration=1.0)  # the benchmark robot: 18 x 7 cm soles
    assert default.sole_scale == (1.5, 1.0)
    assert default.model.geom("right_foot_geom").size == pytest.approx([0.09, 0.035, 0.005])
    small = AidaWalkEnv(duration=1.0, sole_scale=1.0)  # the 12 x 7 cm sensitivity variant
    assert small.model.geom("right_foot_geom").size == pytest.approx([0.06, 0.035, 0.005])
    both = AidaWalkEnv(duration=1.0, sole_scale=1.5)
    assert both.model.geom("right_foot_geom").size == pytest.approx([0.09, 0.0525, 0.005])
    longer = AidaWalkEnv(duration=1.0, sole_scale=(2.0, 1.0))
    assert longer.model.geom("left_foot_geom").size == pytest.approx([0.12, 0.035, 0.005])
    assert longer.model.body("left_foot").mass == default.model.body("left_foot").mass
    for bad in (0.1, float("nan"), (1.0, 1.0, 1.0), (1.0, 5.0), "long", [1.0, None]):
        with pytest.raises(ValueError, match="sole_scale must be"):
            AidaWalkEnv(duration=1.0, sole_scale=bad)


def test_straight_terms_pay_the_heading_and_cost_drift_and_flight():
    """AidaWalk-v2's reading of the paper's angles (straight_walk_terms): the step pays
    d cos(psi) on the ground and nothing in flight; the lateral offset costs beyond 10 cm, at
    most 30 cm's worth; the heading costs 1 - cos(psi)."""
    from rewdecomp.envs.aida import LATERAL_FREE, LATERAL_SPAN, straight_walk_terms

    assert straight_walk_terms(0.1, 0.0, 0.0, True) == (0.1, 0.0, 0.0)
    step, lateral, heading = straight_walk_terms(0.1, math.pi / 3, -0.25, True)
    assert step == pytest.approx(0.05) and heading == pytest.approx(0.5)
    assert lateral == pytest.approx(0.25 - LATERAL_FREE)
    assert straight_walk_terms(0.1, 0.0, 2.0, True)[1] == LATERAL_SPAN
    assert straight_walk_terms(0.1, 0.0, 0.0, False)[0] == 0.0  # flight pays nothing


def test_v2_is_v1_with_the_straight_terms():
    v1, v2 = (
        gym.make("rewdecomp/AidaWalk-v1").unwrapped,
        gym.make("rewdecomp/AidaWalk-v2").unwrapped,
    )
    assert v2.straight_terms and not v1.straight_terms
    assert (v2.step_reward, v2.settle_steps, v2.carry_velocity) == (
        v1.step_reward,
        v1.settle_steps,
        v1.carry_velocity,
    )
    bounds = {c.name: (c.low, c.high) for c in v2.decomposition.components}
    assert bounds["height"][0] == pytest.approx(-(H0 + 0.3))
    assert bounds["orientation"][0] == pytest.approx(-(math.pi / 2 + 2))
    assert v2.decomposition.name == "AidaWalk-v2"
    obs1, _ = v1.reset(seed=3)
    obs2, _ = v2.reset(seed=3)
    np.testing.assert_array_equal(obs1, obs2)  # the same robot and physics
    action = np.full(10, 0.1)
    assert np.array_equal(v1.step(action)[0], v2.step(action)[0])


def test_crouch_and_flight_terms_free_the_crouch_and_cost_flight():
    """AidaWalk-v3's changes (crouch_and_flight_terms): the height error costs beyond the free
    band only; a step that ends in flight costs flight_step, one on the ground keeps v2's step;
    flight_step 0 leaves the step as it is."""
    from rewdecomp.envs.aida import crouch_and_flight_terms

    assert crouch_and_flight_terms(0.05, True, 0.2, 0.08, -0.5) == (0.2, 0.0)
    step, height = crouch_and_flight_terms(0.1, False, 0.2, 0.08, -0.5)
    assert step == -0.5 and height == pytest.approx(0.02)
    assert crouch_and_flight_terms(0.1, False, 0.2, 0.0, 0.0) == (0.2, 0.1)


def test_v3_is_v2_with_the_crouch_free_and_flight_costed():
    v2, v3 = (
        gym.make("rewdecomp/AidaWalk-v2").unwrapped,
        gym.make("rewdecomp/AidaWalk-v3").unwrapped,
    )
    assert v3.straight_terms and (v2.height_free, v2.flight_step) == (0.0, 0.0)
    assert v3.height_free == 0.08 and v3.flight_step == -0.5  # -1 x the step bound, v_max
    assert [(c.low, c.high) for c in v2.decomposition.components] == [
        (c.low, c.high) for c in v3.decomposition.components
    ]
    assert v3.decomposition.name == "AidaWalk-v3"
    np.testing.assert_array_equal(v2.reset(seed=3)[0], v3.reset(seed=3)[0])
    # A crouched, dropped robot: the first steps end in flight and pay v2 0, v3 the flight cost.
    for env in (v2, v3):
        env.reset(seed=3)
        env.data.qpos[2] += 0.05
        mujoco.mj_forward(env.model, env.data)
    i2, i3 = (env.step(np.zeros(10))[4] for env in (v2, v3))
    assert not i3["contact"].any()
    assert (i2["reward_step"], i3["reward_step"]) == (0.0, -0.5)
    height_error = -i2["reward_height"]  # no lateral offset yet
    assert i3["reward_height"] == pytest.approx(-max(0.0, height_error - 0.08))
    for bad in ({"height_free": -0.1}, {"height_free": 0.2}, {"flight_cost": 2.0}):
        with pytest.raises(ValueError, match="height_free must lie"):
            AidaWalkEnv(duration=1.0, **bad)
