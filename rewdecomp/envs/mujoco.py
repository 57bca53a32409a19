"""Reward decompositions of Gymnasium's MuJoCo locomotion envs.

Each builder takes the constructed (unwrapped) env and reads its own reward weights, action
bounds and healthy reward, so non-default ``gym.make`` keyword arguments are honoured. Bounds:

- control cost: exact. -w_ctrl * sum_i a_i^2 lies in [-w_ctrl * sum_i max(|low_i|, |high_i|)^2, 0]
  for actions inside the action space (the env does not clip; larger actions are clipped to 0
  after normalisation).
- healthy: exact, [0, healthy_reward].
- contact cost (Ant, Humanoid): exact from the env's clipping ranges (see each builder).
- forward: w_forward * x_velocity in [-w_forward * v_max, w_forward * v_max], where v_max
  (:data:`TOP_SPEED`) is an estimate, not a hard physical limit: about 1.5 times the average
  forward speed of the best published 1M-step policies (tianshou's SAC returns minus the healthy
  reward, over 1,000 steps), rounded up. Faster steps normalise to 1.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from rewdecomp.decomposition import Component, Decomposition
from rewdecomp.envs import mujoco_warnings

mujoco_warnings.install()

#: v_max in m/s used for the forward bound (see the module docstring for how it was chosen).
TOP_SPEED = {"Hopper": 4.0, "Walker2d": 6.0, "HalfCheetah": 18.0, "Ant": 8.0, "Humanoid": 2.0}


def _ctrl_bounds(env: Any) -> tuple[float, float]:
    space = env.action_space
    amax = np.maximum(np.abs(space.low), np.abs(space.high))
    return -float(env._ctrl_cost_weight * np.sum(amax**2)), 0.0


def _forward_bounds(env: Any, family: str) -> tuple[float, float]:
    v = abs(env._forward_reward_weight) * TOP_SPEED[family]
    return -v, v


def _healthy_bounds(env: Any) -> tuple[float, float]:
    return 0.0, float(env._healthy_reward)


def _component(name: str, bounds: tuple[float, float], **source: Any) -> Component:
    return Component(name, low=bounds[0], high=bounds[1], **source)


def _v5_forward_ctrl(env: Any, family: str) -> list[Component]:
    return [
        _component("forward", _forward_bounds(env, family), info_key="reward_forward"),
        _component("ctrl", _ctrl_bounds(env), info_key="reward_ctrl"),
    ]


def hopper_walker_v5(env: Any, family: str) -> Decomposition:
    """Hopper-v5, Walker2d-v5: forward, ctrl, healthy from ``reward_forward``, ``reward_ctrl``,
    ``reward_survive``. v5 pays the healthy reward only while healthy."""
    comps = _v5_forward_ctrl(env, family)
    comps.append(_component("healthy", _healthy_bounds(env), info_key="reward_survive"))
    return Decomposition(comps, name=f"{family}-v5")


def half_cheetah_v5(env: Any) -> Decomposition:
    """HalfCheetah-v5: forward, ctrl from ``reward_forward``, ``reward_ctrl``."""
    return Decomposition(_v5_forward_ctrl(env, "HalfCheetah"), name="HalfCheetah-v5")


def ant_v5(env: Any) -> Decomposition:
    """Ant-v5: forward, ctrl, contact, healthy. The contact cost is
    w_contact * sum(clip(cfrc_ext, lo, hi)^2) over every body's 6 external forces, so it lies in
    [0, w_contact * n * max(lo^2, hi^2)]."""
    lo, hi = env._contact_force_range
    n = env.data.cfrc_ext.size
    contact = env._contact_cost_weight * n * max(lo**2, hi**2)
    comps = _v5_forward_ctrl(env, "Ant")
    comps += [
        _component("contact", (-float(contact), 0.0), info_key="reward_contact"),
        _component("healthy", _healthy_bounds(env), info_key="reward_survive"),
    ]
    return Decomposition(comps, name="Ant-v5")


def humanoid_v5(env: Any) -> Decomposition:
    """Humanoid-v5: forward, ctrl, contact, healthy. The env clips the contact cost to
    ``contact_cost_range`` (default (-inf, 10)), so it lies in [max(lo, 0), hi]."""
    lo, hi = env._contact_cost_range
    comps = _v5_forward_ctrl(env, "Humanoid")
    comps += [
        _component("contact", (-float(hi), -float(max(lo, 0.0))), info_key="reward_contact"),
        _component("healthy", _healthy_bounds(env), info_key="reward_survive"),
    ]
    return Decomposition(comps, name="Humanoid-v5")


def _v4_forward(obs: Any, action: Any, next_obs: Any, info: Any, weight: float) -> float:
    return weight * info["x_velocity"]


def _v4_ctrl(obs: Any, action: Any, next_obs: Any, info: Any, weight: float) -> float:
    return -(weight * np.sum(np.square(action)))  # same arithmetic (and dtype) as the env


def hopper_walker_v4(env: Any, family: str) -> Decomposition:
    """Hopper-v4, Walker2d-v4 (the reward of the paper's v3 envs): these put no reward terms in
    ``info``, so forward = w_forward * info["x_velocity"], ctrl = -w_ctrl * sum(a^2) from the
    action as passed to the env, and healthy is the remainder reward - forward - ctrl. With
    ``terminate_when_unhealthy=True`` (the default) v4 pays the healthy reward on every step,
    the terminal one included."""
    forward = functools.partial(_v4_forward, weight=env._forward_reward_weight)
    ctrl = functools.partial(_v4_ctrl, weight=env._ctrl_cost_weight)
    comps = [
        _component("forward", _forward_bounds(env, family), fn=forward),
        _component("ctrl", _ctrl_bounds(env), fn=ctrl),
        _component("healthy", _healthy_bounds(env), remainder=True),
    ]
    return Decomposition(comps, name=f"{family}-v4")


def half_cheetah_v4(env: Any) -> Decomposition:
    """HalfCheetah-v4: forward, ctrl from ``reward_run``, ``reward_ctrl``."""
    comps = [
        _component("forward", _forward_bounds(env, "HalfCheetah"), info_key="reward_run"),
        _component("ctrl", _ctrl_bounds(env), info_key="reward_ctrl"),
    ]
    return Decomposition(comps, name="HalfCheetah-v4")


def aida(env: Any) -> Decomposition:
    """rewdecomp/AidaWalk-v0 to -v3: the six components (rewdecomp.envs.aida)."""
    return env.decomposition


MUJOCO_DECOMPOSITIONS = {
    "rewdecomp/AidaWalk-v0": aida,
    "rewdecomp/AidaWalk-v1": aida,
    "rewdecomp/AidaWalk-v2": aida,
    "rewdecomp/AidaWalk-v3": aida,
    "Hopper-v5": functools.partial(hopper_walker_v5, family="Hopper"),
    "Walker2d-v5": functools.partial(hopper_walker_v5, family="Walker2d"),
    "HalfCheetah-v5": half_cheetah_v5,
    "Ant-v5": ant_v5,
    "Humanoid-v5": humanoid_v5,
    "Hopper-v4": functools.partial(hopper_walker_v4, family="Hopper"),
    "Walker2d-v4": functools.partial(hopper_walker_v4, family="Walker2d"),
    "HalfCheetah-v4": half_cheetah_v4,
}
