"""A classical ZMP walking controller for the AIDA biped (Kajita et al. 2003, preview control).

Footstep plan -> ZMP reference -> cart-table preview control of the CoM (integral form, gains
from the discrete Riccati equation) -> swing-foot trajectories -> analytic leg IK -> joint
targets for ``rewdecomp/AidaWalk-v0``.

``ZMPWalker(feedback=FeedbackGains())`` closes the loop on the measured state (pelvis IMU and
joint encoders): capture-point (DCM) step adjustment, early landing of a pushed swing foot and
a high-passed DCM error, rewdecomp.control.zmp_feedback and docs/zmp.md.
``ZMPWalker.closed_loop()`` is the baseline (the deep crouch), ``ZMPWalker.second_closed_loop()``
the baseline until 2026-12-18, ``ZMPWalker.first_closed_loop()`` the first closed loop (step
adjustment only), ``ZMPWalker()`` the open-loop walker.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from rewdecomp.control import zmp_feedback as fb
from rewdecomp.envs import aida_model as am

G = 9.81


def solve_dare(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, iters: int = 10_000
) -> np.ndarray:
    """The discrete algebraic Riccati equation P = A'PA - A'PB (R + B'PB)^-1 B'PA + Q, by
    fixed-point iteration (converges for stabilisable (A, B) and detectable (A, Q))."""
    P = Q.copy()
    for _ in range(iters):
        BtP = B.T @ P
        K = np.linalg.solve(R + BtP @ B, BtP @ A)
        P_next = A.T @ P @ A - A.T @ P @ B @ K + Q
        if np.max(np.abs(P_next - P)) < 1e-12 * max(1.0, np.max(np.abs(P))):
            return P_next
        P = P_next
    return P


@dataclass
class PreviewGains:
    """Gains of the integral-form preview controller:
    u(k) = -Gi sum(e) - Gx x(k) - sum_l Gp(l) p_ref(k + l)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Gi: float
    Gx: np.ndarray
    Gp: np.ndarray


def preview_gains(
    zc: float, T: float, n_preview: int, Qe: float = 1.0, R: float = 1e-6
) -> PreviewGains:
    """Kajita 2003 cart-table model x = [c, c', c''], jerk input, ZMP p = c - zc/g c'':
    A = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]], B = [T^3/6, T^2/2, T]', C = [1, 0, -zc/g];
    augmented with the integrated ZMP error, LQ gains from the Riccati equation."""
    A = np.array([[1.0, T, T * T / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    B = np.array([[T**3 / 6], [T * T / 2], [T]])
    C = np.array([[1.0, 0.0, -zc / G]])
    A1 = np.block([[np.eye(1), C @ A], [np.zeros((3, 1)), A]])
    B1 = np.vstack([C @ B, B])
    I1 = np.array([[1.0], [0.0], [0.0], [0.0]])
    Q = np.zeros((4, 4))
    Q[0, 0] = Qe
    Rm = np.array([[R]])
    P = solve_dare(A1, B1, Q, Rm)
    S = np.linalg.inv(Rm + B1.T @ P @ B1)
    K = S @ B1.T @ P @ A1
    Gi, Gx = float(K[0, 0]), K[0, 1:].copy()
    Ac = A1 - B1 @ K
    # Katayama et al. 1985: Gd(1) = -Gi, Gd(j) = S B1' X(j-1), X(1) = -Ac' P I1, X(j) = Ac' X(j-1).
    Gp = np.zeros(n_preview)
    Gp[0] = -Gi
    X = -Ac.T @ P @ I1
    for j in range(1, n_preview):
        Gp[j] = float((S @ B1.T @ X)[0, 0])
        X = Ac.T @ X
    return PreviewGains(A, B, C, Gi, Gx, Gp)


@dataclass
class GaitParams:
    """Gait settings (AIDA_SPEC: 0.5 s per step, 0.4 s single + 0.1 s double support, step width
    8 cm, swing height 2-2.5 cm; step length 6 cm here for 0.12 m/s). Preview: zc 0.227 m (the CoM
    height), T 0.01 s, 1 s preview."""

    step_length: float = 0.06
    step_width: float = 0.08
    single_support: float = 0.4
    double_support: float = 0.1
    swing_height: float = 0.025
    pelvis_height: float = 0.288
    zc: float = 0.227
    dt: float = 0.01
    preview_time: float = 1.0
    start_delay: float = 0.6
    steps: int = 40
    #: Each footstep this much further left (m; negative: right) than the one before: a
    #: sidestepping walk (the reward analysis's scripted drift); 0 walks straight.
    lateral_step: float = 0.0


#: The closed-loop walker's gait: the open-loop one, crouched (pelvis 1.8 cm lower, the CoM
#: height with it) so that the legs reach an adjusted landing point.
CROUCHED_GAIT = GaitParams(pelvis_height=0.27, zc=0.21)
#: The second closed loop's gait (the baseline until 2026-12-18, ``"zmp-tall"``): crouched, on
#: 11 cm wide steps instead of 8 cm.
SECOND_LOOP_GAIT = GaitParams(pelvis_height=0.27, zc=0.21, step_width=0.11)
#: The baseline's gait (docs/zmp.md, "The deep crouch"): the pelvis at 0.225 m (a lower CoM, a
#: smaller moment of a push about the sole's edge, more reach), 6.5 cm steps (the crouched robot
#: walks a little short of its plan), 13 cm wide.
CLOSED_LOOP_GAIT = GaitParams(pelvis_height=0.225, zc=0.165, step_length=0.065, step_width=0.13)


def leg_ik(foot: np.ndarray, hip: np.ndarray) -> np.ndarray:
    """Joint angles (hip roll, hip pitch, knee, ankle pitch, ankle roll) that put the sole centre
    at ``foot`` (pelvis frame, pelvis upright) with the sole flat, hip at ``hip``."""
    ankle = foot + np.array(
        [-0.01, 0.0, 0.03]
    )  # sole centre is 1 cm ahead of, 3 cm below the ankle
    r = ankle - hip
    hip_roll = math.atan2(r[1], -r[2])
    length = math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2)
    l1 = l2 = 0.11
    length = min(length, l1 + l2 - 1e-6)
    knee = math.pi - math.acos((l1 * l1 + l2 * l2 - length * length) / (2 * l1 * l2))
    alpha = math.atan2(r[0], math.sqrt(r[1] ** 2 + r[2] ** 2))  # forward lean of hip->ankle
    beta = math.acos((l1 * l1 + length * length - l2 * l2) / (2 * l1 * length))
    hip_pitch = -(alpha + beta)
    ankle_pitch = -(hip_pitch + knee)
    return np.array([hip_roll, hip_pitch, knee, ankle_pitch, -hip_roll])


class ZMPWalker:
    """Walks AIDA forward with ZMP preview control. Call :meth:`reset` with the env's control
    period, then :meth:`act` every control step to get the joint targets (radians) — or
    :meth:`action`, the env's normalised action.

    ``feedback=None`` (the default) is open loop: the planned CoM and feet, whatever the robot
    does. With :class:`~rewdecomp.control.zmp_feedback.FeedbackGains` the walker measures the
    DCM from the last observation frame (IMU quaternion and joint encoders) and moves each swing
    foot's landing point, and with it the rest of the plan, by the predicted DCM error
    (docs/zmp.md). ``sole_scale``: the robot's soles (the env's option), for the estimator's
    lowest sole corners."""

    def __init__(
        self,
        params: GaitParams | None = None,
        feedback: fb.FeedbackGains | None = None,
        *,
        sole_scale: tuple[float, float] = am.BENCHMARK_SOLE_SCALE,
    ) -> None:
        self.p = params or GaitParams()
        self.feedback = feedback
        self.n_preview = round(self.p.preview_time / self.p.dt)
        self.gains = preview_gains(self.p.zc, self.p.dt, self.n_preview)
        self.low = np.array([am.joint_range(j)[0] for j in am.JOINTS])
        self.high = np.array([am.joint_range(j)[1] for j in am.JOINTS])
        self.omega = fb.omega(self.p.zc)
        self.estimator = fb.KinematicCoM(sole_scale) if feedback is not None else None
        self._plan()

    @classmethod
    def closed_loop(
        cls,
        feedback: fb.FeedbackGains | None = None,
        params: GaitParams | None = None,
        *,
        sole_scale: tuple[float, float] = am.BENCHMARK_SOLE_SCALE,
    ) -> ZMPWalker:
        """The baseline: :data:`CLOSED_LOOP_GAIT` (or ``params``) with feedback (default gains).
        On soles wider than the spec's (``sole_scale[1]`` > 1) the step width and the default
        ``min_width`` grow by the extra width, so that the feet keep the spec robot's
        clearance."""
        extra = (sole_scale[1] - 1.0) * 2 * am.SOLE_HALF[1]
        params = params or CLOSED_LOOP_GAIT
        params = replace(params, step_width=params.step_width + extra)
        if feedback is None:
            feedback = fb.FeedbackGains()
            feedback = replace(feedback, min_width=feedback.min_width + extra)
        return cls(params, feedback, sole_scale=sole_scale)

    @classmethod
    def second_closed_loop(
        cls, *, sole_scale: tuple[float, float] = am.BENCHMARK_SOLE_SCALE
    ) -> ZMPWalker:
        """The baseline until 2026-12-18 (``"zmp-tall"``): the same feedback on
        :data:`SECOND_LOOP_GAIT`, its pelvis at 0.27 m."""
        return cls.closed_loop(params=SECOND_LOOP_GAIT, sole_scale=sole_scale)

    @classmethod
    def first_closed_loop(
        cls, *, sole_scale: tuple[float, float] = am.BENCHMARK_SOLE_SCALE
    ) -> ZMPWalker:
        """The first closed-loop walker (results/aida-zmp-feedback): step adjustment only, on
        :data:`CROUCHED_GAIT`."""
        return cls(CROUCHED_GAIT, fb.FeedbackGains.first(), sole_scale=sole_scale)

    def _plan(self) -> None:
        """Footsteps, and the ZMP reference (x, y) at every dt: at the stance foot during single
        support, moving linearly between the feet during double support."""
        p = self.p
        half = p.step_width / 2
        feet = {"left": [(0.0, 0.0, half)], "right": [(0.0, 0.0, -half)]}
        keys = [(0.0, 0.0, 0.0), (max(0.0, p.start_delay - 0.3), 0.0, 0.0)]
        t, swing, stance = p.start_delay, "left", (0.0, -half)
        for k in range(1, p.steps + 1):
            x_new = stance[0] if k == p.steps else k * p.step_length
            keys += [(t, *stance), (t + p.single_support, *stance)]
            t += p.single_support
            y_new = (half if swing == "left" else -half) + k * p.lateral_step
            feet[swing].append((t, x_new, y_new))
            stance = (x_new, y_new)
            t += p.double_support
            swing = "right" if swing == "left" else "left"
        keys.append((t + 0.2, stance[0], p.steps * p.lateral_step))
        self.feet = feet
        self.end_time = t
        horizon = t + p.preview_time + 2.0
        times = np.arange(int(horizon / p.dt) + 1) * p.dt
        kt = np.array([k[0] for k in keys])
        self.ref = np.stack(
            [
                np.interp(times, kt, [k[1] for k in keys]),
                np.interp(times, kt, [k[2] for k in keys]),
            ],
            axis=1,
        )

    def reset(self, control_dt: float) -> None:
        self.control_dt = control_dt
        self.t = 0.0
        self.k = 0
        self.state = np.zeros((3, 2))  # [c, c', c''] for x and y
        self.err = np.zeros(2)
        # Feedback: each foot's offset from its planned footprint, the offset of the last
        # landing (every later footstep moves with it), the live adjustment of the swing foot.
        self.offset = {"left": np.zeros(2), "right": np.zeros(2)}
        self.shift = np.zeros(2)
        self.delta = np.zeros(2)
        self.live_step = 0
        self.prev_rel: np.ndarray | None = None
        self.prev_weights = np.array([0.5, 0.5])
        self.velocity = np.zeros(2)
        self.dcm_error = np.zeros(2)
        self.com_error = np.zeros(2)
        self.sole_heights = np.zeros(2)
        self.bias = np.zeros(2)  # the slowly varying part of the DCM error (slopes, CoM offset)
        # Step timing: the plan clock's speed against real time (1 unless a landing is early),
        # real time, and each landing's (step, plan time, real time).
        self.rate = 1.0
        self.real_t = 0.0
        self.touchdowns: list[tuple[int, float, float]] = []

    def _advance(self) -> None:
        g = self.gains
        n = len(self.ref)
        preview = self.ref[np.minimum(np.arange(self.k + 1, self.k + 1 + self.n_preview), n - 1)]
        zmp = (g.C @ self.state)[0]
        self.err += zmp - self.ref[min(self.k, n - 1)]
        u = -g.Gi * self.err - g.Gx @ self.state - g.Gp @ preview
        self.state = g.A @ self.state + g.B @ u[None, :]
        self.k += 1
        self.t = self.k * self.p.dt

    def _foot(self, side: str, t: float) -> np.ndarray:
        """World position of a foot's sole centre at time t (swing: min-jerk in x, sine in z)."""
        p = self.p
        steps = self.feet[side]
        for i in range(1, len(steps)):
            t_land, x1, y1 = steps[i]
            t_lift = t_land - p.single_support
            _, x0, y0 = steps[i - 1]
            if t < t_lift:
                return np.array([x0, y0, 0.0])
            if t < t_land:
                s = (t - t_lift) / p.single_support
                blend = 10 * s**3 - 15 * s**4 + 6 * s**5
                return np.array(
                    [
                        x0 + (x1 - x0) * blend,
                        y0 + (y1 - y0) * blend,
                        p.swing_height * math.sin(math.pi * s),
                    ]
                )
        _, x, y = steps[-1]
        return np.array([x, y, 0.0])

    def _phase(self, t: float) -> tuple[int, float, float]:
        """(step k, time since its lift-off, weight of its swing foot's new footprint in the
        support): k = 0 before the first step; the weight is 0 in single support and rises
        linearly to 1 during the double support after the landing (as the ZMP reference)."""
        p = self.p
        period = p.single_support + p.double_support
        if t < p.start_delay:
            return 0, 0.0, 0.0
        k = min(int((t - p.start_delay) // period) + 1, p.steps)
        since = t - p.start_delay - (k - 1) * period
        landed = min(max((since - p.single_support) / p.double_support, 0.0), 1.0)
        return k, since, landed

    def _support_weights(self, t: float) -> np.ndarray:
        """Weights (left, right) of the feet in the ZMP reference at t (they sum to 1)."""
        p = self.p
        k, _, landed = self._phase(t)
        if k == 0:
            s = min(max((t - (p.start_delay - 0.3)) / 0.3, 0.0), 1.0)
            return np.array([0.5 - 0.5 * s, 0.5 + 0.5 * s])
        swing = 0 if k % 2 == 1 else 1
        w = np.zeros(2)
        w[swing], w[1 - swing] = landed, 1.0 - landed
        if t >= self.end_time:
            s = min((t - self.end_time) / 0.2, 1.0)
            w = (1 - s) * w + s * np.array([0.5, 0.5])
        return w

    def act(self, frame: np.ndarray | None = None) -> np.ndarray:
        """Advance one control period; joint targets (rad) in the env's joint order. ``frame``:
        the env's last 23-D observation frame, needed with feedback."""
        if self.feedback is not None:
            if frame is None:
                raise ValueError("the feedback walker needs the observation frame")
            self._feedback(frame)
        target_k = self.k + round(self.rate * self.control_dt / self.p.dt)
        self.real_t += self.control_dt
        while self.k < target_k:
            self._advance()
        if self.feedback is not None:
            self._land(self.t)
        com = self.state[0]
        pelvis = np.array([com[0], com[1], self.p.pelvis_height])
        pelvis[:2] += self._support_offset(self.t)
        if self.feedback is not None:
            pelvis[:2] += self.feedback.com_gain * self.com_error
        out = []
        for side, y in (("left", 0.04), ("right", -0.04)):
            foot = self._foot(side, self.t) + self._foot_offset(side, self.t) - pelvis
            if self.feedback is not None and self._swinging(side, self.t):
                out.append(self._tilted_leg(foot, np.array([0.0, y, -0.055]), frame))
            else:
                out.append(leg_ik(foot, np.array([0.0, y, -0.055])))
        return np.clip(np.concatenate(out), self.low, self.high)

    def _swinging(self, side: str, t: float) -> bool:
        k, since, _ = self._phase(t)
        return (
            k > 0 and side == ("left" if k % 2 == 1 else "right") and since < self.p.single_support
        )

    def _tilted_leg(self, foot: np.ndarray, hip: np.ndarray, frame: np.ndarray) -> np.ndarray:
        """Swing leg joints for a foot target given in the upright frame, the pelvis tilted by
        the measured roll and pitch (times ``tilt_gain``): target R^T foot, sole flat in the
        world (ankle pitch - pitch, ankle roll - roll)."""
        roll, pitch = np.asarray(self.feedback.tilt_gain) * frame[20:22]
        q = leg_ik(fb.tilt(roll, pitch).T @ foot, hip)
        q[3] -= pitch
        q[4] -= roll
        return q

    # ------------------------------------------------------------------ feedback
    def _support_offset(self, t: float) -> np.ndarray:
        """Offset (2,) of the support point (the ZMP reference's blend of the feet) from plan."""
        w = self._support_weights(t)
        return w[0] * self.offset["left"] + w[1] * self.offset["right"]

    def _foot_offset(self, side: str, t: float) -> np.ndarray:
        """Offset (3,) of a foot from its planned position at t: its footprint's, blending in
        the swing towards the adjusted landing point (shift + delta) as the plan's min-jerk."""
        out = np.zeros(3)
        _, since, _ = self._phase(t)
        if self._swinging(side, t):
            s = since / self.p.single_support
            b = 10 * s**3 - 15 * s**4 + 6 * s**5
            out[:2] = (1 - b) * self.offset[side] + b * (self.shift + self.delta)
        else:
            out[:2] = self.offset[side]
        return out

    def _land(self, t: float) -> None:
        """Commit the live adjustment when its step lands: the foot's footprint and every later
        footstep move by it."""
        k, since, _ = self._phase(t)
        if self.live_step and (k != self.live_step or since >= self.p.single_support):
            side = "left" if self.live_step % 2 == 1 else "right"
            self.offset[side] = self.shift + self.delta
            self.shift = self.offset[side].copy()
            self.delta = np.zeros(2)
            self.touchdowns.append((self.live_step, t, self.real_t))
            self.live_step = 0

    def _measure(self, frame: np.ndarray) -> np.ndarray:
        """The DCM relative to the support point (2,), from the encoders and IMU in ``frame``."""
        rel = self.estimator.com_minus_soles(frame[:10], frame[10:14])[:, :2]
        self.sole_heights = self.estimator.lowest_sole_points()
        w = self._support_weights(self.t)
        if self.prev_rel is not None:
            held = self.prev_weights > 0
            wv = self.prev_weights * held / max(self.prev_weights[held].sum(), 1e-9)
            raw = (wv[:, None] * (rel - self.prev_rel)).sum(axis=0) / self.control_dt
            a = self.feedback.velocity_filter
            self.velocity = a * raw + (1 - a) * self.velocity
        self.prev_rel, self.prev_weights = rel, w
        c = (w[:, None] * rel).sum(axis=0)
        self.com_error = c - (self.state[0] - self.ref[self.k])
        return fb.dcm(c, self.velocity, self.omega)

    def _feedback(self, frame: np.ndarray) -> None:
        """DCM error against the plan, and the swing foot's landing adjustment from it."""
        g = self.feedback
        xi = self._measure(frame)
        raw = fb.dcm_error(xi, self.state[0], self.state[1], self.ref[self.k], self.omega)
        if g.bias_time > 0.0:
            self.bias = fb.error_bias(self.bias, raw, self.control_dt, g.bias_time)
        self.dcm_error = raw - self.bias
        k, since, _ = self._phase(self.t)
        tau = self.p.single_support - since
        self.rate = 1.0
        if k == 0 or tau <= g.freeze or self.t >= self.end_time:
            return
        self.live_step = k
        side = 0 if k % 2 == 1 else 1
        if (
            g.touchdown > 0.0
            and np.any(np.abs(self.dcm_error) > g.deadband)
            and since >= g.touchdown_after * self.p.single_support
            and self.sole_heights[side] - self.sole_heights[1 - side] <= g.touchdown
        ):
            self._touch_down(k, tau)
            return
        room = self._lateral_room(k)
        if g.max_rate > 1.0:
            self.rate = self._clock_rate(tau, room)
        self.delta = fb.step_adjustment(self.dcm_error, self.omega, tau / self.rate, g, room)

    def _touch_down(self, k: int, tau: float) -> None:
        """Early landing: the swing foot of step k is down (its lowest sole corner as low as the
        stance sole's) with the DCM error out of its deadband: it lands where it is commanded
        now, and the plan clock jumps the tau seconds left to the touchdown this period."""
        side = "left" if k % 2 == 1 else "right"
        planned = self._foot(side, self.t)[:2] - np.array(self.feet[side][(k + 1) // 2][1:])
        self.delta = planned + self._foot_offset(side, self.t)[:2] - self.shift
        self.rate = 1.0 + tau / self.control_dt

    def _clock_rate(self, tau: float, room: tuple[float, float]) -> float:
        """Step timing adaptation: the plan clock's speed for this control period, so that the
        swing foot lands while the capture step fits the room (``step_x``, ``room`` along y);
        a whole number of plan periods ``dt`` per control period."""
        g = self.feedback
        e = fb.deadband(self.dcm_error, g.deadband)
        reach = np.array(
            [g.step_x[1] if e[0] > 0 else -g.step_x[0], room[1] if e[1] > 0 else -room[0]]
        )
        tau_star = fb.landing_time(e, self.omega, np.maximum(reach, 0.0))
        rate = fb.clock_rate(tau, tau_star, g.max_rate)
        ticks = self.control_dt / self.p.dt
        return round(rate * ticks) / ticks

    def _lateral_room(self, k: int) -> tuple[float, float]:
        """Bounds on the landing adjustment along y for step k: ``step_y``, and the landing
        foot at least ``min_width`` from the stance foot."""
        g, p = self.feedback, self.p
        swing = "left" if k % 2 == 1 else "right"
        stance = "right" if swing == "left" else "left"
        sign = 1.0 if swing == "left" else -1.0
        y_swing = sign * p.step_width / 2 + self.shift[1]
        y_stance = -sign * p.step_width / 2 + self.offset[stance][1]
        gap = sign * (y_swing - y_stance)  # nominal width, plus the offsets so far
        low, high = g.step_y
        if sign > 0:
            return max(low, g.min_width - gap), high
        return low, min(high, gap - g.min_width)

    def targets(self, env, obs: np.ndarray | None = None) -> np.ndarray:
        """:meth:`act` on ``env``: joint targets (rad); with feedback, measured from ``obs`` (its
        last 23-D frame) or, without it, from the env's current sensors."""
        frame = None
        if self.feedback is not None:
            frame = obs[-23:] if obs is not None else env.unwrapped._frame()
        return self.act(frame)

    def action(self, env, obs: np.ndarray | None = None) -> np.ndarray:
        """The env's normalised action of :meth:`targets` (clipped to the env's action range)."""
        return env.unwrapped.targets_to_action(self.targets(env, obs))


#: The walkers by the challenge harness's names (rewdecomp.studies.aida.challenges.ZMP_WALKERS).
WALKERS = {
    "zmp": ZMPWalker.closed_loop,
    "zmp-tall": ZMPWalker.second_closed_loop,
    "zmp-step": ZMPWalker.first_closed_loop,
    "zmp-open": ZMPWalker,
}
