"""The one interface every controller implements.

A controller is built once for a team size, then asked each step
``plan(problem: StepProblem) -> StepResult``. It sees a StepProblem only, never the
simulator. Subclasses implement :meth:`Controller.solve`; :meth:`Controller.plan` times it,
evaluates the answer exactly and settles the status the same way for every controller.
"""

import abc
import json
import time
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from mjtrack.model.obstacles import Footprints
from mjtrack.model.problem import RESULT_FORMAT, Evaluation, StepProblem, TeamModel
from mjtrack.model.sensors import SensorCatalogue
from mjtrack.textio import jsonable
from mjtrack.validation import real_array

STATUSES = ("controller_error", "solver_error", "infeasible_start", "unobservable",
            "max_iterations", "optimal")
"""The answer statuses of STEP_FORMAT.md, in priority order: the first that applies wins."""

SPACING_TOLERANCE = 1e-9
MOVE_TOLERANCE = 1e-7
"""How far past the move limit an x may lie (relative to max(1, d_m,i)) and still count as on
it."""
DIAGNOSTICS_CHARS = 65536
"""The most characters a controller's diagnostics may take as JSON in an answer."""


@dataclass(frozen=True)
class Solution:
    """What :meth:`Controller.solve` returns: a candidate x and what went wrong, if anything."""

    x: np.ndarray
    iterations: int = 0
    solver_error: bool = False
    max_iterations: bool = False
    diagnostics: dict = field(default_factory=dict)


def answer(controller: str, status: str | None, x: np.ndarray, evaluation: Evaluation,
           **extra) -> dict:
    """STEP_FORMAT.md's answer object: the format, who answered, the status, x and the answer
    fields evaluated exactly at x, then ``extra`` (solve time, iterations, ...) where not None.
    The one place the answer's fields are put together."""
    out = {"format": RESULT_FORMAT, "controller": controller, "status": status,
           "x": np.asarray(x).tolist()}
    out.update(evaluation.to_json())
    out.update({key: value for key, value in extra.items() if value is not None})
    return out


@dataclass(frozen=True)
class StepResult:
    """One answer: x and exactly the answer fields of STEP_FORMAT.md; ``error`` says why the
    status is ``controller_error`` ('' otherwise)."""

    x: np.ndarray
    status: str
    solve_time_s: float
    evaluation: Evaluation
    iterations: int = 0
    diagnostics: dict = field(default_factory=dict)
    error: str = ""

    def to_json(self, controller: str) -> dict:
        return answer(controller, self.status, self.x, self.evaluation,
                      solve_time_s=self.solve_time_s, iterations=self.iterations,
                      diagnostics=self.diagnostics or None,
                      error=self.error or None)


def hard_deficits(problem: StepProblem, x: np.ndarray) -> dict[str, np.ndarray]:
    """How far x falls short of each hard constraint of MODEL.md §8 that x0 itself may break,
    element by element (positive where broken): spacing per pair i < k, d_n − ‖x_i − x_k‖, and
    among obstacles clearance per robot, r_c − min_o sd_o(x_i) (MODEL.md §13; empty without
    obstacles). (The move limit is no such constraint: an x beyond it is no admissible answer
    at all.)"""
    clearance = problem.clearance(x)
    return {"spacing": problem.spacing_deficit(x),
            "clearance": np.zeros(0) if clearance is None else -clearance}


def hard_violations(problem: StepProblem, x: np.ndarray,
                    deficits: dict[str, np.ndarray] | None = None) -> dict[str, float]:
    """The largest of each of :func:`hard_deficits` (0 where every element holds);
    ``deficits`` are those at x when the caller has computed them."""
    if deficits is None:
        deficits = hard_deficits(problem, x)
    return {name: float(max(0.0, deficit.max())) if deficit.size else 0.0
            for name, deficit in deficits.items()}


def worsened(problem: StepProblem, x: np.ndarray, start: dict | None = None,
             at_x: dict | None = None) -> str:
    """'' when x keeps every pair's spacing and every robot's clearance that x0 kept, and
    takes no robot deeper inside r_c of an obstacle than x0 was; else which one and by how
    much. Judged element by element, so that a robot that starts too close to a wall does not
    excuse another's driving into one. (A pair that x0 already brought closer than d_n may
    close further: trading one pair's spacing for another's is how a team leaves a bunched
    start, ``infeasible_start``.) ``start`` and ``at_x`` are :func:`hard_deficits` at x0 and
    at x when the caller has computed them."""
    if start is None:
        start = hard_deficits(problem, problem.robots)
    if at_x is None:
        at_x = hard_deficits(problem, x)
    for name in at_x:
        broke = start[name] > SPACING_TOLERANCE
        if name == "spacing":
            allowed = np.where(broke, np.inf, SPACING_TOLERANCE)
        else:
            allowed = np.where(broke, start[name], 0.0) + SPACING_TOLERANCE
        worse = np.flatnonzero(at_x[name] > allowed)
        if worse.size:
            worst = worse[np.argmax(at_x[name][worse] - allowed[worse])]
            if name == "spacing":
                i, k = (int(index[worst]) for index in problem.pairs)
                which = f"spacing of robots {i} and {k}"
            else:
                which = f"clearance of robot {int(worst)}"
            was = f"x0 broke it by {start[name][worst]:.3g}" if broke[worst] else "x0 kept it"
            return f"x breaks the {which} by {at_x[name][worst]:.3g} where {was}"
    return ""


def settle_status(problem: StepProblem, x: np.ndarray, solution: Solution,
                  at_x: dict[str, float] | None = None, held: str | None = None) -> str:
    """The first status of :data:`STATUSES` after ``controller_error`` that applies to an
    admissible answer, settled from the exact evaluation at x and x0 whatever the solution
    claims: an x that breaks a pair's spacing or a robot's clearance that x0 kept, or takes
    a robot deeper inside r_c (:func:`worsened`), is ``solver_error`` (the solve failed to
    keep what it started with), one that still breaks a constraint x0 broke is
    ``infeasible_start``; neither is ever ``optimal``. ``at_x`` and ``held`` are
    :func:`hard_violations` and :func:`worsened` at x when the caller has computed them."""
    if held is None:
        held = worsened(problem, x)
    if solution.solver_error or held:
        return "solver_error"
    if at_x is None:
        at_x = hard_violations(problem, x)
    if any(violation > SPACING_TOLERANCE for violation in at_x.values()):
        return "infeasible_start"
    if not problem.observable:
        return "unobservable"
    if solution.max_iterations:
        return "max_iterations"
    return "optimal"


def inadmissible(problem: StepProblem, x) -> str:
    """'' when x is an admissible answer (N×p, finite, within the move limit), else why not."""
    return _admissibility(problem, x)[0]


def _admissibility(problem: StepProblem, x) -> tuple[str, float]:
    """:func:`inadmissible`'s reason and, for an x of the right shape, the largest
    move excess max_i ‖x_i − x_i0‖ − d_m,i (NaN otherwise)."""
    array, reason = real_array(x)
    if array is None:
        shown = f" (got {_kind(x)})" if reason.startswith("is not") else ""
        return f"x {reason}{shown}", float("nan")
    x = array
    if x.shape != problem.robots.shape:
        return f"x has shape {x.shape}, expected {problem.robots.shape}", float("nan")
    if not np.isfinite(x).all():
        return "x holds NaN or infinity", float("nan")
    excess = problem.move_excess(x)
    over = excess > MOVE_TOLERANCE * np.maximum(1.0, problem.move_limit)
    largest = float(excess.max())
    if over.any():
        i = int(np.argmax(np.where(over, excess, -np.inf)))
        limit = (f"d_m = {problem.params.d_m:g}" if not isinstance(problem.params.d_m, tuple)
                 else f"robot {i}'s d_m = {problem.move_limit[i]:g}")
        return f"x breaks the move limit {limit} by {excess[i]:.3g}", largest
    return "", largest


def hold_position(problem: StepProblem) -> np.ndarray:
    """x0: always within the move limit; the fallback of last resort."""
    return np.array(problem.robots, dtype=float)


def project_to_move_limit(problem: StepProblem, x: np.ndarray) -> np.ndarray:
    """Each x_i pulled radially onto the disc ‖x_i − x_i0‖ ≤ d_m,i (unchanged inside it)."""
    offset = x - problem.robots
    length = np.sqrt(offset[:, 0] * offset[:, 0] + offset[:, 1] * offset[:, 1])
    limit = problem.move_limit * (1.0 - 1e-12)
    scale = np.where(length > limit, limit / np.maximum(length, 1e-300), 1.0)
    return problem.robots + offset * scale[:, None]


class Controller(abc.ABC):
    """Base class of controllers. ``name`` is the registry name."""

    name: ClassVar[str] = "controller"

    def __init__(self, n_robots: int, n_targets: int):
        self.n_robots = int(n_robots)
        self.n_targets = int(n_targets)

    @abc.abstractmethod
    def solve(self, problem: StepProblem) -> Solution:
        """Solve the program ``problem`` states (risk-aware or the no-risk ablation)."""

    def reset(self) -> None:  # noqa: B027 - an optional hook, empty by design
        """Forget anything carried between steps (warm starts); called at an episode's start."""

    def warm_start(self, problem: StepProblem) -> np.ndarray | None:
        """Where this controller would start on ``problem`` from what it remembers of earlier
        steps (None: nowhere in particular). The simulator writes it into the problem as
        ``x_start`` before :meth:`plan`, so that a dumped step reproduces the run's answer."""
        return problem.x_start

    def plan(self, problem: StepProblem) -> StepResult:
        """Solve ``problem`` and answer for it, trusting nothing the controller returns: a
        solve that raises (SystemExit included), returns something other than an admissible
        x, or changes the problem it was given gets ``controller_error``, x = x0 and the
        message in ``error``; diagnostics that are not JSON data are replaced by a note."""
        if problem.n_robots != self.n_robots or problem.n_targets != self.n_targets:
            raise ValueError(
                f"{self.name} was built for N={self.n_robots}, M={self.n_targets}; the problem "
                f"has N={problem.n_robots}, M={problem.n_targets}")
        snapshot = _snapshot(problem)
        start = time.perf_counter()
        try:
            solution = self.solve(problem)
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # noqa: BLE001 - a plug-in's fault (SystemExit too) is reported
            solution, error = None, f"solve raised {exception_message(exc)}"
        else:
            error = ""
        elapsed = time.perf_counter() - start
        if _snapshot(problem) != snapshot:
            error = "solve changed the problem it was given"
            problem = _restore(problem, snapshot)
        if not error:
            try:
                return self._answer(problem, solution, elapsed)
            except _Refused as exc:
                error = str(exc)
            except KeyboardInterrupt:
                raise
            except BaseException as exc:  # noqa: BLE001 - a malformed Solution is reported
                error = exception_message(exc)
        x0 = hold_position(problem)
        return StepResult(x=x0, status="controller_error", solve_time_s=elapsed,
                          evaluation=problem.evaluate(x0), error=error[:2000])

    def _answer(self, problem: StepProblem, solution, elapsed: float) -> StepResult:
        if not isinstance(solution, Solution):
            raise _Refused(f"solve returned {_kind(solution)}, not a Solution")
        reason, excess = _admissibility(problem, solution.x)
        if reason:
            raise _Refused(reason)
        x = np.array(solution.x, dtype=float)
        iterations = solution.iterations
        if (isinstance(iterations, bool) or not isinstance(iterations, int | np.integer)
                or iterations < 0):
            shown = iterations if isinstance(iterations, int | np.integer) else _kind(iterations)
            raise _Refused(f"iterations must be a whole number >= 0, got {shown}")
        flags = Solution(x, solver_error=bool(solution.solver_error),
                         max_iterations=bool(solution.max_iterations))
        diagnostics = _diagnostics(solution.diagnostics)
        # The move excess and the hard constraints' deficits at x0 and x serve the hold, the
        # status and the answer's max_violation alike: computed once.
        start, deficits = hard_deficits(problem, problem.robots), hard_deficits(problem, x)
        held = worsened(problem, x, start, deficits)
        if held:
            # x0 keeps every constraint x0 kept and breaks none further: the best admissible
            # move left when the solve's own does not
            x, deficits, excess = hold_position(problem), start, 0.0
            diagnostics = {**diagnostics, "held": f"{held}: held at x0"}
        at_x = hard_violations(problem, x, deficits)
        worst = max(0.0, excess, *at_x.values())
        status = "solver_error" if held else settle_status(problem, x, flags, at_x, held)
        return StepResult(x=x, status=status, solve_time_s=elapsed,
                          evaluation=problem.evaluate(x, max_violation=worst),
                          iterations=int(iterations), diagnostics=diagnostics)


def _diagnostics(value) -> dict:
    """A controller's diagnostics as JSON data the answer can carry, or a note saying why not
    (not JSON data, an integer too long to print, more than DIAGNOSTICS_CHARS as JSON)."""
    try:
        diagnostics = jsonable(dict(value))
        size = len(json.dumps(diagnostics, allow_nan=False))
    except (TypeError, ValueError, RecursionError) as exc:
        return {"error": f"diagnostics are not JSON data ({str(exc)[:200]})"}
    if size > DIAGNOSTICS_CHARS:
        return {"error": f"diagnostics take {size} characters as JSON, over the limit of "
                         f"{DIAGNOSTICS_CHARS}"}
    return diagnostics


class _Refused(Exception):
    """A Solution that is not an admissible answer; the message says why."""


def exception_message(exc: BaseException) -> str:
    """``Type: message`` of a plug-in's exception, even one whose message cannot be made."""
    try:
        text = str(exc)
        return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    except Exception:  # noqa: BLE001 - a plug-in's __str__ may fail too
        return f"{type(exc).__name__} (its message could not be made)"


def _kind(value) -> str:
    if value is None:
        return "None"
    if isinstance(value, str):
        return f"the string {value[:40]!r}"
    return f"a {type(value).__name__}"


FOOTPRINT_FIELDS = ("center", "half", "radius", "yaw", "height")


def _arrays(problem: StepProblem) -> tuple:
    team = problem.team
    footprints = tuple(None if team.obstacles is None else getattr(team.obstacles, name)
                       for name in FOOTPRINT_FIELDS)
    return (problem.gamma, problem.robots, problem.target_mean, problem.target_cov,
            problem.x_start, team.gamma_deploy, team.transition, team.risk_c, team.risk_sigma,
            team.process_noise, team.sensors.h, team.sensors.w, team.sensors.lam,
            team.robot_height, *footprints)


def _snapshot(problem: StepProblem) -> tuple:
    """What a solve must leave as it found it: every field of the problem, by value."""
    team = problem.team
    return ([None if a is None else (a.shape, a.dtype.str, a.tobytes()) for a in _arrays(problem)],
            problem.margin, team.params, team.delta, team.risk_aware)


def _restore(problem: StepProblem, snapshot: tuple) -> StepProblem:
    """The problem as it was before a solve changed it."""
    stored, margin, params, delta, risk_aware = snapshot
    (gamma, robots, mean, cov, x_start, deploy, transition, c, sigma, noise, h, w, lam,
     height, *footprints) = (None if a is None
                             else np.frombuffer(a[2], dtype=a[1]).reshape(a[0]).copy()
                             for a in stored)
    obstacles = (None if footprints[0] is None
                 else Footprints(**dict(zip(FOOTPRINT_FIELDS, footprints, strict=True))))
    team = TeamModel(sensors=SensorCatalogue(h=h, w=w, lam=lam), gamma_deploy=deploy,
                     transition=transition, risk_c=c, risk_sigma=sigma, params=params,
                     delta=delta, risk_aware=risk_aware, process_noise=noise,
                     obstacles=obstacles, robot_height=height)
    return team.problem(robots, gamma, mean, cov, margin=margin, x_start=x_start)


class HoldController(Controller):
    """Stays where it is: x = x0. A baseline."""

    name = "hold"

    def solve(self, problem: StepProblem) -> Solution:
        return Solution(x=hold_position(problem))
