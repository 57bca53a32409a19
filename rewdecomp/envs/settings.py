"""A setting whose value is one of the envs' frozen option classes (``LoopFaults``,
``RandomPushes``): read from None, a named preset, a JSON object's text or a mapping of the
class's fields, and stored as the plain dict its ``to_dict`` gives (JSON in configs and
checkpoints)."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from typing import Any, Protocol


class OptionClass(Protocol):
    """A frozen dataclass with ``of(mapping)`` (checking its fields) and ``to_dict()``."""

    __dataclass_fields__: dict[str, Any]

    @classmethod
    def of(cls, value: Mapping[str, Any]) -> Any: ...


def from_fields(cls: type, value: Mapping[str, Any], what: str) -> Any:
    """``cls(**value)`` once every key of ``value`` is one of the dataclass's fields; an unknown
    key raises ValueError naming ``what`` (the setting), the keys and the fields."""
    known = [f.name for f in dataclasses.fields(cls)]
    unknown = set(value) - set(known)
    if unknown:
        raise ValueError(f"unknown {what} keys {sorted(unknown)}; known: {known}")
    return cls(**value)


def option_setting(
    value: Any,
    name: str,
    cls: type[OptionClass],
    presets: Mapping[str, Callable[[], dict[str, Any]]],
) -> dict[str, Any] | None:
    """``value`` as ``cls(...).to_dict()``: None stays None, a word of ``presets`` gives that
    preset, a string is read as JSON. Anything else, or fields ``cls`` refuses, raises
    ConfigError naming ``name`` (the option or setting it came from) and what was expected."""
    from rewdecomp.errors import ConfigError

    if isinstance(value, str) and value in presets:
        return presets[value]()
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{name}={value!r}: not JSON ({exc})") from exc
    if value is None:
        return None
    if not isinstance(value, Mapping):
        fields = ", ".join(f.name for f in dataclasses.fields(cls))
        words = "".join(f", or {word!r}" for word in presets)
        raise ConfigError(
            f"{name}={value!r}: expected null or an object of "
            f"{cls.__module__}.{cls.__qualname__}'s fields ({fields}){words}"
        )
    try:
        return cls.of(value).to_dict()
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name}={value!r}: {exc}") from exc
