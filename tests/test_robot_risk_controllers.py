"""Both controllers on the per-robot risk bound of MODEL.md §12: SCP against SNOPT, the OSQP
path against cvxpy, exempt robots, s = 0, and what SNOPT reports."""

from dataclasses import replace

import numpy as np
import pytest
from mjtrack.controllers import subproblem as sp
from mjtrack.controllers.scp import SCPController
from test_robot_risk import two_robots

from mjtrack import controllers
from mjtrack.generate import random_problem
from mjtrack.model.problem import StepProblem

try:
    import pydrake  # noqa: F401

    HAVE_DRAKE = True
except ImportError:
    HAVE_DRAKE = False

needs_drake = pytest.mark.skipif(not HAVE_DRAKE, reason="pydrake not installed")


def bound_problems(seed=11, count=16):
    rng = np.random.default_rng(seed)
    for k in range(count):
        yield random_problem(rng, int(rng.integers(2, 7)), int(rng.integers(1, 4)),
                             paper="exp1" if k % 2 else "exp2",
                             failed_fraction=0.3 if k % 3 == 0 else 0.0,
                             spread=float(rng.uniform(3, 8)),
                             rho3=float(10 ** rng.uniform(-4, -1)), w3=None if k % 4 else 1e4)


def with_params(problem, **changes):
    team = replace(problem.team, params=replace(problem.params, **changes))
    return replace(problem, team=team)


@needs_drake
def test_scp_against_snopt_with_the_bound():
    for problem in bound_problems():
        assert problem.has_robot_risk_constraint
        scp = SCPController(problem.n_robots, problem.n_targets).plan(problem)
        snopt = controllers.create("snopt", problem.n_robots, problem.n_targets).plan(problem)
        reference = snopt.evaluation.objective
        assert scp.evaluation.objective <= reference + 1e-3 * max(1.0, abs(reference))
        assert scp.evaluation.max_violation <= 1e-7 and snopt.evaluation.max_violation <= 1e-7
        assert scp.evaluation.delta3 is not None and snopt.evaluation.delta3 is not None


def test_the_bound_moves_robots_out_of_the_fields():
    for problem in bound_problems(seed=4, count=6):
        off = with_params(problem, rho3=None)
        with_bound = SCPController(problem.n_robots, problem.n_targets).plan(problem)
        without = SCPController(problem.n_robots, problem.n_targets).plan(off)
        slack_with = problem.evaluate(with_bound.x).delta3
        slack_without = problem.evaluate(without.x).delta3
        assert np.sum(slack_with ** 2) <= np.sum(slack_without ** 2) + 1e-9
        assert with_bound.evaluation.objective <= problem.evaluate(without.x).objective + 1e-6


def test_zero_failure_scale_gives_the_answer_without_the_bound():
    for problem in bound_problems(seed=5, count=4):
        safe = with_params(problem, failure_scale=0.0)
        off = with_params(problem, rho3=None)
        assert not safe.robot_risk_bounded.any()
        a = SCPController(safe.n_robots, safe.n_targets).plan(safe)
        b = SCPController(off.n_robots, off.n_targets).plan(off)
        assert np.all(np.isfinite(a.x)) and np.all(a.evaluation.delta3 == 0.0)
        assert a.evaluation.objective == pytest.approx(b.evaluation.objective, rel=1e-6, abs=1e-9)


def test_exempt_robot_is_left_to_the_tracking():
    # robot 0 has lost every sensor: its bound is off, robot 1's stays
    problem = two_robots(rho3=1e-4, gamma=((0, 0, 0), (1, 1, 1)))
    result = SCPController(2, 2).plan(problem)
    assert result.evaluation.delta3[0] == 0.0
    start = problem.evaluate(problem.robots)
    assert result.evaluation.delta3[1] < start.delta3[1]


def test_osqp_and_cvxpy_solve_the_same_subproblem_with_the_bound():
    rng = np.random.default_rng(8)
    for k, problem in enumerate(bound_problems(seed=8, count=6)):
        controller = SCPController(problem.n_robots, problem.n_targets)
        reach = controller._reach(problem)
        pairs = controller._screened_pairs(problem, reach)
        layout = sp.Layout(problem.n_robots, problem.n_targets, problem.has_risk_constraint,
                           pairs, problem.has_robot_risk_constraint)
        assert layout.h == problem.n_robots
        fast = sp.OsqpSubproblem(layout)
        for _ in range(2):  # the second solve runs through OSQP's update()
            x = problem.robots + rng.uniform(-0.1, 0.1, problem.robots.shape)
            data = controller._qp_data(problem, x, problem.linearise(x), pairs,
                                       rng.uniform(0, 1, problem.n_robots), 0.3, 50.0, reach)
            data.hessian = data.hessian + 0.5 * np.eye(2)  # unique solution
            in_place = fast.solve(data)
        reference = sp.CvxpySubproblem(layout).solve(data)
        assert in_place.ok and reference.ok, k
        # w3 = 1e4 makes the QP's costs span eight decades: both solvers stop within ~1e-5
        assert np.allclose(in_place.dx, reference.dx, atol=1e-4)


def test_scp_on_the_cvxpy_reference_agrees_with_osqp():
    for problem in bound_problems(seed=9, count=3):
        fast = SCPController(problem.n_robots, problem.n_targets).plan(problem)
        slow = SCPController(problem.n_robots, problem.n_targets, backend="cvxpy").plan(problem)
        assert slow.evaluation.objective == pytest.approx(fast.evaluation.objective, rel=1e-4)


@needs_drake
def test_snopt_reports_no_iteration_count_and_keeps_its_exit_info():
    problem = next(bound_problems())
    result = controllers.create("snopt", problem.n_robots, problem.n_targets).plan(problem)
    assert result.iterations == 0
    assert result.diagnostics["snopt_info"] == 1
    assert result.diagnostics["evaluations"] > 0


@needs_drake
def test_an_interrupt_during_snopt_is_raised(monkeypatch):
    problem = next(bound_problems())
    original = StepProblem.tracking_error
    calls = [0]

    def interrupted(self, x, *, gradient=False):
        calls[0] += 1
        if calls[0] == 3:
            raise KeyboardInterrupt
        return original(self, x, gradient=gradient)

    monkeypatch.setattr(StepProblem, "tracking_error", interrupted)
    controller = controllers.create("snopt", problem.n_robots, problem.n_targets)
    with pytest.raises(KeyboardInterrupt):
        controller.solve(problem)
