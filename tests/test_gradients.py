"""Analytic gradients of f_j and g against central finite differences."""

import numpy as np
import pytest

from mjtrack.generate import random_problem

CASES = 60


def central_difference(func, x, step=1e-6):
    grad = np.zeros(x.shape + np.shape(func(x)))
    for index in np.ndindex(x.shape):
        plus, minus = x.copy(), x.copy()
        plus[index] += step
        minus[index] -= step
        grad[index] = (np.asarray(func(plus)) - np.asarray(func(minus))) / (2 * step)
    return grad


def instances():
    rng = np.random.default_rng(2024)
    for case in range(CASES):
        yield random_problem(
            rng, int(rng.integers(1, 9)), int(rng.integers(1, 5)),
            paper="exp1" if case % 2 else "exp2", paper_sensors=bool(case % 3),
            horizon=int(rng.integers(1, 4)), identity_transition=case % 4 == 0,
            failed_fraction=0.25)


def relative_error(analytic, numeric):
    return np.max(np.abs(analytic - numeric)) / max(1e-8, np.max(np.abs(numeric)))


@pytest.mark.parametrize("problem", list(instances()))
def test_tracking_error_gradient(problem):
    x = problem.robots + np.random.default_rng(0).normal(scale=0.5, size=problem.robots.shape)
    _, grad = problem.tracking_error(x, gradient=True)
    numeric = central_difference(lambda y: problem.tracking_error(y), x)
    assert relative_error(grad, numeric.transpose(2, 0, 1)) <= 1e-5


@pytest.mark.parametrize("problem", [p for p in instances() if p.observable])
def test_sog_trace_inverse_gradient(problem):
    x = problem.robots + np.random.default_rng(1).normal(scale=0.5, size=problem.robots.shape)
    g, grad = problem.sog_trace_inverse(x, gradient=True)
    assert np.isfinite(g)
    numeric = central_difference(lambda y: problem.sog_trace_inverse(y), x)
    assert relative_error(grad, numeric) <= 1e-5


def test_enough_varied_instances():
    problems = list(instances())
    assert sum(p.observable for p in problems) >= 50
    assert any(p.params.horizon > 1 and not np.allclose(p.transition, np.eye(2))
               for p in problems)
    assert any(len({tuple(row) for row in p.gamma}) > 1 for p in problems)


def test_gradient_at_target_is_the_zero_subgradient(rng):
    problem = random_problem(rng, 2, 1)
    x = problem.robots.copy()
    x[0] = problem.target_mean[0]
    f, grad = problem.tracking_error(x, gradient=True)
    assert np.all(np.isfinite(grad)) and np.allclose(grad[0, 0], 0.0)
