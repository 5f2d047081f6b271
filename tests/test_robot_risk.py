"""The per-robot risk bound of MODEL.md §12: log h_i, its gradient, its slacks and its place in
the evaluation, the step file and scenarios."""

import copy
import json

import numpy as np
import pytest
from test_gradients import central_difference, relative_error

from mjtrack import scenario as scenarios
from mjtrack import textio
from mjtrack.errors import InputError
from mjtrack.generate import random_problem
from mjtrack.model.problem import StepProblem
from mjtrack.model.risk import risk_field
from mjtrack.model.robot_risk import log_robot_risk


def random_fields(rng, m):
    centres = rng.uniform(-3, 3, (m, 2))
    roots = rng.normal(size=(m, 2, 2))
    sigma = roots @ roots.transpose(0, 2, 1) + 1.5 * np.eye(2)
    c = 0.9 * 2 * np.pi * np.sqrt(np.linalg.det(sigma)) * rng.uniform(0.2, 1.0, m)
    return centres, c, sigma


@pytest.mark.parametrize("seed", range(12))
def test_log_risk_is_the_log_of_the_expected_detections_near_the_targets(seed):
    rng = np.random.default_rng(seed)
    centres, c, sigma = random_fields(rng, int(rng.integers(1, 5)))
    points = rng.uniform(-5, 5, (6, 2))
    scale = rng.uniform(0.1, 3.0)
    expected = np.log(scale * risk_field(points, centres, c, sigma).sum(axis=1))
    assert np.allclose(log_robot_risk(points, centres, c, sigma, scale), expected,
                       rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("where", ["near", "far", "at a target"])
@pytest.mark.parametrize("seed", range(8))
def test_log_risk_gradient_against_finite_differences(seed, where):
    rng = np.random.default_rng(100 + seed)
    centres, c, sigma = random_fields(rng, int(rng.integers(1, 5)))
    points = {"near": rng.uniform(-5, 5, (5, 2)),
              "far": rng.uniform(-5, 5, (5, 2)) + [80.0, -60.0],
              "at a target": centres[rng.integers(0, len(centres), 5)]}[where]
    log_h, grad = log_robot_risk(points, centres, c, sigma, 1.0, gradient=True)
    assert np.all(np.isfinite(log_h)) and np.all(np.isfinite(grad))
    numeric = central_difference(
        lambda y: log_robot_risk(y, centres, c, sigma, 1.0), points, step=1e-5)
    # log h_i depends on x_i alone: the Jacobian is block-diagonal
    n = len(points)
    blocks = numeric[np.arange(n), :, np.arange(n)]
    assert relative_error(grad, blocks) <= 1e-6
    off_diagonal = numeric.copy()
    off_diagonal[np.arange(n), :, np.arange(n)] = 0.0
    assert np.all(off_diagonal == 0.0)


def test_far_from_the_targets_log_risk_stays_exact_where_h_underflows():
    centre, sigma, c = np.array([[1.0, -2.0]]), np.array([[[2.0, 0.3], [0.3, 1.5]]]), [2.0]
    point = np.array([[90.0, 70.0]])
    assert risk_field(point, centre, np.array(c), sigma)[0, 0] == 0.0, "φ underflows here"
    d = point[0] - centre[0]
    by_hand = (np.log(0.5) + np.log(c[0] / (2 * np.pi * np.sqrt(np.linalg.det(sigma[0]))))
               - 0.5 * d @ np.linalg.solve(sigma[0], d))
    log_h, grad = log_robot_risk(point, centre, np.array(c), sigma, 0.5, gradient=True)
    assert log_h[0] == pytest.approx(by_hand, rel=1e-13)
    assert np.allclose(grad[0], -np.linalg.solve(sigma[0], d), rtol=1e-13)
    assert np.linalg.norm(grad) > 10, "the gradient does not vanish far away"


def test_two_far_targets_weight_the_gradient_by_their_fields():
    centres = np.array([[0.0, 0.0], [0.02, 0.0]])
    sigma = np.tile(2.0 * np.eye(2), (2, 1, 1))
    c = np.array([1.0, 1.0])
    point = np.array([[101.0, 0.0]])
    # equal peaks and Σ: log h = log peak + logaddexp(−q_0, −q_1), weights ∝ φ_j ∝ exp(−q_j)
    peak = 1.0 / (2 * np.pi * 2.0)
    q = np.array([101.0 ** 2, 100.98 ** 2]) / 4.0
    log_h, grad = log_robot_risk(point, centres, c, sigma, 1.0, gradient=True)
    assert log_h[0] == pytest.approx(np.log(peak) + np.logaddexp(-q[0], -q[1]), rel=1e-14)
    weight = 1.0 / (1.0 + np.exp(q[0] - q[1]))
    assert 0.2 < weight < 0.4
    assert grad[0] == pytest.approx(
        -(weight * point[0] + (1 - weight) * (point[0] - centres[1])) / 2.0, rel=1e-12)


def test_zero_failure_scale_means_no_risk_and_no_nan():
    rng = np.random.default_rng(3)
    centres, c, sigma = random_fields(rng, 2)
    log_h, grad = log_robot_risk(rng.normal(size=(3, 2)), centres, c, sigma, 0.0, gradient=True)
    assert np.all(log_h == -np.inf) and np.all(grad == 0.0)
    problem = random_problem(rng, 3, 2, rho3=0.002, failure_scale=0.0, spread=2.0)
    evaluation = problem.evaluate(problem.robots)
    assert np.all(evaluation.robot_risk == 0.0) and np.all(evaluation.delta3 == 0.0)
    assert np.isfinite(evaluation.objective)
    lin = problem.linearise(problem.robots)
    assert np.all(lin.grad_log_h == 0.0)
    text = json.dumps(evaluation.to_json(), allow_nan=False)
    assert json.loads(text)["robot_risk"] == [0.0, 0.0, 0.0]


def two_robots(rho3=0.002, w3=None, gamma=((1, 1, 1), (1, 1, 1)), risk_aware=True, delta=None,
               failure_scale=1.0):
    return StepProblem.from_dict({
        "format": "mjtrack-step/1",
        "sensors": {"h": [[1, 0], [0, 1], [1, 1]], "w": [1.8] * 3, "lam": [0.1] * 3},
        "gamma": [list(row) for row in gamma], "gamma_deploy": [[1, 1, 1], [1, 1, 1]],
        "robots": [[0.5, 0.2], [-3.0, -1.0]],
        "targets": {"mean": [[0.0, 0.0], [2.0, 1.0]],
                    "cov": [[[0.6, 0.0], [0.0, 0.6]], [[0.6, 0.1], [0.1, 0.7]]]},
        "risk": {"c": [3.0, 2.0], "sigma": [[[2.0, 0.0], [0.0, 2.0]], [[1.5, 0.2], [0.2, 1.0]]]},
        "params": {"d_m": 0.33, "d_n": 2.0, "rho1": [0.5, 0.5], "rho2": 0.1, "w1": 1.0,
                   "w2": 100.0, "horizon": 1, "rho3": rho3, "w3": w3,
                   "failure_scale": failure_scale},
        "delta": delta, "risk_aware": risk_aware,
    })


def by_hand_detections(problem, x):
    """s·Σ_j φ_j(x_i) written out from MODEL.md §5."""
    out = np.zeros(len(x))
    for i, xi in enumerate(x):
        for j in range(problem.n_targets):
            sigma = problem.risk_sigma[j]
            d = xi - problem.target_mean[j]
            out[i] += (problem.risk_c[j] / (2 * np.pi * np.sqrt(np.linalg.det(sigma)))
                       * np.exp(-0.5 * d @ np.linalg.inv(sigma) @ d))
    return problem.params.failure_scale * out


@pytest.mark.parametrize("w3", [None, 7.0])
def test_evaluation_by_hand(w3):
    problem = two_robots(w3=w3, failure_scale=1.7)
    x = np.array([[0.6, 0.1], [-2.9, -1.1]])
    evaluation = problem.evaluate(x)
    h = by_hand_detections(problem, x)
    assert np.allclose(evaluation.robot_risk, h, rtol=1e-12)
    delta3 = np.maximum(0.0, np.log(h) - np.log(0.002))
    assert delta3[0] > 0 and np.allclose(evaluation.delta3, delta3, rtol=1e-12)
    weight = 100.0 if w3 is None else w3
    delta_eff = max(problem.sensing_margin, 0.01)
    k1 = delta_eff * np.maximum(0.0, evaluation.trace_P - 0.5).sum()
    k2 = 100.0 / delta_eff * max(0.0, evaluation.trace_Oinv - 0.1) ** 2
    k3 = weight / delta_eff * float(np.sum(delta3 ** 2))
    assert evaluation.objective == pytest.approx(k1 + k2 + k3, rel=1e-12)
    off = two_robots(rho3=None).evaluate(x)
    assert off.delta3 is None
    assert off.objective == pytest.approx(k1 + k2, rel=1e-12)
    assert np.allclose(off.robot_risk * 1.7, evaluation.robot_risk, rtol=1e-12)


def test_exempt_robots_and_the_no_risk_ablation():
    x = np.array([[0.6, 0.1], [-2.9, -1.1]])
    exempt = two_robots(rho3=1e-9, gamma=((0, 0, 0), (1, 1, 1))).evaluate(x)
    assert exempt.delta3[0] == 0.0 and exempt.delta3[1] > 0
    assert exempt.robot_risk[0] > 0, "an exempt robot's risk is still reported"
    ablation = two_robots(rho3=1e-9, risk_aware=False)
    assert not ablation.has_robot_risk_constraint
    assert ablation.evaluate(x).delta3 is None
    assert ablation.linearise(x).log_h is None


def test_the_bound_stays_on_an_unobservable_step():
    problem = two_robots(gamma=((1, 0, 0), (1, 0, 0)))
    assert not problem.observable and problem.has_robot_risk_constraint
    evaluation = problem.evaluate(problem.robots)
    assert evaluation.delta2 == 0.0 and evaluation.delta3[0] > 0
    lin = problem.linearise(problem.robots)
    log_h, grad = problem.log_robot_risk(problem.robots, gradient=True)
    assert np.array_equal(lin.log_h, log_h) and np.array_equal(lin.grad_log_h, grad)


def test_answers_carry_delta3_and_robot_risk_as_json(tmp_path):
    for problem in (two_robots(), two_robots(rho3=None)):
        answer = problem.evaluate(problem.robots).to_json()
        decoded = json.loads(json.dumps(answer, allow_nan=False))
        assert len(decoded["robot_risk"]) == 2
        assert (decoded["delta3"] is None) == (problem.params.rho3 is None)


def test_step_file_round_trip_and_old_files(tmp_path, exp1_step_dict):
    problem = two_robots(rho3=0.004, w3=12.0, failure_scale=0.5)
    problem.save(tmp_path / "step.json")
    again = StepProblem.load(tmp_path / "step.json")
    assert again.to_dict() == problem.to_dict()
    assert (again.params.rho3, again.params.w3, again.params.failure_scale) == (0.004, 12.0, 0.5)
    old = copy.deepcopy(exp1_step_dict)
    for key in ("rho3", "w3", "failure_scale"):
        old["params"].pop(key, None)
    read = StepProblem.from_dict(old)
    assert (read.params.rho3, read.params.w3, read.params.failure_scale) == (None, None, 1.0)
    assert not read.has_robot_risk_constraint
    assert read.evaluate(read.robots).delta3 is None


def test_objective_terms_needs_log_risk_while_the_bound_is_on():
    problem = two_robots()
    f = problem.tracking_error(problem.robots)
    with pytest.raises(ValueError, match="log h"):
        problem.objective_terms(f, 1.0)


def test_scenario_program_rho3_and_options(exp1):
    assert exp1.program.parameters.rho3 is None, "the bundled paper scenarios stay the paper's"
    on = exp1.with_options(robot_risk=0.002, failure_scale=0.25)
    problem = on.team_model().problem(on.robot_starts(), on.gamma_deploy(),
                                      on.target_starts(), np.tile(np.eye(2), (2, 1, 1)))
    assert problem.params.rho3 == 0.002 and problem.params.failure_scale == 0.25
    assert problem.has_robot_risk_constraint
    with pytest.raises(InputError, match="robot_risk"):
        exp1.with_options(robot_risk=0.0)
    data = textio.load_yaml(scenarios.resolve("paper-exp1"))
    data["program"].update({"rho3": 0.01, "w3": 50.0})
    loaded = scenarios.from_dict(data)
    assert (loaded.program.parameters.rho3, loaded.program.parameters.w3) == (0.01, 50.0)
    data["program"]["rho3"] = -1.0
    with pytest.raises(InputError, match="program.rho3"):
        scenarios.from_dict(data)
    data["program"].pop("rho3")
    data["program"]["failure_scale"] = 0.5
    with pytest.raises(InputError, match="program.failure_scale"):
        scenarios.from_dict(data)
