"""Measured-state feedback for the ZMP walker (docs/zmp.md): a kinematic CoM estimator from the
pelvis IMU and the joint encoders, the divergent component of motion (DCM, capture point) and
capture-point step adjustment.

References:
- Englsberger, Ott, Albu-Schaeffer 2015, "Three-dimensional bipedal walking control based on
  divergent component of motion", IEEE T-RO 31(2): the DCM xi = c + c'/omega and its dynamics
  xi' = omega (xi - p).
- Pratt, Carff, Drakunov, Goswami 2006, "Capture point: a step toward humanoid push recovery":
  stepping onto the capture point.
- Kajita et al. 2010, "Biped walking stabilization based on linear inverted pendulum tracking"
  (IROS): feedback of the measured CoM state of the linear inverted pendulum.
- Khadiv, Herzog, Moosavian, Righetti 2016, "Step timing adjustment: a step toward generating
  robust gaits" (Humanoids), and Griffin, Wiedebach, Bertrand, Leonessa, Pratt 2017, "Walking
  stabilization using step timing and location adjustment on the humanoid robot, Atlas" (IROS):
  landing earlier when the capture step would not fit the reach.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from rewdecomp.envs import aida_model as am

G = 9.81


@dataclass
class FeedbackGains:
    """Gains of the closed-loop ZMP walker (docs/zmp.md, "Gains").

    step_gain: fraction of the predicted touchdown DCM error added to the swing foot's landing
        point (1 = land where the DCM error says, Englsberger 2015 / Pratt 2006).
    freeze: seconds before touchdown after which the landing point is no longer changed.
    step_x, step_y: bounds (m) on the landing adjustment along x and y.
    min_width: the smallest lateral distance (m) of the landing foot from the stance foot (the
        legs must not cross).
    com_gain: CoM feedback: the commanded pelvis follows this fraction of the measured CoM
        error (0: the plan, position-stiff; 1: where the robot is).
    velocity_filter: weight of the newest finite-difference CoM velocity in its low-pass filter.
    horizon: the longest prediction (s) in exp(omega tau): the stiff stance ankle holds part of
        the error, so the full LIPM prediction over a whole single support overshoots.
    tilt_gain: the swing leg's targets are rotated by these fractions of the measured pelvis
        (roll, pitch), so that the swing foot lands flat and where planned when the body tilts;
        not roll, which sways by +-0.09 rad in unpushed walking (the plan expects it).
    deadband: DCM errors up to this (m, per axis) are left to the stiff stance ankle: unpushed
        walking has errors of about 1 cm in single support (the model's cart vs the robot).
    touchdown: early landing: with the DCM error out of its deadband, from ``touchdown_after``
        of a single support on, the swing foot counts as down once its lowest sole corner is
        within this height (m) of the stance sole's (IMU and encoders); it lands there and the
        plan jumps to the touchdown. 0: off (the first closed-loop walker).
    touchdown_after: fraction of the single support before which no early landing is taken.
    bias_time: time constant (s) of the DCM error's slowly varying part, removed before the
        deadband (:func:`error_bias`): slopes and the CoM offset no longer move the feet. 0: off.
    max_rate: step timing adaptation by the plan clock: it runs up to this many times faster
        than real time in a single support, so that the swing foot lands while the capture step
        still fits the reach (:func:`landing_time`, :func:`clock_rate`); 1 = off (it made pushes
        worse in tuning, docs/zmp.md).
    """

    step_gain: float = 1.0
    freeze: float = 0.08
    step_x: tuple[float, float] = (-0.06, 0.08)
    step_y: tuple[float, float] = (-0.08, 0.08)
    min_width: float = 0.06
    com_gain: float = 0.0
    velocity_filter: float = 0.6
    deadband: float = 0.025
    horizon: float = 0.4
    tilt_gain: tuple[float, float] = (0.0, 0.0)
    touchdown: float = 0.003
    touchdown_after: float = 0.5
    bias_time: float = 1.0
    max_rate: float = 1.0

    @classmethod
    def first(cls) -> FeedbackGains:
        """The gains of the first closed-loop walker: step adjustment only, fixed timing."""
        return cls(touchdown=0.0, bias_time=0.0)


def omega(zc: float) -> float:
    """Natural frequency of the linear inverted pendulum, omega = sqrt(g / zc) (1/s)."""
    return math.sqrt(G / zc)


def dcm(c: np.ndarray, v: np.ndarray, w: float) -> np.ndarray:
    """Divergent component of motion (capture point) xi = c + c' / omega; c, v: (2,) -> (2,)."""
    return c + v / w


def dcm_error(
    xi_measured: np.ndarray, c_plan: np.ndarray, v_plan: np.ndarray, p_ref: np.ndarray, w: float
) -> np.ndarray:
    """DCM error in the support frame: e = xi_meas - (xi_plan - p_ref), xi_plan = c + c'/omega;
    xi_meas is already relative to the measured support point (the reference ZMP's blend of the
    feet), p_ref the planned one; all (2,) -> (2,)."""
    return xi_measured - (dcm(c_plan, v_plan, w) - p_ref)


def predicted_dcm_error(e: np.ndarray, w: float, tau: float) -> np.ndarray:
    """DCM error at touchdown, tau seconds ahead, with the ZMP on its reference:
    e(t + tau) = e(t) exp(omega tau) (from xi' = omega (xi - p)); e: (2,) -> (2,)."""
    return e * math.exp(w * max(tau, 0.0))


def step_adjustment(
    e: np.ndarray, w: float, tau: float, gains: FeedbackGains, lateral_room: tuple[float, float]
) -> np.ndarray:
    """Offset (2,) of the swing foot's landing point from its plan: Delta = k_step
    dz(e) exp(omega tau), dz the deadband (each axis shrunk towards 0 by ``gains.deadband``),
    clipped to ``gains.step_x`` along x and to ``lateral_room`` (low, high) along y."""
    shrunk = deadband(e, gains.deadband)
    d = gains.step_gain * predicted_dcm_error(shrunk, w, min(tau, gains.horizon))
    return np.array([np.clip(d[0], *gains.step_x), np.clip(d[1], *lateral_room)])


def deadband(e: np.ndarray, width: float) -> np.ndarray:
    """Deadband: each axis shrunk towards 0, dz(e) = sign(e) max(|e| - width, 0); (2,) -> (2,)."""
    return np.sign(e) * np.maximum(np.abs(e) - width, 0.0)


def error_bias(b: np.ndarray, e: np.ndarray, dt: float, T: float) -> np.ndarray:
    """The slowly varying part of the DCM error, a first-order low-pass with time constant T:
    b <- b + (dt / T)(e - b); e - b is the high-passed error. b, e: (2,) -> (2,)."""
    return b + (dt / T) * (e - b)


def landing_time(e: np.ndarray, w: float, reach: np.ndarray) -> float:
    """Latest touchdown (s from now) at which the capture step still fits the reach (Khadiv
    2016): the step needed grows as |e_i| exp(omega tau), so tau* = min_i ln(reach_i / |e_i|) /
    omega over the axes with e_i != 0; e (2,) the DCM error beyond the deadband, reach (2,) the
    room (m, >= 0) in the direction of e. inf when e = 0, 0 when a step is already too short."""
    taus = [math.log(r / abs(x)) / w if r > abs(x) else 0.0 for x, r in zip(e, reach) if x != 0.0]
    return min(taus, default=math.inf)


def clock_rate(tau_plan: float, tau_star: float, max_rate: float) -> float:
    """Speed of the plan clock against real time, so that the tau_plan seconds of plan left to
    touchdown pass in tau* real ones: rate = clip(tau_plan / tau*, 1, max_rate)."""
    if tau_star <= 0.0:
        return max_rate
    return min(max(tau_plan / tau_star, 1.0), max_rate)


def tilt(roll: float, pitch: float) -> np.ndarray:
    """Rotation (3, 3) of the pelvis' roll and pitch without yaw: R = Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    return ry @ rx


class KinematicCoM:
    """The whole-body CoM relative to each sole centre, from what the real robot measures: the
    pelvis IMU's orientation and the ten joint encoders, by forward kinematics of the nominal
    model (the estimator does not know the randomised pelvis CoM offset or masses). ``sole_scale``:
    the (length, width) scales of the robot's soles, as the env's."""

    def __init__(self, sole_scale: tuple[float, float] = am.BENCHMARK_SOLE_SCALE) -> None:
        self.model = mujoco.MjModel.from_xml_string(am.build_xml(sole_scale=sole_scale))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qadr = np.array(
            [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in am.JOINTS]
        )
        self.feet = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{s}_foot_geom")
            for s in ("left", "right")
        ]
        self.pelvis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pelvis")

    def com_minus_soles(self, q: np.ndarray, quat: np.ndarray) -> np.ndarray:
        """CoM minus the left and right sole centres in the world-aligned frame, (2, 3), from the
        joint angles q (10,) and the pelvis quaternion (w, x, y, z) (4,)."""
        d = self.data
        d.qpos[:3] = 0.0
        d.qpos[3:7] = quat
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        com = d.subtree_com[self.pelvis]
        soles = [d.geom_xpos[f] - d.geom_xmat[f].reshape(3, 3)[:, 2] * 0.005 for f in self.feet]
        return com[None, :] - np.array(soles)

    def lowest_sole_points(self) -> np.ndarray:
        """Height (2,) of the lowest corner of the left and right soles, in the world-aligned
        frame of the last :meth:`com_minus_soles` (pelvis at 0): a tilted sole touches with it."""
        d, signs = self.data, np.array([(sx, sy, -1.0) for sx in (-1, 1) for sy in (-1, 1)])
        return np.array(
            [
                (d.geom_xpos[f][2] + (signs * self.model.geom_size[f]) @ d.geom_xmat[f][6:]).min()
                for f in self.feet
            ]
        )
