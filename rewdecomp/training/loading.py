"""What loading and resuming a run need besides the agent itself: which class loads a
checkpoint, which env it records, whether a saved run can continue with given settings, and
torch's thread count. This module sits below the agent's and knows it only by the attributes
it reads."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from typing import Any, Protocol

import torch

from rewdecomp.envs.loop_faults import loop_faults_setting
from rewdecomp.envs.push_training import random_pushes_setting
from rewdecomp.envs.recipe import EnvRecipe
from rewdecomp.errors import CheckpointError, ConfigError
from rewdecomp.training.config import BaseConfig
from rewdecomp.training.registry import algorithm_class, algorithm_info, label


class SavedRun(Protocol):
    """What :func:`resume_mismatch` reads of an agent."""

    algo: str
    PRESET: dict[str, Any]
    config: BaseConfig
    env_recipe: EnvRecipe | None
    env_id: str
    seed: int


#: Settings that change only when a run evaluates and what it writes, not what it learns (a test
#: trains with other values and gets the same parameters): a resumed run may take new values
#: (:func:`adopt_free_settings`), and :func:`resume_mismatch` does not count them.
FREE_ON_RESUME = ("keep_policies", "eval_every", "checkpoint_every")


#: Settings a run continued from another's checkpoint (``OffPolicyAgent.continue_from``) may
#: change: how it learns from there on, not what it learns with (networks, heads, observations,
#: rewards, env, buffer). A fine-tuning phase lowers the learning rates or the exploration noise.
TUNABLE_ON_CONTINUE = (
    *FREE_ON_RESUME,
    *("actor_lr", "critic_lr", "alpha_lr", "noise_sigma", "policy_noise", "noise_clip", "tau"),
    *("batch_size", "updates_per_step", "eval_episodes", "log_every"),
)
#: Env settings (``env.NAME`` overrides) a continued run may change, each with the kind of value
#: it takes: the domain-randomisation ranges of the bundled envs, so that a fine-tuning phase can
#: train on harder draws (a curriculum). What the actions, observations and rewards mean stays
#: the checkpoint's.
ENV_TUNABLE_ON_CONTINUE = {
    "com_offset": "distance",
    "mass_scale": "range",
    "kp_scale": "range",
    "friction_range": "range",
    "loop_faults": "faults",
    "random_pushes": "pushes",
}
ENV_PREFIX = "env."
#: The reader of each env option kind of :data:`ENV_TUNABLE_ON_CONTINUE` (``deploy``,
#: ``benchmark``, a JSON object's text or a mapping of the option's fields).
_OPTION_READERS = {"faults": loop_faults_setting, "pushes": random_pushes_setting}
#: What each kind of :data:`ENV_TUNABLE_ON_CONTINUE` value must be, as the error says it.
_ENV_EXPECTED = {
    "distance": "a distance of at least 0 (m)",
    "range": "null or a range [low, high] with 0 <= low <= high",
}


def continued_config(saved: BaseConfig, overrides: Mapping[str, Any]) -> BaseConfig:
    """``saved`` with the ``overrides`` a continued run asks for: keys of
    :data:`TUNABLE_ON_CONTINUE`, and ``env.NAME`` keys of :data:`ENV_TUNABLE_ON_CONTINUE` that
    set ``env_kwargs[NAME]`` (a string value is read as JSON: ``0.025``, ``[0.9, 1.1]``).
    Anything else is refused, naming what may change."""
    env = {k[len(ENV_PREFIX) :]: v for k, v in overrides.items() if k.startswith(ENV_PREFIX)}
    rest = {k: v for k, v in overrides.items() if not k.startswith(ENV_PREFIX)}
    name = type(saved).__name__
    unknown = sorted(k for k in rest if not hasattr(saved, k))
    if unknown:
        raise ConfigError(f"{name} has no settings {unknown}")
    fixed = sorted(k for k in rest if k not in TUNABLE_ON_CONTINUE)
    fixed += sorted(ENV_PREFIX + k for k in env if k not in ENV_TUNABLE_ON_CONTINUE)
    if fixed:
        tunable = [k for k in TUNABLE_ON_CONTINUE if hasattr(saved, k)]
        tunable += [ENV_PREFIX + k for k in ENV_TUNABLE_ON_CONTINUE]
        raise ConfigError(
            f"a continued run keeps what it learns with; it cannot change {fixed}. It may "
            f"change {tunable}"
        )
    if env:
        rest["env_kwargs"] = {**saved.env_kwargs, **{k: _env_value(k, v) for k, v in env.items()}}
    return saved.replace(**rest)


def continued_changes(before: BaseConfig, after: BaseConfig) -> dict[str, list[Any]]:
    """``key -> [before, after]`` for each setting (``env.NAME`` for an env setting) that a
    continued run changed."""
    old, new = before.to_dict(), after.to_dict()
    changed = {k: [old[k], new[k]] for k in new if k != "env_kwargs" and old[k] != new[k]}
    old_env, new_env = before.env_kwargs, after.env_kwargs
    for k in sorted(set(old_env) | set(new_env)):
        if old_env.get(k) != new_env.get(k):
            changed[ENV_PREFIX + k] = [old_env.get(k), new_env.get(k)]
    return changed


def _env_value(key: str, value: Any) -> Any:
    """An ``env.NAME`` value checked against its kind in :data:`ENV_TUNABLE_ON_CONTINUE`: an
    env option by its setting reader (:data:`_OPTION_READERS`, which also takes the option's
    preset word), any other value read as JSON if a string (:data:`_ENV_EXPECTED`)."""
    kind = ENV_TUNABLE_ON_CONTINUE[key]
    if kind in _OPTION_READERS:
        return _OPTION_READERS[kind](value, f"{ENV_PREFIX}{key}")
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except json.JSONDecodeError as exc:
            raise ConfigError(
                f"{ENV_PREFIX}{key}={value!r} is not a JSON value (a number, or a list such as "
                "[0.9, 1.1])"
            ) from exc
    if kind == "distance":
        ok = _is_number(value) and value >= 0
    else:
        ok = value is None or (
            isinstance(value, (list, tuple))
            and len(value) == 2
            and all(_is_number(v) for v in value)
            and 0 <= value[0] <= value[1]
        )
    if not ok:
        raise ConfigError(f"{ENV_PREFIX}{key}={value!r}: expected {_ENV_EXPECTED[kind]}")
    return list(value) if isinstance(value, tuple) else value


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def settings_differences(saved: Mapping[str, Any], wanted: Mapping[str, Any]) -> dict[str, Any]:
    """``key -> (saved, wanted)`` for every setting of ``wanted`` (a config's ``to_dict``) that
    ``saved`` does not hold with the same value."""
    return {k: (saved.get(k), v) for k, v in wanted.items() if saved.get(k) != v}


def resume_mismatch(agent: SavedRun, config: BaseConfig, env: str | EnvRecipe, seed: int) -> str:
    """Why a saved run ``agent`` cannot continue with ``config``, ``env`` (an id or a recipe)
    and ``seed`` (the algorithm's preset fields applied to ``config`` first); "" when it can."""
    saved = agent.config.to_dict()
    wanted = config.with_algorithm(agent.algo, agent.PRESET).to_dict()
    parts = []
    differs = {
        k: v for k, v in settings_differences(saved, wanted).items() if k not in FREE_ON_RESUME
    }
    if differs:
        parts.append(f"settings (saved, asked) {differs}")
    recipe = EnvRecipe(id=env) if isinstance(env, str) else env
    if agent.env_recipe is None:  # an env object or an unnamed factory: compare the labels
        if recipe.label != agent.env_id:
            parts.append(f"env {agent.env_id} vs {recipe.label}")
    elif agent.env_recipe != recipe:
        parts.append(f"env {agent.env_recipe.to_dict()} vs {recipe.to_dict()}")
    if agent.seed != seed:
        parts.append(f"seed {agent.seed} vs {seed}")
    return ", ".join(parts)


def adopt_free_settings(agent: SavedRun, config: BaseConfig) -> None:
    """Give a resumed ``agent`` the :data:`FREE_ON_RESUME` settings of ``config``."""
    free = {k: getattr(config, k) for k in FREE_ON_RESUME if hasattr(config, k)}
    agent.config = agent.config.replace(**free)


def set_threads(threads: int | None) -> None:
    """Set torch's CPU threads for this process (None: leave torch's choice)."""
    if threads is None:
        return
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ConfigError(f"threads must be an integer >= 1 (or None), got {threads!r}")
    torch.set_num_threads(threads)


def class_for(cls: type, algo: str, path: str | os.PathLike[str]) -> type:
    """The class to load a checkpoint of ``algo`` with, called as ``cls.load``."""
    if cls.algo:
        if cls.algo != algo:
            raise CheckpointError(
                f"{path} holds a {label(algo)} checkpoint, not {label(cls.algo)}: load it with "
                f"{algorithm_info(algo).entry_point.rpartition(':')[2]}.load or Agent.load"
            )
        return cls
    target = algorithm_class(algo)
    if not issubclass(target, cls):
        raise CheckpointError(f"{path} holds a {label(algo)} checkpoint, not a {cls.__name__}")
    return target


def saved_env(state: dict[str, Any], path: str | os.PathLike[str], cls: type) -> Any:
    """The env source a checkpoint records (older checkpoints: the env id)."""
    if "env_recipe" not in state:
        return state["env_id"]
    if state["env_recipe"] is None:
        raise CheckpointError(
            f"{path} was trained on {state['env_id']!r}, an env object or a factory without an "
            f"import path (a lambda, a closure, a partial), which the checkpoint cannot rebuild; "
            f"pass the env again: {cls.__name__}.load(path, env=your_factory_or_id), or "
            "--env/--decomposition to rewdecomp eval"
        )
    return EnvRecipe.from_dict(state["env_recipe"])


#: Env defaults that changed, each as (the rewdecomp version that changed it, the env ids it
#: applies to by prefix, the setting, its value before): a checkpoint saved by an older version
#: whose env_kwargs leave the setting out was trained with the old value, and keeps it. The AIDA
#: envs' soles became the benchmark robot's 18 x 7 cm in 0.2.0; before, 12 x 7 cm (scale 1).
CHANGED_ENV_DEFAULTS: tuple[tuple[str, str, str, Any], ...] = (
    ("0.2.0", "rewdecomp/AidaWalk-", "sole_scale", [1.0, 1.0]),
)


def _version_tuple(text: str) -> tuple[int, ...]:
    parts = []
    for piece in str(text).split("."):
        digits = "".join(ch for ch in piece if ch.isdigit())
        parts.append(int(digits) if digits else 0)
    return tuple(parts)


def saved_config_dict(state: Mapping[str, Any]) -> dict[str, Any]:
    """A checkpoint's config as a dict, with the env settings it was trained with where a
    default has changed since (:data:`CHANGED_ENV_DEFAULTS`)."""
    config = dict(state["config"])
    saved_by = _version_tuple(state.get("versions", {}).get("rewdecomp", "0"))
    env_id = str(state.get("env_id", ""))
    for since, prefix, key, before in CHANGED_ENV_DEFAULTS:
        env_kwargs = dict(config.get("env_kwargs") or {})
        if env_id.startswith(prefix) and saved_by < _version_tuple(since) and key not in env_kwargs:
            config["env_kwargs"] = {**env_kwargs, key: before}
    return config
