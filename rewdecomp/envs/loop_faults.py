"""What a real control loop does to a policy's inputs and outputs: action latency, IMU noise,
encoder quantisation, dropped frames. NumPy only.

:class:`LoopFaults` names them; :class:`FaultyLoop` applies them to one episode's frames and
actions. The AIDA env applies them inside its step when built with ``loop_faults`` (for
training and for the harness alike), and the exported-policy runner (:mod:`rewdecomp.bundle`)
builds the env that way, so training-time robustness and the sim-to-sim check use one model of
the loop. Which entries are joints and which the IMU's comes from the frame's layout
(``observation_layout()``: names ``joint.*``, ``imu.quat.*``, ``imu.gyro.*``, ``imu.acc.*``,
``imu.roll`` / ``pitch`` / ``yaw``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rewdecomp.envs.settings import from_fields

__all__ = ["SENSOR_NOISE", "FaultyLoop", "LoopFaults", "quat_from_rpy"]


@dataclasses.dataclass(frozen=True)
class LoopFaults:
    """Args:
    latency: control periods between an observation and the action computed from it taking
        effect (0: the same period, as in the simulator); until then the stand action holds.
    gyro_noise, acc_noise: standard deviations of Gaussian noise on the gyro (rad/s) and the
        accelerometer (m/s^2), drawn per frame.
    orientation_noise: standard deviation (rad) of the orientation estimate's error, drawn per
        frame and axis on roll, pitch and yaw; the quaternion is rebuilt from the noisy angles.
    encoder_counts: joint angles quantised to 2 pi / encoder_counts (None: as the env gives
        them; AIDA's XH430 servos already give 4,096 counts per revolution).
    drop_rate: probability that a frame is lost, the policy then seeing the last one received.
    """

    latency: int = 0
    gyro_noise: float = 0.0
    acc_noise: float = 0.0
    orientation_noise: float = 0.0
    encoder_counts: int | None = None
    drop_rate: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.latency, int) and self.latency >= 0):
            raise ValueError(f"latency must be a whole number of periods >= 0, got {self.latency}")
        for name in ("gyro_noise", "acc_noise", "orientation_noise"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.encoder_counts is not None and not self.encoder_counts >= 2:
            raise ValueError(f"encoder_counts must be >= 2, got {self.encoder_counts}")
        if not 0.0 <= self.drop_rate < 1.0:
            raise ValueError(f"drop_rate must be in [0, 1), got {self.drop_rate}")

    @classmethod
    def of(cls, value: LoopFaults | Mapping[str, Any] | None) -> LoopFaults:
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        return from_fields(cls, value, "loop_faults")

    @property
    def active(self) -> bool:
        return self != LoopFaults()

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


#: The sensor noise of the deployment table: about ten times an MPU-6050's datasheet noise
#: density over a 12.5 Hz band for the gyro (0.005 deg/s/sqrt(Hz)) and accelerometer
#: (400 ug/sqrt(Hz)), and 0.5 deg of orientation error (a complementary filter's order).
SENSOR_NOISE = {"gyro_noise": 0.02, "acc_noise": 0.15, "orientation_noise": math.radians(0.5)}


def loop_faults_setting(value: Any, name: str = "loop_faults") -> dict[str, Any] | None:
    """A ``loop_faults`` setting as the AIDA env takes it (``LoopFaults(...).to_dict()``), from
    None, ``"deploy"`` (the deployment table's one period of latency and :data:`SENSOR_NOISE`),
    a JSON object's text or a mapping of :class:`LoopFaults`'s fields. Anything else raises
    ConfigError naming ``name`` (the option or setting it came from) and the fields."""
    from rewdecomp.envs.settings import option_setting

    deploy = lambda: LoopFaults(latency=1, **SENSOR_NOISE).to_dict()  # noqa: E731
    return option_setting(value, name, LoopFaults, {"deploy": deploy})


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of intrinsic z-y-x (yaw, pitch, roll) angles."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def _indices(layout: Sequence[Mapping[str, Any]], prefix: str) -> np.ndarray:
    return np.array([i for i, e in enumerate(layout) if e["name"].startswith(prefix)], dtype=int)


class FaultyLoop:
    """One episode's loop with ``faults``: :meth:`sense` turns each true frame into the one the
    policy receives, :meth:`command` each action into the one applied now. Draws from ``rng``
    (the env's own, so that its snapshots hold the noise stream too)."""

    def __init__(self, faults: LoopFaults, layout: Sequence[Mapping[str, Any]]) -> None:
        self.faults = faults
        self.joints = _indices(layout, "joint.")
        self.quat = _indices(layout, "imu.quat.")
        self.gyro = _indices(layout, "imu.gyro.")
        self.acc = _indices(layout, "imu.acc.")
        self.rpy = np.array(
            [i for i, e in enumerate(layout) if e["name"] in ("imu.roll", "imu.pitch", "imu.yaw")],
            dtype=int,
        )
        self.last: np.ndarray | None = None
        self.queue: list[np.ndarray] = []

    def reset(self, neutral_action: np.ndarray) -> None:
        self.last = None
        self.queue = [np.asarray(neutral_action, np.float64).copy()] * self.faults.latency

    def sense(self, frame: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        f = self.faults
        if self.last is not None and f.drop_rate and rng.random() < f.drop_rate:
            return self.last.copy()
        out = np.array(frame, dtype=np.float64, copy=True)
        if f.encoder_counts is not None:
            q = 2 * math.pi / f.encoder_counts
            out[self.joints] = np.round(out[self.joints] / q) * q
        if f.gyro_noise:
            out[self.gyro] += rng.normal(0.0, f.gyro_noise, len(self.gyro))
        if f.acc_noise:
            out[self.acc] += rng.normal(0.0, f.acc_noise, len(self.acc))
        if f.orientation_noise and len(self.rpy) == 3:
            out[self.rpy] += rng.normal(0.0, f.orientation_noise, 3)
            if len(self.quat) == 4:
                out[self.quat] = quat_from_rpy(*out[self.rpy])
        self.last = out
        return out.copy()

    def command(self, action: np.ndarray) -> np.ndarray:
        if not self.faults.latency:
            return np.asarray(action)
        self.queue.append(np.asarray(action, np.float64).copy())
        return self.queue.pop(0)

    def state(self) -> dict[str, Any]:
        return {
            "last": np.zeros(0) if self.last is None else self.last.copy(),
            "queue": np.array(self.queue, dtype=np.float64).reshape(len(self.queue), -1),
        }

    def restore(self, state: Mapping[str, Any]) -> None:
        last = np.asarray(state["last"], dtype=np.float64)
        self.last = last.copy() if last.size else None
        self.queue = [np.asarray(a, np.float64).copy() for a in np.asarray(state["queue"])]
