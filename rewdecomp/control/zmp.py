"""A classical ZMP walking controller for the AIDA biped (Kajita et al. 2003, preview control).

Footstep plan -> ZMP reference -> cart-table preview control of the CoM (integral form, gains
from the discrete Riccati equation) -> swing-foot trajectories -> analytic leg IK -> joint
targets for ``rewdecomp/AidaWalk-v0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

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
    :meth:`action`, the env's normalised action."""

    def __init__(self, params: GaitParams | None = None) -> None:
        self.p = params or GaitParams()
        self.n_preview = round(self.p.preview_time / self.p.dt)
        self.gains = preview_gains(self.p.zc, self.p.dt, self.n_preview)
        self.low = np.array([am.joint_range(j)[0] for j in am.JOINTS])
        self.high = np.array([am.joint_range(j)[1] for j in am.JOINTS])
        self._plan()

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
            feet[swing].append((t, x_new, half if swing == "left" else -half))
            stance = (x_new, half if swing == "left" else -half)
            t += p.double_support
            swing = "right" if swing == "left" else "left"
        keys.append((t + 0.2, stance[0], 0.0))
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
            t_land, x1, _ = steps[i]
            t_lift = t_land - p.single_support
            _, x0, y0 = steps[i - 1]
            if t < t_lift:
                return np.array([x0, y0, 0.0])
            if t < t_land:
                s = (t - t_lift) / p.single_support
                blend = 10 * s**3 - 15 * s**4 + 6 * s**5
                return np.array(
                    [x0 + (x1 - x0) * blend, y0, p.swing_height * math.sin(math.pi * s)]
                )
        _, x, y = steps[-1]
        return np.array([x, y, 0.0])

    def act(self) -> np.ndarray:
        """Advance one control period; joint targets (rad) in the env's joint order."""
        target_k = self.k + round(self.control_dt / self.p.dt)
        while self.k < target_k:
            self._advance()
        com = self.state[0]
        pelvis = np.array([com[0], com[1], self.p.pelvis_height])
        out = []
        for side, y in (("left", 0.04), ("right", -0.04)):
            foot = self._foot(side, self.t) - pelvis
            out.append(leg_ik(foot, np.array([0.0, y, -0.055])))
        return np.clip(np.concatenate(out), self.low, self.high)

    def action(self, env) -> np.ndarray:
        return env.unwrapped.targets_to_action(self.act())
