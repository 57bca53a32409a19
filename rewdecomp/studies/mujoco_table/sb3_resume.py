"""Exact, pickle-free checkpoints of Stable-Baselines3's TD3 and SAC, for the peer runs.

SB3's own ``save`` / ``save_replay_buffer`` write pickles, which this project does not load. This
module captures what an SB3 off-policy run needs to continue bit for bit, as tensors, numbers and
strings that :func:`rewdecomp.training.checkpoint.load_checkpoint` reads with
``weights_only=True``:

- the networks (``policy.state_dict()``: actor, critics, targets) and every optimizer, SAC's
  entropy coefficient and its optimizer;
- the replay buffer's filled rows and its position;
- the counters SB3's loop reads (``num_timesteps``, ``_n_updates``, ``_episode_num``), the last
  observation and episode-start flags;
- every RNG an SB3 step draws from: NumPy's and Python's global ones (replay sampling and
  exploration noise), torch's (SAC's actions, TD3's target noise), the action space's (random
  warm-up actions) and the training env's, with the env's simulator state
  (:func:`rewdecomp.envs.snapshot.snapshot_env`).

The training env must be a ``DummyVecEnv`` over one Gymnasium MuJoCo env, without SB3's
``Monitor`` (it keeps episode statistics that only SB3's logger reads). Training continues with
``model.learn(n, reset_num_timesteps=False)``; ``learn`` called in chunks that way equals one call
for the whole budget (tests/test_sb3_baseline.py checks both).
"""

from __future__ import annotations

import random
from typing import Any

import numpy as np
import torch

from rewdecomp.envs.snapshot import restore_env, snapshot_env
from rewdecomp.errors import CheckpointError
from rewdecomp.training.seeding import (
    generator_state,
    restore_generator,
    restore_torch_rng,
    torch_rng_state,
)

__all__ = ["load_sb3_state", "sb3_state"]

_BUFFER_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def _optimizers(model: Any) -> dict[str, torch.optim.Optimizer]:
    out = {"actor": model.actor.optimizer, "critic": model.critic.optimizer}
    if getattr(model, "ent_coef_optimizer", None) is not None:
        out["ent_coef"] = model.ent_coef_optimizer
    return out


def _single_env(model: Any) -> Any:
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    vec = model.get_env()
    if not isinstance(vec, DummyVecEnv) or vec.num_envs != 1:
        raise CheckpointError(
            f"an SB3 checkpoint needs a DummyVecEnv over one env, got {type(vec).__name__} "
            f"with {getattr(vec, 'num_envs', '?')} envs"
        )
    env = vec.envs[0]
    if isinstance(env, Monitor):
        raise CheckpointError(
            "the SB3 training env is wrapped in Monitor, whose episode statistics a checkpoint "
            "does not keep; pass DummyVecEnv([lambda: gym.make(env_id)]) to the model"
        )
    return env


def _numpy_global_state() -> dict[str, Any]:
    name, keys, pos, has_gauss, cached = np.random.get_state()  # noqa: NPY002 (SB3 draws from it)
    return {
        "name": name,
        "keys": keys.astype(np.int64),
        "pos": int(pos),
        "has_gauss": int(has_gauss),
        "cached": float(cached),
    }


def _restore_numpy_global(state: dict[str, Any]) -> None:
    keys = np.asarray(state["keys"]).astype(np.uint32)
    np.random.set_state(  # noqa: NPY002
        (state["name"], keys, int(state["pos"]), int(state["has_gauss"]), float(state["cached"]))
    )


def _python_random_state() -> dict[str, Any]:
    version, internal, gauss = random.getstate()
    return {"version": version, "internal": list(internal), "gauss": gauss}


def _restore_python_random(state: dict[str, Any]) -> None:
    random.setstate(
        (int(state["version"]), tuple(int(v) for v in state["internal"]), state["gauss"])
    )


def sb3_state(model: Any) -> dict[str, Any]:
    """Everything an SB3 TD3/SAC ``model`` needs to continue its training exactly."""
    env = _single_env(model)
    buffer = model.replay_buffer
    rows = buffer.buffer_size if buffer.full else buffer.pos
    state: dict[str, Any] = {
        "class": type(model).__name__,
        "policy": model.policy.state_dict(),
        "optimizers": {k: opt.state_dict() for k, opt in _optimizers(model).items()},
        "buffer": {
            "pos": int(buffer.pos),
            "full": bool(buffer.full),
            **{f: np.array(getattr(buffer, f)[:rows]) for f in _BUFFER_FIELDS},
        },
        "counters": {
            "num_timesteps": int(model.num_timesteps),
            "n_updates": int(model._n_updates),
            "episode_num": int(model._episode_num),
        },
        "last_obs": np.array(model._last_obs),
        "last_episode_starts": np.array(model._last_episode_starts),
        "rng": {
            "numpy_global": _numpy_global_state(),
            "python": _python_random_state(),
            "torch": torch_rng_state(),
            "action_space": generator_state(model.action_space.np_random),
        },
        "env": snapshot_env(env),
    }
    if getattr(model, "log_ent_coef", None) is not None:
        state["log_ent_coef"] = model.log_ent_coef.detach().clone()
    return state


def load_sb3_state(model: Any, state: dict[str, Any]) -> None:
    """Put a freshly built ``model`` (same class, settings and env as the saved one) into the
    saved state; then ``model.learn(n, reset_num_timesteps=False)`` continues the run."""
    if state["class"] != type(model).__name__:
        raise CheckpointError(
            f"the checkpoint holds an SB3 {state['class']}, the model is a {type(model).__name__}"
        )
    env = _single_env(model)
    model.policy.load_state_dict(state["policy"])
    optimizers = _optimizers(model)
    if set(optimizers) != set(state["optimizers"]):
        raise CheckpointError(
            f"the checkpoint has optimizers {sorted(state['optimizers'])}, the model "
            f"{sorted(optimizers)}"
        )
    for name, opt in optimizers.items():
        opt.load_state_dict(state["optimizers"][name])
    if "log_ent_coef" in state:
        with torch.no_grad():
            model.log_ent_coef.copy_(state["log_ent_coef"])

    buffer, saved = model.replay_buffer, state["buffer"]
    for field in _BUFFER_FIELDS:
        rows = np.asarray(saved[field])
        target = getattr(buffer, field)
        if rows.shape[1:] != target.shape[1:] or len(rows) > len(target):
            raise CheckpointError(
                f"the checkpoint's replay buffer field {field} has shape {rows.shape}, the "
                f"model's buffer {target.shape}"
            )
        target[: len(rows)] = rows
    buffer.pos, buffer.full = int(saved["pos"]), bool(saved["full"])

    counters = state["counters"]
    model.num_timesteps = int(counters["num_timesteps"])
    model._n_updates = int(counters["n_updates"])
    model._episode_num = int(counters["episode_num"])

    model.get_env().reset()  # Gymnasium's order check wants one reset before a step
    restore_env(env, state["env"])
    model._last_obs = np.asarray(state["last_obs"]).copy()
    model._last_episode_starts = np.asarray(state["last_episode_starts"]).copy()

    rng = state["rng"]
    _restore_numpy_global(rng["numpy_global"])
    _restore_python_random(rng["python"])
    restore_torch_rng(rng["torch"])
    restore_generator(model.action_space.np_random, rng["action_space"])
