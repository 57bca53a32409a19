"""The MJCF model of the AIDA biped (../shared/AIDA_SPEC.md): 10 DoF, DYNAMIXEL XH430 servo model,
pelvis IMU, and the terrain of the challenges (flat, slope, obstacles)."""

from __future__ import annotations

import math
from collections.abc import Sequence

#: Joint order of observations and actions: per leg hip roll, hip pitch, knee, ankle pitch, ankle roll.
JOINTS = tuple(
    f"{side}_{j}"
    for side in ("left", "right")
    for j in ("hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
)
#: Joint ranges (rad), in JOINTS order.
RANGES = {
    "left_hip_roll": (-0.35, 0.6),
    "right_hip_roll": (-0.6, 0.35),
    "hip_pitch": (-1.6, 0.6),
    "knee": (0.0, 2.2),
    "ankle_pitch": (-1.2, 0.9),
    "ankle_roll": (-0.5, 0.5),
}
#: The stand pose per leg: hip roll, hip pitch, knee, ankle pitch, ankle roll.
STAND_POSE = (0.0, -0.3, 0.6, -0.3, 0.0)
#: Servo model (XH430-W210 at 12 V): position gain, torque limit, back-EMF damping, armature.
SERVO = {"kp": 21.0, "torque": 2.5, "damping": 0.48, "armature": 0.003, "frictionloss": 0.08}
TIMESTEP = 0.002
#: Half length and half width (m) of the reference sole, 12 x 7 cm: ``sole_scale`` scales it.
SOLE_HALF = (0.06, 0.035)
#: The benchmark robot's soles, 18 x 7 cm (AIDA_SPEC): the reference sole 1.5 times as long.
#: The smallest sole of the sole study with which the ZMP walker matches the paper's ZMP under
#: 10 N pushes; ``sole_scale=1`` (12 x 7 cm) is the sensitivity variant.
BENCHMARK_SOLE_SCALE = (1.5, 1.0)


def sole_size_cm(sole_scale: tuple[float, float]) -> tuple[float, float]:
    """The sole's length and width (cm) at ``sole_scale`` (the env's (length, width) scales)."""
    length, width = (200 * half * k for half, k in zip(SOLE_HALF, sole_scale))
    return length, width


def joint_range(name: str) -> tuple[float, float]:
    if name in RANGES:
        return RANGES[name]
    return RANGES[name.split("_", 1)[1]]


def _leg(side: str, y: float, sole_scale: tuple[float, float] = BENCHMARK_SOLE_SCALE) -> str:
    r = {
        j: joint_range(f"{side}_{j}")
        for j in ("hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
    }

    def rng(j: str) -> str:
        return f"{r[j][0]} {r[j][1]}"

    return f"""
      <body name="{side}_hip" pos="0 {y} -0.055">
        <inertial pos="0 0 0" mass="0.09" diaginertia="2e-5 2e-5 2e-5"/>
        <joint name="{side}_hip_roll" axis="1 0 0" range="{rng("hip_roll")}"/>
        <geom name="{side}_hip_geom" type="sphere" size="0.015" contype="0" conaffinity="0" rgba=".3 .3 .3 1"/>
        <body name="{side}_thigh">
          <inertial pos="0 0 -0.055" mass="0.13" diaginertia="1.4e-4 1.4e-4 2e-5"/>
          <joint name="{side}_hip_pitch" axis="0 1 0" range="{rng("hip_pitch")}"/>
          <geom name="{side}_thigh_geom" type="capsule" fromto="0 0 0 0 0 -0.11" size="0.015" rgba=".2 .4 .8 1"/>
          <body name="{side}_shank" pos="0 0 -0.11">
            <inertial pos="0 0 -0.055" mass="0.12" diaginertia="1.3e-4 1.3e-4 2e-5"/>
            <joint name="{side}_knee" axis="0 1 0" range="{rng("knee")}"/>
            <geom name="{side}_shank_geom" type="capsule" fromto="0 0 0 0 0 -0.11" size="0.014" rgba=".2 .4 .8 1"/>
            <body name="{side}_ankle" pos="0 0 -0.11">
              <inertial pos="0 0 0" mass="0.09" diaginertia="2e-5 2e-5 2e-5"/>
              <joint name="{side}_ankle_pitch" axis="0 1 0" range="{rng("ankle_pitch")}"/>
              <body name="{side}_foot">
                <inertial pos="0.01 0 -0.025" mass="0.07" diaginertia="3e-5 8e-5 1e-4"/>
                <joint name="{side}_ankle_roll" axis="1 0 0" range="{rng("ankle_roll")}"/>
                <geom name="{side}_foot_geom" type="box" pos="0.01 0 -0.025" size="{SOLE_HALF[0] * sole_scale[0]:g} {SOLE_HALF[1] * sole_scale[1]:g} 0.005" rgba=".8 .3 .2 1"/>
              </body>
            </body>
          </body>
        </body>
      </body>"""


def terrain_height(x: float, slope_deg: float, slope_start: float) -> float:
    """Height of the ground at x: flat, then rising at ``slope_deg`` from ``slope_start``."""
    if slope_deg == 0.0 or x <= slope_start:
        return 0.0
    return (x - slope_start) * math.tan(math.radians(slope_deg))


def build_xml(
    slope_deg: float = 0.0,
    slope_start: float = 0.3,
    obstacles: Sequence[tuple[float, float]] = (),
    friction: float = 1.0,
    init_z: float = 0.31,
    init_x: float = 0.0,
    sole_scale: tuple[float, float] = BENCHMARK_SOLE_SCALE,
) -> str:
    """The MJCF of the robot and its terrain. ``obstacles``: (x position, height in m) of thin
    boxes across the path. ``sole_scale``: (length, width) scales of the soles (12 x 7 cm) about
    their centre; the feet keep their mass and inertia."""
    s = SERVO
    terrain = ""
    if slope_deg:
        a = math.radians(slope_deg)
        half = 5.0
        # A thick box whose top face passes through (slope_start, 0, 0) and rises with x.
        cx = slope_start + half * math.cos(a) - 0.05 * math.sin(a)
        cz = half * math.sin(a) - 0.05 * math.cos(a)
        terrain += (
            f'<geom name="slope" type="box" size="{half} 1 0.05" pos="{cx} 0 {cz}" '
            f'euler="0 {-a} 0" friction="{friction} 0.005 0.0001" rgba=".5 .6 .5 1"/>'
        )
    for i, (x, h) in enumerate(obstacles):
        z = terrain_height(x, slope_deg, slope_start)
        terrain += (
            f'<geom name="obstacle{i}" type="box" size="0.01 0.15 {h / 2}" pos="{x} 0 {z + h / 2}" '
            f'friction="{friction} 0.005 0.0001" rgba=".7 .5 .2 1"/>'
        )
    actuators = "\n".join(
        f'    <position name="{j}_servo" joint="{j}" kp="{s["kp"]}" '
        f'ctrlrange="{joint_range(j)[0]} {joint_range(j)[1]}" forcerange="-{s["torque"]} {s["torque"]}"/>'
        for j in JOINTS
    )
    return f"""<mujoco model="aida">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP}" integrator="implicitfast"/>
  <default>
    <joint damping="{s["damping"]}" armature="{s["armature"]}" frictionloss="{s["frictionloss"]}"/>
    <geom condim="3" friction="{friction} 0.005 0.0001"/>
  </default>
  <visual><global offwidth="640" offheight="480"/></visual>
  <asset>
    <texture type="skybox" builtin="gradient" rgb1=".5 .7 .9" rgb2=".1 .1 .2" width="32" height="512"/>
    <texture name="grid" type="2d" builtin="checker" rgb1=".8 .8 .8" rgb2=".6 .6 .6" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light pos="0 -1 2" dir="0 1 -1" diffuse=".8 .8 .8"/>
    <geom name="floor" type="plane" size="20 2 0.1" material="grid"/>
    {terrain}
    <body name="pelvis" pos="{init_x} 0 {init_z}">
      <camera name="track" mode="trackcom" pos="0.4 -0.8 0.1" xyaxes="0.894 0.447 0 -0.045 0.089 0.894"/>
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="1.6" diaginertia="3.9e-3 2.6e-3 4.0e-3"/>
      <geom name="pelvis_geom" type="box" size="0.05 0.07 0.05" rgba=".9 .9 .9 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      {_leg("left", 0.04, sole_scale)}
      {_leg("right", -0.04, sole_scale)}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
  </sensor>
</mujoco>"""


#: Encoder resolution of the XH430: 4096 counts per revolution.
ENCODER_RAD = 2 * math.pi / 4096
