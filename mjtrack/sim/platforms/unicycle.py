"""``unicycle``: a differential-drive ground robot (MODEL.md §14), ẋ = v cos θ, ẏ = v sin θ,
θ̇ = ω, made of a chassis, two driven wheels on hinge joints and a caster
(``models/robot/unicycle.xml``), moving by the wheels' friction on the floor.

Defaults (a Pioneer 3-DX, the classic two-wheel-and-caster research robot; Adept
MobileRobots' datasheet): top speed 1.2 m/s, turn rate 300°/s = 5.24 rad/s, mass 9 kg,
wheels 195 mm across; 0.33 m between the wheels (Player/Stage's and Webots' models of it).
Not from the datasheet: each wheel motor's torque limit, 0.75 N·m (about 1.7 m/s² on level
ground, top speed in 0.7 s), and the controller's rate, 50 Hz (ROS diff_drive_controller's
default).

The low-level controller (every 1/``control_rate`` s) turns towards the plan and drives
forward as it faces it, never backwards: with α the bearing of the goal relative to the
heading θ and d its distance,

    ω = clip(k_θ·α, ±min(ω_max, √(2ε_b|α|))),
    v = min(v_max, d / max(t_left, 1/rate), √(2a_b·d))·max(0, cos 2α),

so that a goal ahead is reached at the control period's end, one more than 45° off the
heading is turned to before the robot drives (k_θ = 4 /s), and the robot can stop on a goal
and on its bearing: a_b and ε_b are half the
linear and angular acceleration its motors' torque gives (1.7 m/s² and 9 rad/s² for the
defaults). v is then lowered until neither wheel's rim exceeds v_max
(v + |ω|·b/2 ≤ v_max, b the track) and each wheel's motor is given its speed
(v ∓ ω·b/2)/r: a speed loop (a velocity actuator of gain k_v) whose torque is limited to
``max_torque``. Within 2 cm of the goal it stops.
"""

import math
from dataclasses import dataclass
from typing import ClassVar

import mujoco
import numpy as np

from mjtrack.errors import InputError
from mjtrack.sim.platforms.base import Drive, Platform, every, model_file

TURN_GAIN = 4.0
"""k_θ (1/s): the heading error's time constant is a quarter second."""
BRAKING = 0.5
"""The share of the motors' torque the speed and turn profiles leave for stopping: the
robot aims to stop on its goal (and its heading on the goal's bearing) braking at half of
what its wheels can give, v ≤ √(2·a_b·d), ω ≤ √(2·ε_b·|α|)."""
ARRIVED = 0.02
"""Metres from its goal within which the robot stops."""
TWO_PI = 2.0 * math.pi
RATE_GAIN = 10.0
"""k (1/s) of the speed and turn-rate loops: each error's time constant is 0.1 s."""
NOMINAL_MASS = 9.0
"""The mass of ``unicycle.xml`` (kg); a scenario's mass scales every part's."""


@dataclass(frozen=True)
class Unicycle(Platform):
    kind: ClassVar[str] = "unicycle"
    model: ClassVar[str] = "robot/unicycle.xml"
    ground: ClassVar[bool] = True
    NUMBERS: ClassVar[dict] = {
        "max_speed": {"sign": "positive", "high": 50.0, "unit": " m/s"},
        "max_turn_rate": {"sign": "positive", "high": 100.0, "unit": " rad/s"},
        "mass": {"sign": "positive", "low": 0.5, "high": 1000.0, "unit": " kg"},
        "max_torque": {"sign": "positive", "high": 1000.0, "unit": " N·m"},
        "heading": {"low": -100.0, "high": 100.0, "unit": " rad"},
        "control_rate": {"sign": "positive", "high": 10_000.0, "unit": " Hz"},
    }

    max_speed: float = 1.2
    max_turn_rate: float = 5.24
    mass: float = 9.0
    max_torque: float = 0.75
    """Each wheel motor's torque limit (N·m)."""
    heading: float = 0.0
    """θ at the start (rad, from +x)."""
    control_rate: float = 50.0

    def check(self, where: str) -> None:
        spec = mujoco.MjSpec.from_file(model_file(self.model))
        radius = spec.geom("left_wheel").size[0]
        half_track = spec.body("left_wheel").pos[1]
        if self.max_turn_rate * half_track > self.max_speed:
            raise InputError(f"{where}.max_turn_rate",
                             f"{self.max_turn_rate:g} rad/s turns the wheels' rims faster "
                             f"than max_speed {self.max_speed:g} m/s (track {2 * half_track:g}"
                             f" m, wheel radius {radius:g} m)")

    def body(self) -> mujoco.MjSpec:
        spec = mujoco.MjSpec.from_file(model_file(self.model))
        scale = self.mass / NOMINAL_MASS
        for geom in spec.geoms:
            geom.mass = geom.mass * scale
        for actuator in spec.actuators:
            actuator.ctrlrange = [-self.max_torque, self.max_torque]
        return spec

    @classmethod
    def drive(cls, model, robots, timestep) -> "UnicycleDrive":
        return UnicycleDrive(model, robots, timestep)


class UnicycleDrive(Drive):
    """The controller of the module's docstring, for every unicycle of a world; each robot's
    state is read as Python numbers (a few robots: cheaper than numpy's small arrays)."""

    def __init__(self, model: mujoco.MjModel, robots, timestep: float):
        self.rows = np.array([i for i, _ in robots], dtype=int)
        self.every = min(every(p.control_rate, timestep) for _, p in robots)
        self.floor = self.every * timestep
        self.robots = [_Wheeled(model, i, platform) for i, platform in robots]

    def reset(self, data) -> None:
        for robot in self.robots:
            a, heading = robot.qpos, robot.heading
            data.qpos[a + 2: a + 7] = (robot.radius, math.cos(0.5 * heading), 0.0, 0.0,
                                       math.sin(0.5 * heading))
            data.qvel[robot.dof: robot.dof + 6] = 0.0
            data.ctrl[[robot.left, robot.right]] = 0.0

    def command(self, data, goals, time_left) -> None:
        qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
        horizon = max(time_left, self.floor)
        for robot, (gx, gy) in zip(self.robots, goals.tolist(), strict=True):
            a, b = robot.qpos, robot.dof
            x, y, _, qw, qx, qy, qz = qpos[a: a + 7].tolist()
            vx, vy, _, _, _, spin = qvel[b: b + 6].tolist()
            heading = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
            dx, dy = gx - x, gy - y
            distance = math.hypot(dx, dy)
            speed = turn = 0.0
            if distance > ARRIVED:
                alpha = math.atan2(dy, dx) - heading
                alpha -= TWO_PI * math.floor((alpha + math.pi) / TWO_PI)
                limit = min(robot.max_turn_rate, math.sqrt(robot.spin_braking * abs(alpha)))
                turn = min(limit, max(-limit, TURN_GAIN * alpha))
                speed = (min(robot.max_speed, distance / horizon,
                             math.sqrt(robot.braking * distance))
                         * max(0.0, math.cos(2.0 * alpha)))
                speed = max(0.0, min(speed, robot.max_speed - abs(turn) * robot.half_track))
            # the yaw rate about the vertical (a level chassis: its body z is the world's)
            forward = vx * math.cos(heading) + vy * math.sin(heading)
            # wheel torques for the accelerations that close the speed and turn-rate errors:
            # the turn first, the drive with what the torque limit leaves
            limit = robot.max_torque
            differential = robot.turn_torque * RATE_GAIN * (turn - spin)
            differential = min(limit, max(-limit, differential))
            room = limit - abs(differential)
            common = min(room, max(-room, robot.drive_torque * RATE_GAIN * (speed - forward)))
            ctrl[robot.left] = common - differential
            ctrl[robot.right] = common + differential


class _Wheeled:
    """One unicycle's addresses and constants in a compiled model, as plain numbers."""

    def __init__(self, model: mujoco.MjModel, index: int, platform: "Unicycle"):
        base = model.body(f"robot{index}/base").id
        wheel = model.body(f"robot{index}/left_wheel").id
        self.qpos = int(model.jnt_qposadr[model.joint(f"robot{index}/root").id])
        self.dof = int(model.jnt_dofadr[model.joint(f"robot{index}/root").id])
        self.left = int(model.actuator(f"robot{index}/left").id)
        self.right = int(model.actuator(f"robot{index}/right").id)
        self.radius = float(model.geom(f"robot{index}/left_wheel").size[0])
        self.half_track = float(model.body_pos[wheel, 1])
        self.max_speed, self.max_turn_rate = platform.max_speed, platform.max_turn_rate
        self.max_torque, self.heading = platform.max_torque, platform.heading
        # the robot's inertia as its wheels feel it: rolling (both wheels together) and
        # turning in place (one forward, one back), each wheel's own spin included
        spin = _axis_inertia(model, wheel, 1)
        mass = float(model.body_subtreemass[base]) + 2.0 * spin / self.radius ** 2
        turning = (yaw_inertia(model, base)
                   + 2.0 * spin * (self.half_track / self.radius) ** 2)
        # torque per wheel for 1 m/s² (both alike) and for 1 rad/s² (opposite)
        self.drive_torque = 0.5 * mass * self.radius
        self.turn_torque = 0.5 * turning * self.radius / self.half_track
        self.braking = 2.0 * BRAKING * self.max_torque / self.drive_torque
        self.spin_braking = 2.0 * BRAKING * self.max_torque / self.turn_torque


def yaw_inertia(model: mujoco.MjModel, base: int) -> float:
    """The moment of inertia (kg·m²) about the vertical through the base frame's origin of
    the base body and every body below it, in the pose of the model file."""
    total = 0.0
    for body in range(model.nbody):
        if model.body_rootid[body] != model.body_rootid[base]:
            continue
        frame = np.empty(9)
        mujoco.mju_quat2Mat(frame, model.body_iquat[body])
        frame = frame.reshape(3, 3)
        inertia = frame @ np.diag(model.body_inertia[body]) @ frame.T
        offset = model.body_ipos[body] + (model.body_pos[body] if body != base else 0.0)
        total += inertia[2, 2] + model.body_mass[body] * (offset[0] ** 2 + offset[1] ** 2)
    return float(total)


def _axis_inertia(model: mujoco.MjModel, body: int, axis: int) -> float:
    """A body's moment of inertia about its own frame's ``axis`` through its centre of mass."""
    frame = np.empty(9)
    mujoco.mju_quat2Mat(frame, model.body_iquat[body])
    frame = frame.reshape(3, 3)
    return float((frame @ np.diag(model.body_inertia[body]) @ frame.T)[axis, axis])
