"""Scenario files (YAML): a team, its targets and the program, loaded once into frozen,
validated configuration.

A scenario is named (``paper-exp1``: a bundled file) or given by path. docs/scenarios.md states the
format; every error names the field it is about.
"""

import os
from dataclasses import asdict, dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

from mjtrack import limits, textio
from mjtrack import validation as v
from mjtrack.errors import InputError
from mjtrack.model.obstacles import Footprints, signed_distance
from mjtrack.model.problem import (
    DIM,
    ProgramParameters,
    TeamModel,
    check_deployment,
    check_risk_peak,
    obstacles_to_list,
    read_obstacles,
)
from mjtrack.model.sensors import SensorCatalogue
from mjtrack.model.visibility import segment_box_distance
from mjtrack.paths import nominal_trajectory, path_extent
from mjtrack.sim.platforms import Platform, Point, as_point, read_platform
from mjtrack.sim.platforms.base import every

TARGET_REACH = 0.22
"""How far a target's body reaches from its centre (its collision box, 0.15 m half-sides,
reaches 0.21 m): a scripted path must keep this far from every obstacle."""
PATH_CHUNK = 1024
"""Segments of a scripted path checked against the obstacles at a time."""

PATH_KINDS = {
    "line": {"required": ("velocity",), "optional": ()},
    "circle": {"required": ("center", "period"), "optional": ("clockwise",)},
    "waypoints": {"required": ("points", "speed"), "optional": ("loop",)},
    "random_walk": {"required": ("step_std",), "optional": ()},
    "still": {"required": (), "optional": ()},
}


@dataclass(frozen=True)
class SensorType:
    name: str
    h: tuple[float, float]
    w: float
    lam: float


@dataclass(frozen=True)
class Robot:
    """A team member: where it starts, the sensors it carries and its platform (MODEL.md
    §14; the paper's point unless the file says otherwise)."""

    start: tuple[float, float]
    sensors: tuple[str, ...]
    platform: Platform = Point()


@dataclass(frozen=True)
class TargetPath:
    """A target's scripted motion u_j, per control step: ``line`` (velocity per step),
    ``circle`` (about ``center``, one turn every ``period`` steps), ``waypoints`` (at ``speed``
    per step, optionally looping), ``random_walk`` (steps of std ``step_std``), ``still``."""

    kind: str
    velocity: tuple[float, float] | None = None
    center: tuple[float, float] | None = None
    period: float | None = None
    clockwise: bool = False
    points: tuple[tuple[float, float], ...] | None = None
    speed: float | None = None
    loop: bool = False
    step_std: float | None = None


@dataclass(frozen=True)
class Target:
    start: tuple[float, float]
    path: TargetPath
    process_noise: np.ndarray
    filter_q: np.ndarray
    transition: np.ndarray
    risk_c: float
    risk_sigma: np.ndarray


@dataclass(frozen=True)
class Program:
    """The program of MODEL.md §8 as run in a scenario: its constants, whether it is the
    risk-aware program or the no-risk ablation, Δ fixed by hand (None: computed), and
    whether it is ``obstacle_blind`` (the world keeps its obstacles, the program has none:
    no clearance rows, v = 1)."""

    parameters: ProgramParameters
    risk_aware: bool = True
    delta: float | None = None
    obstacle_blind: bool = False


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    sensors: tuple[SensorType, ...]
    robots: tuple[Robot, ...]
    targets: tuple[Target, ...]
    program: Program
    arena: tuple[tuple[float, float], tuple[float, float]]
    failure_scale: float
    steps: int
    seed: int
    control_period: float
    timestep: float
    initial_cov: float
    obstacles: Footprints | None = None
    """The footprints of MODEL.md §13 (None: none), in the world whatever the program knows."""

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    @property
    def n_targets(self) -> int:
        return len(self.targets)

    @property
    def substeps(self) -> int:
        """Physics steps per control period (a whole number, checked at load)."""
        return int(round(self.control_period / self.timestep))

    def catalogue(self) -> SensorCatalogue:
        return SensorCatalogue(h=np.array([s.h for s in self.sensors]),
                               w=np.array([s.w for s in self.sensors]),
                               lam=np.array([s.lam for s in self.sensors]))

    def gamma_deploy(self) -> np.ndarray:
        """Γ⁰ (N×U)."""
        names = [s.name for s in self.sensors]
        gamma = np.zeros((self.n_robots, len(names)), dtype=np.int8)
        for i, robot in enumerate(self.robots):
            for name in robot.sensors:
                gamma[i, names.index(name)] = 1
        return gamma

    def robot_starts(self) -> np.ndarray:
        return np.array([r.start for r in self.robots], dtype=float)

    @property
    def platforms(self) -> tuple[Platform, ...]:
        """Each robot's platform (MODEL.md §14)."""
        return tuple(r.platform for r in self.robots)

    def move_limits(self) -> float | tuple[float, ...]:
        """The program's move limit: d_m, or where a platform's reach v_max·T falls short of
        it each robot's own d_m,i = min(d_m, v_max,i·T) (MODEL.md §14)."""
        d_m = self.program.parameters.d_m
        reach = [platform.reach(self.control_period) for platform in self.platforms]
        if all(r is None or r >= d_m for r in reach):
            return d_m
        return tuple(d_m if r is None else min(d_m, r) for r in reach)

    def robot_heights(self) -> np.ndarray | None:
        """z_i, each robot's sensor height above the targets (MODEL.md §13–14); None when
        every robot is on the ground."""
        heights = np.array([platform.height for platform in self.platforms])
        return heights if heights.any() else None

    def target_starts(self) -> np.ndarray:
        return np.array([t.start for t in self.targets], dtype=float)

    def as_record(self) -> dict:
        """The whole configuration as plain JSON values (an episode log's header keeps it)."""
        record = _plain(asdict(replace(self, obstacles=None)))
        if self.obstacles is not None:
            record["obstacles"] = obstacles_to_list(self.obstacles)
        for entry, robot in zip(record["robots"], self.robots, strict=True):
            if robot.platform == Point():
                del entry["platform"]
            else:
                entry["platform"] = robot.platform.to_dict()
        return record

    def team_model(self) -> TeamModel:
        """The team's fixed arrays, built once per episode; each step's program is
        ``team_model().problem(x0, Γ, ê⁻, P⁻)``."""
        return TeamModel(
            sensors=self.catalogue(), gamma_deploy=self.gamma_deploy(),
            transition=np.array([t.transition for t in self.targets]),
            risk_c=np.array([t.risk_c for t in self.targets]),
            risk_sigma=np.array([t.risk_sigma for t in self.targets]),
            params=replace(self.program.parameters, failure_scale=self.failure_scale,
                           d_m=self.move_limits()),
            delta=self.program.delta, risk_aware=self.program.risk_aware,
            process_noise=np.array([t.filter_q for t in self.targets]),
            obstacles=None if self.program.obstacle_blind else self.obstacles,
            robot_height=self.robot_heights())

    def with_options(self, *, risk_aware=None, seed=None, steps=None, delta=None,
                     failure_scale=None, robot_risk=None, obstacle_blind=None,
                     platform=None) -> "Scenario":
        """A copy with run options overridden (the CLI's ``--no-risk``, ``--seed``,
        ``--robot-risk RHO3`` (ρ3 of MODEL.md §12; ``"off"`` turns the bound off),
        ``--obstacle-blind`` (MODEL.md §13), ``--platform point`` (every robot the paper's
        point, its reach and height kept: MODEL.md §14), ...), validated as the scenario
        file's entries are."""
        program = self.program
        robots = self.robots
        if platform is not None:
            if platform != "point":
                raise InputError("platform", f"must be 'point' (every robot the paper's "
                                             f"single integrator), got {platform!r}")
            robots = tuple(replace(r, platform=as_point(r.platform)) for r in robots)
        if obstacle_blind is not None:
            program = replace(program,
                              obstacle_blind=v.boolean(obstacle_blind, "obstacle_blind"))
        if robot_risk is not None:
            if isinstance(robot_risk, str):
                if robot_risk != "off":
                    raise InputError("robot_risk", "must be a positive number or 'off', got "
                                                   f"{robot_risk!r:.40}")
                rho3 = None
            else:
                rho3 = _option(robot_risk, "robot_risk", positive=True)
            program = replace(program, parameters=replace(program.parameters, rho3=rho3))
        if risk_aware is not None:
            program = replace(program, risk_aware=v.boolean(risk_aware, "risk_aware"))
        if delta is not None:
            program = replace(program, delta=_option(delta, "delta", positive=True))
        scenario = replace(
            self, program=program, robots=robots,
            seed=self.seed if seed is None else v.integer(seed, "seed", minimum=0),
            steps=self.steps if steps is None else v.integer(steps, "steps", minimum=1),
            failure_scale=(self.failure_scale if failure_scale is None
                           else _option(failure_scale, "failure_scale", nonnegative=True)))
        if scenario.steps != self.steps:
            _check_geometry(scenario)
        return scenario


def _option(value, field: str, **sign) -> float:
    """A run option's number, within the limit a scenario or step file's numbers keep, so
    that a run's dumped step files load."""
    number = v.number(value, field, **sign)
    limits.check_magnitudes(number, field)
    return number


def _plain(value):
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [_plain(item) for item in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


# --- loading ---------------------------------------------------------------------------

TOP_REQUIRED = ("sensors", "robots", "targets", "program")
TOP_OPTIONAL = ("name", "description", "arena", "failure_scale", "steps", "seed",
                "control_period", "timestep", "initial_cov", "obstacles")


def bundled_names() -> list[str]:
    folder = resources.files("mjtrack.scenarios")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def resolve(name_or_path) -> Path:
    """A bundled scenario's name, or a path to a scenario file."""
    if not isinstance(name_or_path, str | os.PathLike) or not str(name_or_path).strip():
        raise InputError("scenario", f"expected a bundled scenario's name or a scenario "
                                     f"file, got {repr(name_or_path)[:80]}")
    path = Path(name_or_path)
    try:
        exists = path.exists()
    except (OSError, ValueError) as error:
        raise InputError("scenario", f"{str(name_or_path)[:80]!r} is not a usable path "
                                     f"({error})") from None
    bundled = str(name_or_path) in bundled_names()
    # a folder named like a bundled scenario (a run's --out, say) does not hide it
    if path.suffix in (".yaml", ".yml") or (exists and not (bundled and path.is_dir())):
        if path.is_dir():
            raise InputError(str(path), "is a folder, not a scenario file")
        if not path.is_file():
            raise InputError(str(path), "is not a regular file (a device, a pipe or a socket), "
                                        "not a scenario file" if exists
                             else "no such scenario file")
        return path
    if bundled:
        return Path(str(resources.files("mjtrack.scenarios") / f"{name_or_path}.yaml"))
    raise InputError("scenario", f"{name_or_path!r} is neither a file nor a bundled scenario "
                                 f"({', '.join(bundled_names())})")


def load(name_or_path) -> Scenario:
    path = resolve(name_or_path)
    return from_dict(textio.load_yaml(path), default_name=path.stem)


def from_dict(data, default_name: str = "scenario") -> Scenario:
    data = v.require_mapping(data, "scenario")
    v.check_keys(data, "", required=TOP_REQUIRED, optional=TOP_OPTIONAL)
    textio.check_size(data, "scenario")
    limits.check_magnitudes(data, "", skip=("seed", "steps"))
    for key, limit in (("sensors", limits.SENSOR_TYPES), ("robots", limits.ROBOTS),
                       ("targets", limits.TARGETS)):
        if isinstance(data[key], list):
            limits.at_most(len(data[key]), limit, key, f"{len(data[key])} entries")

    sensors = _sensors(data["sensors"])
    names = [s.name for s in sensors]
    robots = tuple(_robot(r, f"robots[{i}]", names)
                   for i, r in enumerate(_list(data["robots"], "robots")))
    targets = tuple(_target(t, f"targets[{j}]")
                    for j, t in enumerate(_list(data["targets"], "targets")))
    program = _program(data["program"], len(targets))
    timestep = v.number(data.get("timestep", 0.002), "timestep", positive=True)
    control_period = v.number(data.get("control_period", 0.1), "control_period", positive=True)
    limits.within(timestep, limits.PERIOD, "timestep")
    limits.within(control_period, limits.PERIOD, "control_period")
    ratio = control_period / timestep
    limits.at_most(ratio, limits.SUBSTEPS, "timestep",
                   f"control_period / timestep = {ratio:.3g} physics steps per control step")
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise InputError("control_period", f"{control_period:g} is not a whole multiple of the "
                                           f"physics timestep {timestep:g}")
    for i, robot in enumerate(robots):
        rate = getattr(robot.platform, "control_rate", None)
        if rate is not None:
            every(rate, timestep, f"robots[{i}].platform.control_rate")
    arena = v.array(data.get("arena", [[-10, -10], [10, 10]]), "arena", (2, DIM))
    if np.any(arena[1] <= arena[0]):
        raise InputError("arena", "must be [[x_min, y_min], [x_max, y_max]] with min < max")

    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            raise InputError(key, f"must be a string, got {v._kind(data[key])}")
    scenario = Scenario(
        name=data.get("name", default_name),
        description=data.get("description", ""),
        sensors=sensors, robots=robots, targets=targets, program=program,
        arena=(tuple(arena[0]), tuple(arena[1])),
        failure_scale=v.number(data.get("failure_scale", 1.0), "failure_scale",
                               nonnegative=True),
        steps=v.integer(data.get("steps", 150), "steps", minimum=1, maximum=limits.STEPS),
        seed=v.integer(data.get("seed", 0), "seed", minimum=0, maximum=limits.SEED),
        control_period=control_period, timestep=timestep,
        initial_cov=_initial_cov(data.get("initial_cov", 1.0)),
        obstacles=read_obstacles(data.get("obstacles"), "obstacles"),
    )
    check_deployment(scenario.gamma_deploy(), scenario.gamma_deploy(), scenario.catalogue(),
                     np.array([t.transition for t in targets]), program.parameters.horizon,
                     "robots", "robots[*].sensors")
    check_risk_peak(np.array([t.risk_c for t in targets]),
                    np.array([t.risk_sigma for t in targets]), "targets[*].risk")
    _check_geometry(scenario)
    return scenario


def _list(value, field_name):
    if not isinstance(value, list) or not value:
        raise InputError(field_name, "must be a non-empty list")
    return value


def _sensors(value) -> tuple[SensorType, ...]:
    out = []
    for index, entry in enumerate(_list(value, "sensors")):
        where = f"sensors[{index}]"
        entry = v.require_mapping(entry, where)
        v.check_keys(entry, where, required=("name", "h", "w", "lam"))
        if not isinstance(entry["name"], str) or not entry["name"]:
            raise InputError(f"{where}.name", "must be a non-empty string")
        if entry["name"] in [s.name for s in out]:
            raise InputError(f"{where}.name", f"{entry['name']!r} is defined twice")
        h = v.array(entry["h"], f"{where}.h", (DIM,))
        out.append(SensorType(name=entry["name"], h=tuple(h),
                              w=v.number(entry["w"], f"{where}.w", positive=True),
                              lam=v.number(entry["lam"], f"{where}.lam", positive=True)))
    return tuple(out)


def _lam_range(sensors, arena) -> None:
    diagonal = float(np.linalg.norm(np.diff(np.asarray(arena), axis=0)))
    for index, sensor in enumerate(sensors):
        limits.at_most(sensor.lam * diagonal, limits.EXPONENT, f"sensors[{index}].lam",
                       f"lam·(arena diagonal) = {sensor.lam * diagonal:.3g}, whose "
                       f"e^(-lam·r) underflows,")


def _robot(entry, where, names) -> Robot:
    entry = v.require_mapping(entry, where)
    v.check_keys(entry, where, required=("start", "sensors"), optional=("platform",))
    start = v.array(entry["start"], f"{where}.start", (DIM,))
    sensors = entry["sensors"]
    if not isinstance(sensors, list):
        raise InputError(f"{where}.sensors", "must be a list of sensor names")
    for k, name in enumerate(sensors):
        if not isinstance(name, str) or name not in names:
            raise InputError(f"{where}.sensors[{k}]",
                             f"unknown sensor {name!r} (defined: {', '.join(names)})")
    if len(set(sensors)) != len(sensors):
        raise InputError(f"{where}.sensors", "lists a sensor type twice")
    return Robot(start=tuple(start), sensors=tuple(sensors),
                 platform=read_platform(entry.get("platform"), f"{where}.platform"))


def _initial_cov(value) -> float:
    """The scalar of P_j(0) = initial_cov·I, a covariance like the others."""
    variance = v.number(value, "initial_cov", positive=True)
    v.symmetric_positive_definite(variance * np.eye(DIM), "initial_cov")
    return variance


def _matrix_or_scalar(value, where) -> np.ndarray:
    if isinstance(value, int | float) and not isinstance(value, bool):
        matrix = v.number(value, where, positive=True) * np.eye(DIM)
    else:
        matrix = v.array(value, where, (DIM, DIM))
    v.symmetric_positive_definite(matrix, where)
    return matrix


def _target(entry, where) -> Target:
    entry = v.require_mapping(entry, where)
    v.check_keys(entry, where, required=("start", "path", "risk"),
                 optional=("process_noise", "filter_q", "A"))
    risk = v.require_mapping(entry["risk"], f"{where}.risk")
    v.check_keys(risk, f"{where}.risk", required=("c", "sigma"))
    transition = (v.array(entry["A"], f"{where}.A", (DIM, DIM)) if "A" in entry
                  else np.eye(DIM))
    return Target(
        start=tuple(v.array(entry["start"], f"{where}.start", (DIM,))),
        path=_path(entry["path"], f"{where}.path"),
        process_noise=_matrix_or_scalar(entry.get("process_noise", 0.001),
                                        f"{where}.process_noise"),
        filter_q=_matrix_or_scalar(entry.get("filter_q", 2.0), f"{where}.filter_q"),
        transition=transition,
        risk_c=v.number(risk["c"], f"{where}.risk.c", positive=True),
        risk_sigma=_matrix_or_scalar(risk["sigma"], f"{where}.risk.sigma"),
    )


def _path(entry, where) -> TargetPath:
    entry = v.require_mapping(entry, where)
    kind = entry.get("kind")
    if not isinstance(kind, str) or kind not in PATH_KINDS:
        raise InputError(f"{where}.kind", f"must be one of {', '.join(PATH_KINDS)}, got {kind!r}")
    spec = PATH_KINDS[kind]
    v.check_keys(entry, where, required=("kind", *spec["required"]), optional=spec["optional"])
    out = {"kind": kind}
    if "velocity" in entry:
        out["velocity"] = tuple(v.array(entry["velocity"], f"{where}.velocity", (DIM,)))
    if "center" in entry:
        out["center"] = tuple(v.array(entry["center"], f"{where}.center", (DIM,)))
    if "period" in entry:
        out["period"] = v.number(entry["period"], f"{where}.period", positive=True)
    if "clockwise" in entry:
        out["clockwise"] = v.boolean(entry["clockwise"], f"{where}.clockwise")
    if "points" in entry:
        if isinstance(entry["points"], list):
            limits.at_most(len(entry["points"]), limits.WAYPOINTS, f"{where}.points",
                           f"{len(entry['points'])} points")
        points = v.array(entry["points"], f"{where}.points", (None, DIM))
        if len(points) < 1:
            raise InputError(f"{where}.points", "must list at least one point")
        out["points"] = tuple(tuple(p) for p in points)
    if "speed" in entry:
        out["speed"] = v.number(entry["speed"], f"{where}.speed", positive=True)
    if "loop" in entry:
        out["loop"] = v.boolean(entry["loop"], f"{where}.loop")
    if "step_std" in entry:
        out["step_std"] = v.number(entry["step_std"], f"{where}.step_std", positive=True)
    return TargetPath(**out)


def _program(entry, n_targets) -> Program:
    entry = v.require_mapping(entry, "program")
    extra = ("risk_aware", "delta")
    v.check_keys(entry, "program", required=ProgramParameters.KEYS[:-1],
                 optional=("delta_floor", "rho3", "w3", "clearance", "visibility", *extra))
    v.integer(entry["horizon"], "program.horizon", minimum=1, maximum=limits.HORIZON)
    parameters = ProgramParameters.from_dict({k: entry[k] for k in entry if k not in extra},
                                             "program", n_targets)
    delta = entry.get("delta")
    return Program(parameters=parameters,
                   risk_aware=v.boolean(entry.get("risk_aware", True), "program.risk_aware"),
                   delta=None if delta is None else v.number(delta, "program.delta"))


def _check_geometry(scenario: Scenario) -> None:
    """What depends on the run's length as well as the scenario: the bounds on steps and
    physics steps, transitions that would overflow over the run, the robots' spacing and
    start in the arena, the targets' paths staying inside it, and the obstacles (inside the
    arena, clear of the robots' starts and of the scripted paths)."""
    v.integer(scenario.steps, "steps", minimum=1, maximum=limits.STEPS)
    limits.at_most(scenario.steps * scenario.substeps, limits.PHYSICS_STEPS, "steps",
                   f"{scenario.steps} steps of {scenario.substeps} physics steps each")
    periods = max(scenario.steps, scenario.program.parameters.horizon)
    for j, target in enumerate(scenario.targets):
        limits.check_growth(target.transition, periods, f"targets[{j}].A")
    _lam_range(scenario.sensors, scenario.arena)
    starts = scenario.robot_starts()
    d_n = scenario.program.parameters.d_n
    for i in range(len(starts)):
        for k in range(i + 1, len(starts)):
            gap = float(np.linalg.norm(starts[i] - starts[k]))
            if gap < d_n:
                raise InputError(f"robots[{k}].start",
                                 f"is {gap:.3g} from robot {i}, closer than d_n = {d_n:g}")
    low, high = np.array(scenario.arena)
    for i, start in enumerate(starts):
        if np.any(start < low) or np.any(start > high):
            raise InputError(f"robots[{i}].start", "lies outside the arena")
    for j, target in enumerate(scenario.targets):
        lo, hi = path_extent(target, scenario.steps)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise InputError(f"targets[{j}].path", "is not finite over the run's steps")
        if np.any(lo < low) or np.any(hi > high):
            raise InputError(f"targets[{j}].path",
                             f"leaves the arena {np.asarray(scenario.arena).tolist()} within "
                             f"{scenario.steps} steps")
    if scenario.obstacles is not None:
        _check_obstacles(scenario)


def _check_obstacles(scenario: Scenario) -> None:
    """Obstacles inside the arena, no robot starting within r_c of one (MODEL.md §13), no
    target starting inside one, and no scripted path coming within a target's reach of one."""
    footprints = scenario.obstacles
    low, high = np.array(scenario.arena)
    cos, sin = np.abs(np.cos(footprints.yaw)), np.abs(np.sin(footprints.yaw))
    half = footprints.half
    extent = np.stack([cos * half[:, 0] + sin * half[:, 1],
                       sin * half[:, 0] + cos * half[:, 1]], axis=1) + footprints.radius[:, None]
    outside = np.flatnonzero(np.any(footprints.center - extent < low, axis=1)
                             | np.any(footprints.center + extent > high, axis=1))
    if outside.size:
        raise InputError(f"obstacles[{outside[0]}]",
                         f"reaches outside the arena {np.asarray(scenario.arena).tolist()}")
    clearance = scenario.program.parameters.clearance
    heights = np.array([platform.height for platform in scenario.platforms])
    # an obstacle lower than a flying robot is none of its concern (MODEL.md §13)
    distance = np.where(footprints.height[None, :] >= heights[:, None],
                        signed_distance(scenario.robot_starts(), footprints), np.inf)
    for i, o in np.argwhere(distance < clearance)[:1]:
        raise InputError(f"robots[{i}].start",
                         f"is {max(distance[i, o], 0.0):.3g} from obstacles[{o}], within the "
                         f"clearance r_c = {clearance:g}")
    for j, target in enumerate(scenario.targets):
        trajectory = nominal_trajectory(target, 0 if target.path.kind == "random_walk"
                                        else scenario.steps)
        hit = _path_hit(trajectory, footprints, extent)
        if hit is None:
            continue
        step, o = hit
        gap = signed_distance(trajectory[:1], footprints.select([o]))[0, 0]
        if step == 0 and gap < TARGET_REACH:
            raise InputError(f"targets[{j}].start",
                             f"lies inside obstacles[{o}]" if gap < 0 else
                             f"is {gap:.3g} from obstacles[{o}], within a target's reach "
                             f"({TARGET_REACH:g} m)")
        raise InputError(f"targets[{j}].path",
                         f"crosses obstacles[{o}] (comes within {TARGET_REACH:g} m, a target's "
                         f"reach, of it between steps {step} and {step + 1})")


def _path_hit(trajectory: np.ndarray, footprints: Footprints, extent: np.ndarray):
    """The first (step, obstacle) whose footprint a polyline (K+1 points) comes within
    TARGET_REACH of, or None; in chunks, each against the obstacles near it."""
    points = trajectory if len(trajectory) > 1 else np.repeat(trajectory, 2, axis=0)
    for first in range(0, len(points) - 1, PATH_CHUNK):
        chunk = points[first: first + PATH_CHUNK + 1]
        low, high = chunk.min(axis=0) - TARGET_REACH, chunk.max(axis=0) + TARGET_REACH
        near = np.flatnonzero(np.all(footprints.center + extent >= low, axis=1)
                              & np.all(footprints.center - extent <= high, axis=1))
        if not near.size:
            continue
        nearby = footprints.select(near)
        start = nearby.to_local(chunk[:-1])
        gap = segment_box_distance(start, nearby.to_local(chunk[1:]) - start, nearby.half)
        close = np.argwhere(gap - nearby.radius < TARGET_REACH)
        if close.size:
            step, k = close[np.lexsort((close[:, 1], close[:, 0]))[0]]
            return first + int(step), int(near[k])
    return None
