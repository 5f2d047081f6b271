"""Platforms (MODEL.md §14): what each robot is in the simulation, one module per platform
(its parameters and their sources, its MJCF and its low-level controller) behind the small
interface of :mod:`.base`."""

from collections.abc import Sequence

import mujoco

from mjtrack import validation as v
from mjtrack.errors import InputError
from mjtrack.sim.platforms.base import Drive, Platform
from mjtrack.sim.platforms.point import Point
from mjtrack.sim.platforms.quadrotor import Quadrotor
from mjtrack.sim.platforms.unicycle import Unicycle

PLATFORMS: dict[str, type[Platform]] = {p.kind: p for p in (Point, Unicycle, Quadrotor)}
"""Every platform by its scenario name."""

__all__ = ["PLATFORMS", "Drive", "Platform", "Point", "Quadrotor", "Unicycle", "as_point",
           "platform_drives", "read_platform"]


def read_platform(value, where: str) -> Platform:
    """A robot's ``platform`` entry of a scenario: a name (``unicycle``: its defaults) or a
    mapping with ``kind`` and any of its parameters; absent, the paper's point."""
    if value is None:
        return Point()
    if isinstance(value, str):
        value = {"kind": value}
    value = v.require_mapping(value, where)
    kind = value.get("kind")
    if not isinstance(kind, str) or kind not in PLATFORMS:
        raise InputError(f"{where}.kind", f"must be one of {', '.join(PLATFORMS)}, got "
                                          f"{kind!r}")
    return PLATFORMS[kind].from_dict(value, where)


def as_point(platform: Platform) -> Point:
    """The same robot as the paper's single integrator (``--platform point``): its top
    speed (so its reach) and its height kept, its dynamics gone."""
    return Point(max_speed=platform.max_speed, altitude=platform.height)


def platform_drives(model: mujoco.MjModel, platforms: Sequence[Platform] | None,
                    timestep: float) -> list[Drive]:
    """One drive per kind of platform in the team, for the compiled ``model``."""
    if platforms is None:
        platforms = [Point()] * sum(model.body(b).name.startswith("robot")
                                    and model.body(b).name.endswith("/base")
                                    for b in range(model.nbody))
    kinds: dict[type, list] = {}
    for index, platform in enumerate(platforms):
        kinds.setdefault(type(platform), []).append((index, platform))
    return [kind.drive(model, robots, timestep) for kind, robots in kinds.items()]
