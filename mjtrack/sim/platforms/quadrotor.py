"""``quadrotor``: a free rigid body on four rotors (MODEL.md §14) holding an altitude under a
cascaded position–attitude–thrust controller (``models/robot/quadrotor.xml``).

Defaults: mass 1.325 kg, rotor layout and 0–13 N of thrust per rotor from mujoco_menagerie's
Skydio X2 (``skydio_x2/x2.xml``); top speed 5 m/s, PX4's cruise speed (``MPC_XY_CRUISE``);
tilt limit 30° = 0.5236 rad, ArduPilot's default lean angle (``ANGLE_MAX``). Chosen here: the
altitude, 2.5 m (over the bundled scenarios' low walls), and the controller's rate, 50 Hz
for the whole cascade (PX4 runs its attitude loop at 250 Hz and more; at 50 Hz with the
gains below the attitude settles in about 0.3 s, and a faster loop would cost a Python call
per physics step).

The controller (every 1/``control_rate`` s), after Lee, Leok and McClamroch (2010):

1. Position and velocity, as ArduPilot's position controller (AC_PosControl) runs them.
   A plan within reach (‖g − p₀‖ ≤ v_max·T, p₀ where the robot stood when it began)
   becomes a reference that runs at constant velocity to it over the control period T,
   r(t) = p₀ + ṙ·t, ṙ = (g − p₀)/T: the plan's displacement as a velocity feed-forward,
   held from one period to the next, so the robot stops only where a plan says stay (a plan
   within 1 mm of the last one, or one beyond reach: the reference is then g itself, at
   rest). The velocity set-point is v* = ṙ + s(r − p), s ArduPilot's square-root
   controller (:func:`~mjtrack.sim.platforms.base.approach_speed`: P_pos·e near the
   reference, √(2·a_max·e) beyond, so the robot can brake to it at a_max = g·tan(tilt_max)),
   its length within v_max; the commanded acceleration a = P_vel(v* − ṗ) in the plane, its
   length within a_max, with ArduPilot Copter's default gains P_pos = 1 /s
   (``PSC_POSXY_P``) and P_vel = 2 /s (``PSC_VELXY_P``; its I and D terms are left out, as
   nothing pushes the robot here); a_z = K_pz(z* − z) − K_vz ż for the altitude z*
   (ω_n = 4 rad/s, critically damped).
2. Thrust and attitude. The thrust vector F = m(a + g e_z) sets the desired body axis
   b3* = F/‖F‖ and, with the heading held at its start, the desired attitude R*; the
   collective thrust is F·b3 (b3 the body's z axis now).
3. Attitude. τ = −K_R e_R − K_ω ω with e_R = ½(R*ᵀR − RᵀR*)^∨, K_R = J ω_n², K_ω = 2ζω_n J
   (ω_n = 12 rad/s, ζ = 0.8; yaw ω_n = 4 rad/s), J the body's inertia.
4. Mixing. The four rotor thrusts f solve [Σf, τ] = A f for the rotors' positions and their
   drag torques (A from the compiled model), each clipped to [0, max_thrust].
"""

import math
from dataclasses import dataclass
from typing import ClassVar

import mujoco
import numpy as np

from mjtrack.errors import InputError
from mjtrack.sim.platforms.base import (
    GRAVITY,
    HELD,
    REACH_TOLERANCE,
    Drive,
    Platform,
    approach_speed,
    every,
    model_file,
)

NOMINAL_MASS = 1.325
"""The mass of ``quadrotor.xml`` (kg); a scenario's mass scales every part's."""
SENSOR_BELOW_BASE = 0.06
"""The sensor site hangs this far below the body's frame."""
MARKER_HEIGHT = 0.12
"""The targets' markers stand this high: altitude is the sensor's height above them."""
ROTORS = 4
POSITION_GAIN = 1.0
"""P_pos (1/s): ArduPilot Copter's PSC_POSXY_P."""
VELOCITY_GAIN = 2.0
"""P_vel (1/s): ArduPilot Copter's PSC_VELXY_P."""
ALTITUDE_FREQUENCY = 4.0
ATTITUDE_FREQUENCY = 12.0
ATTITUDE_DAMPING = 0.8
YAW_FREQUENCY = 4.0
KPZ, KVZ = ALTITUDE_FREQUENCY ** 2, 2.0 * ALTITUDE_FREQUENCY
"""The altitude loop's gains: critically damped at its frequency."""
HOVER_MARGIN = 1.2
"""The rotors together must lift this many times the robot's weight."""


@dataclass(frozen=True)
class Quadrotor(Platform):
    kind: ClassVar[str] = "quadrotor"
    model: ClassVar[str] = "robot/quadrotor.xml"
    ground: ClassVar[bool] = False
    NUMBERS: ClassVar[dict] = {
        "max_speed": {"sign": "positive", "high": 100.0, "unit": " m/s"},
        "max_tilt": {"sign": "positive", "high": 1.3, "unit": " rad"},
        "mass": {"sign": "positive", "low": 0.05, "high": 100.0, "unit": " kg"},
        "max_thrust": {"sign": "positive", "high": 10_000.0, "unit": " N"},
        "altitude": {"sign": "positive", "low": 0.5, "high": 1000.0, "unit": " m"},
        "heading": {"low": -100.0, "high": 100.0, "unit": " rad"},
        "control_rate": {"sign": "positive", "high": 10_000.0, "unit": " Hz"},
    }

    max_speed: float = 5.0
    max_tilt: float = 0.5236
    mass: float = 1.325
    max_thrust: float = 13.0
    """Each rotor's largest thrust (N)."""
    altitude: float = 2.5
    """The sensor's height above the targets (m), held in flight."""
    heading: float = 0.0
    control_rate: float = 50.0

    @property
    def height(self) -> float:
        return self.altitude

    def check(self, where: str) -> None:
        weight = self.mass * GRAVITY
        lift = ROTORS * self.max_thrust * math.cos(self.max_tilt)
        if lift < HOVER_MARGIN * weight:
            raise InputError(f"{where}.max_thrust",
                             f"{ROTORS} rotors of {self.max_thrust:g} N tilted by max_tilt "
                             f"{self.max_tilt:g} rad lift {lift:.3g} N, less than "
                             f"{HOVER_MARGIN:g}× the weight of {self.mass:g} kg "
                             f"({weight:.3g} N)")

    def body(self) -> mujoco.MjSpec:
        spec = mujoco.MjSpec.from_file(model_file(self.model))
        scale = self.mass / NOMINAL_MASS
        for geom in spec.geoms:
            geom.mass = geom.mass * scale
        for actuator in spec.actuators:
            actuator.ctrlrange = [0.0, self.max_thrust]
        spec.body("base").pos[2] = MARKER_HEIGHT + self.altitude + SENSOR_BELOW_BASE
        return spec

    @classmethod
    def drive(cls, model, robots, timestep) -> "QuadrotorDrive":
        return QuadrotorDrive(model, robots, timestep)


class _Rotorcraft:
    """One quadrotor's addresses and constants in a compiled model, as plain numbers."""

    def __init__(self, model: mujoco.MjModel, index: int, platform: Quadrotor):
        body = model.body(f"robot{index}/base")
        self.qpos = int(model.jnt_qposadr[model.joint(f"robot{index}/root").id])
        self.dof = int(model.jnt_dofadr[model.joint(f"robot{index}/root").id])
        self.actuators = [int(model.actuator(f"robot{index}/thrust{k + 1}").id)
                          for k in range(ROTORS)]
        self.mass = float(model.body_subtreemass[body.id])
        # the inertia in the body's frame (its principal axes may be ordered otherwise)
        frame = np.empty(9)
        mujoco.mju_quat2Mat(frame, model.body_iquat[body.id])
        frame = frame.reshape(3, 3)
        inertia = np.diag(frame @ np.diag(model.body_inertia[body.id]) @ frame.T)
        attitude = (ATTITUDE_FREQUENCY, ATTITUDE_FREQUENCY, YAW_FREQUENCY)
        self.k_r = [float(j * w * w) for j, w in zip(inertia, attitude, strict=True)]
        self.k_w = [float(2.0 * ATTITUDE_DAMPING * j * w)
                    for j, w in zip(inertia, attitude, strict=True)]
        mixer = np.empty((4, ROTORS))
        for k, actuator in enumerate(self.actuators):
            site = model.actuator_trnid[actuator, 0]
            x, y = model.site_pos[site, :2] - model.body_ipos[body.id, :2]
            mixer[:, k] = (1.0, y, -x, model.actuator_gear[actuator, 5])
        self.unmix = np.linalg.inv(mixer).tolist()
        self.altitude = MARKER_HEIGHT + platform.altitude + SENSOR_BELOW_BASE
        self.max_accel = GRAVITY * math.tan(platform.max_tilt)
        self.max_speed = platform.max_speed
        self.max_thrust = platform.max_thrust
        self.heading = (math.cos(platform.heading), math.sin(platform.heading))
        self.heading_angle = platform.heading
        self.start = self.feed = self.goal = (0.0, 0.0)


class QuadrotorDrive(Drive):
    """The cascade of the module's docstring, for every quadrotor of a world; each robot's
    state is read as Python numbers (a few robots: cheaper than numpy's small arrays)."""

    def __init__(self, model: mujoco.MjModel, robots, timestep: float):
        self.rows = np.array([i for i, _ in robots], dtype=int)
        self.craft = [_Rotorcraft(model, i, p) for i, p in robots]
        self.every = min(every(p.control_rate, timestep) for _, p in robots)
        self.period = 1.0

    def reset(self, data) -> None:
        for craft in self.craft:
            half = 0.5 * craft.heading_angle
            data.qpos[craft.qpos + 2: craft.qpos + 7] = (craft.altitude, math.cos(half), 0.0,
                                                         0.0, math.sin(half))
            data.qvel[craft.dof: craft.dof + 6] = 0.0
            data.ctrl[craft.actuators] = craft.mass * GRAVITY / ROTORS
            craft.start = craft.goal = tuple(data.qpos[craft.qpos: craft.qpos + 2].tolist())

    def begin(self, data, goals, period: float) -> None:
        """A new plan: within reach (‖g − p₀‖ ≤ v_max·T) the reference runs from where the
        robot stands to the plan, r(t) = p₀ + ṙ·t, ṙ = (g − p₀)/T; beyond reach, or within
        1 mm of the last plan (one that says stay), it is the plan itself, at rest."""
        self.period = period
        qpos = data.qpos
        for craft, (gx, gy) in zip(self.craft, goals.tolist(), strict=True):
            x, y = qpos[craft.qpos: craft.qpos + 2].tolist()
            fx, fy = (gx - x) / period, (gy - y) / period
            held = math.hypot(gx - craft.goal[0], gy - craft.goal[1]) < HELD
            if held or math.hypot(fx, fy) > craft.max_speed * REACH_TOLERANCE:
                x, y, fx, fy = gx, gy, 0.0, 0.0
            craft.start, craft.feed, craft.goal = (x, y), (fx, fy), (gx, gy)

    def command(self, data, goals, time_left) -> None:
        elapsed = max(0.0, self.period - time_left)
        qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
        for craft in self.craft:
            a, b = craft.qpos, craft.dof
            px, py, pz, qw, qx, qy, qz = qpos[a: a + 7].tolist()
            vx, vy, vz, wx, wy, wz = qvel[b: b + 6].tolist()
            (sx, sy), (fx, fy) = craft.start, craft.feed
            # 1. the reference r = p₀ + ṙ·t, the velocity v* = ṙ + s(r − p) that closes on
            # it, and the acceleration a = P_vel(v* − ṗ) that gives that velocity
            ex = sx + fx * elapsed - px
            ey = sy + fy * elapsed - py
            error = math.hypot(ex, ey)
            if error > 0.0:
                closing = approach_speed(error, POSITION_GAIN, craft.max_accel) / error
                fx, fy = fx + closing * ex, fy + closing * ey
            speed = math.hypot(fx, fy)
            if speed > craft.max_speed:
                fx, fy = fx * craft.max_speed / speed, fy * craft.max_speed / speed
            ax, ay = VELOCITY_GAIN * (fx - vx), VELOCITY_GAIN * (fy - vy)
            push = math.hypot(ax, ay)
            if push > craft.max_accel:
                ax, ay = ax * craft.max_accel / push, ay * craft.max_accel / push
            az = KPZ * (craft.altitude - pz) - KVZ * vz + GRAVITY
            # 2. the desired body axes b3* ∥ F = m(a + g e_z), b2* ⊥ (b3*, heading), b1*
            norm = math.sqrt(ax * ax + ay * ay + az * az)
            d3x, d3y, d3z = ax / norm, ay / norm, az / norm
            hx, hy = craft.heading
            d2x, d2y, d2z = -d3z * hy, d3z * hx, d3x * hy - d3y * hx
            scale = 1.0 / math.sqrt(d2x * d2x + d2y * d2y + d2z * d2z)
            d2x, d2y, d2z = d2x * scale, d2y * scale, d2z * scale
            d1x, d1y, d1z = d2y * d3z - d2z * d3y, d2z * d3x - d2x * d3z, d2x * d3y - d2y * d3x
            # the body's axes now: the columns of R(q)
            r1x, r1y, r1z = 1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + qz * qw), 2 * (
                qx * qz - qy * qw)
            r2x, r2y, r2z = 2 * (qx * qy - qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (
                qy * qz + qx * qw)
            r3x, r3y, r3z = 2 * (qx * qz + qy * qw), 2 * (qy * qz - qx * qw), 1 - 2 * (
                qx * qx + qy * qy)
            thrust = craft.mass * (ax * r3x + ay * r3y + az * r3z)
            # 3. e_R = ½(R*ᵀR − RᵀR*)^∨, whose entries are dᵢ·rⱼ − dⱼ·rᵢ
            ex = 0.5 * ((d3x * r2x + d3y * r2y + d3z * r2z) - (d2x * r3x + d2y * r3y + d2z * r3z))
            ey = 0.5 * ((d1x * r3x + d1y * r3y + d1z * r3z) - (d3x * r1x + d3y * r1y + d3z * r1z))
            ez = 0.5 * ((d2x * r1x + d2y * r1y + d2z * r1z) - (d1x * r2x + d1y * r2y + d1z * r2z))
            kr, kw = craft.k_r, craft.k_w
            tx = -kr[0] * ex - kw[0] * wx
            ty = -kr[1] * ey - kw[1] * wy
            tz = -kr[2] * ez - kw[2] * wz
            # 4. rotor thrusts from [Σf, τ] = A f, each within [0, max_thrust]
            top = craft.max_thrust
            for row, actuator in zip(craft.unmix, craft.actuators, strict=True):
                value = row[0] * thrust + row[1] * tx + row[2] * ty + row[3] * tz
                ctrl[actuator] = top if value > top else (value if value > 0.0 else 0.0)
