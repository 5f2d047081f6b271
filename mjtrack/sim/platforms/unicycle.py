"""``unicycle``: a differential-drive ground robot (MODEL.md §14), ẋ = v cos θ, ẏ = v sin θ,
θ̇ = ω, made of a chassis, two driven wheels on hinge joints and a caster
(``models/robot/unicycle.xml``), moving by the wheels' friction on the floor.

Defaults (a Pioneer 3-DX, the classic two-wheel-and-caster research robot; Adept
MobileRobots' datasheet): top speed 1.2 m/s, turn rate 300°/s = 5.24 rad/s, mass 9 kg,
wheels 195 mm across; 0.33 m between the wheels (Player/Stage's and Webots' models of it).
Not from the datasheet: each wheel motor's torque limit, 0.75 N·m (1.64 m/s² on level
ground, the wheels' own inertia counted: top speed in 0.73 s), and the controller's rate,
50 Hz (ROS diff_drive_controller's default).

The low-level controller (every 1/``control_rate`` s) follows the plan the way a mobile
robot's stack follows a path, with the plan's displacement as a velocity feed-forward. A
plan within reach (‖g − p₀‖ ≤ v_max·T, p₀ where the robot stood when it began) becomes a
reference that runs at constant velocity to it over the control period T,
r(t) = p₀ + ṙ·t, ṙ = (g − p₀)/T, and the robot's speed carries over from one period to the
next: it stops only where a plan says stay (a plan within 1 mm of the last one, or one
beyond reach: the reference is then g itself, at rest). A point l ahead of the axle is
steered by feedback linearisation (Siegwart, Nourbakhsh and Scaramuzza, *Introduction to
Autonomous Mobile Robots*, 2nd ed., §3.6), with h = (cos θ, sin θ), h⊥ = (−sin θ, cos θ):

    u = ṙ + s(r − p)   (its length within v_max),
    v = h·u,   ω = h⊥·u / l,

which moves the point ahead at u. s is ArduPilot's square-root controller
(:func:`~mjtrack.sim.platforms.base.approach_speed`): k_p·e near the reference
(k_p = 4 /s, a quarter second), √(2·a_b·e) beyond it, so that the robot can brake onto it
at a_b, half the acceleration its motors give (0.82 m/s² for the defaults); l = 0.35 m
(about the track) keeps the heading loop, |u|/l ≤ 3.4 /s, within what the turn's torque
follows. It never drives backwards: where h·u < 0 it first brakes to 0.1 m/s, then turns on
the spot towards u, ω = ±min(ω_max, k_θ|α|, √(2ε_b|α|)), α the bearing of u from the
heading (k_θ = 4 /s), ε_b half the angular acceleration the turn's share of the torque
gives (2.6 rad/s² for the defaults), so that it stops turning on the bearing. ω is
clipped to ±ω_max, then v lowered until neither wheel's rim exceeds v_max
(v + |ω|·b/2 ≤ v_max, b the track). Each wheel's
torque is what closes the speed and turn-rate errors at 20 /s (0.05 s, a fifteenth of the
time to top speed), the turn first but within 60 % of ``max_torque`` (the rest holds the
speed: turning on the spot, the chassis's centre of mass behind the axle pulls it back),
the drive with what is left, plus what the hinge's damping takes at the wheel's speed now;
each within ``max_torque``. Within 2 cm of a plan that says stay it stops.
"""

import math
from dataclasses import dataclass
from typing import ClassVar

import mujoco
import numpy as np

from mjtrack.errors import InputError
from mjtrack.sim.platforms.base import (
    HELD,
    REACH_TOLERANCE,
    Drive,
    Platform,
    approach_speed,
    every,
    model_file,
)

TURN_GAIN = 4.0
"""k_θ (1/s) of turning on the spot: the heading error's time constant is a quarter second."""
TRACKING_GAIN = 4.0
"""k_p (1/s): the error from the reference decays in a quarter second."""
LOOK_AHEAD = 0.35
"""l (m): the point ahead of the axle that feedback linearisation steers."""
BRAKING = 0.5
"""The share of the acceleration its torque gives that the robot plans to brake with, onto
the reference (a_b) and onto a bearing (ε_b)."""
ARRIVED = 0.02
"""Metres from a plan that says stay within which the robot stops."""
TURN_SHARE = 0.6
"""The share of each motor's torque the turn may take: the rest holds the speed (turning on
the spot, the chassis's centre of mass behind the axle pulls it back)."""
ROLLING = 0.1
"""m/s: a robot driving faster than this brakes to it before it turns on the spot."""
RATE_GAIN = 20.0
"""k (1/s) of the speed and turn-rate loops: each error's time constant is 0.05 s."""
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
        self.period = 1.0
        self.robots = [_Wheeled(model, i, platform) for i, platform in robots]

    def reset(self, data) -> None:
        for robot in self.robots:
            a, heading = robot.qpos, robot.heading
            data.qpos[a + 2: a + 7] = (robot.radius, math.cos(0.5 * heading), 0.0, 0.0,
                                       math.sin(0.5 * heading))
            data.qvel[robot.dof: robot.dof + 6] = 0.0
            data.ctrl[[robot.left, robot.right]] = 0.0
            robot.start = robot.goal = tuple(data.qpos[a: a + 2].tolist())

    def begin(self, data, goals, period: float) -> None:
        """A new plan: within reach (‖g − p₀‖ ≤ v_max·T) the reference runs from where the
        robot stands to the plan, r(t) = p₀ + ṙ·t, ṙ = (g − p₀)/T; beyond reach, or within
        1 mm of the last plan (one that says stay), it is the plan itself, at rest."""
        self.period = period
        qpos = data.qpos
        for robot, (gx, gy) in zip(self.robots, goals.tolist(), strict=True):
            x, y = qpos[robot.qpos: robot.qpos + 2].tolist()
            fx, fy = (gx - x) / period, (gy - y) / period
            held = math.hypot(gx - robot.goal[0], gy - robot.goal[1]) < HELD
            if held or math.hypot(fx, fy) > robot.max_speed * REACH_TOLERANCE:
                x, y, fx, fy = gx, gy, 0.0, 0.0
            robot.start, robot.feed, robot.goal = (x, y), (fx, fy), (gx, gy)
            robot.stay = held

    def command(self, data, goals, time_left) -> None:
        qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
        elapsed = max(0.0, self.period - time_left)
        for robot in self.robots:
            a, b = robot.qpos, robot.dof
            x, y, _, qw, qx, qy, qz = qpos[a: a + 7].tolist()
            vx, vy, _, _, _, spin = qvel[b: b + 6].tolist()
            heading = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
            cos, sin = math.cos(heading), math.sin(heading)
            (sx, sy), (fx, fy) = robot.start, robot.feed
            # u = ṙ + s(r − p), the velocity the point ahead is given
            ex, ey = sx + fx * elapsed - x, sy + fy * elapsed - y
            error = math.hypot(ex, ey)
            ux, uy = fx, fy
            if error > 0.0:
                closing = approach_speed(error, TRACKING_GAIN, robot.braking) / error
                ux, uy = ux + closing * ex, uy + closing * ey
            norm = math.hypot(ux, uy)
            if norm > robot.max_speed:
                ux, uy = ux * robot.max_speed / norm, uy * robot.max_speed / norm
            along, across = ux * cos + uy * sin, uy * cos - ux * sin
            if robot.stay and error < ARRIVED:
                speed = turn = 0.0
            elif along >= 0.0:
                speed = along
                turn = min(robot.max_turn_rate, max(-robot.max_turn_rate, across / LOOK_AHEAD))
            else:
                # behind: brake, then turn on the spot towards u, slowing to stop on its
                # bearing
                alpha = abs(math.atan2(across, along))
                speed = turn = 0.0
                if vx * cos + vy * sin < ROLLING:
                    turn = math.copysign(min(robot.max_turn_rate, TURN_GAIN * alpha,
                                             math.sqrt(robot.spin_braking * alpha)), across)
            speed = max(0.0, min(speed, robot.max_speed - abs(turn) * robot.half_track))
            # the yaw rate about the vertical (a level chassis: its body z is the world's)
            forward = vx * cos + vy * sin
            # wheel torques for the accelerations that close the speed and turn-rate errors:
            # the turn first, the drive with what the torque limit leaves
            limit = robot.max_torque
            turning = TURN_SHARE * limit
            differential = robot.turn_torque * RATE_GAIN * (turn - spin)
            differential = min(turning, max(-turning, differential))
            room = limit - abs(differential)
            common = min(room, max(-room, robot.drive_torque * RATE_GAIN * (speed - forward)))
            # plus what the hinges' damping takes at the wheels' speeds now
            left = common - differential + robot.damping * qvel[robot.left_dof]
            right = common + differential + robot.damping * qvel[robot.right_dof]
            ctrl[robot.left] = min(limit, max(-limit, left))
            ctrl[robot.right] = min(limit, max(-limit, right))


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
        self.left_dof = int(model.jnt_dofadr[model.joint(f"robot{index}/left").id])
        self.right_dof = int(model.jnt_dofadr[model.joint(f"robot{index}/right").id])
        self.damping = float(model.dof_damping[self.left_dof])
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
        self.spin_braking = 2.0 * BRAKING * TURN_SHARE * self.max_torque / self.turn_torque
        self.braking = BRAKING * self.max_torque / self.drive_torque
        self.start = self.feed = self.goal = (0.0, 0.0)
        self.stay = True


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
