"""``point``: the paper's single integrator (MODEL.md §14), today's body and the default.

A puck on two slide joints, each driven by a velocity actuator (``models/robot/robot.xml``),
commanded every ``COMMAND_PERIOD`` (the nearest whole number of physics steps) with the
velocity that closes the remaining gap to the plan in the remaining time: it arrives on its
plan (within 1e-6 m at the bundled scenarios' physics steps, 2 ms and 10 ms) and stops
there. ``max_speed`` (none by default) bounds its reach v_max·T; ``altitude`` lifts it, a
single integrator flying level at that height (0: a ground robot), so that ``--platform
point`` can stand in for a quadrotor with its reach and height kept."""

from dataclasses import dataclass
from typing import ClassVar

import mujoco
import numpy as np

from mjtrack.sim.platforms.base import Drive, Platform, model_file

COMMAND_PERIOD = 0.02
"""Seconds between two velocity commands (10 physics steps at the bundled 2 ms)."""


SERVO_LAG = 0.006
"""Seconds: a command aims to close the gap in at least this long (the puck's velocity servo,
400 N·s/m on about 1 kg, follows its command within a few milliseconds), so that it stays
bounded as the period ends."""


def command_every(timestep: float) -> int:
    """Physics steps between two velocity commands of a point (and two samples of the
    motion a video replays): ``COMMAND_PERIOD`` in whole physics steps (10 at the bundled
    2 ms, 2 at 10 ms); at physics steps of twice ``SERVO_LAG`` and more, every step, so that
    the last command of a period still lands the point on its plan."""
    if timestep >= 2 * SERVO_LAG:
        return 1
    return max(1, round(COMMAND_PERIOD / timestep))


def floor_steps(timestep: float) -> int:
    """The least time left a command divides the gap by, in physics steps (``SERVO_LAG``)."""
    return max(1, round(SERVO_LAG / timestep))


BASE_HEIGHT = 0.06
"""The puck's centre above the floor; its sensor is 0.06 above that (``robot.xml``)."""


@dataclass(frozen=True)
class Point(Platform):
    kind: ClassVar[str] = "point"
    model: ClassVar[str] = "robot/robot.xml"
    ground: ClassVar[bool] = False
    NUMBERS: ClassVar[dict] = {"max_speed": {"sign": "positive", "unit": " m/s"},
                               "altitude": {"sign": "nonnegative", "high": 1000.0,
                                            "unit": " m"}}

    max_speed: float | None = None
    altitude: float = 0.0
    """The sensor's height above the targets (m)."""

    @property
    def height(self) -> float:
        return self.altitude

    @property
    def moving(self) -> bool:
        return False

    def to_dict(self) -> dict:
        out = super().to_dict()
        if not self.altitude:
            out.pop("altitude")
        return out

    def body(self) -> mujoco.MjSpec:
        spec = mujoco.MjSpec.from_file(model_file(self.model))
        if self.altitude:
            spec.body("base").pos[2] = BASE_HEIGHT + self.altitude
        return spec

    @classmethod
    def drive(cls, model, robots, timestep) -> "PointDrive":
        return PointDrive(model, [i for i, _ in robots], "robot")


class PointDrive(Drive):
    """Velocity commands of pucks on slide joints (the robots of ``rows``, or targets): the
    gap to the goal over the time left, at least ``SERVO_LAG`` (:func:`floor_steps`) so that
    the command stays bounded; at the period's end they stop."""

    def __init__(self, model: mujoco.MjModel, rows, kind: str = "robot"):
        self.rows = np.asarray(rows, dtype=int)
        self.timestep = model.opt.timestep
        self.every = command_every(self.timestep)
        self.floor = floor_steps(self.timestep) * self.timestep
        self.q = np.array([[model.jnt_qposadr[model.joint(f"{kind}{i}/{axis}").id]
                            for axis in "xy"] for i in self.rows], dtype=int).reshape(-1, 2)
        self.dof = np.array([[model.jnt_dofadr[model.joint(f"{kind}{i}/{axis}").id]
                              for axis in "xy"] for i in self.rows], dtype=int).reshape(-1, 2)
        self.u = np.array([[model.actuator(f"{kind}{i}/v{axis}").id for axis in "xy"]
                           for i in self.rows], dtype=int).reshape(-1, 2)

    def reset(self, data) -> None:
        data.ctrl[self.u] = 0.0

    def command(self, data, goals, time_left) -> None:
        data.ctrl[self.u] = (goals - data.qpos[self.q]) / max(time_left, self.floor)

    def end_period(self, data) -> None:
        data.ctrl[self.u] = 0.0
        data.qvel[self.dof] = 0.0
