"""StepProblem: exact evaluation on hand-computed cases, the file round trip, bad input."""

import copy
import json

import numpy as np
import pytest
from conftest import set_path

from mjtrack.errors import InputError
from mjtrack.model.problem import StepProblem


def one_robot_one_sensor(**changes):
    """One robot with the single sensor h = [1, 0], observable only through a 90° turn of A
    over a horizon of 2."""
    data = {
        "format": "mjtrack-step/1",
        "sensors": {"h": [[1, 0]], "w": [2.0], "lam": [0.1]},
        "gamma": [[1]],
        "robots": [[3.0, 4.0]],
        "targets": {"mean": [[0.0, 0.0]], "cov": [[[1.0, 0.0], [0.0, 2.0]]],
                    "A": [[[0, -1], [1, 0]]]},
        "risk": {"c": [1.0], "sigma": [[[2.0, 0.0], [0.0, 2.0]]]},
        "params": {"d_m": 0.33, "d_n": 2.0, "rho1": [0.5], "rho2": 0.1, "w1": 1.0,
                   "w2": 100.0, "horizon": 2, "delta_floor": 0.01},
        "delta": None,
        "risk_aware": True,
    }
    data.update(changes)
    return data


def test_evaluate_by_hand():
    problem = StepProblem.from_dict(one_robot_one_sensor())
    x = np.array([[3.3, 4.0]])
    r = np.hypot(3.3, 4.0)
    f = 1.0 / (1.0 + 2.0 * np.exp(-0.1 * r)) + 2.0
    pi = np.log(4 * np.pi) + 0.5 * r**2 / 2.0
    g = 2.0 / pi
    ev = problem.evaluate(x)
    assert ev.trace_P == pytest.approx([f], abs=1e-12)
    assert ev.trace_Oinv == pytest.approx(g, abs=1e-12)
    assert problem.sog_trace(x) == pytest.approx(2.0 * pi, abs=1e-12)  # O = π(HᵀH + AᵀHᵀHA) = πI
    assert ev.sensing_margin == 0.0  # one sensor, and one is needed
    assert ev.delta1 == pytest.approx([f - 0.5], abs=1e-12)
    assert ev.delta2 == pytest.approx(g - 0.1, abs=1e-12)
    assert ev.objective == pytest.approx(0.01 * (f - 0.5) + 100 / 0.01 * (g - 0.1) ** 2,
                                         rel=1e-12)
    assert ev.max_violation == 0.0
    assert problem.evaluate([[3.5, 4.0]]).max_violation == pytest.approx(0.17, abs=1e-12)


def test_evaluate_no_risk_reports_g_without_cost():
    problem = StepProblem.from_dict(one_robot_one_sensor(risk_aware=False, delta=2.0))
    ev = problem.evaluate(problem.robots)
    f = 1.0 / (1.0 + 2.0 * np.exp(-0.5)) + 2.0
    assert ev.delta2 == 0.0 and np.isfinite(ev.trace_Oinv)
    assert ev.sensing_margin == 2.0
    assert ev.objective == pytest.approx(2.0 * (f - 0.5), rel=1e-12)


def test_unobservable_step_drops_the_risk_constraint():
    data = one_robot_one_sensor()
    data["params"]["horizon"] = 1
    data["gamma_deploy"] = [[1]]
    data["sensors"] = {"h": [[1, 0], [0, 1]], "w": [2.0, 2.0], "lam": [0.1, 0.1]}
    data["gamma"], data["gamma_deploy"] = [[1, 0]], [[1, 1]]
    data["targets"]["A"] = None
    problem = StepProblem.from_dict(data)
    ev = problem.evaluate(problem.robots)
    assert not problem.observable and ev.trace_Oinv == np.inf
    assert ev.to_json()["trace_Oinv"] is None and ev.delta2 == 0.0
    assert ev.sensing_margin == pytest.approx(1 - np.sqrt(2))


def test_spacing_violation_two_robots():
    data = one_robot_one_sensor()
    data["robots"] = [[0.0, 5.0], [1.5, 5.0]]
    data["gamma"] = [[1], [1]]
    problem = StepProblem.from_dict(data)
    assert problem.evaluate(problem.robots).max_violation == pytest.approx(0.5)


def test_round_trip_is_identical(tmp_path, exp1_step_dict):
    with_start = {**exp1_step_dict, "x_start": [[-2.9, -3.9], [2.95, -3.8]]}
    for data in (one_robot_one_sensor(), exp1_step_dict, with_start):
        problem = StepProblem.from_dict(data)
        problem.save(tmp_path / "step.json")
        again = StepProblem.load(tmp_path / "step.json")
        assert again.to_dict() == problem.to_dict()
        assert json.loads((tmp_path / "step.json").read_text()) == problem.to_dict()


_set = set_path


BAD = [
    ("wrong shape", _set(["robots"], [[1.0, 2.0, 3.0]]), "robots"),
    ("unknown key", _set(["speed"], 3), "speed"),
    ("unknown nested key", _set(["params", "rho4"], 1), "params.rho4"),
    ("rho3 not positive", _set(["params", "rho3"], 0.0), "params.rho3"),
    ("rho3 a boolean", _set(["params", "rho3"], True), "params.rho3"),
    ("w3 negative", _set(["params", "w3"], -1.0), "params.w3"),
    ("failure_scale negative", _set(["params", "failure_scale"], -0.5), "params.failure_scale"),
    ("missing key", lambda d: d.pop("risk") and d, "risk"),
    ("gamma not 0/1", _set(["gamma"], [[2]]), "gamma"),
    ("sensor Γ⁰ lacks", lambda d: {**d, "sensors": {"h": [[1, 0], [0, 1]], "w": [1, 1],
                                                    "lam": [1, 1]},
                                   "gamma": [[1, 1]], "gamma_deploy": [[1, 0]]}, "gamma[0][1]"),
    ("Γ⁰ cannot observe", _set(["params", "horizon"], 1), "gamma_deploy"),
    ("risk peak above 1", _set(["risk", "c"], [20.0]), "risk.c[0]"),
    ("sigma not symmetric", _set(["risk", "sigma"], [[[2, 1], [0, 2]]]), "risk.sigma[0]"),
    ("cov not positive definite", _set(["targets", "cov"], [[[1, 0], [0, -1]]]),
     "targets.cov[0]"),
    ("w not positive", _set(["sensors", "w"], [0.0]), "sensors.w[0]"),
    ("lam not positive", _set(["sensors", "lam"], [-1.0]), "sensors.lam[0]"),
    ("c not positive", _set(["risk", "c"], [0.0]), "risk.c[0]"),
    ("d_m not positive", _set(["params", "d_m"], 0.0), "params.d_m"),
    ("horizon not an integer", _set(["params", "horizon"], 1.5), "params.horizon"),
    ("horizon below 1", _set(["params", "horizon"], 0), "params.horizon"),
    ("boolean for a number", _set(["params", "w1"], True), "params.w1"),
    ("boolean in an array", _set(["robots"], [[True, 4.0]]), "robots[0][0]"),
    ("NaN", _set(["robots"], [[float("nan"), 4.0]]), "robots"),
    ("infinity", _set(["params", "rho2"], float("inf")), "params.rho2"),
    ("wrong format", _set(["format"], "mjtrack-step/9"), "format"),
    ("string for a number", _set(["delta"], "1.0"), "delta"),
    ("x_start wrong shape", _set(["x_start"], [[0.0, 4.0], [1.0, 1.0]]), "x_start"),
    ("rho1 wrong length", _set(["params", "rho1"], [0.5, 0.5]), "params.rho1"),
]


@pytest.mark.parametrize(("case", "mutate", "field"), BAD, ids=[b[0] for b in BAD])
def test_bad_step_input_names_the_field(case, mutate, field):
    data = mutate(copy.deepcopy(one_robot_one_sensor()))
    with pytest.raises(InputError) as caught:
        StepProblem.from_dict(data)
    assert caught.value.field == field, str(caught.value)


def test_not_json_at_all(tmp_path):
    path = tmp_path / "x.json"
    path.write_text("format: yaml\n")
    with pytest.raises(InputError, match="not valid JSON"):
        StepProblem.load(path)
    path.write_text('{"robots": [[NaN, 1]]}')
    with pytest.raises(InputError, match="NaN"):
        StepProblem.load(path)


def test_the_teams_kept_sensor_terms_follow_gamma(exp1_step_dict):
    """The team keeps Γ's Gramian blocks and observability per Γ; a problem with another Γ
    gets its own, equal to Σ_k (A_jᵀ)^k (Σ_l Γ_il h_lᵀh_l) A_j^k summed by hand, and is
    observable when that summed over robots is positive definite for every target."""
    problem = StepProblem.from_dict(exp1_step_dict)
    h, powers = problem.sensors.h, problem.transition_powers
    for gamma in ([[1, 1, 1], [1, 1, 1]], [[1, 0, 0], [0, 1, 0]], [[0, 0, 0], [1, 0, 0]]):
        step = problem.team.problem(problem.robots, np.array(gamma, dtype=float),
                                    problem.target_mean, problem.target_cov)
        total = np.zeros((problem.n_targets, 2, 2))
        for j in range(problem.n_targets):
            for i in range(problem.n_robots):
                outer = sum(gamma[i][u] * np.outer(h[u], h[u]) for u in range(len(h)))
                expected = sum(powers[j, k].T @ outer @ powers[j, k]
                               for k in range(powers.shape[1]))
                assert np.allclose(step.gramian_blocks[j, i], expected, atol=1e-12)
                total[j] += expected
        assert step.observable == bool(np.all(np.linalg.eigvalsh(total)[:, 0] > 1e-9))
