"""The episode log: a header (format version, scenario, team model, the compiled MJCF) and one
frozen record per control step, saved as ``meta.json`` + ``episode.npz`` and loadable back into
the same typed object."""


import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from mjtrack import limits, outputs, textio
from mjtrack import validation as v
from mjtrack.errors import InputError
from mjtrack.model.obstacles import Footprints
from mjtrack.model.problem import StepProblem, TeamModel, read_json, read_obstacles
from mjtrack.sim.metrics import episode_summary
from mjtrack.sim.world import STATE_SPEC

LOG_FORMAT = "mjtrack-episode/4"


@dataclass(frozen=True)
class State:
    """The world and the team after a step (or at the start): true positions, working sensors
    Γ, Δ, MuJoCo's integration state, and the motion within the step that led here (the full
    ``qpos`` at every velocity-command update, at simulation times ``motion_time``)."""

    robots: np.ndarray
    targets: np.ndarray
    gamma: np.ndarray
    delta: float
    physics: np.ndarray
    motion: np.ndarray
    motion_time: np.ndarray


@dataclass(frozen=True)
class StepRecord:
    """Control step t, whole: what the filter knew (posterior ê_j, P_j and the predicted ê⁻,
    P⁻ the controller planned with), what the controller answered (its warm start, x, status,
    error message, and its answer evaluated exactly at x), the state after the step, the
    failures it caused as (robot, sensor type, target), and where the time went; which
    robots saw which targets when they measured, which bodies touched an obstacle during the
    step, and the pairs detected and those whose detection an obstacle blocked (MODEL.md §13;
    every pair in sight and no contact without obstacles); which robots touched another robot
    (MODEL.md §14). ``planned`` is the plan; where the robot arrived is ``after.robots``."""

    estimate: np.ndarray
    covariance: np.ndarray
    predicted_mean: np.ndarray
    predicted_cov: np.ndarray
    x_start: np.ndarray | None
    planned: np.ndarray
    status: str
    error: str
    objective: float
    trace_P: np.ndarray
    trace_Oinv: float
    solve_time: float
    after: State
    failures: tuple[tuple[int, int, int], ...]
    filter_time: float
    controller_time: float
    physics_time: float
    visible: np.ndarray
    contacts: np.ndarray
    detected: np.ndarray
    blocked: np.ndarray
    robot_contacts: np.ndarray


@dataclass(frozen=True)
class LogHeader:
    """What is the same for every step: the scenario (its name and its configuration), the
    controller's name, the seed, the team model, the compiled MJCF the physics ran, the
    control period and physics timestep, and the obstacles of the world (MODEL.md §13; the
    team's are None where the program was obstacle-blind); ``versions`` what made the run
    (:func:`mjtrack.provenance.versions`; empty for a log written before they were
    recorded)."""

    scenario: str
    controller: str
    seed: int
    risk_aware: bool
    team: TeamModel
    team_document: dict
    config: dict
    mjcf: str
    control_period: float
    timestep: float
    obstacles: Footprints | None = None
    versions: dict = field(default_factory=dict)


STEP_ARRAYS = ("planned", "estimate", "covariance", "predicted_mean", "predicted_cov",
               "x_start", "objective", "trace_P", "trace_Oinv", "solve_time", "physics_time",
               "filter_time", "controller_time", "status", "error", "visible", "contacts",
               "detected", "blocked", "robot_contacts")
STATE_ARRAYS = ("robots", "targets", "gamma", "delta", "states")
ARRAYS = (*STEP_ARRAYS, *STATE_ARRAYS, "failures", "motion", "motion_time")
HEADER_KEYS = ("format", "scenario", "controller", "seed", "risk_aware", "team", "config",
               "mjcf", "control_period", "timestep", "interrupted")
OPTIONAL_HEADER_KEYS = ("versions",)


@dataclass(frozen=True, eq=False)
class EpisodeLog:
    """Every step of one run, stacked. Per step t = 0..K−1 (K steps run): ``planned`` x,
    ``x_start`` (NaN rows where the controller had none), ``estimate``/``covariance`` (the
    posterior), ``predicted_mean``/``predicted_cov`` (the program's ê⁻, P⁻), ``objective``,
    ``trace_P`` (f_j) and ``trace_Oinv`` (g) of the answer evaluated at x, ``status``,
    ``error`` ('' when none), the timings, ``visible`` (K×N×M: robot i saw target j when it
    measured), ``contacts`` (K×(N+M): robot, then target, touched an obstacle), ``detected``
    and ``blocked`` (K×N×M: the failure draw fell under the detection probability and the
    target saw the robot, or an obstacle hid it), ``robot_contacts`` (K×N: robot i touched
    another robot). Per state t = 0..K: ``robots`` (where the robots arrived: step t's plan
    is ``planned[t]``, its arrival ``robots[t + 1]``), ``targets``, ``gamma``, ``delta`` and
    MuJoCo's ``states`` (a platform's heading and attitude are in them, MODEL.md §14).
    ``failures`` rows are (step, robot, sensor type, target); ``motion``/``motion_time`` the
    qpos every 20 ms of simulated time (the world's ``command_every`` physics steps),
    starting with the initial state."""

    header: LogHeader
    robots: np.ndarray
    targets: np.ndarray
    gamma: np.ndarray
    delta: np.ndarray
    states: np.ndarray
    planned: np.ndarray
    x_start: np.ndarray
    estimate: np.ndarray
    covariance: np.ndarray
    predicted_mean: np.ndarray
    predicted_cov: np.ndarray
    objective: np.ndarray
    trace_P: np.ndarray
    trace_Oinv: np.ndarray
    solve_time: np.ndarray
    physics_time: np.ndarray
    filter_time: np.ndarray
    controller_time: np.ndarray
    status: np.ndarray
    error: np.ndarray
    visible: np.ndarray
    contacts: np.ndarray
    detected: np.ndarray
    blocked: np.ndarray
    robot_contacts: np.ndarray
    failures: np.ndarray
    motion: np.ndarray
    motion_time: np.ndarray
    interrupted: bool = False

    @classmethod
    def from_records(cls, header: LogHeader, initial: State, records: list[StepRecord],
                     interrupted: bool = False) -> "EpisodeLog":
        """The log of an episode from its header, its initial state and one record per step
        taken (``interrupted``: it stopped before the scenario's steps)."""
        n, m = header.team.n_robots, header.team.n_targets
        states = [initial, *(record.after for record in records)]

        def stack(name, shape, dtype=float):
            values = [getattr(record, name) for record in records]
            return np.array(values, dtype=dtype).reshape((len(records), *shape))

        x_start = [np.full((n, 2), np.nan) if r.x_start is None else r.x_start
                   for r in records]
        return cls(
            header=header,
            robots=np.array([s.robots for s in states]),
            targets=np.array([s.targets for s in states]),
            gamma=np.array([s.gamma for s in states]),
            delta=np.array([s.delta for s in states], dtype=float),
            states=np.array([s.physics for s in states]),
            planned=stack("planned", (n, 2)),
            x_start=np.array(x_start, dtype=float).reshape(len(records), n, 2),
            estimate=stack("estimate", (m, 2)), covariance=stack("covariance", (m, 2, 2)),
            predicted_mean=stack("predicted_mean", (m, 2)),
            predicted_cov=stack("predicted_cov", (m, 2, 2)),
            objective=stack("objective", ()), trace_P=stack("trace_P", (m,)),
            trace_Oinv=stack("trace_Oinv", ()), solve_time=stack("solve_time", ()),
            physics_time=stack("physics_time", ()), filter_time=stack("filter_time", ()),
            controller_time=stack("controller_time", ()),
            status=np.array([r.status for r in records], dtype=str),
            error=np.array([r.error for r in records], dtype=str),
            visible=stack("visible", (n, m), bool), contacts=stack("contacts", (n + m,), bool),
            detected=stack("detected", (n, m), bool), blocked=stack("blocked", (n, m), bool),
            robot_contacts=stack("robot_contacts", (n,), bool),
            failures=np.array([(t, *event) for t, r in enumerate(records)
                               for event in r.failures], dtype=np.int64).reshape(-1, 4),
            motion=np.concatenate([s.motion for s in states]),
            motion_time=np.concatenate([s.motion_time for s in states]),
            interrupted=interrupted)

    scenario = property(lambda self: self.header.scenario)
    controller = property(lambda self: self.header.controller)
    seed = property(lambda self: self.header.seed)
    risk_aware = property(lambda self: self.header.risk_aware)
    team = property(lambda self: self.header.team)
    control_period = property(lambda self: self.header.control_period)
    timestep = property(lambda self: self.header.timestep)

    @property
    def steps(self) -> int:
        """The number of control steps logged."""
        return len(self.planned)

    def arrival_error(self) -> np.ndarray:
        """‖x_i(t+1) − x_i^plan(t)‖ per step and robot (K×N): how far each robot arrived
        from its plan (MODEL.md §14; a point lands on its plan within 1e-7 m)."""
        return np.linalg.norm(self.robots[1:] - self.planned, axis=2)

    def filter_trace(self) -> np.ndarray:
        """Tr(P_j) of the filter's posterior per step and target (K×M)."""
        return np.trace(self.covariance, axis1=2, axis2=3)

    def step_problem(self, t: int) -> StepProblem:
        """The program the controller solved at step t, with the warm start it was given."""
        start = None if np.isnan(self.x_start[t]).any() else self.x_start[t]
        return self.team.problem(self.robots[t], self.gamma[t], self.predicted_mean[t],
                                 self.predicted_cov[t], margin=float(self.delta[t]),
                                 x_start=start)

    def summary(self) -> dict:
        """``summary.json``: the run's figures (:func:`episode_summary`) and what made it."""
        return {**episode_summary(self), "versions": self.header.versions}

    def save(self, folder, before_header=None) -> Path:
        """``meta.json`` (the header), ``episode.npz`` (the arrays) and ``summary.json``;
        ``before_header(folder)``, when given, writes what belongs to the log (its figures)
        before the header, so that a folder that loads as this log holds all of it."""
        from mjtrack.sim.journal import header_document

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        # An earlier log's header and summary go first and the header comes back last, so
        # that a save that fails midway leaves no folder that loads as a log; what a killed
        # save left half-written goes too.
        discard(folder)
        outputs.clear_stale(folder)
        with outputs.replacing(folder / "episode.npz") as temporary:
            np.savez_compressed(temporary, **{name: np.asarray(getattr(self, name))
                                              for name in ARRAYS})
        h = self.header
        meta = {**header_document(h), "interrupted": self.interrupted}
        summary = textio.dumps(self.summary(), indent=1)
        outputs.write_text(folder / "summary.json", summary + "\n")
        if before_header is not None:
            before_header(folder)
        outputs.write_text(folder / "meta.json", textio.dumps(meta, indent=1) + "\n")
        return folder

    @classmethod
    def load(cls, folder) -> "EpisodeLog":
        """Read a log written by :meth:`save`, or the finished steps of a run that died
        (:mod:`mjtrack.sim.journal`); a corrupt, foreign or older one is an InputError that
        says which file and what is wrong."""
        from mjtrack.sim import journal

        folder = Path(folder)
        if not (folder / "meta.json").exists() and (folder / journal.NAME).is_file():
            return journal.recover(folder)
        meta = _read_header(folder / "meta.json")
        arrays = _read_arrays(folder / "episode.npz")
        header = header_from(meta, folder / "meta.json")
        try:
            interrupted = v.boolean(meta["interrupted"], "interrupted")
        except InputError as error:
            raise InputError(str(folder / "meta.json"), f"{error}: the header is corrupt"
                             ) from None
        return checked(cls(header=header, interrupted=interrupted, **arrays),
                       folder / "episode.npz")


def discard(folder: Path) -> None:
    """Make ``folder`` no longer load as the log it held: its header and summary go."""
    for name in ("meta.json", "summary.json"):
        (folder / name).unlink(missing_ok=True)


def header_from(meta: dict, path: Path) -> LogHeader:
    """The :class:`LogHeader` of a header document (``meta.json``'s fields), every field
    checked; an InputError names ``path``."""
    try:
        team = StepProblem.from_dict(meta["team"]).team
    except InputError as error:
        raise InputError(f"{path}: team.{error.field}", error.problem) from None
    except (TypeError, KeyError) as error:
        raise InputError(str(path), f"holds a malformed header ({error})") from None
    try:
        header = LogHeader(
            scenario=str(meta["scenario"]), controller=str(meta["controller"]),
            seed=v.integer(meta["seed"], "seed", minimum=0, maximum=limits.SEED),
            risk_aware=v.boolean(meta["risk_aware"], "risk_aware"), team=team,
            team_document=meta["team"], config=meta["config"], mjcf=str(meta["mjcf"]),
            control_period=_period(meta["control_period"], "control_period"),
            timestep=_period(meta["timestep"], "timestep"),
            obstacles=read_obstacles(v.require_mapping(meta["config"], "config").get(
                "obstacles"), "config.obstacles"),
            versions=_versions(meta.get("versions", {})))
    except InputError as error:
        raise InputError(str(path), f"{error}: the header is corrupt") from None
    except (TypeError, ValueError, KeyError) as error:
        raise InputError(str(path), f"holds a malformed header ({error})") from None
    return header


def checked(log: EpisodeLog, path: Path) -> EpisodeLog:
    """``log``, once its shapes and values are those a run writes (InputError naming
    ``path`` otherwise)."""
    model = _check_mjcf(log.header.mjcf, path)
    _check_shapes(log, path)
    _check_values(log, model, path)
    return log


def _read_header(path: Path) -> dict:
    if not path.is_file():
        raise InputError(str(path.parent), "holds no episode log (meta.json is missing); "
                                           "write one with 'mjtrack run'")
    meta = read_json(path)
    if not isinstance(meta, dict):
        raise InputError(str(path), "is not an mjtrack episode header")
    if "format" not in meta:
        raise InputError(str(path), "has no format version: it was written by an older "
                                    "mjtrack, or is no episode log; run the episode again")
    if meta["format"] != LOG_FORMAT:
        raise InputError(str(path), f"is a log of format {meta['format']!r}; this mjtrack "
                                    f"reads {LOG_FORMAT!r}: run the episode again")
    missing = [key for key in HEADER_KEYS if key not in meta]
    extra = [key for key in meta if key not in HEADER_KEYS + OPTIONAL_HEADER_KEYS]
    if missing or extra:
        raise InputError(str(path), f"is not a whole episode header (missing {missing}, "
                                    f"unknown {extra})")
    return meta


def _period(value, field: str) -> float:
    """A control period or physics timestep: a number of seconds within
    :data:`limits.PERIOD`, as a scenario's."""
    value = v.number(value, field, positive=True)
    limits.within(value, limits.PERIOD, field)
    return value


def _versions(record) -> dict:
    """The header's ``versions``: names to version strings (None for an absent library)."""
    if not isinstance(record, dict) or not all(
            isinstance(name, str) and (value is None or isinstance(value, str))
            for name, value in record.items()):
        raise TypeError("versions must map names to version strings")
    return dict(record)


def _read_arrays(path: Path) -> dict:
    try:
        with np.load(path, allow_pickle=False) as stored:
            missing = [name for name in ARRAYS if name not in stored.files]
            if missing:
                raise InputError(str(path), f"lacks {missing}: not a log of this mjtrack")
            return {name: stored[name] for name in ARRAYS}
    except InputError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        raise InputError(str(path), f"cannot be read as an episode log ({error})") from None


def _check_mjcf(mjcf: str, path: Path) -> mujoco.MjModel:
    """The logged model must compile: a replay runs it, not today's model files."""
    try:
        return mujoco.MjModel.from_xml_string(mjcf)
    except (ValueError, mujoco.FatalError) as error:
        reason = str(error).strip().splitlines()[0] if str(error).strip() else "it is empty"
        raise InputError(str(path), f"its mjcf does not compile ({reason})") from None


def _check_shapes(log: EpisodeLog, path: Path) -> None:
    k, n, m = log.steps, log.team.n_robots, log.team.n_targets
    expected = {"planned": (k, n, 2), "x_start": (k, n, 2), "estimate": (k, m, 2),
                "covariance": (k, m, 2, 2), "predicted_mean": (k, m, 2),
                "predicted_cov": (k, m, 2, 2), "trace_P": (k, m), "robots": (k + 1, n, 2),
                "targets": (k + 1, m, 2), "gamma": (k + 1, n, log.team.sensors.count)}
    expected.update({name: (k,) for name in ("objective", "trace_Oinv", "solve_time",
                                              "physics_time", "filter_time",
                                              "controller_time", "status", "error")})
    expected["delta"] = (k + 1,)
    expected.update({name: (k, n, m) for name in ("visible", "detected", "blocked")})
    expected["contacts"] = (k, n + m)
    expected["robot_contacts"] = (k, n)
    for name, shape in expected.items():
        if getattr(log, name).shape != shape:
            raise InputError(str(path), f"{name} has shape {getattr(log, name).shape}, "
                                        f"expected {shape}: the log is corrupt")
    if log.states.ndim != 2 or len(log.states) != k + 1:
        raise InputError(str(path), f"states has shape {log.states.shape}, expected "
                                    f"({k + 1}, state size): the log is corrupt")
    if log.failures.ndim != 2 or log.failures.shape[1] != 4:
        raise InputError(str(path), f"failures has shape {log.failures.shape}, expected "
                                    "(failures, 4): the log is corrupt")
    if log.motion_time.ndim != 1 or not len(log.motion_time):
        raise InputError(str(path), f"motion_time has shape {log.motion_time.shape}, "
                                    "expected (samples,): the log is corrupt")
    if log.motion.ndim != 2 or len(log.motion) != len(log.motion_time):
        raise InputError(str(path), f"motion has shape {log.motion.shape}, expected "
                                    f"({len(log.motion_time)}, nq): the log is corrupt")


POSITIONS = ("robots", "targets", "planned", "x_start", "estimate", "predicted_mean")
"""The arrays of plane positions (m), held to the arena's reach."""


def _check_reach(log: EpisodeLog, path: Path) -> None:
    """Every position within :data:`limits.MAGNITUDE` of the origin, as a scenario's numbers,
    and the robots within the arena grown by what they can travel, d_m per step (NaN rows of
    x_start, where there was no warm start, are no positions)."""
    for name in POSITIONS:
        values = getattr(log, name)
        values = values[np.isfinite(values)]
        if values.size and np.abs(values).max() > limits.MAGNITUDE:
            raise InputError(str(path), f"{name} holds a position {np.abs(values).max():.3g} m "
                                        f"from the origin, beyond the limit of "
                                        f"{limits.MAGNITUDE:g} (see docs/limits.md): the log is "
                                        "corrupt")
    try:
        arena = v.array(log.header.config.get("arena"), "arena", (2, 2))
    except (InputError, AttributeError):
        return
    reach = (log.steps + 1) * log.team.params.largest_move + 1.0
    for name in ("robots", "planned"):
        points = getattr(log, name).reshape(-1, 2)
        outside = ((points < arena[0] - reach) | (points > arena[1] + reach)).any(axis=1)
        if outside.any():
            raise InputError(str(path), f"{name} holds a position {points[outside][0].tolist()} "
                                        f"beyond the arena {arena.tolist()} grown by {reach:g} "
                                        f"m ({log.steps} steps of d_m): the log is corrupt")


def _positive_definite(matrices: np.ndarray) -> bool:
    """Whether every 2×2 matrix of ``matrices`` (…×2×2) is symmetric positive definite: the
    diagonal positive and the determinant positive."""
    a, b = matrices[..., 0, 0], matrices[..., 0, 1]
    c, d = matrices[..., 1, 0], matrices[..., 1, 1]
    scale = np.maximum(1.0, np.maximum(np.abs(a), np.abs(d)))
    return bool(np.all(np.abs(b - c) <= 1e-9 * scale) and np.all(a > 0) and np.all(d > 0)
                and np.all(a * d - b * c > 0))


TEXT_ARRAYS = ("status", "error")
COUNT_ARRAYS = ("gamma", "failures")
FLAG_ARRAYS = ("visible", "contacts", "detected", "blocked", "robot_contacts")
FINITE_ARRAYS = ("robots", "targets", "states", "motion", "motion_time", "estimate",
                 "covariance", "planned", "predicted_mean", "predicted_cov")
"""What a replay draws or restores; the other series may hold NaN (a failed step's solve
time, no warm start) or infinity (Tr(O⁻¹) of a team that cannot observe)."""


def _check_values(log: EpisodeLog, model: mujoco.MjModel, path: Path) -> None:
    """Kinds, finiteness and ranges of what :meth:`EpisodeLog.save` writes, so that an
    altered log is refused here rather than failing (or drawing NaN) in a replay."""
    for name in ARRAYS:
        kind = getattr(log, name).dtype.kind
        wanted = ("U" if name in TEXT_ARRAYS else "iu" if name in COUNT_ARRAYS
                  else "b" if name in FLAG_ARRAYS else "fiu")
        if kind not in wanted:
            what = {"U": "text", "iu": "integers", "b": "booleans", "fiu": "numbers"}[wanted]
            raise InputError(str(path), f"{name} holds {getattr(log, name).dtype} values, "
                                        f"not {what}: the log is corrupt")
    for name in FINITE_ARRAYS:
        if not np.isfinite(getattr(log, name)).all():
            raise InputError(str(path), f"{name} holds NaN or infinity: the log is corrupt")
    widths = {"states": mujoco.mj_stateSize(model, STATE_SPEC), "motion": model.nq}
    for name, width in widths.items():
        if getattr(log, name).shape[1] != width:
            raise InputError(str(path), f"{name} has {getattr(log, name).shape[1]} columns, "
                                        f"the logged model's state {width}: the log is corrupt")
    if np.any(np.diff(log.motion_time) < 0):
        raise InputError(str(path), "motion_time goes back in time: the log is corrupt")
    if (log.detected & log.blocked).any():
        raise InputError(str(path), "a pair is both detected and blocked: the log is corrupt")
    duration = log.motion_time[-1] - log.motion_time[0]
    if abs(duration - log.steps * log.control_period) > 1e-6 * max(1.0, duration):
        raise InputError(str(path), f"motion_time spans {duration:.6g} s, not the {log.steps} "
                                    f"steps of {log.control_period:g} s the header says: the "
                                    "log is corrupt")
    if not np.isfinite(log.delta).all():
        raise InputError(str(path), "delta holds NaN or infinity: the log is corrupt")
    _check_reach(log, path)
    for name in ("covariance", "predicted_cov"):
        if not _positive_definite(getattr(log, name)):
            raise InputError(str(path), f"{name} holds a matrix that is not symmetric positive "
                                        "definite: the log is corrupt")
    if not np.isin(log.gamma, (0, 1)).all():
        raise InputError(str(path), "gamma holds values other than 0 and 1: the log is corrupt")
    team = log.team
    bounds = np.array([log.steps, team.n_robots, team.sensors.count, team.n_targets])
    if len(log.failures) and not ((log.failures >= 0) & (log.failures < bounds)).all():
        raise InputError(str(path), "failures holds a (step, robot, sensor type, target) "
                                    f"outside the episode's 0..{(bounds - 1).tolist()}: the "
                                    "log is corrupt")
