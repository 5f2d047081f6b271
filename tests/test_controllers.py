"""Controllers: one conformance suite for all, known optima, SCP against SNOPT, faults."""

import json
import textwrap

import numpy as np
import pytest
from mjtrack.controllers import subproblem as sp
from mjtrack.controllers.scp import SCPController

from mjtrack import controllers
from mjtrack.cli import main
from mjtrack.errors import InputError
from mjtrack.generate import random_problem
from mjtrack.model.problem import StepProblem

try:
    import pydrake  # noqa: F401

    HAVE_DRAKE = True
except ImportError:
    HAVE_DRAKE = False


def conformance_problems():
    rng = np.random.default_rng(99)
    problems = [random_problem(rng, n, m, paper=paper, risk_aware=ra, failed_fraction=ff,
                               close_start=cs, spread=3.0)
                for n, m, paper, ra, ff, cs in [(2, 2, "exp1", True, 0.0, False),
                                                (4, 2, "exp2", True, 0.3, False),
                                                (3, 1, "exp1", False, 0.0, False),
                                                (3, 2, "exp2", True, 0.0, True),
                                                (5, 3, "exp1", True, 0.6, False)]]
    return problems


@pytest.mark.parametrize("name", controllers.names())
def test_conformance(name):
    if name == "snopt" and not HAVE_DRAKE:
        pytest.skip("pydrake not installed")
    for problem in conformance_problems():
        controller = controllers.create(name, problem.n_robots, problem.n_targets)
        result = controller.plan(problem)
        again = controllers.create(name, problem.n_robots, problem.n_targets).plan(problem)
        assert result.status in controllers.base.STATUSES
        assert result.x.shape == problem.robots.shape and np.all(np.isfinite(result.x))
        assert np.all(problem.move_excess(result.x) <= 1e-9)
        if problem.spacing_violation(problem.robots) == 0:
            assert problem.spacing_violation(result.x) <= 1e-7
        else:
            assert result.status == "infeasible_start" or problem.spacing_violation(
                result.x) == 0
        exact = problem.evaluate(result.x)
        assert result.evaluation.objective == exact.objective
        assert np.array_equal(result.evaluation.trace_P, exact.trace_P)
        if not problem.observable:
            assert result.status in ("unobservable", "infeasible_start", "solver_error")
        assert np.array_equal(result.x, again.x), "same problem, same answer"
        answer = result.to_json(name)
        for key in ("format", "controller", "status", "x", "delta1", "delta2", "objective",
                    "trace_P", "trace_Oinv", "sensing_margin", "max_violation", "solve_time_s"):
            assert key in answer
        json.dumps(answer)


def isotropic_single(distance_to_target, risk_aware=True, w2=100.0):
    """One robot, one target, isotropic Σ and P⁻, sensors h1 and h2 of equal w and λ: f and g
    depend on the robot–target distance alone."""
    return StepProblem.from_dict({
        "format": "mjtrack-step/1",
        "sensors": {"h": [[1, 0], [0, 1]], "w": [1.8, 1.8], "lam": [0.1, 0.1]},
        "gamma": [[1, 1]], "robots": [[distance_to_target, 0.0]],
        "targets": {"mean": [[0.0, 0.0]], "cov": [[[3.0, 0], [0, 3.0]]]},
        "risk": {"c": [3.0], "sigma": [[[2.0, 0], [0, 2.0]]]},
        "params": {"d_m": 0.33, "d_n": 2.0, "rho1": [0.5], "rho2": 0.1, "w1": 1.0, "w2": w2,
                   "horizon": 1},
        "delta": 1.0, "risk_aware": risk_aware,
    })


@pytest.mark.parametrize(("start", "risk_aware", "w2"),
                         [(4.0, True, 100.0), (1.0, True, 100.0), (6.0, True, 5.0),
                          (3.0, False, 100.0), (0.2, False, 100.0), (2.5, True, 20.0)])
def test_scp_matches_a_dense_search_over_the_distance(start, risk_aware, w2):
    problem = isotropic_single(start, risk_aware, w2)
    # the optimum lies on the line through the target: search its allowed distances densely

    def search(low, high):
        distances = np.linspace(max(0.0, start - 0.33, low), min(start + 0.33, high), 4001)
        objectives = np.array([problem.evaluate([[d, 0.0]]).objective for d in distances])
        return distances, objectives, int(np.argmin(objectives))

    distances, objectives, best = search(start - 0.33, start + 0.33)
    step = distances[1] - distances[0]
    distances, objectives, best = search(distances[best] - 2 * step, distances[best] + 2 * step)
    result = SCPController(1, 1).plan(problem)
    distance = float(np.linalg.norm(result.x[0]))
    assert result.status == "optimal"
    assert result.evaluation.objective <= objectives[best] + 1e-4
    assert abs(result.evaluation.objective - objectives[best]) <= 1e-4
    flat = np.ptp(objectives) < 1e-12
    if not flat:
        assert distance == pytest.approx(distances[best], abs=1e-4)


def _layout_and_data(rng, problem):
    controller = SCPController(problem.n_robots, problem.n_targets)
    reach = problem.move_limit
    pairs = controller._screened_pairs(problem, reach)
    x = problem.robots + rng.uniform(-0.1, 0.1, problem.robots.shape)
    lin = problem.linearise(x)
    mu = rng.uniform(0, 1, problem.n_robots)
    data = controller._qp_data(problem, x, lin, pairs, mu, 0.3, 50.0, reach)
    # strongly convex, so that the QP's solution is unique and two solvers must agree on it
    data.hessian = data.hessian + 0.5 * np.eye(2)
    return sp.Layout(problem.n_robots, problem.n_targets, problem.has_risk_constraint,
                     pairs), data


def test_in_place_osqp_matches_a_plain_cvxpy_solve():
    rng = np.random.default_rng(5)
    for k in range(6):
        problem = random_problem(rng, 2 + k, 1 + k % 3, close_start=k % 2 == 0, spread=2.0)
        layout, data = _layout_and_data(rng, problem)
        fast = sp.OsqpSubproblem(layout)
        fast.solve(data)
        _, data2 = _layout_and_data(rng, problem)
        in_place = fast.solve(data2)  # the second solve runs through update()
        reference = sp.CvxpySubproblem(layout).solve(data2)
        assert in_place.ok and reference.ok
        assert np.allclose(in_place.dx, reference.dx, atol=1e-5)


def test_daqp_matches_a_plain_cvxpy_solve():
    rng = np.random.default_rng(6)
    for k in range(6):
        problem = random_problem(rng, 2 + k, 1 + k % 3, close_start=k % 2 == 0, spread=2.0)
        layout, data = _layout_and_data(rng, problem)
        exact = sp.DaqpSubproblem(layout).solve(data)
        reference = sp.CvxpySubproblem(layout).solve(data)
        assert exact.ok and reference.ok and exact.finished
        assert np.allclose(exact.dx, reference.dx, atol=1e-6)
        assert np.allclose(exact.move_duals, reference.move_duals, atol=1e-5)


def test_the_cvxpy_reference_answers_a_problem_alike_alone_and_after_another():
    """cvxpy's warm start reused Clarabel's solver of the previous QP; once a robot lost its
    last sensor (zero rows) the update failed, and every later step of the episode with it."""
    for seed in range(3):
        first = random_problem(np.random.default_rng(seed), 2, 2)
        gamma = np.array(first.gamma)
        gamma[1] = 0
        second = first.team.problem(first.robots, gamma, first.target_mean, first.target_cov)
        alone = SCPController(2, 2, backend="cvxpy").plan(second)
        controller = SCPController(2, 2, backend="cvxpy")
        controller.plan(first)
        after = controller.plan(second)
        assert alone.status == after.status == "optimal", after.error
        assert np.array_equal(alone.x, after.x)


@pytest.mark.skipif(not HAVE_DRAKE, reason="pydrake not installed")
def test_scp_against_snopt_on_generated_files():
    rng = np.random.default_rng(31)
    good, total = 0, 0
    for k in range(24):
        problem = random_problem(rng, int(rng.integers(2, 7)), int(rng.integers(1, 4)),
                                 paper="exp1" if k % 2 else "exp2", risk_aware=k % 5 != 0,
                                 failed_fraction=0.2 if k % 3 == 0 else 0.0, spread=3.0)
        scp = SCPController(problem.n_robots, problem.n_targets).plan(problem)
        snopt = controllers.create("snopt", problem.n_robots, problem.n_targets).plan(problem)
        reference = snopt.evaluation.objective
        total += 1
        good += scp.evaluation.objective <= reference + 1e-3 * max(1.0, abs(reference))
        if snopt.evaluation.max_violation <= 1e-7:
            assert scp.evaluation.max_violation <= 1e-7
    assert good / total >= 0.95


def test_osqp_failure_still_gives_an_admissible_x(monkeypatch):
    def broken(self, data):
        return sp.QPSolution(dx=np.zeros(self.layout.nx), move_duals=np.zeros(self.layout.n),
                             ok=False, status="injected failure", solve_time_s=0.0)

    monkeypatch.setattr(sp.OsqpSubproblem, "solve", broken)
    problem = conformance_problems()[1]
    result = SCPController(problem.n_robots, problem.n_targets, compiled=False).plan(problem)
    assert result.status == "solver_error"
    assert problem.max_violation(result.x) <= 1e-9


def test_infeasible_start_reports_and_reduces_the_violation():
    problem = conformance_problems()[3]
    before = problem.spacing_violation(problem.robots)
    result = SCPController(problem.n_robots, problem.n_targets).plan(problem)
    assert before > 0
    assert result.status in ("infeasible_start", "optimal")
    assert problem.spacing_violation(result.x) < before - 0.3


def test_unknown_controller_lists_the_valid_names():
    with pytest.raises(InputError, match="scp") as caught:
        controllers.get("nope")
    assert "hold" in str(caught.value)


DOCUMENTED_EXAMPLE = '''
import numpy as np
from mjtrack.controllers import Controller, Solution


class TowardsTargets(Controller):
    """Each robot steps d_m towards the nearest target estimate."""

    name = "towards"

    def solve(self, problem):
        x0 = problem.robots
        gaps = problem.target_mean[None] - x0[:, None]
        nearest = gaps[np.arange(len(x0)), np.argmin(np.linalg.norm(gaps, axis=2), axis=1)]
        length = np.maximum(np.linalg.norm(nearest, axis=1, keepdims=True), 1e-12)
        step = nearest / length * np.minimum(length, problem.move_limit[:, None])
        return Solution(x=x0 + step)
'''


def test_documented_plugin_example(tmp_path, monkeypatch, capsys):
    from conftest import DATA
    from docpages import page

    assert textwrap.dedent(DOCUMENTED_EXAMPLE).strip() in page("controllers")
    (tmp_path / "my_controllers.py").write_text(DOCUMENTED_EXAMPLE)
    monkeypatch.syspath_prepend(str(tmp_path))
    path = str(DATA / "paper-exp1-step0.json")
    assert main(["solve-step", path, "--controller", "my_controllers:TowardsTargets"]) == 0
    answer = json.loads(capsys.readouterr().out)
    problem = StepProblem.load(path)
    moved = np.linalg.norm(np.array(answer["x"]) - problem.robots, axis=1)
    assert np.allclose(moved, 0.33)
    assert answer["objective"] == problem.evaluate(np.array(answer["x"])).objective


def test_solve_step_cli_bad_file_does_not_stop_the_rest(tmp_path, capsys):
    from conftest import DATA

    bad = tmp_path / "bad.json"
    bad.write_text("{")
    assert main(["solve-step", str(bad), str(DATA / "paper-exp1-step0.json")]) == 2
    out = capsys.readouterr()
    answer = json.loads(out.out)
    assert answer["controller"] == "scp" and answer["status"] == "optimal"
    assert "bad.json" in out.err


def test_entry_point_plugins_are_registered(monkeypatch):
    from mjtrack.controllers import registry

    monkeypatch.setattr(registry, "_plugins",
                        lambda: {"held": "mjtrack.controllers.base:HoldController"})
    assert "held" in controllers.names()
    assert controllers.get("held") is controllers.HoldController
