"""Bundled reward decompositions and ``make`` / ``make_vec``."""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from rewdecomp.decomposition import Decomposition
from rewdecomp.envs.importing import import_env_module, import_object
from rewdecomp.envs.mujoco import MUJOCO_DECOMPOSITIONS
from rewdecomp.errors import DecompositionError, EnvError
from rewdecomp.wrappers import (
    RewardVector,
    ScalarizeVectorReward,
    has_vector_reward,
    reward_vector,
    vector_reward_decomposition,
)

#: ``builder(unwrapped_env) -> Decomposition`` per env id.
DecompositionBuilder = Callable[[Any], Decomposition]

_REGISTRY: dict[str, DecompositionBuilder] = dict(MUJOCO_DECOMPOSITIONS)

_HOW_TO_DECLARE = """\
To use another env, declare its decomposition in a module (mypkg/envs.py):

    from rewdecomp import Component, Decomposition

    def ctrl_cost(obs, action, next_obs, info):  # a module-level function, not a lambda
        return -float((action**2).sum())

    DECOMP = Decomposition([
        Component("forward", info_key="reward_forward"),  # read from info
        Component("ctrl", fn=ctrl_cost),                  # computed from the transition
        Component("rest", remainder=True),                # reward - the others
    ])

then pass it in: rewdecomp.make("MyEnv-v0", decomposition=DECOMP), or register it once in that
module: rewdecomp.register_decomposition("MyEnv-v0", DECOMP). The rewdecomp command takes
--env mypkg.envs:MyEnv-v0 (imports the module first) and --decomposition mypkg.envs:DECOMP.
See docs/extending.md."""


def bundled_env_ids() -> list[str]:
    """The env ids that :func:`make` knows a decomposition for."""
    return sorted(_REGISTRY)


def register_decomposition(
    env_id: str, decomposition: Decomposition | DecompositionBuilder, overwrite: bool = False
) -> None:
    """Make ``make(env_id)`` use ``decomposition`` (or ``builder(unwrapped_env)``)."""
    if env_id in _REGISTRY and not overwrite:
        raise DecompositionError(
            f"{env_id!r} already has a decomposition; pass overwrite=True to replace it"
        )
    if isinstance(decomposition, Decomposition):
        _REGISTRY[env_id] = functools.partial(_constant, decomposition)
    else:
        _REGISTRY[env_id] = decomposition


def _constant(decomposition: Decomposition, env: Any) -> Decomposition:
    return decomposition


def _no_decomposition(env_id: str) -> DecompositionError:
    return DecompositionError(
        f"rewdecomp has no decomposition for {env_id!r}. Bundled: "
        f"{', '.join(bundled_env_ids())}.\n{_HOW_TO_DECLARE}"
    )


def _builder(env_id: str) -> DecompositionBuilder:
    try:
        return _REGISTRY[env_id]
    except KeyError:
        raise _no_decomposition(env_id) from None


def decomposition_for(env_id: str, env: gym.Env) -> Decomposition:
    """The bundled or registered decomposition of ``env_id``, built for the constructed ``env``."""
    return _builder(env_id)(env.unwrapped)


def resolve_decomposition(
    decomposition: Decomposition | DecompositionBuilder | str | None,
) -> Decomposition | DecompositionBuilder | None:
    """A decomposition, a builder ``builder(unwrapped_env) -> Decomposition``, or the import
    path (``"mypkg.envs:DECOMP"``) of either."""
    value = import_object(decomposition) if isinstance(decomposition, str) else decomposition
    if value is None or isinstance(value, Decomposition) or callable(value):
        return value
    raise DecompositionError(
        f"{decomposition!r} is a {type(value).__name__}, not a Decomposition or a function "
        "builder(unwrapped_env) -> Decomposition"
    )


def make(
    env_id: str,
    decomposition: Decomposition | DecompositionBuilder | str | None = None,
    wrapper_kwargs: dict[str, Any] | None = None,
    **kwargs: Any,
) -> RewardVector:
    """``gym.make(env_id, **kwargs)`` wrapped in :class:`RewardVector` with its decomposition.

    Args:
        env_id: a Gymnasium id. ``"package.module:EnvId"`` imports the module first (where the
            env, and maybe its decomposition, are registered); ``mo-`` ids import MO-Gymnasium.
        decomposition: use this instead of the bundled or registered one: a
            :class:`Decomposition`, a builder ``builder(unwrapped_env) -> Decomposition``, or the
            import path of either (``"mypkg.envs:DECOMP"``). Envs that return a reward vector
            (MO-Gymnasium) are scalarised first and, without a decomposition, get one component
            per entry (r0, r1, ...; see :func:`~rewdecomp.wrappers.from_vector_reward`).
        wrapper_kwargs: passed to :class:`RewardVector` (``atol``, ``rtol``, ``check_sum``).
        **kwargs: passed to ``gym.make`` (e.g. ``render_mode``, ``ctrl_cost_weight``).
    """
    gym_id = import_env_module(env_id)
    builder = resolve_decomposition(decomposition)
    if builder is None:
        builder = _REGISTRY.get(gym_id)
    entry = getattr(gym.registry.get(gym_id), "entry_point", None)
    if isinstance(entry, str) and entry.startswith("mo_gymnasium"):
        kwargs.setdefault("disable_env_checker", True)  # its checker wants a scalar reward
    try:
        env = gym.make(gym_id, **kwargs)
    except gym.error.Error as exc:
        raise EnvError(f"cannot make {env_id!r}: {exc}") from None
    if has_vector_reward(env):
        env = ScalarizeVectorReward(env)
        if builder is None:
            builder = vector_reward_decomposition
    if builder is None:
        env.close()
        raise _no_decomposition(gym_id)
    decomp = builder if isinstance(builder, Decomposition) else builder(env.unwrapped)
    return RewardVector(env, decomp, **(wrapper_kwargs or {}))


def make_vec(
    env_id: str,
    num_envs: int,
    vectorization_mode: str = "sync",
    decomposition: Decomposition | DecompositionBuilder | str | None = None,
    vector_kwargs: dict[str, Any] | None = None,
    **kwargs: Any,
) -> gym.vector.VectorEnv:
    """``num_envs`` copies of :func:`make` in a Gymnasium ``SyncVectorEnv`` or ``AsyncVectorEnv``.

    ``info["reward_vector"]`` then has shape (num_envs, K). ``vector_kwargs`` go to the vector
    env (e.g. ``autoreset_mode``).
    """
    fns: Sequence[Callable[[], gym.Env]] = [
        functools.partial(make, env_id, decomposition, **kwargs) for _ in range(num_envs)
    ]
    if vectorization_mode == "sync":
        return gym.vector.SyncVectorEnv(fns, **(vector_kwargs or {}))
    if vectorization_mode == "async":
        return gym.vector.AsyncVectorEnv(fns, **(vector_kwargs or {}))
    raise ValueError(f"vectorization_mode must be 'sync' or 'async', got {vectorization_mode!r}")


def component_names(env: gym.Env | gym.vector.VectorEnv) -> tuple[str, ...]:
    """The component names of a :class:`RewardVector` env or a vector env of them."""
    if isinstance(env, gym.vector.VectorEnv):
        names = env.get_attr("component_names")
        return tuple(names[0])
    return tuple(env.get_wrapper_attr("component_names"))


def step_reward_vectors(info: dict[str, Any]) -> np.ndarray:
    """The (n_envs, K) reward vectors of the step a vector env just took: the former name of
    :func:`rewdecomp.wrappers.reward_vector`, which reads one env's info too; a copy, never
    the info's own array."""
    return np.array(reward_vector(info))
