"""The one interface every controller implements.

A controller is built once for a team size, then asked each step
``plan(problem: StepProblem) -> StepResult``. It sees a StepProblem only, never the
simulator. Subclasses implement :meth:`Controller.solve`; :meth:`Controller.plan` times it,
evaluates the answer exactly and settles the status the same way for every controller.
"""

import abc
import time
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from mjtrack.model.problem import RESULT_FORMAT, Evaluation, StepProblem

STATUSES = ("solver_error", "infeasible_start", "unobservable", "max_iterations", "optimal")
"""The answer statuses of STEP_FORMAT.md, in priority order: the first that applies wins."""

SPACING_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Solution:
    """What :meth:`Controller.solve` returns: a candidate x and what went wrong, if anything."""

    x: np.ndarray
    iterations: int = 0
    solver_error: bool = False
    max_iterations: bool = False
    diagnostics: dict = field(default_factory=dict)


@dataclass(frozen=True)
class StepResult:
    """One answer: x and exactly the answer fields of STEP_FORMAT.md."""

    x: np.ndarray
    status: str
    solve_time_s: float
    evaluation: Evaluation
    iterations: int = 0
    setup_time_s: float | None = None
    diagnostics: dict = field(default_factory=dict)

    def to_json(self, controller: str) -> dict:
        out = {"format": RESULT_FORMAT, "controller": controller, "status": self.status,
               "x": self.x.tolist()}
        out.update(self.evaluation.to_json())
        out["solve_time_s"] = self.solve_time_s
        out["iterations"] = self.iterations
        if self.setup_time_s is not None:
            out["setup_time_s"] = self.setup_time_s
        if self.diagnostics:
            out["diagnostics"] = self.diagnostics
        return out


def settle_status(problem: StepProblem, x: np.ndarray, solution: Solution) -> str:
    """The first status of :data:`STATUSES` that applies to this answer."""
    if solution.solver_error:
        return "solver_error"
    if (problem.spacing_violation(problem.robots) > SPACING_TOLERANCE
            and problem.spacing_violation(x) > SPACING_TOLERANCE):
        return "infeasible_start"
    if not problem.observable:
        return "unobservable"
    if solution.max_iterations:
        return "max_iterations"
    return "optimal"


def hold_position(problem: StepProblem) -> np.ndarray:
    """x0: always within the move limit; the fallback of last resort."""
    return np.array(problem.robots, dtype=float)


def project_to_move_limit(problem: StepProblem, x: np.ndarray) -> np.ndarray:
    """Each x_i pulled radially onto the disc ‖x_i − x_i0‖ ≤ d_m (unchanged inside it)."""
    offset = x - problem.robots
    length = np.linalg.norm(offset, axis=1)
    limit = problem.params.d_m * (1.0 - 1e-12)
    scale = np.where(length > limit, limit / np.maximum(length, 1e-300), 1.0)
    return problem.robots + offset * scale[:, None]


class Controller(abc.ABC):
    """Base class of controllers. ``name`` is the registry name."""

    name: ClassVar[str] = "controller"

    def __init__(self, n_robots: int, n_targets: int):
        self.n_robots = int(n_robots)
        self.n_targets = int(n_targets)
        self.setup_time_s: float | None = None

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
        if problem.n_robots != self.n_robots or problem.n_targets != self.n_targets:
            raise ValueError(
                f"{self.name} was built for N={self.n_robots}, M={self.n_targets}; the problem "
                f"has N={problem.n_robots}, M={problem.n_targets}")
        start = time.perf_counter()
        solution = self.solve(problem)
        elapsed = time.perf_counter() - start
        x = np.array(solution.x, dtype=float)
        return StepResult(x=x, status=settle_status(problem, x, solution), solve_time_s=elapsed,
                          evaluation=problem.evaluate(x), iterations=solution.iterations,
                          setup_time_s=self.setup_time_s, diagnostics=solution.diagnostics)


class HoldController(Controller):
    """Stays where it is: x = x0. A baseline, and what the simulator falls back to."""

    name = "hold"

    def solve(self, problem: StepProblem) -> Solution:
        return Solution(x=hold_position(problem))
