"""AIDA's native physics loop gives the Python loop's trajectories to the last bit."""

from __future__ import annotations

import types

import mujoco
import numpy as np
import pytest
from helpers import require_native

from rewdecomp import native_build
from rewdecomp.envs import aida, native_physics
from rewdecomp.envs.aida import AidaWalkEnv


class PythonLoopEnv(AidaWalkEnv):
    native_physics = False


@pytest.fixture(scope="module")
def built():
    require_native(native_physics.load, native_physics.failure, "the native physics loop")


def state(env: AidaWalkEnv) -> list[np.ndarray]:
    d = env.data
    return [d.qpos, d.qvel, d.qacc, d.qacc_warmstart, d.ctrl, d.actuator_force, d.sensordata,
            np.array([d.time])]  # fmt: skip


@pytest.mark.parametrize(
    "kwargs",
    [
        {"com_offset": 0.015, "action_scale": 0.7, "step_reward": "velocity"},
        {"carry_velocity": True, "kp_scale": (0.9, 1.1), "slope_deg": 6.0, "frame_stack": 3},
        {"pushes": [(0.5, (12.0, 0.0, 0.0), 0.2), (1.13, (0.0, -9.0, 0.0), 0.05)]},
        {"random_pushes": {"count": 2, "window": (0.2, 3.0), "force": (20.0, 30.0)}},
    ],
    ids=["v1-like", "slope-carry", "pushes", "random-pushes"],
)
def test_native_physics_equals_the_python_loop_bit_for_bit(built, kwargs, monkeypatch):
    module, calls = native_physics.load(), []

    def counted(name):
        def call(*args):
            calls.append(name)
            getattr(module, name)(*args)

        return call

    native = types.SimpleNamespace(integrate=counted("integrate"), plan=counted("plan"))
    monkeypatch.setattr(native_physics, "load", lambda: native)
    rng = np.random.default_rng(5)
    fast, ref = AidaWalkEnv(**kwargs), PythonLoopEnv(**kwargs)
    for episode in range(3):
        obs_f, _ = fast.reset(seed=episode)
        obs_r, _ = ref.reset(seed=episode)
        np.testing.assert_array_equal(obs_f, obs_r)
        for _ in range(120):
            action = rng.uniform(-0.6, 0.6, 10)
            out_f, out_r = fast.step(action), ref.step(action)
            np.testing.assert_array_equal(out_f[0], out_r[0])
            assert out_f[1:4] == out_r[1:4]
            info_f, info_r = out_f[4], out_r[4]
            assert info_f.keys() == info_r.keys()
            for key, value in info_f.items():
                np.testing.assert_array_equal(value, info_r[key])
            for a, b in zip(state(fast), state(ref), strict=True):
                np.testing.assert_array_equal(a, b)
            if out_f[2] or out_f[3]:
                break
    assert calls.count("integrate") >= 3
    if "pushes" in kwargs or "random_pushes" in kwargs:  # the pushed periods run in Python
        assert calls.count("plan") > calls.count("integrate")
    else:
        assert calls.count("plan") == calls.count("integrate")


def test_native_plan_equals_min_jerk_coeffs_and_eval(built):
    """The native plan against the Python functions over random states, targets and both
    boundary forms, to the last bit (beyond the trajectories above: extreme values too)."""
    module, rng = native_physics.load(), np.random.default_rng(0)
    for carry in (False, True):
        for scale in (1e-3, 1.0, 30.0):
            env = AidaWalkEnv(carry_velocity=carry)
            state, targets = rng.normal(0, scale, (3, 10)), rng.normal(0, scale, 10)
            plan, end = np.empty((6, 10)), np.empty((3, 10))
            module.plan(state, targets, env.dt, env._plan_consts, carry, plan, end)
            vf = (targets - state[0]) / env.dt if carry else 0.0
            ref = aida.min_jerk_coeffs(*state, targets, env.dt, vf)
            np.testing.assert_array_equal(plan, ref)
            np.testing.assert_array_equal(end, np.array(aida.min_jerk_eval(ref, env.dt)))
    with pytest.raises(ValueError, match="plan takes state"):
        module.plan(np.zeros((2, 10)), targets, env.dt, env._plan_consts, False, plan, end)


def test_a_pushed_period_and_the_switch_keep_the_python_loop(built, monkeypatch):
    calls = []
    python_loop = AidaWalkEnv._integrate_python
    monkeypatch.setattr(
        AidaWalkEnv,
        "_integrate_python",
        lambda self, c: calls.append(self.t) or python_loop(self, c),
    )
    env = AidaWalkEnv(pushes=[(0.1, (5.0, 0.0, 0.0), 0.2)])  # periods of 0.04 s: steps 2-7
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.zeros(10))
    assert calls == [2, 3, 4, 5, 6, 7]
    assert not env.data.xfrc_applied.any()
    monkeypatch.setenv("REWDECOMP_NATIVE", "0")
    env = AidaWalkEnv()
    env.reset(seed=0)
    env.step(np.zeros(10))
    assert calls[6:] == [0]


def test_settling_in_one_call_equals_the_step_by_step_loop(monkeypatch):
    env = AidaWalkEnv(com_offset=0.01)
    env.reset(seed=3)
    settled = [a.copy() for a in state(env)]

    def one_at_a_time(m, d, nstep=1):
        for _ in range(nstep):
            mujoco.mj_step(m, d)

    shim = types.SimpleNamespace(**{k: getattr(mujoco, k) for k in dir(mujoco) if k[0] != "_"})
    shim.mj_step = one_at_a_time
    monkeypatch.setattr(aida, "mujoco", shim)
    env.reset(seed=3)
    for a, b in zip(settled, state(env), strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_failed_physics_build_warns_and_the_env_steps_on(monkeypatch, request):
    def no_compiler(*args, **kwargs):
        raise RuntimeError("no C++ compiler found")

    native_build.forget(native_physics.NAME)
    request.addfinalizer(lambda: native_build.forget(native_physics.NAME))
    monkeypatch.setattr("torch.utils.cpp_extension.load", no_compiler)
    env = AidaWalkEnv()
    env.reset(seed=0)
    with pytest.warns(RuntimeWarning, match="no C\\+\\+ compiler.*from Python"):
        env.step(np.zeros(10))
    assert "compiler" in native_physics.failure()
    env.step(np.zeros(10))
