"""``rewdecomp/AidaWalk-v0``: the paper's 10-DoF AIDA biped rebuilt in MuJoCo (docs/aida.md).

Each control step (25 Hz by default) takes 10 target joint angles as actions in [-1, 1] (0 is
the stand pose; see ``action_scale``), plans a minimum-jerk trajectory to them from the
planner's current position, velocity and acceleration, and lets the servos track it at every
physics step (500 Hz). The reward is the sum of the paper's six components, reported in
``info["reward_gait"]`` ... ``info["reward_fall"]``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, Literal

import gymnasium as gym
import mujoco
import numpy as np

from rewdecomp.decomposition import Component, Decomposition
from rewdecomp.envs import aida_model as am
from rewdecomp.envs import native_physics
from rewdecomp.envs.loop_faults import FaultyLoop, LoopFaults
from rewdecomp.envs.push_training import RandomPushes
from rewdecomp.errors import SnapshotUnsupportedError

G = 9.81
#: Paper, "Reward normalization": w1 (gait) = 1, w2 (step) = 1, w3 (torque) = 0.001, w4 = w5 = 1.
WEIGHTS = {"gait": 1.0, "step": 1.0, "torque": 0.001, "height": 1.0, "orientation": 1.0}
FALL_REWARD = -50.0
H0 = 0.294  # pelvis height in the stand pose (the spec's, checked when the model settles)
COMPONENTS = ("gait", "step", "torque", "height", "orientation", "fall")
V_MAX = 0.5  # m/s, the spec's bound on walking speed for the step component's normalisation
#: ``straight_terms`` (AidaWalk-v2): the lateral offset of the pelvis from the start line that
#: costs nothing (a straight walk's sway and drift) and the offset beyond it that the height
#: component's bound allows for (m).
LATERAL_FREE, LATERAL_SPAN = 0.1, 0.3


def min_jerk_coeffs(x0, v0, a0, xf, T, vf=0.0):
    """Minimum-jerk polynomial from (x0, v0, a0) to (xf, vf, 0) over T (Flash and Hogan 1985;
    AIDA_SPEC's boundary form with af = 0): coefficients c0..c5, each shaped like x0.

    c3 = [20 D - (8 vf + 12 v0) T - 3 a0 T^2] / (2 T^3), D = xf - x0,
    c4 = [-30 D + (14 vf + 16 v0) T + 3 a0 T^2] / (2 T^4),
    c5 = [12 D - 6 (vf + v0) T - a0 T^2] / (2 T^5).
    """
    D = xf - x0
    c3 = (20 * D - (8 * vf + 12 * v0) * T - 3 * a0 * T**2) / (2 * T**3)
    c4 = (-30 * D + (14 * vf + 16 * v0) * T + 3 * a0 * T**2) / (2 * T**4)
    c5 = (12 * D - 6 * (vf + v0) * T - a0 * T**2) / (2 * T**5)
    return np.stack([x0, v0, a0 / 2, c3, c4, c5])


def min_jerk_eval(c: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration of the polynomial ``c`` at time t."""
    x = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
    v = c[1] + t * (2 * c[2] + t * (3 * c[3] + t * (4 * c[4] + t * 5 * c[5])))
    a = 2 * c[2] + t * (6 * c[3] + t * (12 * c[4] + t * 20 * c[5]))
    return x, v, a


def min_jerk_samples(c: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Positions of the polynomial ``c`` (6, n) at every time of ``times`` (m,), shape (m, n):
    one matrix product, x(t) = sum_j c_j t^j (equal to :func:`min_jerk_eval` to rounding)."""
    return np.vander(times, 6, increasing=True) @ c


def sole_scales(value: float | Sequence[float]) -> tuple[float, float]:
    """The (length, width) scales of the soles from one number or a pair, each from 0.5 to 3."""
    try:
        pair = tuple(float(v) for v in ((value, value) if np.ndim(value) == 0 else value))
    except (TypeError, ValueError):
        pair = ()
    if len(pair) != 2 or not all(math.isfinite(v) and 0.5 <= v <= 3.0 for v in pair):
        raise ValueError(
            f"sole_scale must be a number or a (length, width) pair of numbers from 0.5 to 3 "
            f"(1: the 12 x 7 cm reference sole; the benchmark robot's 18 x 7 cm is (1.5, 1)), "
            f"got {value!r}"
        )
    return pair[0], pair[1]


def quat_to_rpy(q: np.ndarray) -> np.ndarray:
    """(w, x, y, z) -> roll, pitch, yaw."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def aida_decomposition(
    v_max: float = V_MAX,
    dt: float = 0.04,
    step_reward: str = "distance",
    name: str = "AidaWalk-v0",
    straight_terms: bool = False,
) -> Decomposition:
    """The six components from info, with the spec's physical normalisation bounds. The step
    component's is +-w2 v_max dt (the distance of a control step at the top walking speed) when
    it is a distance, +-w2 v_max when it is a velocity (``step_reward="velocity"``). With
    ``straight_terms`` the height bound adds the lateral span and the orientation bound the
    heading term's largest value, 2 (:func:`straight_walk_terms`)."""
    step = v_max * dt if step_reward == "distance" else v_max
    height = H0 + (LATERAL_SPAN if straight_terms else 0.0)
    orientation = math.pi / 2 + (2.0 if straight_terms else 0.0)
    bounds = {
        "gait": (-WEIGHTS["gait"] * 0.15, WEIGHTS["gait"] * 0.15),
        "step": (-WEIGHTS["step"] * step, WEIGHTS["step"] * step),
        "torque": (-WEIGHTS["torque"] * 25.0, 0.0),
        "height": (-WEIGHTS["height"] * height, 0.0),
        "orientation": (-WEIGHTS["orientation"] * orientation, 0.0),
        "fall": (FALL_REWARD, 0.0),
    }
    return Decomposition(
        [
            Component(n, info_key=f"reward_{n}", low=bounds[n][0], high=bounds[n][1])
            for n in COMPONENTS
        ],
        name=name,
    )


def straight_walk_terms(
    moved_x: float, yaw: float, lateral: float, grounded: bool
) -> tuple[float, float, float]:
    """What ``straight_terms`` (AidaWalk-v2) changes in the step, height and orientation
    components, before their weights (docs/aida.md, "The straight-walking variant").

    The paper's step reward is w2 d_s cos(theta_s), theta_s "the angle between the direction
    of the robot at (t-1) and t". v2 reads theta_s as the robot's heading psi_t against the
    walking direction (+x, the start heading), so that a slow turn is not free, and pays nothing
    for a control step that ends in flight:

        step_t = d_x,t cos(psi_t) [a foot is on the ground at t]
        height_t += max(0, |y_t| - LATERAL_FREE) clipped to LATERAL_SPAN
        orientation_t += 1 - cos(psi_t)

    d_x,t is the step's forward distance (or velocity), y_t the pelvis's offset from the start
    line (m). Scalars in, (step, extra height cost, extra orientation cost) out, each >= 0 but
    the step.
    """
    step = moved_x * math.cos(yaw) if grounded else 0.0
    lateral_cost = min(max(abs(lateral) - LATERAL_FREE, 0.0), LATERAL_SPAN)
    return step, lateral_cost, 1.0 - math.cos(yaw)


def crouch_and_flight_terms(
    height_error: float, grounded: bool, step: float, height_free: float, flight_step: float
) -> tuple[float, float]:
    """What AidaWalk-v3 changes in v2's height and step components, before their weights
    (docs/aida.md, "The crouch-tolerant variant").

    The paper's height reward is -w4 |h - h0|, h0 the stand pose's height: it charges every
    walking gait's bent knees every step. v3 frees a band of ``height_free`` m around h0, and
    a control step that ends with no foot on the ground costs instead of paying nothing:

        height_t = max(0, |h_t - h0| - h_free)
        step_t   = flight_step (< 0)   [no foot on the ground at t], else v2's step

    ``flight_step`` 0 leaves the step as it is. Scalars in (``height_error`` = |h_t - h0|,
    ``step`` v2's step component), (step, height error) out."""
    in_flight = not grounded and flight_step != 0.0
    return (flight_step if in_flight else step), max(0.0, height_error - height_free)


class AidaWalkEnv(gym.Env):
    """The AIDA biped walking forward (+x). See the module docstring and docs/aida.md.

    Args:
        control_hz: policy rate (the physics runs at 500 Hz).
        duration: seconds until truncation.
        frame_stack: observations concatenated (3 gives the paper's 69-D state); the frames are
            filled with the first observation at reset.
        slope_deg, slope_start: a slope rising with x from ``slope_start`` (m).
        obstacles: (x, height) of thin boxes across the path.
        pushes: (time s, (fx, fy, fz) N, duration s) applied to the pelvis.
        random_pushes: pushes drawn anew at every reset, beside ``pushes``
            (:class:`rewdecomp.envs.push_training.RandomPushes`' keys: ``probability``,
            ``count``, ``force`` (low, high) N, ``duration``, ``window`` (first, last) s,
            ``directions``): for training against the push challenge; None: none.
        com_offset: the pelvis CoM is moved uniformly within +-com_offset (m) per axis at reset
            (the paper's randomisation).
        mass_scale, kp_scale, friction_range: optional ranges (low, high) for randomisation.
        step_vmax: the top walking speed (m/s) in the step component's normalisation bounds;
            the spec's 0.5 is an estimate (a lower one makes walking count for more).
        action_scale: None maps each action coordinate piecewise linearly onto the whole joint
            range, -1 -> lower limit, 0 -> stand pose, 1 -> upper limit; a number r (rad) maps
            it to stand + r * a, clipped to the range (a smaller, easier space to learn in).
        step_reward: "distance" (the paper as written: w2 times the forward distance of the
            control step, m) or "velocity" (w2 times the forward velocity over it, m/s, as in
            Walker2d, whose weight the paper borrows; 1/dt times larger).
        settle_time: seconds of physics holding the stand pose at reset before the first
            observation (0: the first frame is the robot dropped 4 mm above the ground).
        carry_velocity: plan each control step's minimum-jerk trajectory to end at the mean
            velocity of the step, (target - start) / dt, instead of at rest, so that joints do
            not stop at every control step.
        sole_scale: scales of the soles' (length, width) from the 12 x 7 cm reference sole,
            about their centre, or one number for both. The default, (1.5, 1), is the benchmark
            robot's 18 x 7 cm (AIDA_SPEC); 1 is the 12 x 7 cm sensitivity variant; others are
            the sole-size study of docs/zmp.md (the feet keep their mass and inertia).
        straight_terms: the straight-walking variant's reading of the paper's angles
            (``rewdecomp/AidaWalk-v2``; :func:`straight_walk_terms`): the step pays the forward
            distance times cos(heading error) and nothing in flight, the gait reward's
            theta_gait is the heading change over the gait, the height component also costs
            the pelvis's lateral offset beyond 10 cm and the orientation component the heading
            error, 1 - cos(psi).
        height_free, flight_cost: AidaWalk-v3's changes (:func:`crouch_and_flight_terms`):
            the pelvis height error that costs nothing (m), and the step component of a
            control step that ends in flight, -flight_cost times the step bound (1: a flight
            step costs what a step at the top walking speed pays); 0 and 0 leave the reward as
            it is.
        loop_faults: a real control loop's faults between the sensors, the policy and the
            servos (:class:`rewdecomp.envs.loop_faults.LoopFaults`'s keys: ``latency`` in
            control periods, ``gyro_noise``, ``acc_noise``, ``orientation_noise``,
            ``encoder_counts``, ``drop_rate``), applied to every frame and action: for
            training robust policies and for the sim-to-sim check of exported ones.
        variant: the decomposition's name (set by the registered ids).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 25}
    #: Plan a control period and step its physics in native calls where they build (a
    #: subclass sets False to keep Python's; ``REWDECOMP_NATIVE=0`` turns it off for all).
    native_physics: ClassVar[bool] = True
    #: The model's fields that :meth:`reset` randomises (from their nominal values).
    RANDOMISED_FIELDS: ClassVar[tuple[str, ...]] = (
        "body_ipos",
        "body_mass",
        "actuator_gainprm",
        "actuator_biasprm",
        "geom_friction",
    )

    def __init__(
        self,
        control_hz: int = 25,
        duration: float = 20.0,
        frame_stack: int = 1,
        slope_deg: float = 0.0,
        slope_start: float = 0.3,
        obstacles: Sequence[tuple[float, float]] = (),
        pushes: Sequence[tuple[float, Sequence[float], float]] = (),
        random_pushes: Mapping[str, Any] | None = None,
        com_offset: float = 0.0,
        mass_scale: tuple[float, float] | None = None,
        kp_scale: tuple[float, float] | None = None,
        friction_range: tuple[float, float] | None = None,
        action_scale: float | None = None,
        step_vmax: float = V_MAX,
        step_reward: Literal["distance", "velocity"] = "distance",
        settle_time: float = 0.0,
        carry_velocity: bool = False,
        sole_scale: float | tuple[float, float] = am.BENCHMARK_SOLE_SCALE,
        straight_terms: bool = False,
        height_free: float = 0.0,
        flight_cost: float = 0.0,
        loop_faults: Mapping[str, Any] | None = None,
        variant: str = "AidaWalk-v0",
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
    ) -> None:
        self.substeps = round(1.0 / (control_hz * am.TIMESTEP))
        self.dt = self.substeps * am.TIMESTEP
        #: t^j at every physics step of a control period, (substeps, 6): the plan's controls in
        #: one product (see min_jerk_samples).
        self._powers = np.vander(np.arange(1, self.substeps + 1) * am.TIMESTEP, 6, increasing=True)
        #: T^2, 2 T^3, 2 T^4, 2 T^5 of the control period T as min_jerk_coeffs computes them.
        self._plan_consts = np.array(
            [self.dt**2, 2 * self.dt**3, 2 * self.dt**4, 2 * self.dt**5], dtype=np.float64
        )
        self.metadata = {**self.metadata, "render_fps": control_hz}
        self.max_steps = round(duration / self.dt)
        self.frame_stack = frame_stack
        self.slope_deg, self.slope_start = float(slope_deg), float(slope_start)
        self._fixed_pushes = [(float(t), np.asarray(f, np.float64), float(d)) for t, f, d in pushes]
        #: This episode's pushes: the fixed ones and, with ``random_pushes``, the drawn ones.
        self.pushes = list(self._fixed_pushes)
        self.random_pushes = None if random_pushes is None else RandomPushes.of(random_pushes)
        self.com_offset = com_offset
        if action_scale is not None and not action_scale > 0:
            raise ValueError(
                f"action_scale must be a positive angle in radians, got {action_scale}"
            )
        self.action_scale = action_scale
        self.mass_scale, self.kp_scale, self.friction_range = mass_scale, kp_scale, friction_range
        self.sole_scale = sole_scales(sole_scale)
        self.model = mujoco.MjModel.from_xml_string(
            am.build_xml(slope_deg, slope_start, obstacles, sole_scale=self.sole_scale)
        )
        self._forces = np.zeros((self.substeps, self.model.nu))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.pelvis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
        m.body_sameframe[self.pelvis] = 0  # else body_ipos changes are ignored (spec pitfall)
        self._nominal = {k: getattr(m, k).copy() for k in self.RANDOMISED_FIELDS}
        self.qadr = np.array(
            [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in am.JOINTS]
        )
        self.vadr = np.array(
            [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in am.JOINTS]
        )
        ranges = np.array([am.joint_range(j) for j in am.JOINTS])
        self.low, self.high = ranges[:, 0], ranges[:, 1]
        self.stand = np.array(am.STAND_POSE * 2)
        self.feet = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{s}_foot_geom")
            for s in ("left", "right")
        ]
        ground = ["floor", "slope"] + [f"obstacle{i}" for i in range(len(obstacles))]
        self.ground = {
            g for g in (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ground) if g >= 0
        }
        self.foot_threshold = (
            0.1 * m.body_subtreemass[self.pelvis] * G,
            0.05 * m.body_subtreemass[self.pelvis] * G,
        )
        frame = 23
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (frame * frame_stack,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (10,), np.float32)
        if not step_vmax > 0:
            raise ValueError(f"step_vmax must be a positive speed in m/s, got {step_vmax}")
        if step_reward not in ("distance", "velocity"):
            raise ValueError(f"step_reward must be 'distance' or 'velocity', got {step_reward!r}")
        if not settle_time >= 0:
            raise ValueError(f"settle_time must be >= 0 seconds, got {settle_time}")
        self.step_reward = step_reward
        self.settle_steps = round(settle_time / am.TIMESTEP)
        self.carry_velocity = bool(carry_velocity)
        self.straight_terms = bool(straight_terms)
        if not (0 <= height_free < 0.6 * H0 and 0 <= flight_cost <= 1):
            raise ValueError(
                f"height_free must lie in [0, {0.6 * H0:.3f}) m (below it the robot has fallen) "
                f"and flight_cost in [0, 1] (the step bound's share), got {height_free} and "
                f"{flight_cost}"
            )
        self.height_free = float(height_free)
        step_bound = step_vmax * (self.dt if step_reward == "distance" else 1.0)
        self.flight_step = -float(flight_cost) * step_bound
        self.decomposition = aida_decomposition(
            step_vmax, self.dt, step_reward, variant, self.straight_terms
        )
        self.loop_faults = LoopFaults.of(loop_faults)
        self._loop = (
            FaultyLoop(self.loop_faults, self.observation_layout())
            if self.loop_faults.active
            else None
        )
        self.render_mode = render_mode
        self._renderer = None
        self._render_size = (width, height)

    # ------------------------------------------------------------------ helpers
    def observation_layout(self) -> list[dict[str, Any]]:
        """One frame's 23 entries (the exported policy's manifest): name, unit, quantum."""
        joints = [
            {"name": f"joint.{j}", "unit": "rad", "quantum": am.ENCODER_RAD} for j in am.JOINTS
        ]
        imu = [{"name": f"imu.quat.{c}", "unit": ""} for c in "wxyz"]
        imu += [{"name": f"imu.gyro.{c}", "unit": "rad/s"} for c in "xyz"]
        imu += [{"name": f"imu.acc.{c}", "unit": "m/s^2"} for c in "xyz"]
        imu += [{"name": f"imu.{c}", "unit": "rad"} for c in ("roll", "pitch", "yaw")]
        return joints + imu

    def action_layout(self) -> dict[str, Any]:
        """What an action commands (the exported policy's manifest)."""
        scale = self.action_scale
        meaning = (
            f"joint position targets: stand + {scale} rad * action, clipped to the joint range"
            if scale is not None
            else "joint position targets: -1 the lower limit, 0 the stand pose, 1 the upper"
        )
        return {
            "joints": list(am.JOINTS),
            "meaning": meaning + "; each period a minimum-jerk plan to them, tracked by PD servos",
            "stand_pose_rad": [float(x) for x in self.stand],
            "joint_low_rad": [float(x) for x in self.low],
            "joint_high_rad": [float(x) for x in self.high],
            "action_scale_rad": scale,
        }

    def action_to_targets(self, action: np.ndarray) -> np.ndarray:
        """Joint targets (rad) of an action in [-1, 1]^10 (see ``action_scale``)."""
        a = np.clip(np.asarray(action, np.float64), -1.0, 1.0)
        if self.action_scale is not None:
            return np.clip(self.stand + self.action_scale * a, self.low, self.high)
        return self.stand + a * np.where(a < 0, self.stand - self.low, self.high - self.stand)

    def targets_to_action(self, targets: np.ndarray) -> np.ndarray:
        """The action that commands ``targets`` (rad), clipped to [-1, 1]; 0 is the stand pose."""
        d = np.asarray(targets, np.float64) - self.stand
        if self.action_scale is not None:
            a = d / self.action_scale
        else:
            a = d / np.where(d < 0, self.stand - self.low, self.high - self.stand)
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    def terrain_height(self, x: float) -> float:
        return am.terrain_height(x, self.slope_deg, self.slope_start)

    def pelvis_com_offset(self) -> np.ndarray:
        """How far the last reset moved the pelvis CoM from the model's (m, x y z;
        ``com_offset``)."""
        return self.model.body_ipos[self.pelvis] - self._nominal["body_ipos"][self.pelvis]

    def pelvis_height(self) -> float:
        x, _, z = self.data.xpos[self.pelvis]
        return float(z - self.terrain_height(float(x)))

    def rpy(self) -> np.ndarray:
        return quat_to_rpy(self.data.xquat[self.pelvis])

    def _foot_forces(self) -> np.ndarray:
        """Normal force of each foot on the ground (N)."""
        out = np.zeros(2)
        f6 = np.zeros(6)
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            for k, foot in enumerate(self.feet):
                if (c.geom1 == foot and c.geom2 in self.ground) or (
                    c.geom2 == foot and c.geom1 in self.ground
                ):
                    mujoco.mj_contactForce(self.model, self.data, i, f6)
                    out[k] += abs(f6[0])
        return out

    def _non_foot_contact(self) -> bool:
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            g1, g2 = c.geom1, c.geom2
            if (g1 in self.ground) != (g2 in self.ground):
                other = g2 if g1 in self.ground else g1
                if other not in self.feet:
                    return True
        return False

    def fallen(self) -> bool:
        """The spec's fall: pelvis below 0.6 h0 above the terrain, |roll| or |pitch| > 0.785,
        or a non-foot geom touching the ground."""
        roll, pitch, _ = self.rpy()
        return (
            self.pelvis_height() < 0.6 * H0
            or abs(roll) > 0.785
            or abs(pitch) > 0.785
            or self._non_foot_contact()
        )

    def _frame(self) -> np.ndarray:
        d = self.data
        q = d.qpos[self.qadr]
        q = np.round(q / am.ENCODER_RAD) * am.ENCODER_RAD
        quat, gyro, acc = d.sensordata[0:4], d.sensordata[4:7], d.sensordata[7:10]
        return np.concatenate([q, quat, gyro, acc, quat_to_rpy(quat)])

    def _sensed(self) -> np.ndarray:
        """The frame the policy receives: :meth:`_frame` through the loop's faults."""
        if self._loop is None:
            return self._frame()
        return self._loop.sense(self._frame(), self.np_random)

    def _obs(self) -> np.ndarray:
        return np.concatenate(list(self._frames))

    # ------------------------------------------------------------------ randomisation
    def _randomise(self) -> None:
        m, nom, rng = self.model, self._nominal, self.np_random
        for k in self.RANDOMISED_FIELDS:
            getattr(m, k)[:] = nom[k]
        if self.com_offset:
            m.body_ipos[self.pelvis] = nom["body_ipos"][self.pelvis] + rng.uniform(
                -self.com_offset, self.com_offset, 3
            )
        if self.mass_scale:
            m.body_mass[1:] = nom["body_mass"][1:] * rng.uniform(*self.mass_scale, m.nbody - 1)
        if self.kp_scale:
            s = rng.uniform(*self.kp_scale, m.nu)
            m.actuator_gainprm[:, 0] = nom["actuator_gainprm"][:, 0] * s
            m.actuator_biasprm[:, 1] = nom["actuator_biasprm"][:, 1] * s
        if self.friction_range:
            m.geom_friction[:, 0] = rng.uniform(*self.friction_range)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._randomise()
        if self.random_pushes is not None:
            self.pushes = self._fixed_pushes + self.random_pushes.draw(self.np_random)
        mujoco.mj_resetData(self.model, self.data)
        d = self.data
        d.qpos[2] = H0 + 0.004 + self.terrain_height(0.0)
        d.qpos[self.qadr] = self.stand
        d.ctrl[:] = self.stand
        mujoco.mj_forward(self.model, self.data)
        if self.settle_steps:
            mujoco.mj_step(self.model, self.data, self.settle_steps)
            mujoco.mj_forward(self.model, self.data)
        self._plan = min_jerk_coeffs(self.stand, np.zeros(10), np.zeros(10), self.stand, self.dt)
        self._plan_state = np.stack([self.stand, np.zeros(10), np.zeros(10)])
        self.t = 0
        self._contact = self._foot_forces() > self.foot_threshold[0]
        self._phase_since = 0.0
        self._lift_pos = [d.geom_xpos[f].copy() for f in self.feet]
        self._gait_origin = d.xpos[self.pelvis, :2].copy()
        self._gait_yaw = float(self.rpy()[2])
        self._pelvis_xy = d.xpos[self.pelvis, :2].copy()
        if self._loop is not None:
            self._loop.reset(self.targets_to_action(self.stand))
        self._frames = [self._sensed()] * self.frame_stack
        return self._obs(), self._info(np.zeros(6))

    def step(self, action: np.ndarray):
        d = self.data
        if self._loop is not None:
            action = self._loop.command(action)
        self._plan, plan_end = self._replan(self.action_to_targets(action))
        before = self._pelvis_xy
        torque = self._integrate()
        self._plan_state = plan_end
        self.t += 1
        self._pelvis_xy = d.xpos[self.pelvis, :2].copy()
        moved = self._pelvis_xy - before
        if self.step_reward == "velocity":
            moved = moved / self.dt
        fell = self.fallen()
        gait = self._gait_event()
        rpy = self.rpy()
        step = float(moved[0])  # |d| cos(angle to the walking direction +x)
        height = abs(self.pelvis_height() - H0)
        orientation = float(np.abs(rpy[:2]).sum())
        grounded = bool(self._contact.any())
        lateral = 0.0
        if self.straight_terms:
            step, lateral, heading = straight_walk_terms(
                step, float(rpy[2]), float(self._pelvis_xy[1]), grounded
            )
            orientation += heading
        if self.height_free or self.flight_step:
            step, height = crouch_and_flight_terms(
                height, grounded, step, self.height_free, self.flight_step
            )
        height += lateral
        r = np.array(
            [
                WEIGHTS["gait"] * gait,
                WEIGHTS["step"] * step,
                -WEIGHTS["torque"] * torque,
                -WEIGHTS["height"] * height,
                -WEIGHTS["orientation"] * orientation,
                FALL_REWARD if fell else 0.0,
            ]
        )
        self._frames = [*self._frames[1:], self._sensed()]
        truncated = self.t >= self.max_steps and not fell
        if self.render_mode == "human":
            self.render()
        return self._obs(), float(r.sum()), fell, truncated, self._info(r)

    # ------------------------------------------------------------------ snapshots
    def episode_state(self) -> dict[str, Any]:
        """What the running episode keeps beyond MuJoCo's state and the RNG (both stored by
        :func:`rewdecomp.envs.snapshot.snapshot_env`): this reset's randomised model fields,
        the planner's state, the step count, the gait detector's state, the pelvis position the
        next step's distance starts from, and the observation frames. NumPy arrays and numbers."""
        m = self.model
        return {
            "build": self._build_fingerprint(),
            "model": {k: getattr(m, k).copy() for k in self.RANDOMISED_FIELDS},
            "plan_state": self._plan_state.copy(),
            "t": int(self.t),
            "contact": self._contact.copy(),
            "phase_since": float(self._phase_since),
            "lift_pos": np.stack(self._lift_pos),
            "gait_origin": self._gait_origin.copy(),
            "gait_yaw": float(self._gait_yaw),
            "pelvis_xy": self._pelvis_xy.copy(),
            "frames": np.stack(self._frames),
            **({"loop": self._loop.state()} if self._loop is not None else {}),
            **({"drawn_pushes": self._drawn_pushes()} if self.random_pushes is not None else {}),
        }

    def _drawn_pushes(self) -> np.ndarray:
        """This episode's drawn pushes, (n, 5): start s, force (3,) N, duration s."""
        drawn = self.pushes[len(self._fixed_pushes) :]
        return np.array([[t, *f, d] for t, f, d in drawn], dtype=np.float64).reshape(-1, 5)

    def _build_fingerprint(self) -> np.ndarray:
        """The numbers that tell this env's build apart: the control period, the slope, the
        fixed pushes and the geometry (bodies' and geoms' placements and sizes: obstacles,
        soles)."""
        m = self.model
        pushes = [[t, *f, d] for t, f, d in self._fixed_pushes]
        head = [self.dt, self.slope_deg, self.slope_start, len(pushes)]
        parts = [np.ravel(pushes), m.body_pos, m.body_quat, m.geom_pos, m.geom_quat, m.geom_size]
        return np.concatenate([head, *(np.ravel(p) for p in parts)])

    def restore_episode_state(self, state: dict[str, Any]) -> None:
        """Put :meth:`episode_state`'s values back (arrays may arrive as tensors); the env must
        be built with the same arguments. MuJoCo's state is the snapshot's to restore."""
        m = self.model
        build = np.asarray(state["build"], dtype=np.float64)
        mine = self._build_fingerprint()
        if build.shape != mine.shape or not np.array_equal(build, mine):
            raise SnapshotUnsupportedError(
                "the snapshot was taken of an AIDA env built otherwise (another control rate, "
                "slope, push schedule, obstacle set or sole size)"
            )
        fields = {
            k: np.asarray(state["model"][k], dtype=np.float64) for k in self.RANDOMISED_FIELDS
        }
        for k, value in fields.items():  # every check before anything changes
            if value.shape != getattr(m, k).shape:
                raise SnapshotUnsupportedError(
                    f"the snapshot's model.{k} has shape {value.shape}, this env's "
                    f"{getattr(m, k).shape}: it was taken of an AIDA env built otherwise"
                )
        frames = np.asarray(state["frames"], dtype=np.float64)
        if frames.shape != (self.frame_stack, 23):
            raise SnapshotUnsupportedError(
                f"the snapshot holds {frames.shape[0]} frames, this env stacks {self.frame_stack}"
            )
        if self._loop is not None and "loop" not in state:
            raise SnapshotUnsupportedError(
                "the snapshot was taken of an AIDA env without loop_faults, this one has them"
            )
        if (self.random_pushes is None) != ("drawn_pushes" not in state):
            raise SnapshotUnsupportedError(
                "the snapshot was taken of an AIDA env "
                + ("without random_pushes, this one has them" if self.random_pushes is not None
                   else "with random_pushes, this one has none")
            )  # fmt: skip
        drawn = np.asarray(state.get("drawn_pushes", np.zeros((0, 5))), dtype=np.float64)
        if drawn.ndim != 2 or drawn.shape[1] != 5:
            raise SnapshotUnsupportedError(
                f"the snapshot's drawn pushes have shape {drawn.shape}, expected (n, 5)"
            )
        for k, value in fields.items():
            getattr(m, k)[:] = value
        self._plan_state = np.asarray(state["plan_state"], dtype=np.float64).copy()
        self.t = int(state["t"])
        self._contact = np.asarray(state["contact"], dtype=bool).copy()
        self._phase_since = float(state["phase_since"])
        self._lift_pos = list(np.asarray(state["lift_pos"], dtype=np.float64).copy())
        self._gait_origin = np.asarray(state["gait_origin"], dtype=np.float64).copy()
        self._gait_yaw = float(state.get("gait_yaw", 0.0))  # snapshots from before v2: unused
        self._pelvis_xy = np.asarray(state["pelvis_xy"], dtype=np.float64).copy()
        self._frames = list(frames.copy())
        if self._loop is not None:
            self._loop.restore(state["loop"])
        self.pushes = self._fixed_pushes + [
            (float(p[0]), p[1:4].copy(), float(p[4])) for p in drawn
        ]

    def _replan(self, targets: np.ndarray) -> tuple[np.ndarray, Any]:
        """The control period's minimum-jerk plan (6, 10) from the planner's state to
        ``targets``, and the planner's position, velocity and acceleration at its end; in one
        native call (:mod:`rewdecomp.envs.native_physics`) where it builds, the same numbers."""
        physics = native_physics.load() if self.native_physics else None
        if physics is None:
            x0, v0, a0 = self._plan_state
            vf = (targets - x0) / self.dt if self.carry_velocity else 0.0
            plan = min_jerk_coeffs(x0, v0, a0, targets, self.dt, vf)
            return plan, min_jerk_eval(plan, self.dt)
        plan, end = np.empty((6, 10)), np.empty((3, 10))
        state = np.asarray(self._plan_state, dtype=np.float64)
        physics.plan(state, targets, self.dt, self._plan_consts, self.carry_velocity, plan, end)
        return plan, end

    def _integrate(self) -> float:
        """The physics steps of one control period, tracking ``self._plan`` (all its controls
        evaluated in one product); returns the mean of sum_i |tau_i| over them. A period no
        push acts in runs in one native call (:mod:`rewdecomp.envs.native_physics`) where it
        builds, the same trajectory as the Python loop."""
        controls = self._powers @ self._plan
        pushed = self._pushed_period()
        physics = None if pushed or not self.native_physics else native_physics.load()
        if physics is None:
            return self._integrate_python(controls)
        if self.pushes:  # a push that ended with the last period leaves its force behind
            self.data.xfrc_applied[self.pelvis, :3] = 0.0
        physics.integrate(self.model._address, self.data._address, controls, self._forces)
        torque = 0.0
        for per_step in np.abs(self._forces).sum(axis=1).tolist():
            torque += per_step
        return torque / self.substeps

    def _integrate_python(self, controls: np.ndarray) -> float:
        """:meth:`_integrate`'s steps one by one from Python (with the pushes' forces)."""
        d, m = self.data, self.model
        torque = 0.0
        for k in range(1, self.substeps + 1):
            if self.pushes:
                d.xfrc_applied[self.pelvis, :3] = self._push_force(
                    (self.t * self.substeps + k) * am.TIMESTEP
                )
            d.ctrl[:] = controls[k - 1]
            mujoco.mj_step(m, d)
            torque += float(np.abs(d.actuator_force).sum())
        return torque / self.substeps

    def _pushed_period(self) -> bool:
        """Whether a push acts at any physics step of the coming control period: the steps at
        times (t substeps + k) timestep, k = 1..substeps, as :meth:`_integrate_python` has them."""
        first = (self.t * self.substeps + 1) * am.TIMESTEP
        last = (self.t * self.substeps + self.substeps) * am.TIMESTEP
        return any(start <= last and first < start + duration for start, _, duration in self.pushes)

    def _push_force(self, time_s: float) -> np.ndarray:
        f = np.zeros(3)
        for start, force, duration in self.pushes:
            if start <= time_s < start + duration:
                f += force
        return f

    def _gait_event(self) -> float:
        """The spec's gait detection, once per control step; returns d_gait cos(theta_gait) when a
        gait (single -> double support, landing with the swing foot) occurs, else 0."""
        d = self.data
        forces = self._foot_forces()
        on, off = self.foot_threshold
        contact = np.where(self._contact, forces > off, forces > on)
        was_single = self._contact.sum() == 1
        self._phase_since += self.dt
        reward = 0.0
        for k in range(2):
            if self._contact[k] and not contact[k]:
                self._lift_pos[k] = d.geom_xpos[self.feet[k]].copy()
        if was_single and contact.all():
            swing = int(np.flatnonzero(~self._contact)[0])
            landed = d.geom_xpos[self.feet[swing]]
            if (
                self._phase_since >= 0.08
                and np.linalg.norm(landed[:2] - self._lift_pos[swing][:2]) >= 0.005
            ):
                disp = d.xpos[self.pelvis, :2] - self._gait_origin
                reward = float(disp[0])  # |d_gait| cos(angle between it and +x)
                yaw = float(self.rpy()[2])
                if self.straight_terms:  # theta_gait: the heading change over the gait
                    reward *= math.cos(yaw - self._gait_yaw)
                self._gait_origin = d.xpos[self.pelvis, :2].copy()
                self._gait_yaw = yaw
        if (contact != self._contact).any():
            self._phase_since = 0.0
        self._contact = contact
        return reward

    def _info(self, r: np.ndarray) -> dict[str, Any]:
        info = {f"reward_{n}": float(v) for n, v in zip(COMPONENTS, r)}
        info["x_position"] = float(self.data.xpos[self.pelvis, 0])
        info["pelvis_height"] = self.pelvis_height()
        info["contact"] = self._contact.copy()
        return info

    def render(self):
        if self.render_mode is None:
            return None
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            w, h = self._render_size
            self._renderer = MujocoRenderer(
                self.model, self.data, width=w, height=h, camera_name="track"
            )
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class StepByStepAidaWalkEnv(AidaWalkEnv):
    """The original physics loop, one :func:`min_jerk_eval` per physics step: the reference that
    tests and ``benchmarks/aida_train_speed.py`` compare :class:`AidaWalkEnv` with (and the
    plan from Python, as it was)."""

    native_physics = False

    def _integrate(self) -> float:
        d, m = self.data, self.model
        torque = 0.0
        for k in range(1, self.substeps + 1):
            time_s = (self.t * self.substeps + k) * am.TIMESTEP
            d.xfrc_applied[self.pelvis, :3] = self._push_force(time_s)
            d.ctrl[:] = min_jerk_eval(self._plan, k * am.TIMESTEP)[0]
            mujoco.mj_step(m, d)
            torque += float(np.abs(d.actuator_force).sum())
        return torque / self.substeps
