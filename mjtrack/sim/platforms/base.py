"""What a platform is to the simulation (MODEL.md §14), behind one small interface.

A :class:`Platform` is a robot's kind and its parameters (a frozen dataclass, validated once
from the scenario file). It offers:

- :meth:`Platform.body`: the MJCF the robot is made of (a file under ``models/robot/``, its
  masses and limits set to the parameters), for :mod:`mjtrack.sim.world` to attach;
- :meth:`Platform.drive`: the low-level controller of every robot of this kind in a world,
  a :class:`Drive` that turns each robot's plan (its goal for the control period) into
  actuator commands, evaluated in the physics loop every :attr:`Drive.every` physics steps;
- :meth:`Platform.reach` and :attr:`Platform.height`: what the program may know of it, the
  reach v_max·T of its move limit d_m,i = min(d_m, v_max·T) and its sensor's height z_i.

The program and the model know nothing else of a platform; the world knows nothing of a
platform's dynamics beyond its body and its drive.
"""

import abc
import math
from dataclasses import asdict, dataclass, fields
from importlib import resources
from typing import ClassVar

import mujoco
import numpy as np

from mjtrack import validation as v
from mjtrack.errors import InputError

GRAVITY = 9.81
"""m/s², as ``models/scene.xml`` has it."""

REACH_TOLERANCE = 1.0 + 1e-6
"""A plan counts as within the reach v_max·T up to this factor (the program's move limit
holds to its solver's tolerance)."""

HELD = 1e-3
"""Metres: a plan this near the last one says stay there (a goal held, not a move)."""


def model_file(name: str) -> str:
    return str(resources.files("mjtrack.mjcf") / name)


@dataclass(frozen=True)
class Platform(abc.ABC):
    """A robot's platform and its parameters; subclasses add their own fields, each with the
    default of a real platform of that kind (their modules say which).

    ``max_speed`` (m/s; None: none) bounds the robot's reach per control period T;
    ``control_rate`` (Hz) is how often its low-level controller runs in the physics loop."""

    kind: ClassVar[str]
    model: ClassVar[str]
    """The MJCF file under ``mjtrack.mjcf`` (``models/``)."""
    ground: ClassVar[bool]
    """Whether it stands on the floor (contacts with the floor are then on)."""
    NUMBERS: ClassVar[dict[str, dict]] = {}
    """Each numeric field's sign (``positive`` or ``nonnegative``) and its bounds (``low``,
    ``high``), as :func:`read_number` checks them."""

    def reach(self, period: float) -> float | None:
        """v_max·T, how far the platform can go in one control period; None without a top
        speed (the program's d_m alone bounds it)."""
        return None if self.max_speed is None else self.max_speed * period

    @property
    def height(self) -> float:
        """z_i of the program (MODEL.md §13–14): the sensor's height above the targets that
        the program plans with, 0 for a ground robot."""
        return 0.0

    @property
    def moving(self) -> bool:
        """Whether the platform has dynamics of its own (every platform but the point)."""
        return True

    def to_dict(self) -> dict:
        """The scenario file's ``platform`` mapping of this platform."""
        return {"kind": self.kind, **{k: val for k, val in asdict(self).items()
                                      if val is not None}}

    @classmethod
    def from_dict(cls, entry, where: str) -> "Platform":
        """The platform of a scenario's ``platform`` mapping (its ``kind`` already read), each
        field validated and defaulted."""
        names = [f.name for f in fields(cls)]
        v.check_keys(entry, where, required=("kind",), optional=names)
        values = {}
        for name in names:
            if name in entry and entry[name] is not None:
                values[name] = read_number(entry[name], f"{where}.{name}", cls.NUMBERS[name])
        platform = cls(**values)
        platform.check(where)
        return platform

    def check(self, where: str) -> None:  # noqa: B027 - an optional hook
        """Refuse parameters that each are valid but together are not a working platform."""

    @abc.abstractmethod
    def body(self) -> mujoco.MjSpec:
        """The robot's MJCF as a spec, set to these parameters, ready to attach."""

    @classmethod
    @abc.abstractmethod
    def drive(cls, model: mujoco.MjModel, robots: list[tuple[int, "Platform"]],
              timestep: float) -> "Drive":
        """The low-level controller of the robots ``robots`` ((index, platform) pairs, all of
        this kind) in the compiled ``model``, whose physics steps ``timestep`` seconds."""


def approach_speed(distance: float, gain: float, accel: float) -> float:
    """The speed at which to close a ``distance`` (m) to a point at rest, ArduPilot's
    ``sqrt_controller`` (AC_AttitudeControl): gain·d where that is gentle, √(2·accel·(d −
    accel/(2·gain²))) beyond d = accel/gain², so that braking at ``accel`` (m/s²) from
    that speed stops on the point; continuous at the join."""
    linear = accel / (gain * gain)
    if distance <= linear:
        return gain * distance
    return math.sqrt(2.0 * accel * (distance - 0.5 * linear))


def read_number(value, field: str, rule: dict) -> float:
    number = v.number(value, field, positive=rule.get("sign") == "positive",
                      nonnegative=rule.get("sign") == "nonnegative")
    low, high = rule.get("low"), rule.get("high")
    if low is not None and number < low:
        raise InputError(field, f"must be at least {low:g}{rule.get('unit', '')}, got {number:g}")
    if high is not None and number > high:
        raise InputError(field, f"must be at most {high:g}{rule.get('unit', '')}, got "
                                f"{number:g}")
    return number


def every(rate: float, timestep: float, field: str = "control_rate") -> int:
    """Physics steps between two evaluations of a controller run at ``rate`` Hz: a whole
    number of them, as dm_control refuses a control timestep that is not a whole multiple
    of the physics timestep."""
    ratio = 1.0 / (rate * timestep)
    steps = round(ratio)
    if steps < 1 or abs(ratio - steps) > 1e-9 * max(1.0, ratio):
        raise InputError(field, f"{rate:g} Hz is not a whole fraction of the physics rate "
                                f"{1.0 / timestep:g} Hz (timestep {timestep:g} s)")
    return steps


class Drive(abc.ABC):
    """The low-level controller of the robots of one platform in a world: it binds to their
    joints and actuators once, then steers them to their goals.

    ``rows`` are the robots' indices in the team (their rows of the goals); ``every`` the
    physics steps between two evaluations of :meth:`command`."""

    rows: np.ndarray
    every: int

    @abc.abstractmethod
    def reset(self, data: mujoco.MjData) -> None:
        """Each robot at rest in its start pose (its planar position is already in
        ``qpos``), with the actuator commands of rest (a quadrotor's hover thrust)."""

    @abc.abstractmethod
    def command(self, data: mujoco.MjData, goals: np.ndarray, time_left: float) -> None:
        """Write the actuator commands that steer each robot towards its goal (K×2, one row
        per robot of ``rows``), to arrive at the control period's end, ``time_left`` seconds
        from now, as near as its dynamics let it."""

    def begin(self, data: mujoco.MjData, goals: np.ndarray,  # noqa: B027 - optional
              period: float) -> None:
        """A new plan, ``goals`` (K×2) for a control period of ``period`` seconds, begins
        now."""

    def end_period(self, data: mujoco.MjData) -> None:  # noqa: B027 - an optional hook
        """What happens at the end of a control period (the point robot stops dead)."""

