"""The compiled model terms (mjtrack.model.kernels.terms, .obstacles) against the numpy model
they compile — among obstacles (MODEL.md §13) and for robots above the targets (§14) too — and
the C bindings of the compiled QP backends (controllers.qp_kernel) against the solvers' own
Python interfaces."""

import functools
from pathlib import Path

import daqp
import numba
import numpy as np
import osqp
import pytest
from mjtrack.controllers import compiled, qp_kernel, scp_kernel
from mjtrack.controllers.scp import SCPController, _robot_risk_rows

from mjtrack.generate import random_problem
from mjtrack.model.problem import StepProblem

EPISODE_STEPS = sorted((Path(__file__).parent / "data" / "episode-steps").glob("*.json"))


def instances():
    """Random problems of every kind the kernels branch on: risk-aware or not, per-robot bound
    on or off, unobservable (failed sensors), s = 0, a robot exactly on an estimate."""
    rng = np.random.default_rng(20)
    out = []
    for case in range(24):
        problem = random_problem(
            rng, int(rng.integers(1, 7)), int(rng.integers(1, 4)),
            paper="exp1" if case % 2 else "exp2", paper_sensors=bool(case % 3),
            horizon=int(rng.integers(1, 4)), identity_transition=case % 4 == 0,
            failed_fraction=0.5 if case % 5 == 0 else 0.2, risk_aware=case % 6 != 1,
            rho3=None if case % 3 == 0 else 1e-2)
        out.append(problem)
    scale_zero = random_problem(np.random.default_rng(3), 3, 2, rho3=1e-2)
    data = scale_zero.to_dict()
    data["params"]["failure_scale"] = 0.0
    out.append(StepProblem.from_dict(data))
    blind = random_problem(np.random.default_rng(4), 3, 2, rho3=1e-2, identity_transition=True)
    data = blind.to_dict()
    data["gamma_deploy"] = [[1, 1, 1]] * 3
    data["gamma"] = [[1, 0, 0], [0, 0, 0], [1, 0, 0]]
    out.append(StepProblem.from_dict(data))
    return out + obstacle_instances() + aloft_instances()


def obstacle_instances():
    """Problems among discs and rectangles (some lower than a robot), robots near them."""
    rng = np.random.default_rng(21)
    out = []
    for case in range(10):
        n = int(rng.integers(1, 6))
        out.append(random_problem(
            rng, n, int(rng.integers(1, 4)), obstacles=int(rng.integers(1, 10)),
            close_obstacle=case % 3 == 0, spread=4.0, rho3=None if case % 4 == 1 else 1e-2,
            paper="exp1" if case % 2 else "exp2", risk_aware=case != 5,
            robot_height=rng.choice([0.0, 1.0], n) if case % 4 == 0 else None))
    return out


def aloft_instances():
    """Robots at heights above the targets (the slant range of MODEL.md §14), one exactly
    above an estimate (its planar distance 0)."""
    rng = np.random.default_rng(22)
    out = []
    for case in range(4):
        n = int(rng.integers(1, 5))
        problem = random_problem(rng, n, int(rng.integers(1, 3)), rho3=1e-2,
                                 robot_height=rng.uniform(0.5, 4.0, n))
        if case == 0:
            data = problem.to_dict()
            data["robots"][0] = data["targets"]["mean"][0]
            problem = StepProblem.from_dict(data)
        out.append(problem)
    return out


def kernel_terms(problem, x):
    program = compiled.program(problem, tie_break=1e-6, tolerance=1e-9, max_iterations=100,
                               robot_risk_rows=_robot_risk_rows(problem))
    terms = scp_kernel._terms(program, 1)
    scp_kernel.evaluate_into(program.model, np.array(x, dtype=float), terms, 0)
    return program, terms


def close(kernel, reference, rtol=1e-12):
    kernel, reference = np.asarray(kernel, float), np.asarray(reference, float)
    assert kernel.shape == reference.shape
    finite = np.isfinite(reference)
    assert np.array_equal(finite, np.isfinite(kernel))
    assert np.array_equal(kernel[~finite], reference[~finite])
    scale = max(1e-300, float(np.max(np.abs(reference[finite]), initial=0.0)))
    assert np.max(np.abs(kernel[finite] - reference[finite]), initial=0.0) <= rtol * scale


def points(problem):
    rng = np.random.default_rng(problem.n_robots)
    moved = problem.robots + rng.normal(scale=0.5, size=problem.robots.shape)
    on_target = moved.copy()
    on_target[0] = problem.target_mean[0]
    return [problem.robots, moved, on_target]


@pytest.mark.parametrize("problem", instances())
def test_values_and_gradients_match_the_numpy_model(problem):
    for x in points(problem):
        _, terms = kernel_terms(problem, x)
        lin = problem.linearise(x)
        close(terms.f[0], lin.f)
        close(terms.grad_f[0], lin.grad_f)
        if problem.observable:
            close(terms.g[0], lin.g)
            close(terms.grad_g[0], lin.grad_g)
        else:
            assert terms.g[0] == np.inf and not np.any(terms.grad_g[0])
        if problem.has_robot_risk_constraint:
            close(terms.log_h[0], lin.log_h)
            close(terms.grad_log_h[0], lin.grad_log_h)
        if problem.obstacles is None:
            continue
        close(terms.sight[0], lin.sight_clearance)
        close(terms.grad_sight[0], lin.grad_sight_clearance)
        close(terms.log_v[0], lin.log_visibility)
        close(terms.grad_log_v[0], lin.grad_log_visibility)
        seen = problem._visibility(x, gradient=True)
        close(terms.log_v_minus[0], seen.log_v_minus)
        close(terms.grad_log_v_minus[0], seen.grad_log_v_minus)
        if problem.clearance_rows.count:
            close(terms.clearance[0], lin.clearance)
            close(terms.grad_clearance[0], lin.grad_clearance)


@functools.cache
def elementary_functions_agree() -> bool:
    """Whether numba's exp, log and log1p round as numpy's do on this machine. numpy picks its
    kernels by CPU (on AVX-512 its exp and log are SVML's, which differ from the C library's
    that numba calls by an ulp on a few inputs in a hundred), so the same operations are
    equal to the last bit only where the two agree."""
    @numba.njit
    def compiled_functions(v):
        return np.exp(v), np.log(np.abs(v)), np.log1p(np.abs(v))

    v = np.random.default_rng(0).normal(scale=8.0, size=4096)
    return all(np.array_equal(a, b) for a, b in zip(
        compiled_functions(v), (np.exp(v), np.log(np.abs(v)), np.log1p(np.abs(v))), strict=True))


@pytest.mark.parametrize("problem", obstacle_instances())
def test_obstacle_terms_are_the_numpy_models_to_the_last_bit(problem):
    """d, ∇d, sd_o and the soft visibility (summed over the obstacles in order, as the numpy
    model sums them) are computed by the same operations: equal, not merely close, where
    numba's elementary functions round as numpy's do; elsewhere within a few roundings
    (1e-15 of each array's largest entry)."""
    agree = elementary_functions_agree()
    for x in points(problem):
        _, terms = kernel_terms(problem, x)
        lin = problem.linearise(x)
        pairs = [(terms.sight[0], lin.sight_clearance),
                 (terms.grad_sight[0], lin.grad_sight_clearance),
                 (terms.log_v[0], lin.log_visibility),
                 (terms.grad_log_v[0], lin.grad_log_visibility)]
        if problem.clearance_rows.count:
            pairs.append((terms.clearance[0], lin.clearance))
        for kernel, reference in pairs:
            if agree:
                assert np.array_equal(kernel, reference)
            else:
                close(kernel, reference, rtol=1e-15)


@pytest.mark.parametrize("problem", instances())
def test_hessian_blocks_match_the_numpy_model(problem):
    for x in points(problem):
        program, terms = kernel_terms(problem, x)
        for floor in (0.0, 0.3):
            hess_f, hess_g, hess_h = problem.hessian_blocks(problem.linearise(x), floor=floor)
            out = np.empty_like(hess_f)
            scp_kernel.tracking_hessian_into(program.model, terms, 0, floor, out)
            close(out, hess_f)
        if hess_g is not None:
            out = np.empty_like(hess_g)
            scp_kernel.sog_hessian_into(program.model, terms, 0, out)
            close(out, hess_g)
        if hess_h is not None:
            out = np.empty_like(hess_h)
            scp_kernel.log_risk_hessian_into(program.model, terms, 0, out)
            close(out, hess_h)


def test_the_instances_cover_every_branch():
    problems = instances()
    assert any(not p.observable for p in problems)
    assert any(not p.risk_aware for p in problems)
    assert any(p.has_robot_risk_constraint for p in problems)
    assert any(p.has_robot_risk_constraint and p.params.failure_scale == 0 for p in problems)
    among = [p for p in problems if p.obstacles is not None]
    assert sum(p.clearance_rows.count > 0 for p in among) >= 3
    assert any(not p.team.obstacle_counts.all() for p in among)
    assert any(p.obstacles is not None and p.has_robot_risk_constraint for p in among)
    assert sum(p.obstacles is None and p.robot_height.any() for p in problems) >= 3
    x = [points(p)[1] for p in among]
    # visibility terms in every regime: deep in a shadow, in transition, in the clear
    z = np.concatenate([(p.params.visibility_kappa * (p.linearise(y).sight_clearance
                                                     - p.params.visibility_margin)).ravel()
                        for p, y in zip(among, x, strict=True)])
    assert (z < -10).any() and (abs(z) < 3).any() and (z > 10).any()


@pytest.mark.parametrize("problem", instances()[:12])
def test_objective_and_merit_match_the_reference(problem):
    controller = SCPController(problem.n_robots, problem.n_targets, compiled=False)
    nu = controller._penalty(problem)
    for x in points(problem):
        program, terms = kernel_terms(problem, x)
        expected = controller._merit(problem, x, nu)
        got = scp_kernel.merit(program, terms, 0, np.array(x, dtype=float), nu)
        close(got, expected)


def test_osqp_settings_words_hold_the_python_interface_settings():
    """The settings struct written at fixed offsets reads back as osqp's Python settings (but
    for polishing, which the compiled path replaces by its exact step)."""
    for tight in (False, True):
        words = qp_kernel.osqp_settings(tight)
        ints, floats = words.view(np.int32), words.view(np.float64)
        expected = osqp.ext_builtin.OSQPSettings()
        osqp.ext_builtin.osqp_set_default_settings(expected)
        from mjtrack.controllers.subproblem import OsqpSubproblem

        for key, value in {**OsqpSubproblem.SETTINGS,
                           **(OsqpSubproblem.TIGHT if tight else {})}.items():
            setattr(expected, key, value)
        expected.polishing = False
        assert (ints[3], ints[5], ints[7], ints[21], ints[22], ints[28], ints[46]) == (
            expected.verbose, expected.warm_starting, expected.polishing,
            int(expected.adaptive_rho), expected.adaptive_rho_interval, expected.max_iter,
            expected.polish_refine_iter)
        assert (floats[4], floats[6], floats[7], floats[15], floats[16], floats[21],
                floats[22]) == (expected.rho, expected.sigma, expected.alpha, expected.eps_abs,
                                expected.eps_rel, expected.time_limit, expected.delta)
        assert ints[39] == expected.check_termination and ints[6] == expected.scaling


def first_qp(path, scaled=True):
    """The first QP of the compiled step on ``path``'s problem, as dense arrays."""
    problem = StepProblem.load(path)
    program = compiled.program(problem, tie_break=1e-6, tolerance=1e-9, max_iterations=100,
                               robot_risk_rows=_robot_risk_rows(problem))
    n, m = problem.n_robots, problem.n_targets
    terms = scp_kernel._terms(program, 1)
    x = program.x0.copy()
    scp_kernel.evaluate_into(program.model, x, terms, 0)
    reach = scp_kernel.reach_of(program)
    pairs = scp_kernel.screened_pairs(program, reach)
    r, h = int(problem.has_risk_constraint), n if _robot_risk_rows(problem) else 0
    rows = program.model.row_robot
    lay = scp_kernel.layout(n, m, r, h, len(pairs), len(rows))
    curv = np.zeros((n, 3))
    scp_kernel.curvature(program, terms, 0, reach.max(), np.zeros(lay.row_move), False, curv)
    arrays = (np.zeros((lay.nz, lay.nz)), np.zeros(lay.nz), np.zeros((lay.rows, lay.nz)),
              np.zeros(lay.rows), np.zeros(lay.rows), np.zeros(lay.nz), np.zeros(lay.nz))
    nu = 10.0
    scp_kernel.assemble(program, terms, 0, x, lay, pairs, np.zeros(n), reach.max(), nu, reach,
                        curv, x, np.zeros((n, 2)), scaled, np.zeros(n, np.bool_), *arrays)
    return lay, scp_kernel.structure(lay, n, m, r, h, pairs, rows), arrays


@pytest.mark.parametrize("path", EPISODE_STEPS[:5], ids=lambda p: p.stem)
def test_daqp_binding_solves_as_daqps_python_interface(path):
    _, _, (p, q, a, lower, upper, z_lo, z_hi) = first_qp(path, scaled=False)
    z, y = np.zeros(len(q)), np.zeros(len(lower) + len(q))
    code = qp_kernel.daqp_solve_qp(qp_kernel.daqp_settings(), p, q, a, lower, upper, z_lo,
                                   z_hi, z, y, np.zeros(len(y), np.int64))
    expected, _, flag, info = daqp.solve(p, q, a, np.concatenate((z_hi, upper)),
                                         np.concatenate((z_lo, lower)))
    assert flag == 1 and code == qp_kernel.FINISHED
    assert np.array_equal(z, expected)
    assert np.array_equal(y, np.concatenate((info["lam"][len(q):], info["lam"][:len(q)])))


@pytest.mark.parametrize("path", EPISODE_STEPS[:5], ids=lambda p: p.stem)
def test_osqp_binding_finds_the_exact_optimum_daqp_finds(path):
    """The compiled OSQP solve (loose, then made exact from its active set) and DAQP agree on
    the QP's optimal value."""
    lay, shape, (p, q, a, lower, upper, z_lo, z_hi) = first_qp(path, scaled=False)
    z, y = np.zeros(len(q)), np.zeros(len(lower) + len(q))
    state, counters = np.array([0, 0], np.int64), np.zeros(3)
    code = qp_kernel.osqp_solve_qp(state, counters, qp_kernel.osqp_settings(False),
                                   qp_kernel.osqp_settings(True), qp_kernel.daqp_settings(),
                                   shape, p, q, a, lower, upper, z_lo, z_hi, False, z, y)
    qp_kernel.osqp_release(state)
    assert code == qp_kernel.FINISHED and state[0] == 0 and counters[1] > 0
    exact, _, flag, _ = daqp.solve(p, q, a, np.concatenate((z_hi, upper)),
                                   np.concatenate((z_lo, lower)))

    def value(v):
        return 0.5 * v @ p @ v + q @ v

    assert flag == 1
    assert abs(value(z) - value(exact)) <= 1e-7 * max(1.0, abs(value(exact)))
    assert np.all(a @ z <= upper + 1e-7) and np.all(a @ z >= lower - 1e-7)


def test_exact_on_active_set_refuses_a_wrong_active_set():
    """min ½‖z‖² − z₁ subject to z₁ ≤ u: with u = 2 the optimum z = (1, 0)
    leaves the row inactive. The set that takes it as active gives a negative multiplier:
    refused; the empty set is certified with z exact. With u = 0.5 the row binds: the empty
    set breaks it and is refused, the active one is certified."""
    p, q = np.eye(2), np.array([-1.0, 0.0])
    a, lower = np.array([[1.0, 0.0]]), np.array([-1e30])
    z_lo, z_hi = np.full(2, -1e30), np.full(2, 1e30)
    none, row = np.zeros(3, np.int64), np.array([1, 0, 0])
    for upper, wrong, right, z_star in ((2.0, row, none, [1.0, 0.0]),
                                        (0.5, none, row, [0.5, 0.0])):
        u = np.array([upper])
        assert not qp_kernel.exact_on_active_set(p, q, a, lower, u, z_lo, z_hi, wrong)[0]
        ok, z, y = qp_kernel.exact_on_active_set(p, q, a, lower, u, z_lo, z_hi, right)
        assert ok and np.allclose(z, z_star, atol=1e-12) and np.all(y >= 0)
    sides = qp_kernel.active_sides(a, lower, np.array([0.5]), z_lo, z_hi,
                                   np.array([0.5, 0.0]), np.array([0.5, 0.0, 0.0]))
    assert list(sides) == [1, 0, 0]
