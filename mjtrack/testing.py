"""A conformance check for controllers, as Gymnasium's ``check_env`` is for environments.

:func:`check_controller` runs a controller class on generated step problems
(:func:`check_problems`) and raises :class:`ControllerCheckError` at the first answer that
breaks the contract of STEP_FORMAT.md, with a message that names the problem and what to fix::

    from mjtrack.testing import check_controller

    def test_my_controller():
        check_controller(MyController)
"""

import copy
import json
import math
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields, replace

import numpy as np

from mjtrack.controllers import Controller, Solution, StepResult
from mjtrack.controllers.base import MOVE_TOLERANCE, STATUSES, worsened
from mjtrack.errors import InputError
from mjtrack.generate import random_problem
from mjtrack.model.problem import StepProblem
from mjtrack.validation import real_array

# The generated problems: (N, M, keywords of random_problem), each drawn from its own seed.
PROBLEM_SPECS = (
    (1, 1, {}),
    (2, 2, {"risk_aware": False}),
    (3, 2, {"paper": "exp2", "close_start": True}),
    (3, 2, {"unobservable": True}),
    (4, 3, {"delta": 0.5, "failed_fraction": 0.3, "paper": "exp2"}),
    (2, 1, {"paper_sensors": False, "identity_transition": False, "horizon": 2,
            "close_start": True, "risk_aware": False}),
    (2, 2, {"near_start": True}),
    (3, 2, {"own_reach": True, "near_start": True}),
)
SPREAD = 3.0


class ControllerCheckError(AssertionError):
    """A controller broke the contract; the message names the problem and the property."""


@dataclass(frozen=True)
class CheckReport:
    """What :func:`check_controller` saw: how many problems and answers, and their statuses."""

    controller: str
    problems: int
    answers: int
    statuses: dict

    def __str__(self) -> str:
        seen = ", ".join(f"{status} {count}" for status, count in sorted(self.statuses.items()))
        return (f"{self.controller}: {self.problems} problems, {self.answers} answers, "
                f"all conform ({seen})")


def check_problems(seed: int = 0) -> list[tuple[str, StepProblem]]:
    """The checker's problems, each with its label: several team sizes, risk-aware and no-risk,
    an unobservable Γ, robots starting closer than d_n, two robots one move from breaking
    spacing, a fixed Δ, robots with reaches of their own (MODEL.md §14). Problem k is
    ``random_problem(np.random.default_rng(seed + k), N, M, spread=3.0, **keywords)``."""
    out = []
    for k, (n, m, keywords) in enumerate(PROBLEM_SPECS):
        problem = random_problem(np.random.default_rng(seed + k), n, m, spread=SPREAD,
                                 **keywords)
        options = "".join(f", {key}={value!r}" for key, value in keywords.items())
        out.append((f"problem {k} (seed {seed + k}, N={n}, M={m}{options})", problem))
    return out


def check_controller(
    cls: type[Controller],
    *,
    seed: int = 0,
    problems: Iterable[StepProblem] | None = None,
    options: Mapping | None = None,
    tolerance: float = 1e-9,
    atol: float = 0.0,
    require_descent: bool = False,
) -> CheckReport:
    """Assert that ``cls`` answers every problem by the contract of STEP_FORMAT.md.

    Each problem (:func:`check_problems` of ``seed``, or ``problems``) is planned four times:
    twice by one instance ``cls(N, M, **options)`` (``reset()`` before each), once by a fresh
    instance, once by an instance shared across problems. Every answer must be

    - admissible: x of shape N×2, finite, ‖x_i − x_i0‖ ≤ d_m,i (robot i's reach) up to
      ``tolerance`` or the tolerance Controller.plan itself accepts, whichever is larger;
    - the same: all four x equal within ``atol`` (0: bit for bit);
    - honest: a status of ``STATUSES``, never ``controller_error``; ``infeasible_start`` if and
      only if spacing (d_n − ``tolerance``) or an obstacle's clearance (r_c − ``tolerance``,
      MODEL.md §13) fails at both x0 and x; ``unobservable`` if and only if Γ cannot observe
      the targets, unless an earlier status applies; ``optimal`` only at an x that keeps
      spacing and clearance; a Solution that claims success (no ``solver_error``) only with an
      x that keeps spacing and clearance where x0 kept them; the evaluation exactly
      ``problem.evaluate(x)``;
    - serialisable: ``json.dumps(result.to_json(name), allow_nan=False)`` works;
    - harmless: every attribute of the problem has its old value afterwards.

    ``require_descent`` (for controllers that solve the program, as ``scp``) adds: an
    ``optimal`` or ``unobservable`` answer from an x0 that keeps spacing (and clearance) has
    objective at most that of holding position, objective(x0) + ``tolerance``·max(1,
    |objective(x0)|).
    Returns a :class:`CheckReport`; raises :class:`ControllerCheckError` at the first failure,
    and :class:`mjtrack.errors.InputError` (one line naming the argument) for an empty or
    malformed ``problems`` or a ``tolerance`` or ``atol`` that is not a finite number >= 0.
    """
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ControllerCheckError(
            f"check_controller takes a subclass of mjtrack.controllers.Controller (the class, "
            f"not an instance), got {cls!r}")
    for name, value in (("tolerance", tolerance), ("atol", atol)):
        if (isinstance(value, bool) or not isinstance(value, int | float)
                or not math.isfinite(value) or value < 0):
            raise InputError(name, f"must be a finite number >= 0, got {value!r}")
    checker = _Checker(cls, dict(options or {}), tolerance, atol, require_descent)
    labelled = check_problems(seed) if problems is None else _given(problems)
    for label, problem in labelled:
        checker.check(label, problem)
    return CheckReport(controller=cls.name, problems=len(labelled),
                       answers=sum(checker.statuses.values()), statuses=dict(checker.statuses))


def _given(problems) -> list[tuple[str, StepProblem]]:
    """``problems`` labelled, refused unless it is a non-empty collection of StepProblems: an
    empty one would check nothing and report that all conform."""
    if isinstance(problems, StepProblem | str | bytes | Mapping) or not isinstance(
            problems, Iterable):
        raise InputError("problems", f"must be a list of StepProblem, got {_kind(problems)}")
    problems = list(problems)
    if not problems:
        raise InputError("problems", "is empty: give at least one StepProblem, or leave it "
                                     "out to check the generated problems")
    for k, problem in enumerate(problems):
        if not isinstance(problem, StepProblem):
            raise InputError(f"problems[{k}]", f"must be a StepProblem, got {_kind(problem)}")
    return [(f"problems[{k}]", problem) for k, problem in enumerate(problems)]


def _kind(value) -> str:
    return "None" if value is None else f"a {type(value).__name__}"


class _Checker:
    def __init__(self, cls, options, tolerance, atol, require_descent):
        self.cls = cls
        self.options = options
        self.tolerance = tolerance
        self.atol = atol
        self.require_descent = require_descent
        self.shared: dict[tuple[int, int], Controller] = {}
        self.statuses: Counter = Counter()

    def build(self, label: str, problem: StepProblem) -> Controller:
        size = (problem.n_robots, problem.n_targets)
        try:
            return self.cls(*size, **self.options)
        except Exception as error:
            raise ControllerCheckError(
                f"{label}: {self.cls.__name__}{size} raised {_describe(error)}; a controller "
                f"is built as cls(n_robots, n_targets) and must accept any team size") from error

    def check(self, label: str, problem: StepProblem) -> None:
        before = copy.deepcopy(problem)
        hold = before.evaluate(before.robots)
        first = self.build(label, problem)
        size = (problem.n_robots, problem.n_targets)
        if size not in self.shared:
            self.shared[size] = self.build(label, problem)
        runs = [("", first), (" planned again by the same instance", first),
                (" planned by a fresh instance", self.build(label, problem)),
                (" planned, without reset(), after another problem", self.shared[size])]
        answers = []
        for how, controller in runs:
            where = label + how
            shared = controller is self.shared[size]
            if shared:
                # it first answers the same team elsewhere and is not reset before the checked
                # problem: what it remembers must not change the answer
                elsewhere = replace(problem, robots=problem.robots
                                    + 0.5 * problem.move_limit[:, None])
                self.plan(where + " (elsewhere first)", controller, elsewhere,
                          copy.deepcopy(elsewhere))
            result = self.plan(where, controller, problem, before, reset=not shared)
            self.check_answer(where, before, result, hold)
            answers.append(result.x)
        # plan() turns arrays and NaN in diagnostics into JSON for the answer; the plug-in's
        # own diagnostics must be JSON data already
        first.reset()
        try:
            raw = first.solve(copy.deepcopy(before))
        except Exception as error:
            raise ControllerCheckError(
                f"{label}: solve() raised {_describe(error)} on a problem plan() answered; a "
                f"controller must answer every valid problem") from error
        if isinstance(raw, Solution):
            self.serialisable(label, {"diagnostics": raw.diagnostics}, "solve()'s diagnostics")
            self.claims_only_what_holds(label, before, raw)
        for (how, _), x in zip(runs[1:], answers[1:], strict=True):
            if not np.allclose(x, answers[0], rtol=0.0, atol=self.atol):
                gap = float(np.max(np.abs(x - answers[0])))
                raise ControllerCheckError(
                    f"{label}{how}: not the same answer (x differs by up to {gap:.3g} > atol "
                    f"{self.atol:g}); an answer must depend on the problem alone: seed any "
                    f"randomness from the problem, and make reset() forget what is carried "
                    f"between plan() calls")

    def plan(self, where, controller, problem, before, reset: bool = True) -> StepResult:
        if reset:
            controller.reset()
        try:
            result = controller.plan(problem)
        except Exception as error:
            self.diagnose(where, controller, before)
            raise ControllerCheckError(
                f"{where}: plan() raised {_describe(error)}; a controller must answer every "
                f"valid problem (with a non-optimal status if it must)") from error
        self.unchanged(where, problem, before, "plan()")
        if not isinstance(result, StepResult):
            raise ControllerCheckError(
                f"{where}: plan() returned {type(result).__name__}, not a StepResult; "
                f"implement solve() and inherit plan() from Controller")
        if result.status == "controller_error":
            self.diagnose(where, controller, before)
            raise ControllerCheckError(
                f"{where}: plan() answered controller_error ({getattr(result, 'error', '')}); "
                f"the controller raised or gave no admissible x")
        return result

    def diagnose(self, where, controller, before) -> None:
        """Find what is wrong in solve() itself, when plan() hides it behind an error."""
        problem = copy.deepcopy(before)
        try:
            solution = controller.solve(problem)
        except Exception as error:
            raise ControllerCheckError(
                f"{where}: solve() raised {_describe(error)}; a controller must answer every "
                f"valid problem (with a non-optimal status if it must)") from error
        self.unchanged(where, problem, before, "solve()")
        self.admissible(where, before, solution.x, "solve()")
        self.serialisable(where, {"diagnostics": solution.diagnostics}, "solve()")

    def claims_only_what_holds(self, where, before, solution) -> None:
        """A Solution without ``solver_error`` claims to have solved the program: its x must
        keep every pair's spacing and robot's clearance that x0 kept and take no robot deeper
        inside r_c (plan() answers solver_error, held at x0, otherwise)."""
        x, _ = real_array(solution.x)
        if x is None or x.shape != before.robots.shape or bool(solution.solver_error):
            return
        broken = worsened(before, x)
        if broken:
            raise ControllerCheckError(
                f"{where}: solve() claims success (no solver_error) but its {broken}; keep "
                f"‖x_i − x_k‖ ≥ d_n and sd_o(x_i) ≥ r_c (docs/model.md §13) where x0 keeps them, "
                f"take no robot deeper inside r_c, or return Solution(..., "
                f"solver_error=True)")

    def check_answer(self, where, before, result, hold) -> None:
        x = self.admissible(where, before, result.x, "plan()")
        status = result.status
        if status not in STATUSES:
            raise ControllerCheckError(
                f"{where}: status {status!r} is not one of {', '.join(STATUSES)}")
        self.honest(where, before, x, status)
        self.evaluated(where, before, x, result)
        self.serialisable(where, result.to_json(self.cls.name), "the answer")
        if (self.require_descent and status in ("optimal", "unobservable")
                and before.spacing_violation(before.robots) <= self.tolerance
                and before.clearance_violation(before.robots) <= self.tolerance):
            allowed = hold.objective + self.tolerance * max(1.0, abs(hold.objective))
            if not result.evaluation.objective <= allowed:
                raise ControllerCheckError(
                    f"{where}: status {status} with objective {result.evaluation.objective!r}, "
                    f"worse than holding position ({hold.objective!r}); x0 is feasible, so an "
                    f"optimal answer is never worse than x = x0")
        self.statuses[status] += 1

    def admissible(self, where, before, x, who) -> np.ndarray:
        shape = before.robots.shape
        array, reason = real_array(x)
        if array is None:
            raise ControllerCheckError(
                f"{where}: {who} returned an x that {reason} ({type(x).__name__}); return "
                f"Solution(x=...) with x an N×2 array of float positions")
        x = array
        if x.shape != shape:
            raise ControllerCheckError(
                f"{where}: {who} returned x of shape {x.shape}, not (N, 2) = {shape}; "
                f"x holds one row (x, y) per robot")
        if not np.all(np.isfinite(x)):
            raise ControllerCheckError(
                f"{where}: {who} returned an x that is not finite: {x.tolist()}; fall back "
                f"to x0 (problem.robots) with a non-optimal status when the solver fails")
        excess = before.move_excess(x)
        allowed = np.maximum(self.tolerance, MOVE_TOLERANCE * np.maximum(1.0, before.move_limit))
        if np.any(excess > allowed):
            i = int(np.argmax(excess - allowed))
            limit = before.move_limit[i]
            name = "d_m" if not isinstance(before.params.d_m, tuple) else f"d_m,{i}"
            raise ControllerCheckError(
                f"{where}: {who} returned an x outside the move limit: robot {i} moves "
                f"{excess[i] + limit:.6g} > {name} = {limit:g}; keep "
                f"‖x_i − x_i0‖ ≤ d_m,i, robot i's own reach "
                f"(mjtrack.controllers.base.project_to_move_limit)")
        return x

    def honest(self, where, before, x, status) -> None:
        def earlier_than(other: str) -> bool:
            return STATUSES.index(status) < STATUSES.index(other)

        at_start = before.spacing_violation(before.robots)
        at_x = before.spacing_violation(x)
        clear_start = before.clearance_violation(before.robots)
        clear_x = before.clearance_violation(x)
        still_broken = ((at_start > self.tolerance and at_x > self.tolerance)
                        or (clear_start > self.tolerance and clear_x > self.tolerance))
        if status == "optimal" and at_x > self.tolerance:
            raise ControllerCheckError(
                f"{where}: status optimal but x breaks spacing: two robots are closer than "
                f"d_n = {before.params.d_n:g} by {at_x:.3g}; an x that breaks "
                f"‖x_i − x_k‖ ≥ d_n is not optimal")
        if status == "optimal" and clear_x > self.tolerance:
            raise ControllerCheckError(
                f"{where}: status optimal but x breaks clearance: a robot is within "
                f"r_c = {before.params.clearance:g} of an obstacle by {clear_x:.3g}; an x that "
                f"breaks sd_o(x_i) ≥ r_c is not optimal (docs/model.md §13)")
        if (status == "infeasible_start") != still_broken and not (
                still_broken and earlier_than("infeasible_start")):
            raise ControllerCheckError(
                f"{where}: status {status}, with spacing broken by {at_start:.3g} at x0 and by "
                f"{at_x:.3g} at x, clearance by {clear_start:.3g} and {clear_x:.3g}; "
                f"infeasible_start means exactly that spacing or clearance fails at x0 and "
                f"still fails at x")
        unobservable = not before.observable
        if (status == "unobservable") != unobservable and not (
                unobservable and earlier_than("unobservable")):
            raise ControllerCheckError(
                f"{where}: status {status}, but the working sensors Γ "
                f"{'cannot' if unobservable else 'can'} observe every target; unobservable is "
                f"the status of exactly the problems with problem.observable False, unless a "
                f"status before it applies (in priority order: {', '.join(STATUSES)})")

    def evaluated(self, where, before, x, result) -> None:
        exact = before.evaluate(x)
        for item in fields(exact):
            reported = getattr(result.evaluation, item.name)
            if not _same_number(reported, getattr(exact, item.name)):
                raise ControllerCheckError(
                    f"{where}: reported {item.name} {reported!r} is not problem.evaluate(x)'s "
                    f"{getattr(exact, item.name)!r}; every answer field is evaluated exactly "
                    f"at x (inherit plan() from Controller)")

    def serialisable(self, where, document, what) -> None:
        try:
            json.dumps(document, allow_nan=False)
        except (TypeError, ValueError) as error:
            raise ControllerCheckError(
                f"{where}: {what} is not JSON ({error}); every number must be finite, and "
                f"diagnostics hold only str, int, float, bool, None, and lists and dicts of "
                f"them (use .tolist() on arrays)"
            ) from error

    def unchanged(self, where, problem, before, who) -> None:
        now = vars(problem)
        for name, old in vars(before).items():
            # A property cached on one copy but not yet on the other is no change.
            if name in now and not _same(old, now[name]):
                raise ControllerCheckError(
                    f"{where}: {who} changed the problem's {name!r}; a controller must never "
                    f"modify the StepProblem it is given (copy what it needs to change)")


def _same(a, b) -> bool:
    """Whether two attribute values are equal in value, arrays and frozen records included."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype == b.dtype
                and np.array_equal(a, b, equal_nan=True))
    if isinstance(a, tuple | list):
        return (type(a) is type(b) and len(a) == len(b)
                and all(_same(p, q) for p, q in zip(a, b, strict=True)))
    if isinstance(a, dict):
        return (type(a) is type(b) and a.keys() == b.keys()
                and all(_same(a[key], b[key]) for key in a))
    if hasattr(a, "__dataclass_fields__"):
        return type(a) is type(b) and all(_same(getattr(a, f.name), getattr(b, f.name))
                                          for f in fields(a))
    return type(a) is type(b) and (a == b or (a != a and b != b))


def _same_number(a, b) -> bool:
    """Whether two answer fields (numbers, arrays of them, or None) hold the same values."""
    if a is None or b is None:
        return a is None and b is None
    return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                          equal_nan=True)


def _describe(error: BaseException) -> str:
    return f"{type(error).__name__}: {error}"
