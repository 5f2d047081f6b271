"""The compiled SCP step (:mod:`.scp_kernel`) from Python: a :class:`StepProblem` packed into
the kernel's plain arrays, and the one-off compilation kept out of users' way.

numba compiles the kernels once per machine and keeps them in its cache (``cache=True``:
beside the sources, or in the user's cache directory where the installed package is read-only,
or in ``NUMBA_CACHE_DIR``); later processes load them in a fraction of a second. The first use
after an install says so on stderr, in one line. Only the ``scp`` controllers import this
module, so commands that solve nothing never import numba.
"""

import os
import sys

import numpy as np

from mjtrack.model.kernels.terms import Model
from mjtrack.model.problem import StepProblem
from mjtrack.model.visibility import TRANSITION_EDGE
from mjtrack.signals import held

from . import qp_kernel, scp_kernel
from .scp_kernel import Program, Solver

BACKENDS = {"osqp": scp_kernel.OSQP, "daqp": scp_kernel.DAQP}
_solvers: dict[str, Solver] = {}
_warm = False


def _cached(dispatcher) -> bool:
    """Whether numba's cache holds ``dispatcher``'s compiled code (its index file exists);
    False where that cannot be told."""
    try:
        return os.path.exists(dispatcher._cache._cache_file._index_path)
    except AttributeError:
        return False


def solver(backend: str) -> Solver:
    """The settings structs of ``backend`` (made once per process), the kernels compiled or
    loaded on first use."""
    warm()
    if backend not in _solvers:
        _solvers[backend] = Solver(BACKENDS[backend], qp_kernel.osqp_settings(False),
                                   qp_kernel.osqp_settings(True), qp_kernel.daqp_settings())
    return _solvers[backend]


def warm() -> None:
    """Compile (first use on this machine) or load the kernels, by solving one small step with
    each backend; says so on stderr when it compiles."""
    global _warm
    if _warm:
        return
    if not _cached(scp_kernel.scp_step):
        print("mjtrack: compiling the scp controller's kernels (once per install, about a "
              "minute; later runs load them from numba's cache)", file=sys.stderr, flush=True)
    _warm = True
    for backend in BACKENDS.values():
        settings = Solver(backend, qp_kernel.osqp_settings(False), qp_kernel.osqp_settings(True),
                          qp_kernel.daqp_settings())
        with held():
            scp_kernel.scp_step(_example(), settings, np.zeros((2, 2)), np.zeros(7))


def _example() -> Program:
    """A two-robot, one-target step whose x0 is not optimal (so that a QP is solved), a disc
    between the first robot and the target (its clearance row and visibility terms)."""
    model = Model(mean=np.array([[3.0, 0.0]]), gain=np.ones((2, 1)), lam=np.array([0.2]),
                  outer=np.array([[1.0, 0.0, 1.0]]), prior=np.array([[1.0, 0.0, 1.0]]),
                  log_peak=np.array([-2.0]), sigma_inv=np.array([[1.0, 0.0, 1.0]]),
                  gram=np.ones((1, 2, 3)) * np.array([1.0, 0.0, 1.0]),
                  flags=np.array([1, 1, 1, 1], np.int64), scale=np.array([1.0]),
                  height=np.zeros(2), center=np.array([[0.8, 0.0]]), half=np.zeros((1, 2)),
                  radius=np.array([0.3]), axes=np.eye(2)[None].copy(),
                  counts=np.ones((2, 1), np.bool_),
                  visibility=np.array([10.0, 0.3, TRANSITION_EDGE]),
                  row_robot=np.array([0], np.int64), row_obstacle=np.array([0], np.int64),
                  row_bound=np.array([0.4]))
    return Program(model, np.array([[0.0, 0.0], [0.0, 1.0]]), np.zeros((2, 2)),
                   np.array([0.1]), np.ones(2, np.bool_), np.full(2, 0.5),
                   np.array([1.0, 1.0, 1.0, 0.1, np.log(0.002), 0.5, 1.0, 1e-6, 1e-9, 1.0]),
                   np.array([1, 1, 1, 100, 0], np.int64), np.zeros(0, np.int64),
                   np.zeros((0, 2)))


def program(problem: StepProblem, *, tie_break: float, tolerance: float,
            max_iterations: int, robot_risk_rows: bool) -> Program:
    """``problem`` as the kernel's arrays (writable copies: numba types a read-only array
    apart, and would compile every kernel twice)."""
    from .scp import _clearance_rows, _escapes

    terms = problem._model
    params = problem.params
    n = problem.n_robots
    has_rr = problem.has_robot_risk_constraint
    footprints = problem.obstacles
    rows = _clearance_rows(problem)
    escapes = _escapes(problem)
    if footprints is None:
        center, half, radius, axes = np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(
            (0, 2, 2))
        counts = np.zeros((n, 0), np.bool_)
    else:
        center, half = np.array(footprints.center), np.array(footprints.half)
        radius, axes = np.array(footprints.radius), np.array(footprints.axes)
        counts = np.array(problem.team.obstacle_counts, np.bool_)
    model = Model(mean=np.array(problem.target_mean, dtype=float),
                  gain=np.array(terms["gain"], dtype=float),
                  lam=np.array(terms["lam"], dtype=float),
                  outer=np.array(terms["outer"], dtype=float),
                  prior=np.array(terms["prior"], dtype=float),
                  log_peak=np.array(terms["log_peak"], dtype=float),
                  sigma_inv=np.array(terms["sigma_inv"], dtype=float),
                  gram=np.array(terms["gram"], dtype=float),
                  flags=np.array([problem.observable, problem.has_risk_constraint, has_rr,
                                  footprints is not None], np.int64),
                  scale=np.array([params.failure_scale]),
                  height=np.array(problem.robot_height, dtype=float),
                  center=center, half=half, radius=radius, axes=axes, counts=counts,
                  visibility=np.array([params.visibility_kappa, params.visibility_margin,
                                       TRANSITION_EDGE]),
                  row_robot=(np.zeros(0, np.int64) if rows is None
                             else np.array(rows.robot, np.int64)),
                  row_obstacle=(np.zeros(0, np.int64) if rows is None
                                else np.array(rows.obstacle, np.int64)),
                  row_bound=np.zeros(0) if rows is None else np.array(rows.bound, dtype=float))
    x_start = problem.x_start
    numbers = np.array([params.w1, params.w2, params.robot_risk_weight, params.rho2,
                        np.log(params.rho3) if params.rho3 is not None else 0.0, params.d_n,
                        problem.delta_eff, tie_break, tolerance,
                        problem.team.risk_terms["spread"]])
    flags = np.array([problem.has_risk_constraint, has_rr, robot_risk_rows, max_iterations,
                      x_start is not None], np.int64)
    return Program(model, np.array(problem.robots, dtype=float),
                   np.zeros((n, 2)) if x_start is None else np.array(x_start, dtype=float),
                   np.array(params.rho1, dtype=float),
                   np.array(problem.robot_risk_bounded, dtype=np.bool_),
                   np.array(problem.move_limit, dtype=float), numbers, flags,
                   np.zeros(0, np.int64) if escapes is None else np.array(escapes[0], np.int64),
                   np.zeros((0, 2)) if escapes is None else np.array(escapes[1], dtype=float))


def step(program_: Program, solver_: Solver):
    """One compiled SCP step: (x, the kernel's status code, its info array)."""
    x = np.empty_like(program_.x0)
    info = np.zeros(7)
    with held():
        code = scp_kernel.scp_step(program_, solver_, x, info)
    return x, code, info
