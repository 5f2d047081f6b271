"""Obstacles in the per-step program (MODEL.md §13): f_j with v, h_i with v⁻, the SOG blind,
the clearance rows and their rules, the answer's fields, the step file, and SNOPT keeping
clearance; analytic gradients against central differences."""

import copy
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import set_path
from hypothesis import given, settings
from mjtrack.controllers.base import STATUSES
from test_gradients import central_difference, relative_error
from test_properties import SETTINGS, contract, examples, mutated, on_step_file

from mjtrack.cli import main
from mjtrack.errors import InputError
from mjtrack.generate import random_problem
from mjtrack.model.obstacles import Footprints, signed_distance
from mjtrack.model.problem import StepProblem
from mjtrack.model.risk import risk_field
from mjtrack.model.visibility import sight_clearance
from mjtrack.testing import check_controller

try:
    from mjtrack.controllers.snopt import SnoptController, _pydrake

    _pydrake()
except ImportError:  # pragma: no cover - the snopt extra is not installed
    SnoptController = None
needs_snopt = pytest.mark.skipif(SnoptController is None, reason="needs mjtrack[snopt]")


def sigmoid(z):
    return 1.0 / (1.0 + np.exp(-z))


def obstacle_problems(count=24):
    rng = np.random.default_rng(1813)
    for case in range(count):
        n = int(rng.integers(1, 5))
        yield random_problem(rng, n, int(rng.integers(1, 4)), obstacles=int(rng.integers(1, 7)),
                             rho3=0.002 if case % 2 else None, spread=4.0,
                             paper="exp2" if case % 3 == 0 else "exp1",
                             robot_height=rng.choice([0.0, 1.0], n) if case % 4 == 0 else None)


def shadowed_problem(rho3=0.002):
    """Robot 0 deep in a disc's shadow from target 0, robot 1 beside a wall's edge."""
    data = json.loads((Path(__file__).parent / "data" / "paper-exp1-step0.json").read_text())
    data["robots"] = [[-3.0, -4.0], [3.0, -4.0]]
    data["targets"]["mean"] = [[0.0, 0.0], [4.0, 0.5]]
    data["obstacles"] = [{"kind": "disc", "center": [-1.45, -2.05], "radius": 0.8},
                         {"kind": "rect", "center": [3.5, -2.0], "half": [1.0, 0.2],
                          "yaw": 0.1}]
    data["params"]["rho3"] = rho3
    return StepProblem.from_dict(data)


# --- values -------------------------------------------------------------------------------

@pytest.mark.parametrize("problem", list(obstacle_problems(8)))
def test_tracking_error_weights_each_pair_by_its_visibility(problem):
    x = problem.robots + np.random.default_rng(0).normal(scale=0.2, size=problem.robots.shape)
    d = sight_clearance(x, problem.target_mean, problem.obstacles)
    kappa, m = problem.params.visibility_kappa, problem.params.visibility_margin
    counts = problem.team.obstacle_counts[:, None, :]
    v = np.prod(np.where(counts, sigmoid(kappa * (d - m)), 1.0), axis=-1)
    assert np.allclose(problem.visibility(x), v, rtol=1e-12, atol=1e-300)
    sensors = problem.sensors
    for j in range(problem.n_targets):
        information = np.linalg.inv(problem.target_cov[j])
        for i in range(problem.n_robots):
            # the 3-D slant range for a robot above the targets (MODEL.md §14)
            r = np.hypot(np.linalg.norm(x[i] - problem.target_mean[j]), problem.robot_height[i])
            for kind in np.flatnonzero(problem.gamma[i]):
                h = sensors.h[kind][:, None]
                information += (v[i, j] * sensors.w[kind] * np.exp(-sensors.lam[kind] * r)
                                * (h @ h.T))
        assert problem.tracking_error(x)[j] == pytest.approx(np.trace(np.linalg.inv(information)),
                                                             rel=1e-12)


@pytest.mark.parametrize("problem", list(obstacle_problems(8)))
def test_robot_risk_weights_each_field_by_the_visibility_with_margin_minus_m(problem):
    x = problem.robots + np.random.default_rng(1).normal(scale=0.2, size=problem.robots.shape)
    d = sight_clearance(x, problem.target_mean, problem.obstacles)
    kappa, m = problem.params.visibility_kappa, problem.params.visibility_margin
    counts = problem.team.obstacle_counts[:, None, :]
    v_minus = np.prod(np.where(counts, sigmoid(kappa * (d + m)), 1.0), axis=-1)
    phi = risk_field(x, problem.target_mean, problem.risk_c, problem.risk_sigma)
    expected = problem.params.failure_scale * (v_minus * phi).sum(axis=1)
    assert np.allclose(problem.evaluate(x).robot_risk, expected, rtol=1e-11)
    assert np.allclose(np.exp(problem.log_robot_risk(x)), expected, rtol=1e-11)


def test_the_sog_is_obstacle_blind():
    problem = shadowed_problem()
    blind = replace(problem, team=replace(problem.team, obstacles=None))
    x = problem.robots + 0.1
    assert problem.sog_trace_inverse(x, gradient=True)[0] == blind.sog_trace_inverse(x)
    assert np.array_equal(problem.sog_trace_inverse(x, gradient=True)[1],
                          blind.sog_trace_inverse(x, gradient=True)[1])
    assert problem.linearise(x).g == blind.linearise(x).g
    assert not np.allclose(problem.tracking_error(x), blind.tracking_error(x))


def test_a_robot_in_a_shadow_gets_almost_no_information_and_no_exposure():
    problem = shadowed_problem()
    v = problem.visibility(problem.robots)
    assert v[0, 0] < 1e-3 < 0.01 < v[0, 1]
    blind = replace(problem, team=replace(problem.team, obstacles=None))
    assert problem.evaluate(problem.robots).robot_risk[0] < blind.evaluate(
        problem.robots).robot_risk[0]


# --- gradients ----------------------------------------------------------------------------

def gradient_cases():
    yield "shadowed", shadowed_problem(), np.array([[-3.0, -4.0], [3.0, -4.0]])
    yield "shadow edge", shadowed_problem(), np.array([[-2.2, -4.0], [2.4, -4.2]])
    for k, problem in enumerate(obstacle_problems(16)):
        yield f"random {k}", problem, problem.robots + np.random.default_rng(k).normal(
            scale=0.3, size=problem.robots.shape)


@pytest.mark.parametrize(("label", "problem", "x"), list(gradient_cases()),
                         ids=[c[0] for c in gradient_cases()])
def test_tracking_error_gradient_with_visibility(label, problem, x):
    _, grad = problem.tracking_error(x, gradient=True)
    numeric = central_difference(lambda y: problem.tracking_error(y), x, 1e-7)
    assert relative_error(grad, numeric.transpose(2, 0, 1)) <= 1e-5
    lin = problem.linearise(x)
    assert np.array_equal(lin.grad_f, grad) and np.array_equal(lin.f, problem.tracking_error(x))


@pytest.mark.parametrize(("label", "problem", "x"), list(gradient_cases()),
                         ids=[c[0] for c in gradient_cases()])
def test_log_robot_risk_gradient_with_visibility(label, problem, x):
    log_h, grad = problem.log_robot_risk(x, gradient=True)
    numeric = central_difference(lambda y: problem.log_robot_risk(y), x, 1e-7)
    n = len(x)
    blocks = numeric[np.arange(n), :, np.arange(n)]
    assert relative_error(grad, blocks) <= 1e-5
    if problem.has_robot_risk_constraint:
        lin = problem.linearise(x)
        assert np.array_equal(lin.log_h, log_h) and np.array_equal(lin.grad_log_h, grad)


def test_linearise_carries_d_log_v_and_their_gradients():
    problem = shadowed_problem()
    x = np.array([[-2.2, -4.0], [2.4, -4.2]])
    lin = problem.linearise(x)
    d, grad_d = sight_clearance(x, problem.target_mean, problem.obstacles, gradient=True)
    assert np.array_equal(lin.sight_clearance, d) and np.array_equal(lin.grad_sight_clearance,
                                                                      grad_d)
    assert np.allclose(np.exp(lin.log_visibility), problem.visibility(x), rtol=1e-14)
    numeric = central_difference(lambda y: np.log(problem.visibility(y)), x, 1e-7)
    blocks = numeric[np.arange(2), :, np.arange(2)].transpose(0, 2, 1)
    assert relative_error(lin.grad_log_visibility, blocks) <= 1e-5


# --- clearance rows -----------------------------------------------------------------------

def rows_problem():
    """Robot 0: obstacle 0 far (no row), obstacle 1 within reach of r_c (row at r_c), robot 1:
    obstacle 2 out of reach (least violation), obstacle 3 lower than robot 1 (no row)."""
    data = json.loads((Path(__file__).parent / "data" / "paper-exp1-step0.json").read_text())
    data["robots"] = [[-3.0, -4.0], [3.0, -4.0]]
    data["obstacles"] = [
        {"kind": "disc", "center": [-3.0, 0.0], "radius": 1.0},                # sd 3.0
        {"kind": "rect", "center": [-3.0, -5.0], "half": [2.0, 0.5], "yaw": 0.0},  # sd 0.5
        {"kind": "disc", "center": [3.55, -4.0], "radius": 0.5},               # sd 0.05
        {"kind": "disc", "center": [3.0, -5.0], "radius": 0.2, "height": 0.5}]  # sd 0.8
    data["robot_height"] = [0.0, 1.0]
    return StepProblem.from_dict(data)


def test_clearance_rows_drop_far_pairs_relax_unreachable_ones_and_skip_low_obstacles():
    problem = rows_problem()
    rows = problem.clearance_rows
    assert list(zip(rows.robot.tolist(), rows.obstacle.tolist(), strict=True)) == [(0, 1), (1, 2)]
    assert rows.bound[0] == 0.4
    assert rows.bound[1] == pytest.approx(0.05 + 0.33 - 1e-6, abs=1e-14)
    assert not problem.team.obstacle_counts[1, 3] and problem.team.obstacle_counts[0, 3]


def test_clearance_values_and_gradients_against_finite_differences():
    problem = rows_problem()
    x = problem.robots + np.array([[0.1, 0.05], [-0.2, 0.1]])
    value, grad = problem.clearance_constraints(x, gradient=True)
    rows = problem.clearance_rows
    assert np.allclose(value, signed_distance(x, problem.obstacles)[rows.robot, rows.obstacle])
    numeric = central_difference(lambda y: problem.clearance_constraints(y), x, 1e-7)
    assert np.allclose(grad, numeric[rows.robot, :, np.arange(rows.count)], atol=1e-7)
    lin = problem.linearise(x)
    assert np.array_equal(lin.clearance, value) and np.array_equal(lin.grad_clearance, grad)


def test_the_answer_reports_clearance_against_r_c_and_counts_it_in_max_violation():
    problem = rows_problem()
    x = problem.robots.copy()
    evaluation = problem.evaluate(x)
    sd = signed_distance(x, problem.obstacles)
    assert evaluation.clearance[0] == pytest.approx(sd[0].min() - 0.4)
    assert evaluation.clearance[1] == pytest.approx(sd[1, :3].min() - 0.4)  # not obstacle 3
    assert evaluation.max_violation == pytest.approx(0.4 - 0.05)
    answer = evaluation.to_json()
    assert answer["visibility"] == problem.visibility(x).tolist()
    assert np.isfinite(answer["clearance"]).all()


def test_a_robot_that_must_clear_no_obstacle_has_null_clearance():
    problem = rows_problem()
    low = replace(problem.obstacles, height=np.array([2.0, 2.0, 2.0, 0.5]))
    team = replace(problem.team, obstacles=low, robot_height=np.array([0.0, 9.0]))
    high = team.problem(problem.robots, problem.gamma, problem.target_mean, problem.target_cov)
    answer = high.evaluate(high.robots).to_json()
    assert answer["clearance"][1] is None and answer["clearance"][0] is not None
    assert json.dumps(answer, allow_nan=False)
    assert high.max_violation(high.robots) == 0.0


# --- the step file ------------------------------------------------------------------------

def test_a_step_file_with_obstacles_round_trips(tmp_path):
    problem = rows_problem()
    problem.save(tmp_path / "step.json")
    again = StepProblem.load(tmp_path / "step.json")
    assert again.to_dict() == problem.to_dict()
    document = problem.to_dict()
    assert document["params"]["clearance"] == 0.4
    assert document["params"]["visibility"] == {"kappa": 10.0, "margin": 0.3}
    assert document["obstacles"][3] == {"kind": "disc", "center": [3.0, -5.0], "radius": 0.2,
                                        "height": 0.5}
    assert "height" not in document["obstacles"][1] and document["obstacles"][1]["yaw"] == 0.0
    x = problem.robots + 0.1
    assert again.evaluate(x).to_json() == problem.evaluate(x).to_json()


def test_an_empty_obstacle_list_is_no_obstacles(exp1_step_dict):
    plain = StepProblem.from_dict(exp1_step_dict)
    empty = StepProblem.from_dict({**exp1_step_dict, "obstacles": []})
    assert empty.obstacles is None
    assert empty.evaluate(empty.robots).to_json() == plain.evaluate(plain.robots).to_json()
    assert empty.to_dict() == plain.to_dict()


def with_obstacles(data):
    return {**data, "obstacles": [{"kind": "disc", "center": [0.0, -2.0], "radius": 0.5},
                                  {"kind": "rect", "center": [2.0, -2.0], "half": [1.0, 0.3],
                                   "yaw": 0.2, "height": 1.5}]}


BAD = [
    ("obstacles not a list", set_path(["obstacles"], {"kind": "disc"}), "obstacles"),
    ("unknown kind", set_path(["obstacles", 0, "kind"], "box"), "obstacles[0].kind"),
    ("no kind", lambda d: d["obstacles"][0].pop("kind") and d, "obstacles[0].kind"),
    ("unknown key", set_path(["obstacles", 0, "yaw"], 0.3), "obstacles[0].yaw"),
    ("misspelt key", set_path(["obstacles", 1, "halfs"], [1, 1]), "obstacles[1].halfs"),
    ("radius missing", lambda d: d["obstacles"][0].pop("radius") and d, "obstacles[0].radius"),
    ("radius zero", set_path(["obstacles", 0, "radius"], 0.0), "obstacles[0].radius"),
    ("radius a boolean", set_path(["obstacles", 0, "radius"], True), "obstacles[0].radius"),
    ("half negative", set_path(["obstacles", 1, "half"], [1.0, -0.3]), "obstacles[1].half[1]"),
    ("half wrong shape", set_path(["obstacles", 1, "half"], [1.0]), "obstacles[1].half"),
    ("centre NaN", set_path(["obstacles", 1, "center"], [float("nan"), 0]),
     "obstacles[1].center"),
    ("yaw infinite", set_path(["obstacles", 1, "yaw"], float("inf")), "obstacles[1].yaw"),
    ("height zero", set_path(["obstacles", 1, "height"], 0), "obstacles[1].height"),
    ("entry not a mapping", set_path(["obstacles", 0], [0, 0, 1]), "obstacles[0]"),
    ("robot_height wrong length", set_path(["robot_height"], [0.0]), "robot_height"),
    ("robot_height negative", set_path(["robot_height"], [0.0, -1.0]), "robot_height"),
    ("clearance negative", set_path(["params", "clearance"], -0.1), "params.clearance"),
    ("visibility not a mapping", set_path(["params", "visibility"], 10), "params.visibility"),
    ("kappa zero", set_path(["params", "visibility"], {"kappa": 0}), "params.visibility.kappa"),
    ("margin negative", set_path(["params", "visibility"], {"margin": -0.3}),
     "params.visibility.margin"),
    ("visibility unknown key", set_path(["params", "visibility"], {"k": 1}),
     "params.visibility.k"),
]


@pytest.mark.parametrize(("case", "mutate", "field"), BAD, ids=[b[0] for b in BAD])
def test_bad_obstacle_input_names_the_field(case, mutate, field, exp1_step_dict):
    data = mutate(copy.deepcopy(with_obstacles(exp1_step_dict)))
    with pytest.raises(InputError) as caught:
        StepProblem.from_dict(data)
    assert caught.value.field == field, str(caught.value)


def test_more_than_a_thousand_obstacles_are_refused_before_validation(tmp_path, exp1_step_dict,
                                                                      capsys):
    data = {**exp1_step_dict, "obstacles": [{"kind": "disc", "center": [9, 9], "radius": 1}]
            * 1001}
    (tmp_path / "step.json").write_text(json.dumps(data))
    assert main(["step-eval", str(tmp_path / "step.json")]) == 2
    error = capsys.readouterr().err
    assert "obstacles: 1001 entries exceeds the limit of 1000" in error


STEP_WITH_OBSTACLES = with_obstacles(
    json.loads((Path(__file__).parent / "data" / "paper-exp1-step0.json").read_text()))


@settings(max_examples=examples(200), **SETTINGS)
@given(data=mutated(STEP_WITH_OBSTACLES))
def test_step_files_with_obstacles_evaluated_by_the_cli(data, capsys):
    code = on_step_file("step-eval", data)
    captured = capsys.readouterr()
    answers = contract(code, captured, answers_on_success=True)
    assert code in (0, 2)
    assert len(answers) == (1 if code == 0 else 0)


@settings(max_examples=examples(60), **SETTINGS)
@given(data=mutated(STEP_WITH_OBSTACLES))
def test_step_files_with_obstacles_solved_by_the_cli(data, capsys):
    code = on_step_file("solve-step", data)
    captured = capsys.readouterr()
    answers = contract(code, captured, answers_on_success=True)
    if code != 2:
        (answer,) = answers
        assert answer["status"] in STATUSES and answer["status"] != "controller_error"


# --- controllers --------------------------------------------------------------------------

@needs_snopt
@pytest.mark.parametrize("problem", list(obstacle_problems(10)))
def test_snopt_keeps_every_clearance_row(problem):
    result = SnoptController(problem.n_robots, problem.n_targets).plan(problem)
    rows = problem.clearance_rows
    value = problem.clearance_constraints(result.x)
    assert np.all(value >= rows.bound - 1e-8)
    assert result.evaluation.max_violation <= 1e-8
    hold = problem.evaluate(problem.robots)
    assert result.evaluation.objective <= hold.objective + 1e-8 * max(1.0, hold.objective)


def wall_problem():
    """A wall between a robot and the spot it wants: the straight move would cross it."""
    data = copy.deepcopy(STEP_WITH_OBSTACLES)
    data["robots"] = [[0.0, -3.0], [6.0, -4.0]]
    data["targets"]["mean"] = [[0.0, -2.0], [6.0, 1.0]]
    data["obstacles"] = [{"kind": "rect", "center": [0.0, -2.5], "half": [2.0, 0.05],
                          "yaw": 0.0}]
    data["risk_aware"] = False
    return StepProblem.from_dict(data)


def retreat_problem():
    """Robot 0 1 m inside its own risk bound flees straight back, where a disc stands
    (behind it, off its sight lines)."""
    data = copy.deepcopy(STEP_WITH_OBSTACLES)
    data["robots"] = [[0.0, -2.0], [8.0, -4.0]]
    data["targets"]["mean"] = [[0.0, 0.0], [6.0, 1.0]]
    data["obstacles"] = [{"kind": "disc", "center": [0.0, -2.85], "radius": 0.3}]
    data["params"]["rho3"] = 0.002
    return StepProblem.from_dict(data)


def test_an_answer_that_breaks_clearance_x0_kept_is_a_solver_error():
    """A controller that backs into the disc (straight back, its move limit's length) gets
    solver_error from plan(), never optimal, and the robots hold at x0."""
    from mjtrack.controllers.base import Controller, Solution

    class Backs(Controller):
        def solve(self, problem):
            x = problem.robots.copy()
            x[0, 1] -= problem.params.d_m * 0.999
            return Solution(x=x)

    problem = retreat_problem()
    assert problem.clearance_violation(problem.robots) == 0.0
    result = Backs(2, 2).plan(problem)
    assert result.status == "solver_error"
    assert result.diagnostics["held"].startswith("x breaks the clearance of robot 0 by ")
    assert np.array_equal(result.x, problem.robots)
    assert result.evaluation.clearance.min() >= 0 and result.evaluation.max_violation == 0


def test_one_robot_starting_inside_clearance_does_not_excuse_another_driving_in():
    """Robot 1 starts inside r_c of a second disc and may stay there; robot 0, clear at x0,
    backs into the first disc: that is solver_error (judged robot by robot, not by the
    team's worst), held at x0. Holding still, robot 1 still inside, is infeasible_start."""
    from mjtrack.controllers.base import Controller, Solution

    class Backs(Controller):
        move = (0, -0.999)

        def solve(self, problem):
            return Solution(x=problem.robots + np.array([self.move, (0.0, 0.0)])
                            * problem.params.d_m)

    problem = retreat_problem()
    data = problem.to_dict()
    inside = np.array(data["robots"][1]) + (0.0, problem.params.clearance + 0.2)
    data["obstacles"].append({"kind": "disc", "center": inside.tolist(), "radius": 0.3})
    problem = StepProblem.from_dict(data)
    start = problem.clearance(problem.robots)
    assert start[0] >= 0 > start[1]
    result = Backs(2, 2).plan(problem)
    assert result.status == "solver_error" and "robot 0" in result.diagnostics["held"]
    assert np.array_equal(result.x, problem.robots)
    Backs.move = (0.0, 0.0)
    assert Backs(2, 2).plan(problem).status == "infeasible_start"


@pytest.mark.parametrize("backend", ["osqp", "daqp"])
@pytest.mark.parametrize("compiled", [True, False])
def test_scp_keeps_clear_backing_away(backend, compiled):
    """The robot flees its risk bound straight back, where the disc stands: it stops on r_c
    (its clearance row binds) and is better off than holding."""
    from mjtrack.controllers.scp import SCPController

    problem = retreat_problem()
    result = SCPController(2, 2, backend=backend, compiled=compiled).plan(problem)
    assert result.status == "optimal"
    assert -1e-9 <= result.evaluation.clearance[0] <= 1e-6
    assert result.evaluation.objective < problem.evaluate(problem.robots).objective


@needs_snopt
def test_snopt_keeps_clear_backing_away():
    problem = retreat_problem()
    result = SnoptController(2, 2).plan(problem)
    assert result.status == "optimal" and result.evaluation.clearance[0] >= -1e-9


@needs_snopt
def test_snopt_does_not_drive_through_a_wall_to_its_target():
    problem = wall_problem()
    assert problem.clearance_rows.count == 1
    result = SnoptController(2, 2).plan(problem)
    assert result.evaluation.clearance[0] >= -1e-8
    assert result.status == "optimal"


@needs_snopt
def test_snopt_conforms_on_obstacle_problems():
    problems = [*obstacle_problems(4),
                random_problem(np.random.default_rng(5), 2, 2, obstacles=3,
                               close_obstacle=True, spread=4.0)]
    report = check_controller(SnoptController, problems=problems)
    assert report.answers == 4 * len(problems)


@needs_snopt
def test_a_start_that_breaks_clearance_out_of_reach_is_an_infeasible_start():
    problem = rows_problem()
    result = SnoptController(2, 2).plan(problem)
    assert result.status == "infeasible_start"
    moved = signed_distance(result.x, problem.obstacles)[1, 2]
    assert moved == pytest.approx(0.05 + 0.33, abs=1e-5)


def test_scp_answers_obstacle_files_without_crashing_and_reports_what_it_breaks():
    from mjtrack.controllers.scp import SCPController

    for problem in [*obstacle_problems(6), rows_problem(), shadowed_problem()]:
        result = SCPController(problem.n_robots, problem.n_targets).plan(problem)
        assert result.status != "controller_error"
        exact = problem.evaluate(result.x)
        assert exact.max_violation == result.evaluation.max_violation
        assert np.array_equal(exact.clearance, result.evaluation.clearance)


def test_a_plug_in_that_moves_an_obstacle_is_caught_and_the_answer_uses_the_original():
    from mjtrack.controllers.base import HoldController

    class MovesObstacles(HoldController):
        def solve(self, problem):
            centre = problem.obstacles.center
            centre.setflags(write=True)
            centre[0] += 5.0
            return super().solve(problem)

    problem = rows_problem()
    before = problem.evaluate(problem.robots)
    result = MovesObstacles(2, 2).plan(problem)
    assert result.status == "controller_error" and "changed the problem" in result.error
    assert result.evaluation.clearance.tolist() == before.clearance.tolist()


def test_obstacles_are_never_written_through(exp1_step_dict):
    problem = StepProblem.from_dict(with_obstacles(exp1_step_dict))
    for name in ("center", "half", "radius", "yaw", "height"):
        with pytest.raises(ValueError):
            getattr(problem.obstacles, name)[0] = 1.0
    assert isinstance(problem.obstacles, Footprints)


def test_the_sensitivity_of_f_to_log_v_against_finite_differences():
    """∂f_j/∂log v_ij, what a controller linearising d needs: f_j with v_ij scaled by e^ε."""
    from mjtrack.model import sym2
    from mjtrack.model.tracking import tracking_terms, visibility_sensitivity

    problem = shadowed_problem()
    x = np.array([[-2.2, -4.0], [2.4, -4.2]])
    model = problem._model
    offsets = x[:, None, :] - problem.target_mean[None]
    v = problem.visibility(x)
    terms = tracking_terms(offsets, model["gain"], model["lam"], model["outer"], model["prior"], v)
    analytic = visibility_sensitivity(terms, model["outer"])
    step = 1e-6
    for i in range(2):
        for j in range(2):
            bump = np.zeros_like(v)
            bump[i, j] = step
            f = [sym2.trace(tracking_terms(offsets, model["gain"], model["lam"], model["outer"],
                                           model["prior"], v * np.exp(sign * bump)).cov)
                 for sign in (1, -1)]
            numeric = (f[0] - f[1]) / (2 * step)
            assert numeric[j] == pytest.approx(analytic[j, i], rel=1e-6, abs=1e-12)
            assert np.all(np.delete(numeric, j) == 0.0)
