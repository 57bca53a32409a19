import gymnasium as gym
import mujoco
import numpy as np
import pytest

import rewdecomp  # noqa: F401
from rewdecomp.control import GaitParams, ZMPWalker, leg_ik, preview_gains, solve_dare
from rewdecomp.envs.aida import AidaWalkEnv


def test_dare_matches_scipy():
    linalg = pytest.importorskip("scipy.linalg")
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.0], [0.1]])
    Q, R = np.eye(2), np.array([[0.5]])
    np.testing.assert_allclose(
        solve_dare(A, B, Q, R), linalg.solve_discrete_are(A, B, Q, R), rtol=1e-8
    )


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
    env = gym.make("rewdecomp/AidaWalk-v0", duration=12, com_offset=0.01)
    env.reset(seed=seed)
    walker = ZMPWalker(GaitParams())
    walker.reset(env.unwrapped.dt)
    for _ in range(250):  # 10 s at 25 Hz
        _, _, terminated, _, info = env.step(walker.action(env))
        assert not terminated
    assert info["x_position"] >= 1.0
