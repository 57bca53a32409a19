"""Configurations as dataclasses, with named presets and overrides from files and the CLI."""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, ClassVar, Literal, TypeVar

import torch

from rewdecomp.errors import ConfigError
from rewdecomp.training.ranges import COUNT, POSITIVE, STEPS, Range, check_range

C = TypeVar("C", bound="BaseConfig")

__all__ = ["AgentConfig", "BaseConfig", "ConfigError"]


def parse_items(items: Iterable[str]) -> dict[str, str]:
    """``key=value`` strings as ``{key: value}`` (dashes in keys read as underscores); the
    values stay strings for the config's ``replace`` to parse by field type."""
    values: dict[str, str] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep:
            raise ConfigError(f"override {item!r} must look like key=value")
        values[key.strip().replace("-", "_")] = raw
    return values


@dataclasses.dataclass
class BaseConfig:
    """Shared behaviour: presets, ``key=value`` overrides, JSON/TOML files, round trips, and
    validation: every config, however it is built, has values of the declared types within
    :attr:`RANGES` and no contradictory settings (:meth:`check_consistency`)."""

    #: name -> overrides of the defaults; filled by subclasses.
    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {}
    #: fields an algorithm preset fixes; overriding them is an error.
    FIXED: ClassVar[tuple[str, ...]] = ()
    #: allowed range of each numeric field (subclasses add theirs).
    RANGES: ClassVar[dict[str, Range]] = {}

    def __post_init__(self) -> None:
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):
            setattr(self, f.name, _coerce(f.name, getattr(self, f.name), hints[f.name]))
        name = type(self).__name__
        for cls in type(self).__mro__:
            for key, allowed in vars(cls).get("RANGES", {}).items():
                check_range(name, key, getattr(self, key), allowed)
        self.check_consistency()

    def check_consistency(self) -> None:
        """Raise a :class:`ConfigError` for settings that contradict each other."""

    def to_dict(self) -> dict[str, Any]:
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls: type[C], values: Mapping[str, Any]) -> C:
        return cls().replace(**values)

    def replace(self: C, **values: Any) -> C:
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ConfigError(
                f"unknown {type(self).__name__} keys {unknown}; known keys: {sorted(names)}"
            )
        hints = typing.get_type_hints(type(self))
        coerced = {k: _coerce(k, v, hints[k]) for k, v in values.items()}
        return dataclasses.replace(self, **coerced)

    @classmethod
    def preset(cls: type[C], name: str, **overrides: Any) -> C:
        if name not in cls.PRESETS:
            raise ConfigError(f"unknown preset {name!r}; presets: {sorted(cls.PRESETS)}")
        return cls().replace(**cls.PRESETS[name]).replace(**overrides)

    def with_overrides(self: C, items: Iterable[str]) -> C:
        """Apply ``key=value`` strings; values are parsed by the field's type (JSON for
        lists and dicts)."""
        values = parse_items(items)
        self.check_not_fixed(values)
        return self.replace(**values)

    def with_file(self: C, path: str | Path) -> C:
        """Apply the keys of a JSON or TOML file."""
        path = Path(path)
        text = path.read_text()
        if path.suffix == ".toml":
            try:
                import tomllib
            except ModuleNotFoundError:  # Python 3.10
                raise ConfigError("TOML config files need Python 3.11+; use JSON") from None
            values = tomllib.loads(text)
        else:
            try:
                values = json.loads(text)
            except json.JSONDecodeError as exc:
                raise ConfigError(f"{path} is not valid JSON: {exc}") from None
        if not isinstance(values, dict):
            raise ConfigError(f"{path} must hold a mapping of config keys")
        self.check_not_fixed(values)
        return self.replace(**values)

    def check_not_fixed(self, values: Mapping[str, Any]) -> None:
        fixed = sorted(set(values) & set(self.FIXED))
        if fixed:
            raise ConfigError(f"{fixed} are set by the algorithm (--algo), not by overrides")


@dataclasses.dataclass
class AgentConfig(BaseConfig):
    """Fields every rewdecomp algorithm has: the heads, the weights m_k, the state, evaluation,
    checkpoints and the env."""

    heads: Literal["sum", "components"] | None = None
    """"sum": one head on the summed reward (DDPG, PPO); "components": one per component. Fixed
    by the algorithm; None takes the algorithm's."""
    weights: Literal["static", "dynamic"] | None = None
    """m_k: "static" (all 1) or "dynamic" (the paper's priority weights). Fixed by the algorithm;
    None takes the algorithm's."""
    weight_period: int = 20
    """T: episodes between recomputations of the dynamic weights."""
    weight_sigma: Literal["std", "variance"] = "std"
    """Reading of sigma in m_k (see rewdecomp.weights.priority_weights)."""
    weight_sharpness: float = 1.0
    """beta, the power of the priority scores in m_k (beyond the paper; 1 is the paper's form,
    larger values widen the band m_k moves in: rewdecomp.weights.priority_weights)."""
    reward_scale: Literal["raw", "normalized"] = "raw"
    """What the heads learn from: the raw components, or each min-max normalised to [0, 1] with
    the decomposition's declared bounds (the paper's AIDA setting; every component needs bounds)."""
    frame_stack: int = 1
    """Observations concatenated into the state (the paper's AIDA policy uses 3)."""
    eval_every: int = 5_000
    """Env steps between deterministic evaluations (at the next safe point)."""
    eval_episodes: int = 10
    """Deterministic episodes per evaluation (0: no evaluation)."""
    keep_policies: bool = False
    """Also save the policy at every evaluation as ``policies/step-<N>.pt`` in the run folder (no
    replay buffer), so a checkpoint can be chosen afterwards by another criterion than the test
    return (rewdecomp.training.agent.policy_snapshots)."""
    checkpoint_every: int = 50_000
    """Env steps between checkpoints (at the next safe point); 0: only at the end."""
    fused_adam: bool = True
    """Use torch's fused Adam (same maths, less time per step)."""
    env_kwargs: dict = dataclasses.field(default_factory=dict)
    """Keyword arguments for gym.make."""

    FIXED: ClassVar[tuple[str, ...]] = ("heads", "weights")

    RANGES: ClassVar[dict[str, Range]] = {
        "weight_period": COUNT,
        "weight_sharpness": POSITIVE,
        "frame_stack": COUNT,
        "eval_every": STEPS,
        "eval_episodes": STEPS,
        "checkpoint_every": STEPS,
    }

    def adam(self, params: Iterable[torch.Tensor], lr: float) -> torch.optim.Adam:
        """Adam over ``params`` at ``lr``: torch's fused implementation if :attr:`fused_adam`."""
        return torch.optim.Adam(params, lr=lr, **({"fused": True} if self.fused_adam else {}))

    def check_consistency(self) -> None:
        super().check_consistency()
        if self.heads == "sum" and self.weights == "dynamic":
            raise ConfigError(
                "heads='sum' learns one summed head, so there are no per-component weights to "
                "adapt: weights='dynamic' would be ignored. Use weights='static' (DDPG, PPO) or "
                "heads='components' (HDPG, HD-PPO)"
            )
        bad = [k for k in self.env_kwargs if not isinstance(k, str)]
        if bad:
            raise ConfigError(f"env_kwargs keys must be strings, got {bad}")

    def with_algorithm(self: C, algo: str, preset: dict[str, Any]) -> C:
        """This config with the fields ``preset`` fixes filled in; a field the config sets to
        another value is an error (a preset never overwrites a choice silently)."""
        clash = {
            k: getattr(self, k) for k, v in preset.items() if getattr(self, k) not in (None, v)
        }
        if clash:
            fixed = ", ".join(f"{k}={preset[k]!r}" for k in clash)
            asked = ", ".join(f"{k}={v!r}" for k, v in clash.items())
            raise ConfigError(
                f"{algo} fixes {fixed}, but the config asks for {asked}; leave them unset (None) "
                "or choose the algorithm that has them"
            )
        return self.replace(**preset)


def _plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return list(value)
    return value


def _coerce(key: str, value: Any, hint: Any) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    try:
        if origin is typing.Union or origin is types.UnionType:
            is_none = value is None or (
                isinstance(value, str) and value.lower() in ("none", "null")
            )
            if is_none and type(None) in args:
                return None
            inner = [a for a in args if a is not type(None)]
            if value is None:
                raise ConfigError(f"{key} must not be None")
            return _coerce(key, value, inner[0])
        if origin is typing.Literal:
            if value not in args:
                raise ConfigError(f"{key} must be one of {list(args)}, got {value!r}")
            return value
        if origin is tuple:
            if isinstance(value, str):
                value = (
                    json.loads(value)
                    if value.strip().startswith("[")
                    else [v for v in value.split(",") if v.strip()]
                )
            return tuple(_coerce(key, v, args[0]) for v in value)
        if origin is dict or hint is dict:
            if isinstance(value, str):
                value = json.loads(value)
            if not isinstance(value, dict):
                raise ConfigError(f"{key} must be a mapping, got {value!r}")
            return dict(value)
        if hint is bool:
            if isinstance(value, str):
                low = value.lower()
                if low in ("1", "true", "yes", "on"):
                    return True
                if low in ("0", "false", "no", "off"):
                    return False
                raise ConfigError(f"{key} must be true or false, got {value!r}")
            return bool(value)
        if hint is int:
            if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
                raise ConfigError(f"{key} must be an integer, got {value!r}")
            if isinstance(value, str):
                number = float(value)
                if not number.is_integer():
                    raise ConfigError(f"{key} must be an integer, got {value!r}")
                return int(number)
            return int(value)
        if hint is float:
            if isinstance(value, bool):
                raise ConfigError(f"{key} must be a number, got {value!r}")
            return float(value)
        if hint is str:
            return str(value)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{key}: cannot read {value!r} as {hint}: {exc}") from None
    return value
