"""How straight and how grounded a walk is, from what an AIDA episode records each control step.

A walking trial is more than pelvis x: the robot has no hip yaw joint, so a gait that turns,
slides sideways or hops to move forward is not the straight walk the challenges ask for. A
:class:`GaitTrace` collects the pelvis pose and the feet's contacts after reset and after every
control step; :meth:`GaitTrace.metrics` gives, in the units the trial records use:

- ``yaw_final_deg`` / ``yaw_max_deg``: |heading - start heading| at the end / at its largest;
- ``lateral_final_m`` / ``lateral_max_m``: the pelvis's distance from the line through its start
  along the start heading, at the end / at its largest;
- ``progress_m``: the pelvis's displacement along the start heading;
- ``airborne``: the share of control steps that end with no foot on the ground (flight);
- ``cadence_hz``: single-support alternations (the stance foot changing from one single support
  to the next) per second.

:data:`STRAIGHT_LIMITS` are the bounds a straight walk keeps (docs/aida.md, "What counts as
walking"), and :func:`straight_walk` checks a record against them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: The bounds of a straight walk without flight phases (AIDA_SPEC, "Walking means walking
#: straight ahead"): the heading within 20 deg of the start heading throughout, the pelvis within
#: 0.3 m of the start line throughout, and at most 2% of control steps with no foot down. The
#: closed-loop ZMP walker stays far inside them on flat ground (docs/results/aida/benchmark/
#: gait.md); a gait that turns by hopping leaves them within seconds.
STRAIGHT_LIMITS: dict[str, float] = {"yaw_max_deg": 20.0, "lateral_max_m": 0.3, "airborne": 0.02}

#: The keys :meth:`GaitTrace.metrics` adds to a trial's record.
METRIC_KEYS = (
    "yaw_final_deg",
    "yaw_max_deg",
    "lateral_final_m",
    "lateral_max_m",
    "progress_m",
    "airborne",
    "cadence_hz",
)


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a, dtype=np.float64) + math.pi) % (2 * math.pi) - math.pi


def heading_deviation(yaw: np.ndarray, yaw0: float) -> np.ndarray:
    """|yaw_t - yaw_0| wrapped to [0, pi] (rad). yaw: (T,)."""
    return np.abs(wrap_angle(np.asarray(yaw) - yaw0))


def start_frame_offsets(xy: np.ndarray, yaw0: float) -> tuple[np.ndarray, np.ndarray]:
    """The pelvis's progress along the start heading and its signed offset from the start line.

    With u = (cos yaw_0, sin yaw_0) and n = (-sin yaw_0, cos yaw_0):
    progress_t = (p_t - p_0) . u, lateral_t = (p_t - p_0) . n. xy: (T, 2) with p_0 = xy[0];
    returns two (T,) arrays.
    """
    d = np.asarray(xy, dtype=np.float64) - xy[0]
    c, s = math.cos(yaw0), math.sin(yaw0)
    return d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c


def single_support_alternations(contacts: np.ndarray) -> int:
    """How often the stance foot changes between consecutive single supports.

    contacts: (T, 2) booleans (left, right foot on the ground) per control step. Single support
    is exactly one foot down; double support and flight between two single supports do not
    count, so L, LR, R counts one alternation and L, LR, L none.
    """
    c = np.asarray(contacts, dtype=bool)
    single = c.sum(axis=1) == 1
    stance = c[single, 1].astype(np.int8)  # 0: left stance, 1: right stance
    return int(np.count_nonzero(np.diff(stance)))


def airborne_fraction(contacts: np.ndarray) -> float:
    """The share of control steps with no foot on the ground. contacts: (T, 2) booleans."""
    c = np.asarray(contacts, dtype=bool)
    return float((~c.any(axis=1)).mean()) if len(c) else 0.0


@dataclass
class GaitTrace:
    """Pelvis position (x, y) and yaw, and the feet's contacts, per control step of an episode:
    :meth:`add` after reset (the start) and after each step."""

    dt: float
    xy: list[np.ndarray] = field(default_factory=list)
    yaw: list[float] = field(default_factory=list)
    contacts: list[np.ndarray] = field(default_factory=list)

    def add(self, env: Any, contact: np.ndarray | None = None) -> None:
        """Record ``env``'s pelvis pose (an AIDA env, or a wrapper of one) and, after a step,
        its feet's contacts (``info["contact"]``)."""
        u = env.unwrapped
        self.xy.append(np.array(u.data.xpos[u.pelvis, :2], dtype=np.float64))
        self.yaw.append(float(u.rpy()[2]))
        if contact is not None:
            self.contacts.append(np.asarray(contact, dtype=bool))

    def metrics(self) -> dict[str, float]:
        """The record's gait keys (:data:`METRIC_KEYS`) of the episode so far."""
        xy, yaw = np.array(self.xy), np.array(self.yaw)
        dev = np.degrees(heading_deviation(yaw, yaw[0]))
        progress, lateral = start_frame_offsets(xy, yaw[0])
        contacts = np.array(self.contacts, dtype=bool).reshape(-1, 2)
        duration = len(contacts) * self.dt
        return {
            "yaw_final_deg": float(dev[-1]),
            "yaw_max_deg": float(dev.max()),
            "lateral_final_m": float(abs(lateral[-1])),
            "lateral_max_m": float(np.abs(lateral).max()),
            "progress_m": float(progress[-1]),
            "airborne": airborne_fraction(contacts),
            "cadence_hz": single_support_alternations(contacts) / duration if duration else 0.0,
        }


def straight_walk(record: dict[str, Any], limits: dict[str, float] = STRAIGHT_LIMITS) -> bool:
    """Whether a trial's record stays within ``limits`` (each key of the record at most its
    bound). A record without the gait keys (written before they existed) cannot be judged: it
    raises KeyError naming the missing keys, so that stale results are rerun, not passed."""
    missing = [k for k in limits if k not in record]
    if missing:
        raise KeyError(
            f"trial record lacks the gait metrics {missing}: it was written before straight "
            "walking was scored; rerun its trials (examples/aida_benchmark.py)"
        )
    return all(record[k] <= bound for k, bound in limits.items())
