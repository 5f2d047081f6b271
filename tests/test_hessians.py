"""The per-robot Hessian blocks of f_j, g and log h_i (the SCP's QP curvature) against central
finite differences of the analytic gradients, and the 2×2 algebra they use against numpy."""

import numpy as np
import pytest

from mjtrack.generate import random_problem
from mjtrack.model import sym2

CASES = 30
STEP = 1e-5


def instances():
    rng = np.random.default_rng(77)
    for case in range(CASES):
        yield random_problem(
            rng, int(rng.integers(1, 7)), int(rng.integers(1, 4)),
            paper="exp1" if case % 2 else "exp2", paper_sensors=bool(case % 3),
            horizon=int(rng.integers(1, 4)), identity_transition=case % 4 == 0,
            failed_fraction=0.25, rho3=1e-2)


def jacobian_blocks(gradient, x):
    """∂(gradient row i)/∂x_i by central differences: N×2×2 (or …×N×2×2 for M×N×2 rows)."""
    n = x.shape[0]
    first = np.asarray(gradient(x))
    blocks = np.zeros(first.shape[:-2] + (n, 2, 2))
    for i in range(n):
        for a in range(2):
            plus, minus = x.copy(), x.copy()
            plus[i, a] += STEP
            minus[i, a] -= STEP
            diff = (np.asarray(gradient(plus)) - np.asarray(gradient(minus))) / (2 * STEP)
            blocks[..., i, :, a] = diff[..., i, :]
    return blocks


def relative_error(analytic, numeric):
    return np.max(np.abs(analytic - numeric)) / max(1e-8, np.max(np.abs(numeric)))


def moved(problem, seed):
    rng = np.random.default_rng(seed)
    return problem.robots + rng.normal(scale=0.5, size=problem.robots.shape)


def assert_blocks_match_the_gradient(problem, term: int, value, seed: int):
    """hessian_blocks' ``term`` (0 f_j, 1 g, 2 log h_i) at a moved x against central
    differences of ``value(x, gradient=True)``'s gradient."""
    x = moved(problem, seed)
    blocks = problem.hessian_blocks(problem.linearise(x))[term]
    assert blocks is not None
    numeric = jacobian_blocks(lambda y: value(y, gradient=True)[1], x)
    assert relative_error(sym2.matrix(blocks), numeric) <= 1e-5


@pytest.mark.parametrize("problem", list(instances()))
def test_tracking_hessian_blocks(problem):
    assert_blocks_match_the_gradient(problem, 0, problem.tracking_error, 0)


@pytest.mark.parametrize("problem", [p for p in instances() if p.has_risk_constraint])
def test_sog_hessian_blocks(problem):
    assert_blocks_match_the_gradient(problem, 1, problem.sog_trace_inverse, 1)


def test_enough_instances_with_each_term():
    problems = list(instances())
    assert sum(p.has_risk_constraint for p in problems) >= 20
    assert all(p.has_robot_risk_constraint for p in problems)


@pytest.mark.parametrize("problem", list(instances()))
def test_log_robot_risk_hessian_blocks(problem):
    assert_blocks_match_the_gradient(problem, 2, problem.log_robot_risk, 2)


def test_the_cone_floor_caps_only_the_tangential_term():
    problem = next(instances())
    x = problem.target_mean[:1].repeat(problem.n_robots, axis=0) + 1e-4
    lin = problem.linearise(x)
    (exact, _, _), (capped, _, _) = problem.hessian_blocks(lin), problem.hessian_blocks(lin, 0.5)
    radial = np.array([1.0, 1.0]) / np.sqrt(2.0)
    along = np.einsum("a,jnab,b->jn", radial, sym2.matrix(exact), radial)
    assert np.allclose(np.einsum("a,jnab,b->jn", radial, sym2.matrix(capped), radial), along)
    trace_exact, trace_capped = sym2.trace(exact), sym2.trace(capped)
    assert np.all(trace_capped <= trace_exact + 1e-12)
    assert np.any(trace_capped < 0.5 * trace_exact)


def test_sym2_algebra_against_numpy():
    rng = np.random.default_rng(5)
    s = sym2.components(rng.normal(size=(50, 2, 2)))
    t = sym2.components(rng.normal(size=(50, 2, 2)))
    v = rng.normal(size=(50, 2))
    S, T = sym2.matrix(s), sym2.matrix(t)
    assert np.allclose(sym2.matrix(sym2.congruence(s, t)), S @ T @ S)
    assert np.allclose(sym2.matrix(sym2.outer(v)), v[:, :, None] * v[:, None, :])
    values, vectors = np.linalg.eigh(S)
    clipped = np.einsum("nab,nb,ncb->nac", vectors, np.maximum(values, 0.0), vectors)
    assert np.allclose(sym2.matrix(sym2.psd_part(s)), clipped)
    low, _ = sym2.eigenvalues(sym2.psd_part(s))
    assert np.all(low >= -1e-12)
