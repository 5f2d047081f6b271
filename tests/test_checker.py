"""mjtrack.testing.check_controller: the built-in controllers pass it, faulty plug-ins fail it
with a message that names the problem and what is wrong."""

import dataclasses

import numpy as np
import pytest
from docpages import blocks, page
from mjtrack.controllers import Controller, HoldController, Solution
from mjtrack.controllers.scp import SCPController

from mjtrack.errors import InputError
from mjtrack.generate import random_problem
from mjtrack.model.problem import StepProblem
from mjtrack.testing import (
    CheckReport,
    ControllerCheckError,
    check_controller,
    check_problems,
)

try:
    from mjtrack.controllers.snopt import SnoptController

    SnoptController(1, 1)
    HAVE_SNOPT = True
except ImportError:
    HAVE_SNOPT = False


def test_the_problems_cover_what_the_checker_promises():
    problems = [problem for _, problem in check_problems()]
    sizes = {(p.n_robots, p.n_targets) for p in problems}
    assert len(sizes) >= 4
    assert {p.risk_aware for p in problems} == {True, False}
    assert any(not p.observable for p in problems)
    assert any(p.spacing_violation(p.robots) > 0 for p in problems)
    assert any(p.delta is not None for p in problems)
    assert any(isinstance(p.params.d_m, tuple) and len(set(p.params.d_m)) == p.n_robots
               for p in problems)
    label, problem = check_problems(seed=7)[3]
    assert label.startswith("problem 3 (seed 10, N=3, M=2")
    again = random_problem(np.random.default_rng(10), 3, 2, spread=3.0, unobservable=True)
    assert np.array_equal(problem.gamma, again.gamma)


def test_unobservable_problems_stay_valid_step_files():
    for seed in range(5):
        problem = random_problem(np.random.default_rng(seed), 4, 3, unobservable=True)
        assert not problem.observable
        assert np.all(problem.gamma <= problem.gamma_deploy)
        assert not StepProblem.from_dict(problem.to_dict()).observable


def test_hold_conforms_and_reports_what_it_saw():
    report = check_controller(HoldController, require_descent=True)
    assert isinstance(report, CheckReport)
    assert (report.controller, report.problems, report.answers) == ("hold", 8, 32)
    assert report.statuses == {"optimal": 20, "infeasible_start": 8, "unobservable": 4}
    assert str(report).startswith("hold: 8 problems, 32 answers, all conform")


def test_scp_conforms_bit_for_bit_and_never_does_worse_than_holding():
    report = check_controller(SCPController, require_descent=True)
    assert report.statuses["optimal"] == 20


@pytest.mark.skipif(not HAVE_SNOPT, reason="pydrake's SNOPT is not available")
def test_snopt_conforms():
    check_controller(SnoptController, require_descent=True)


def test_problems_and_options_can_be_given():
    problem = random_problem(np.random.default_rng(3), 2, 1)
    report = check_controller(SCPController, problems=[problem], options={"max_iterations": 5})
    assert (report.problems, report.answers) == (1, 4)


# --- faulty plug-ins -------------------------------------------------------------------


class Holds(Controller):
    name = "holds"

    def solve(self, problem):
        return Solution(x=np.array(problem.robots))


class ReturnsNaN(Holds):
    def solve(self, problem):
        return Solution(x=np.full(problem.robots.shape, np.nan))


class WrongShape(Holds):
    def solve(self, problem):
        return Solution(x=np.array(problem.robots).ravel())


class BeyondMoveLimit(Holds):
    def solve(self, problem):
        return Solution(x=problem.robots + [2.0 * problem.params.d_m, 0.0])


class Jitters(Holds):
    def solve(self, problem):
        step = np.random.default_rng().uniform(-1e-6, 1e-6, problem.robots.shape)
        return Solution(x=problem.robots + step)


class Remembers(Holds):
    """Starts from where it was last asked to plan (forgotten on reset): an answer that
    depends on the problems before it."""

    def reset(self):
        self.last = None

    def solve(self, problem):
        last = getattr(self, "last", None)
        self.last = np.array(problem.robots)
        nudge = 0.0 if last is None else 1e-3 * np.tanh(last - problem.robots)
        return Solution(x=problem.robots + nudge)


class Raises(Holds):
    def solve(self, problem):
        raise RuntimeError("the solver exploded")


class FailsToBuild(Holds):
    def __init__(self, n_robots, n_targets):
        raise ValueError("needs a licence")


class ArrayDiagnostics(Holds):
    def solve(self, problem):
        return Solution(x=np.array(problem.robots), diagnostics={"residual": np.zeros(2)})


class NaNDiagnostics(Holds):
    def solve(self, problem):
        return Solution(x=np.array(problem.robots), diagnostics={"gap": float("nan")})


class ReplacesAttribute(Holds):
    def solve(self, problem):
        x = np.array(problem.robots)
        object.__setattr__(problem, "target_mean", problem.target_mean + 1.0)
        return Solution(x=x)


class WritesThroughFlags(Holds):
    def solve(self, problem):
        cov = problem.target_cov
        cov.setflags(write=True)
        cov[0, 0, 0] += 1.0
        return Solution(x=np.array(problem.robots))


class EditsDict(Holds):
    def solve(self, problem):
        vars(problem)["margin"] = 0.123
        return Solution(x=np.array(problem.robots))


class Claims(Holds):
    """Holds position and overrides plan() to report ``claim`` as its status."""

    claim = "optimal"

    def plan(self, problem):
        return dataclasses.replace(super().plan(problem), status=self.claim)


class ClaimsUnobservable(Claims):
    claim = "unobservable"


class ClaimsConverged(Claims):
    claim = "converged"


class MisreportsObjective(Holds):
    def plan(self, problem):
        result = super().plan(problem)
        better = dataclasses.replace(result.evaluation, objective=0.0)
        return dataclasses.replace(result, evaluation=better)


class StepsAway(Holds):
    """Every robot steps d_m away from the targets' centroid, and says optimal."""

    def solve(self, problem):
        away = problem.robots - problem.target_mean.mean(axis=0)
        away /= np.linalg.norm(away, axis=1, keepdims=True)
        return Solution(x=problem.robots + 0.999 * problem.move_limit[:, None] * away)


class Converges(Holds):
    """Every robot steps d_m towards the first robot: breaks spacing from a feasible start."""

    def solve(self, problem):
        towards = problem.robots[0] - problem.robots
        length = np.maximum(np.linalg.norm(towards, axis=1, keepdims=True), 1e-12)
        return Solution(x=problem.robots + towards / length * np.minimum(
            length, 0.999 * problem.move_limit[:, None]))


class MeetsMidway(Holds):
    """Every robot steps d_m towards the team's centre: from d_n + d_m apart, spacing breaks."""

    def solve(self, problem):
        towards = problem.robots.mean(axis=0) - problem.robots
        length = np.maximum(np.linalg.norm(towards, axis=1, keepdims=True), 1e-12)
        return Solution(x=problem.robots + towards / length * np.minimum(
            length, 0.999 * problem.move_limit[:, None]))


FAULTS = [
    (ReturnsNaN, r"problem 0 \(seed 0, N=1, M=1\): solve\(\) returned an x that is not finite|"
                 r"problem 0 \(seed 0, N=1, M=1\): plan\(\) returned an x that is not finite"),
    (WrongShape, r"problem 0 .*: solve\(\) returned x of shape \(2,\), not \(N, 2\) = \(1, 2\)"),
    (BeyondMoveLimit, r"problem 0 .*returned an x outside the move limit: robot 0 moves 0\.66 "
                      r"> d_m = 0\.33"),
    (Jitters, r"problem 0 .* planned again by the same instance: not the same answer"),
    (Remembers, r"problem 0 .* planned, without reset\(\), after another problem: not the same "
                r"answer"),
    (Raises, r"problem 0 .*: (plan|solve)\(\) raised RuntimeError: the solver exploded"),
    (FailsToBuild, r"problem 0 .*: FailsToBuild\(1, 1\) raised ValueError: needs a licence"),
    (ArrayDiagnostics, r"problem 0 .*is not JSON \(Object of type ndarray is not JSON "
                       r"serializable\).*tolist"),
    (NaNDiagnostics, r"problem 0 .*is not JSON \(Out of range float values"),
    (ReplacesAttribute, r"problem 0 .*changed the problem's 'target_mean'"),
    (WritesThroughFlags, r"problem 0 .*changed the problem's 'target_cov'"),
    (EditsDict, r"problem 0 .*changed the problem's 'margin'"),
    (Claims, r"problem 2 \(seed 2, N=3, M=2, .*close_start=True\): status optimal but x "
             r"breaks spacing: two robots are closer than d_n = 2 by 1"),
    (ClaimsUnobservable, r"problem 0 .*: status unobservable, but the working sensors Γ can "
                         r"observe every target"),
    (ClaimsConverged, r"problem 0 .*: status 'converged' is not one of .*optimal"),
    (MisreportsObjective, r"problem 0 .*: reported objective 0\.0 is not problem\.evaluate"),
]


@pytest.mark.parametrize(("cls", "message"), FAULTS, ids=[cls.__name__ for cls, _ in FAULTS])
def test_a_faulty_plugin_fails_with_a_clear_message(cls, message):
    with pytest.raises(ControllerCheckError, match=message):
        check_controller(cls)


def test_the_error_is_an_assertion_error():
    with pytest.raises(AssertionError):
        check_controller(ReturnsNaN)


def test_descent_is_checked_only_when_asked():
    check_controller(StepsAway)
    with pytest.raises(ControllerCheckError, match=r"problem \d .*: status optimal with "
                                                   r"objective .*worse than holding position"):
        check_controller(StepsAway, require_descent=True)


def test_breaking_spacing_from_a_feasible_start_is_not_optimal():
    """plan() settles it solver_error whatever the Solution claims, and the checker fails the
    claim itself: the generated problems now include two robots one move from d_n (none did,
    so a spacing breaker passed)."""
    problem = random_problem(np.random.default_rng(1), 2, 1)
    robots = np.array([[0.0, 0.0], [1.1 * problem.params.d_n, 0.0]])
    tight = dataclasses.replace(problem, robots=robots)
    assert Converges(2, 1).plan(tight).status == "solver_error"
    with pytest.raises(ControllerCheckError, match=r"problems\[0\]: solve\(\) claims success "
                                                   r"\(no solver_error\) but its x breaks "
                                                   r"the spacing of robots 0 and 1"):
        check_controller(Converges, problems=[tight])
    with pytest.raises(ControllerCheckError, match=r"problem 6 \(seed 6, N=2, M=2, "
                                                   r"near_start=True\): solve\(\) claims success"):
        check_controller(MeetsMidway)


def test_only_controller_classes_are_checked():
    with pytest.raises(ControllerCheckError, match="subclass of mjtrack.controllers.Controller"):
        check_controller(HoldController(2, 1))


def test_the_documented_plugin_passes_the_documented_check(tmp_path, monkeypatch):
    code = blocks(page("controllers"), "python")
    plugin = next(block.code for block in code if "class TowardsTargets" in block.code)
    usage = next(block.code for block in code
                 if "check_controller(TowardsTargets)" in block.code)
    (tmp_path / "my_controllers.py").write_text(plugin)
    monkeypatch.syspath_prepend(str(tmp_path))
    namespace: dict = {}
    exec(compile(usage, "docs/controllers.md", "exec"), namespace)
    tests = [value for name, value in namespace.items() if name.startswith("test_")]
    assert len(tests) == 1
    tests[0]()


class AnswersText(Holds):
    """x0 as decimal strings: numpy turns them into floats, and the checker believed them."""

    def solve(self, problem):
        return Solution(x=problem.robots.astype(str))


def test_an_x_of_text_fails_the_check():
    with pytest.raises(ControllerCheckError, match=r"problem 0 .*returned an x that holds "
                                                   r"text, not numbers"):
        check_controller(AnswersText)


@pytest.mark.parametrize(("keywords", "message"), [
    ({"problems": []}, r"^problems: is empty"),
    ({"problems": [None]}, r"^problems\[0\]: must be a StepProblem, got None"),
    ({"problems": None, "tolerance": float("nan")}, r"^tolerance: must be a finite number"),
    ({"tolerance": -1e-9}, r"^tolerance: must be a finite number >= 0, got -1e-09"),
    ({"atol": float("inf")}, r"^atol: must be a finite number"),
    ({"problems": "problem.json"}, r"^problems: must be a list of StepProblem, got a str")])
def test_arguments_that_would_check_nothing_are_refused_in_one_line(keywords, message):
    with pytest.raises(InputError, match=message):
        check_controller(HoldController, **keywords)
