"""Random pushes on the AIDA biped's pelvis while it trains (beyond the paper, which randomises
only the pelvis CoM): each episode draws its own push schedule from the env's RNG at reset, so
the policy meets the benchmark's push challenge before it is scored on it. NumPy only.

:class:`RandomPushes` names the distribution; the AIDA env takes its fields as
``random_pushes`` and adds the drawn pushes to any fixed ``pushes`` it was built with.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from rewdecomp.envs.settings import from_fields

__all__ = [
    "PUSH_DIRECTIONS",
    "TRAINING_ONLY",
    "RandomPushes",
    "random_pushes_setting",
    "trial_kwargs",
]

#: Horizontal unit directions of a push on the pelvis (the robot walks along +x; left is +y).
PUSH_DIRECTIONS: dict[str, tuple[int, int, int]] = {
    "forward": (1, 0, 0),
    "backward": (-1, 0, 0),
    "left": (0, 1, 0),
    "right": (0, -1, 0),
}

#: The env options that shape training only: a trial of a trained policy (the harness's, the
#: selection's, the exported-policy runner's) builds its env without them, its pushes its own.
TRAINING_ONLY = ("random_pushes",)

#: One push schedule: (start time s, force (3,) N, duration s) per push.
Schedule = list[tuple[float, np.ndarray, float]]


@dataclasses.dataclass(frozen=True)
class RandomPushes:
    """Args:
    probability: the chance that an episode is pushed at all (else it runs unpushed).
    count: pushes in a pushed episode.
    force: (low, high) N: each push's magnitude, drawn uniformly (the benchmark's 6-14 N).
    duration: seconds each push lasts (the benchmark's 0.2).
    window: (first, last) s: each push's start time, drawn uniformly.
    directions: the directions (:data:`PUSH_DIRECTIONS`' names) drawn from, uniformly.
    """

    probability: float = 1.0
    count: int = 1
    force: tuple[float, float] = (6.0, 14.0)
    duration: float = 0.2
    window: tuple[float, float] = (2.0, 8.0)
    directions: tuple[str, ...] = tuple(PUSH_DIRECTIONS)

    def __post_init__(self) -> None:
        object.__setattr__(self, "force", _pair(self.force, "force"))
        object.__setattr__(self, "window", _pair(self.window, "window"))
        object.__setattr__(self, "directions", tuple(self.directions))
        if not 0.0 <= self.probability <= 1.0:
            raise ValueError(f"probability must be in [0, 1], got {self.probability}")
        if not (isinstance(self.count, int) and self.count >= 1):
            raise ValueError(f"count must be a whole number >= 1, got {self.count!r}")
        if not 0.0 <= self.force[0] <= self.force[1]:
            raise ValueError(f"force must be (low, high) N with 0 <= low <= high, got {self.force}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration must be a positive number of seconds, got {self.duration}")
        if not 0.0 <= self.window[0] <= self.window[1]:
            raise ValueError(
                f"window must be (first, last) s with 0 <= first <= last, got {self.window}"
            )
        unknown = [d for d in self.directions if d not in PUSH_DIRECTIONS]
        if unknown or not self.directions:
            raise ValueError(
                f"directions must be a non-empty list of {list(PUSH_DIRECTIONS)}, "
                f"got {list(self.directions)}"
            )

    @classmethod
    def of(cls, value: RandomPushes | Mapping[str, Any]) -> RandomPushes:
        if isinstance(value, cls):
            return value
        return from_fields(cls, value, "random_pushes")

    def draw(self, rng: np.random.Generator) -> Schedule:
        """One episode's pushes, in start order (empty for an unpushed episode)."""
        if rng.random() >= self.probability:
            return []
        pushes = []
        for _ in range(self.count):
            start = float(rng.uniform(*self.window))
            magnitude = float(rng.uniform(*self.force))
            direction = self.directions[int(rng.integers(len(self.directions)))]
            force = magnitude * np.asarray(PUSH_DIRECTIONS[direction], dtype=np.float64)
            pushes.append((start, force, self.duration))
        return sorted(pushes, key=lambda push: push[0])

    def to_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        return {**out, "force": list(self.force), "window": list(self.window),
                "directions": list(self.directions)}  # fmt: skip


def _pair(value: Any, name: str) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a pair of numbers (low, high), got {value!r}") from exc
    if not (math.isfinite(low) and math.isfinite(high)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return low, high


def random_pushes_setting(value: Any, name: str = "random_pushes") -> dict[str, Any] | None:
    """A ``random_pushes`` setting as the AIDA env takes it (``RandomPushes(...).to_dict()``),
    from None, ``"benchmark"`` (one push per episode, 6-14 N in one of the four directions,
    0.2 s, starting within 2-8 s: :class:`RandomPushes`' defaults), a JSON object's text or a
    mapping of its fields. Anything else raises ConfigError naming ``name`` and the fields."""
    from rewdecomp.envs.settings import option_setting

    return option_setting(
        value, name, RandomPushes, {"benchmark": lambda: RandomPushes().to_dict()}
    )


def trial_kwargs(env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """A trained policy's env options for a trial: ``env_kwargs`` without :data:`TRAINING_ONLY`."""
    return {k: v for k, v in env_kwargs.items() if k not in TRAINING_ONLY}
