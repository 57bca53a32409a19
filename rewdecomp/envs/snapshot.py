"""Exact snapshots of a running env, so that a checkpoint taken mid-episode resumes bit for bit:
the simulator state of a MuJoCo env (MuJoCo's mjSTATE_INTEGRATION: everything a step depends
on, warm-start included), the env's RNG, what the env itself keeps, and the state of the
wrappers above it (time limit, frame stack, reward vector). Plain numbers, lists and NumPy
arrays only.

Supported: Gymnasium's MuJoCo envs (and subclasses such as MO-Gymnasium's), whose whole state
is the simulator's and the RNG's, and any env that says what else it keeps by two methods,
``episode_state()`` (a dict of arrays and numbers) and ``restore_episode_state(state)``: the
bundled :class:`rewdecomp.envs.aida.AidaWalkEnv` (its planner, gait detector, frames and
randomised model fields; its simulator state is stored here, as it has ``model`` and
``data``), or a user's pure-Python env (its whole state in those two methods). Another env may
keep state (a controller's plan, contact history) that no snapshot here would capture, so it
raises :class:`SnapshotUnsupportedError` with the reason instead of resuming inexactly.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from rewdecomp.errors import SnapshotUnsupportedError
from rewdecomp.wrappers import RewardVector

__all__ = ["SnapshotUnsupportedError", "restore_env", "snapshot_env"]

_STATELESS = (
    "PassiveEnvChecker",
    "OrderEnforcing",
    "FlattenObservation",
    "ScalarizeVectorReward",
    "EnvCompatibility",
)


def _chain(env: gym.Env) -> list[gym.Env]:
    out = [env]
    while isinstance(out[-1], gym.Wrapper):
        out.append(out[-1].env)
    return out


def _keeps_episode_state(base: gym.Env) -> bool:
    return callable(getattr(base, "episode_state", None)) and callable(
        getattr(base, "restore_episode_state", None)
    )


def _check_supported(base: gym.Env) -> None:
    from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

    if isinstance(base, MujocoEnv) or _keeps_episode_state(base):
        return
    raise SnapshotUnsupportedError(
        f"{type(base).__name__} is not one of Gymnasium's MuJoCo envs, whose whole state is "
        "the simulator's and the RNG's, nor an env with episode_state() and "
        "restore_episode_state() (docs/extending.md)"
    )


def _mujoco(base: gym.Env) -> bool:
    import mujoco

    return isinstance(getattr(base, "model", None), mujoco.MjModel) and isinstance(
        getattr(base, "data", None), mujoco.MjData
    )


def snapshot_env(env: gym.Env) -> dict[str, Any]:
    """The state of ``env`` (outermost wrapper first) and everything under it."""
    import mujoco

    base = env.unwrapped
    _check_supported(base)
    physics = None
    if _mujoco(base):
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        physics = np.empty(mujoco.mj_stateSize(base.model, spec))
        mujoco.mj_getState(base.model, base.data, physics, spec)
    wrappers: list[dict[str, Any]] = []
    for w in _chain(env)[:-1]:
        name = type(w).__name__
        if isinstance(w, RewardVector):
            wrappers.append(w.get_state())
        elif isinstance(w, gym.wrappers.TimeLimit):
            wrappers.append({"elapsed": int(w._elapsed_steps or 0)})
        elif isinstance(w, gym.wrappers.FrameStackObservation):
            wrappers.append({"frames": [np.asarray(f).copy() for f in w.obs_queue]})
        elif name in _STATELESS:
            wrappers.append({})
        else:
            raise SnapshotUnsupportedError(f"cannot snapshot the state of wrapper {name}")
    out: dict[str, Any] = {"rng": base.np_random.bit_generator.state, "wrappers": wrappers}
    if physics is not None:
        out["physics"] = physics
    if _keeps_episode_state(base):
        out["episode"] = base.episode_state()
    return out


def restore_env(env: gym.Env, state: dict[str, Any]) -> None:
    """Put ``env`` (built and reset the same way) into the snapshot's state. Arrays may arrive
    as any array-like (a checkpoint stores them as tensors). A snapshot that does not fit the
    env is refused before anything changes."""
    import mujoco

    base = env.unwrapped
    _check_supported(base)
    chain = _chain(env)[:-1]
    if len(chain) != len(state["wrappers"]):
        raise SnapshotUnsupportedError(
            f"the env has {len(chain)} wrappers, the snapshot {len(state['wrappers'])}"
        )
    physics = None
    if _mujoco(base):
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        size = mujoco.mj_stateSize(base.model, spec)
        physics = np.asarray(state.get("physics", ()), np.float64)
        if physics.shape != (size,):
            raise SnapshotUnsupportedError(
                f"the snapshot's simulator state has {physics.size} numbers, this env's "
                f"{size}: it was taken of another model"
            )
    if _keeps_episode_state(base):
        if "episode" not in state:
            raise SnapshotUnsupportedError(
                f"the snapshot holds no episode state, which {type(base).__name__} needs"
            )
        base.restore_episode_state(state["episode"])  # first: its model fields shape mj_forward
    if physics is not None:
        mujoco.mj_setState(base.model, base.data, physics, spec)
        mujoco.mj_forward(base.model, base.data)
    base.np_random.bit_generator.state = state["rng"]
    for w, ws in zip(chain, state["wrappers"]):
        if isinstance(w, RewardVector):
            w.set_state(ws)
        elif isinstance(w, gym.wrappers.TimeLimit):
            w._elapsed_steps = int(ws["elapsed"])
        elif isinstance(w, gym.wrappers.FrameStackObservation):
            w.obs_queue.clear()
            w.obs_queue.extend(np.asarray(f).copy() for f in ws["frames"])
