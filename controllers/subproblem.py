"""The SCP's convex subproblem, a QP in z = [dx (2N), δ1 (M), δ2 (0 or 1), δ3 (0 or N), σ (1),
σ_c (0 or 1)]:

    minimize    ½ dxᵀ B dx + q_dxᵀ dx + w1·Δ_eff·Σ δ1 + (w2/Δ_eff)·δ2² + (w3/Δ_eff)·Σ δ3²
                + ν·σ + ν·σ_c
    subject to  ∇f_j·dx − δ1_j ≤ ρ1_j − f_j                  (tracking, linearised)
                ∇g·dx − δ2 ≤ ρ2 − g                           (SOG, linearised; risk-aware only)
                ∇log h_i·dx_i − δ3_i ≤ log ρ3 − log h_i       (per-robot risk, MODEL.md §12,
                                                               when on; off for exempt robots)
                û_i·dx_i ≤ d_m − ‖x_i − x_i0‖                 (move limit, tangent half-plane)
                n_ik·(dx_i − dx_k) + σ ≥ d_n − n_ik·(x_i − x_k)  (spacing, linearised; elastic)
                ∇sd_o(x_i)·dx_i + σ_c ≥ b_k − sd_o(x_i)       (clearance row k of robot i from
                                                               obstacle o, MODEL.md §13)
                dx_lo ≤ dx ≤ dx_hi,  δ1, δ2, δ3, σ ≥ 0        (trust region within the move box)
                0 ≤ σ_c ≤ max(0, max_k b_k − sd_o(x_i))

σ is one elastic slack shared by every spacing row, so the QP is always feasible and, when
spacing cannot be met, it minimises the worst violation. The clearance rows are the
linearisations of the convex sd_o, half-planes inside the free space; their slack σ_c may not
exceed the current iterate's own worst violation, so that the rows are hard (every QP point
collision-free) while the iterate keeps them, and elastic only to leave a start that breaks
them. Without obstacles there are neither rows nor σ_c.

Three solvers of the same QP for the SCP's Python reference loop: :class:`OsqpSubproblem`
assembles OSQP's matrices once with fixed sparsity and updates their values in place each
iteration (cvxpy's ``solve()`` costs about 2 ms a call, OSQP itself 0.01 ms);
:class:`DaqpSubproblem` hands the dense QP to DAQP, an exact dual active-set solver; and
:class:`CvxpySubproblem` states it once in cvxpy with Parameters (DPP) and is the reference
the tests hold the others against. The compiled SCP step solves the same QP from compiled
code (:mod:`.qp_kernel`).
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from osqp import ext_builtin

from mjtrack.signals import held

INFINITY = 1e30


@dataclass
class QPData:
    """One instance of the subproblem (arrays indexed as in the module docstring)."""

    hessian: np.ndarray  # B, N×2×2 blocks
    q_dx: np.ndarray  # 2N
    delta1_cost: float  # w1·Δ_eff
    delta2_curvature: float  # 2·w2/Δ_eff (∂² of (w2/Δ)δ2²)
    grad_f: np.ndarray  # M×2N
    rhs_f: np.ndarray  # M
    grad_g: np.ndarray | None  # 2N, None without the SOG constraint
    rhs_g: float
    move_normal: np.ndarray  # N×2
    move_rhs: np.ndarray  # N (INFINITY where the row is off)
    spacing_normal: np.ndarray  # P×2
    spacing_rhs: np.ndarray  # P, lower bounds
    spacing_cost: float  # ν
    dx_lower: np.ndarray  # 2N
    dx_upper: np.ndarray  # 2N
    grad_log_h: np.ndarray | None = None  # N×2, row i: ∇_{x_i} log h_i; None while the bound is off
    rhs_log_h: np.ndarray | None = None  # N, log ρ3 − log h_i (INFINITY where the row is off)
    delta3_curvature: float = 0.0  # 2·w3/Δ_eff
    clearance_normal: np.ndarray | None = None  # K×2, row k: ∇sd_o(x_i); None without rows
    clearance_rhs: np.ndarray | None = None  # K, lower bounds b_k − sd_o(x_i)
    clearance_cap: float = 0.0  # σ_c's upper bound, max(0, max_k clearance_rhs)


@dataclass
class QPSolution:
    dx: np.ndarray
    move_duals: np.ndarray  # N, ≥ 0: the move rows' multipliers
    ok: bool
    status: str
    solve_time_s: float
    model_duals: np.ndarray | None = None  # M + r + h, ≥ 0: tracking, SOG, robot-risk rows
    finished: bool = True  # solved to tolerance (not stopped at max_iter, not inaccurate)


class Layout:
    """Index bookkeeping of z and of the constraint rows for N, M, the SOG flag, P pairs, the
    per-robot risk flag (``robot_risk``: N more slacks and rows) and the robot of each
    clearance row (``clearance_robots``, K; K more rows and σ_c where K > 0)."""

    def __init__(self, n_robots: int, n_targets: int, risk: bool, pairs: np.ndarray,
                 robot_risk: bool = False, clearance_robots: np.ndarray | None = None):
        self.n, self.m, self.r = n_robots, n_targets, int(risk)
        self.h = n_robots if robot_risk else 0
        self.pairs = pairs
        self.p = len(pairs)
        self.clearance_robots = (np.zeros(0, np.int64) if clearance_robots is None
                                 else np.asarray(clearance_robots, np.int64))
        self.c = len(self.clearance_robots)
        self.nx = 2 * n_robots
        self.i_delta1 = self.nx
        self.i_delta2 = self.nx + self.m
        self.i_delta3 = self.i_delta2 + self.r
        self.i_sigma = self.i_delta3 + self.h
        self.i_sigma_c = self.i_sigma + 1
        self.nz = self.i_sigma + 1 + int(self.c > 0)
        self.row_track = 0
        self.row_risk = self.m
        self.row_robot_risk = self.m + self.r
        self.row_move = self.row_robot_risk + self.h
        self.row_spacing = self.row_move + self.n
        self.row_clearance = self.row_spacing + self.p
        self.row_bounds = self.row_clearance + self.c
        self.rows = self.row_bounds + self.nz


class OsqpSubproblem:
    """The QP on one OSQP solver, driven through OSQP's C extension directly (the Python
    wrapper's per-call checks and conversions cost 0.25 ms a set-up and solve, the solver
    itself 0.02). :meth:`reset` starts a new SCP step: the next solve sets OSQP up afresh (its
    scaling, ρ and warm start come from this step's data alone, so that an answer never
    depends on the problems solved before it); the later solves of the step update q, l, u
    and the values of P and A in place (same sparsity) and warm-start from the previous
    iterate's solution. A failed set-up or update is rebuilt."""

    SETTINGS = dict(verbose=False, polishing=True, polish_refine_iter=5, eps_abs=1e-4,
                    eps_rel=1e-4, max_iter=400, sigma=1e-4, adaptive_rho=True,
                    adaptive_rho_interval=25, warm_starting=True)
    TIGHT = dict(eps_abs=1e-6, eps_rel=1e-6, max_iter=4000)
    """A fixed ρ-adaptation interval: OSQP's default, 0, times its own set-up, so that two solves
    of one QP could differ. Polishing makes each step the exact vertex the LP part has, which
    the SCP needs to converge in few iterations."""
    LARGEST = 1e15
    """Data beyond this magnitude (a step file with coordinates near 1e300, say) is not
    handed to OSQP, which would overflow or print; the solve reports failure instead."""

    def __init__(self, layout: Layout):
        self.layout = layout
        self._build_patterns()
        self._build_buffers()
        self._loose = _settings(self.SETTINGS)
        self._tight = _settings({**self.SETTINGS, **self.TIGHT})
        self.solver = None
        self._scaled = True
        self.osqp_time_s = 0.0
        self.admm_iterations = 0
        self.tight_admm_iterations = 0

    def reset(self) -> None:
        self.solver = None
        self._scaled = True

    def _build_patterns(self) -> None:
        L = self.layout
        n, m, nx = L.n, L.m, L.nx
        rows, cols = [], []
        for j in range(m):
            rows += [j] * (nx + 1)
            cols += list(range(nx)) + [L.i_delta1 + j]
        if L.r:
            rows += [L.row_risk] * (nx + 1)
            cols += list(range(nx)) + [L.i_delta2]
        for i in range(L.h):
            rows += [L.row_robot_risk + i] * 3
            cols += [2 * i, 2 * i + 1, L.i_delta3 + i]
        for i in range(n):
            rows += [L.row_move + i] * 2
            cols += [2 * i, 2 * i + 1]
        for q, (i, k) in enumerate(L.pairs):
            rows += [L.row_spacing + q] * 5
            cols += [2 * i, 2 * i + 1, 2 * k, 2 * k + 1, L.i_sigma]
        for q, i in enumerate(L.clearance_robots):
            rows += [L.row_clearance + q] * 3
            cols += [2 * i, 2 * i + 1, L.i_sigma_c]
        rows += list(range(L.row_bounds, L.row_bounds + L.nz))
        cols += list(range(L.nz))
        self._a_shape = (L.rows, L.nz)
        self._a_perm, self._a_pattern = _csc_permutation(rows, cols, self._a_shape)

        p_rows, p_cols = [], []
        for i in range(n):
            p_rows += [2 * i, 2 * i, 2 * i + 1]
            p_cols += [2 * i, 2 * i + 1, 2 * i + 1]
        if L.r:
            p_rows.append(L.i_delta2)
            p_cols.append(L.i_delta2)
        p_rows += list(range(L.i_delta3, L.i_delta3 + L.h))
        p_cols += list(range(L.i_delta3, L.i_delta3 + L.h))
        self._p_shape = (L.nz, L.nz)
        self._p_perm, self._p_pattern = _csc_permutation(p_rows, p_cols, self._p_shape)
        self._p_matrix = sp.csc_matrix((np.zeros(len(self._p_perm)), *self._p_pattern),
                                       shape=self._p_shape)
        self._a_matrix = sp.csc_matrix((np.zeros(len(self._a_perm)), *self._a_pattern),
                                       shape=self._a_shape)

    def _build_buffers(self) -> None:
        """The value arrays in assembly order, their constant entries (the slacks' −1s, the
        bounds' 1s, the open sides of rows) filled once; each solve writes the rest."""
        L = self.layout
        self._a_order = np.ones(len(self._a_perm))
        at = 0
        self._a_track = self._a_order[at: at + L.m * (L.nx + 1)].reshape(L.m, L.nx + 1)
        self._a_track[:, L.nx] = -1.0
        at += L.m * (L.nx + 1)
        self._a_risk = self._a_order[at: at + L.r * (L.nx + 1)]
        if L.r:
            self._a_risk[L.nx] = -1.0
        at += L.r * (L.nx + 1)
        self._a_robot_risk = self._a_order[at: at + 3 * L.h].reshape(L.h, 3)
        self._a_robot_risk[:, 2] = -1.0
        at += 3 * L.h
        self._a_move = self._a_order[at: at + L.nx].reshape(L.n, 2)
        at += L.nx
        self._a_spacing = self._a_order[at: at + 5 * L.p].reshape(L.p, 5)
        at += 5 * L.p
        self._a_clearance = self._a_order[at: at + 3 * L.c].reshape(L.c, 3)
        self._p_order = np.empty(len(self._p_perm))
        self._p_order[3 * L.n:] = 0.0
        self._q = np.zeros(L.nz)
        self._lower = np.full(L.rows, -INFINITY)
        self._upper = np.full(L.rows, INFINITY)
        self._lower[L.row_bounds: L.row_bounds + L.nz] = 0.0

    def _values(self, data: QPData):
        L = self.layout
        self._a_track[:, : L.nx] = data.grad_f
        if L.r:
            self._a_risk[: L.nx] = data.grad_g
        if L.h:
            self._a_robot_risk[:, :2] = data.grad_log_h
        self._a_move[:] = data.move_normal
        if L.p:
            self._a_spacing[:, :2] = data.spacing_normal
            self._a_spacing[:, 2:4] = -data.spacing_normal
            # σ̃ = ν·σ: OSQP's relative tolerance scales with ‖q‖∞, which ν (≈ 1e3) would set
            # far above the objective's gradients; a unit cost keeps it at their scale.
            self._a_spacing[:, 4] = 1.0 / data.spacing_cost if self._scaled else 1.0
        if L.c:
            self._a_clearance[:, :2] = data.clearance_normal
            self._a_clearance[:, 2] = 1.0 / data.spacing_cost if self._scaled else 1.0
        a_values = self._a_order[self._a_perm]

        h = data.hessian
        p_block = self._p_order[: 3 * L.n].reshape(L.n, 3)
        p_block[:, 0] = h[:, 0, 0]
        p_block[:, 1] = h[:, 0, 1]
        p_block[:, 2] = h[:, 1, 1]
        if L.r:
            self._p_order[3 * L.n] = data.delta2_curvature
        self._p_order[3 * L.n + L.r:] = data.delta3_curvature
        p_values = self._p_order[self._p_perm]

        q = self._q.copy()
        q[: L.nx] = data.q_dx
        q[L.i_delta1: L.i_delta1 + L.m] = data.delta1_cost
        q[L.i_sigma] = 1.0 if self._scaled else data.spacing_cost
        if L.c:
            q[L.i_sigma_c] = 1.0 if self._scaled else data.spacing_cost

        lower = self._lower.copy()
        upper = self._upper.copy()
        upper[: L.m] = data.rhs_f
        if L.r:
            upper[L.row_risk] = data.rhs_g
        if L.h:
            upper[L.row_robot_risk: L.row_robot_risk + L.h] = np.minimum(data.rhs_log_h, INFINITY)
        upper[L.row_move: L.row_move + L.n] = data.move_rhs
        lower[L.row_spacing: L.row_spacing + L.p] = data.spacing_rhs
        lower[L.row_bounds: L.row_bounds + L.nx] = data.dx_lower
        upper[L.row_bounds: L.row_bounds + L.nx] = data.dx_upper
        if L.c:
            lower[L.row_clearance: L.row_clearance + L.c] = data.clearance_rhs
            # σ̃_c = ν·σ_c where σ is scaled
            upper[L.row_bounds + L.i_sigma_c] = (data.clearance_cap
                                                 * (data.spacing_cost if self._scaled else 1.0))
        return p_values, q, a_values, lower, upper

    def solve(self, data: QPData, *, tight: bool = False) -> QPSolution:
        """One QP. ADMM runs to a loose tolerance and polishes (``tight``: to the tight one
        from the start); where the polish fails it goes on to a tight one; where that stops
        unfinished (the scaled σ̃ can slow ADMM when the costs span many decades) the step's
        QPs are set up afresh with σ itself."""
        result = self._solve(data, tight)
        if (isinstance(result, QPSolution) or result.status in ("solved", "interrupted")
                or not self._scaled):
            return self._answer(result)
        self.osqp_time_s += result.run_time
        self._scaled = False
        self.solver = None
        return self._answer(self._solve(data, tight))

    def _solve(self, data: QPData, tight: bool):
        """OSQP's result for ``data``, or a failed :class:`QPSolution`."""
        p_values, q, a_values, lower, upper = self._values(data)
        L = self.layout
        failed = QPSolution(dx=np.zeros(L.nx), move_duals=np.zeros(L.n), ok=False,
                            status="data out of range", solve_time_s=0.0)
        if not all(_sane(v, self.LARGEST) for v in (p_values, q, a_values)) or not (
                _sane(lower, INFINITY) and _sane(upper, INFINITY)):
            self.solver = None
            return failed
        try:
            with held():
                if self.solver is None:
                    # The matrices are built once; a set-up swaps in their values (OSQP copies).
                    self._p_matrix.data = p_values
                    self._a_matrix.data = a_values
                    self.solver = ext_builtin.OSQPSolver(
                        ext_builtin.CSC(self._p_matrix), q, ext_builtin.CSC(self._a_matrix),
                        lower, upper, L.rows, L.nz, self._loose)
                else:
                    self.solver.update_data_vec(q=q, l=lower, u=upper)
                    self.solver.update_data_mat(P_x=p_values, P_i=None, A_x=a_values, A_i=None)
                result = self._run(self._tight if tight else self._loose)
                if tight:
                    self.solver.update_settings(self._loose)
                elif result.status != "interrupted" and result.status_polish != 1:
                    # A polish that fails leaves the loose ADMM iterate: finish it tightly.
                    self.osqp_time_s += result.run_time
                    result = self._run(self._tight)
                    self.solver.update_settings(self._loose)
        except ValueError as error:
            self.solver = None
            return QPSolution(dx=failed.dx, move_duals=failed.move_duals, ok=False,
                              status=f"OSQP: {error}", solve_time_s=0.0)
        return result

    def _run(self, settings) -> "_Result":
        """One OSQP solve under ``settings`` (updated first where they are not the current)."""
        if settings is not self._loose:
            self.solver.update_settings(settings)
        self.solver.solve()
        info, solution = self.solver.info, self.solver.solution
        self.admm_iterations += info.iter
        if settings is self._tight:
            self.tight_admm_iterations += info.iter
        return _Result(info.status, info.status_polish, info.run_time, solution.x, solution.y)

    def _answer(self, result) -> QPSolution:
        if isinstance(result, QPSolution):
            return result
        L = self.layout
        failed = QPSolution(dx=np.zeros(L.nx), move_duals=np.zeros(L.n), ok=False,
                            status="", solve_time_s=0.0)
        status = result.status
        if status == "interrupted":
            # OSQP catches SIGINT during its iterations and returns; the user asked to stop.
            self.solver = None
            raise KeyboardInterrupt
        self.osqp_time_s += result.run_time
        # An unfinished solve still gives a usable trial step: the SCP judges every step by the
        # exact merit, so only a non-answer (infeasible, non-convex, NaN) is a failure.
        ok = (status in ("solved", "solved inaccurate", "maximum iterations reached")
              and bool(np.all(np.isfinite(result.x))) and bool(np.all(np.isfinite(result.y))))
        if not ok:
            self.solver = None
            return QPSolution(dx=failed.dx, move_duals=failed.move_duals, ok=False,
                              status=status, solve_time_s=result.run_time)
        return QPSolution(dx=np.array(result.x[: L.nx]),
                          move_duals=np.maximum(0.0, result.y[L.row_move: L.row_move + L.n]),
                          model_duals=np.maximum(0.0, result.y[: L.row_move]),
                          finished=status == "solved", ok=True, status=status,
                          solve_time_s=result.run_time)


@dataclass(frozen=True)
class _Result:
    """What one OSQP solve left: its status, polish status, time and primal/dual solution."""

    status: str
    status_polish: int
    run_time: float
    x: np.ndarray
    y: np.ndarray


def _settings(values: dict):
    """OSQP's settings object: its defaults with ``values`` set."""
    settings = ext_builtin.OSQPSettings()
    ext_builtin.osqp_set_default_settings(settings)
    for key, value in values.items():
        setattr(settings, key, value)
    return settings


def _sane(values: np.ndarray, largest: float) -> bool:
    """Finite and within ±largest (a NaN makes the maximum NaN, which fails the test)."""
    return not values.size or bool(np.abs(values).max() <= largest)


def _csc_permutation(rows, cols, shape):
    """For a fixed pattern given as (rows, cols) in assembly order: the permutation that puts
    values in that order into CSC data order, and the CSC (indices, indptr)."""
    order = np.arange(1, len(rows) + 1, dtype=float)
    matrix = sp.csc_matrix((order, (rows, cols)), shape=shape)
    matrix.sort_indices()
    if matrix.nnz != len(rows):
        raise AssertionError("duplicate entries in a QP sparsity pattern")
    return matrix.data.astype(int) - 1, (matrix.indices.copy(), matrix.indptr.copy())


def dense(layout: Layout, data: QPData, sigma_scale: float = 1.0):
    """The QP of ``data`` as dense arrays: P (nz×nz), q, the general rows A (in the row order of
    :class:`Layout`, bounds excluded) with their bounds, and z's bounds. ``sigma_scale`` is
    the spacing and clearance rows' coefficient of σ and σ_c (1: the slacks themselves)."""
    L = layout
    p = np.zeros((L.nz, L.nz))
    for i, block in enumerate(data.hessian):
        p[2 * i: 2 * i + 2, 2 * i: 2 * i + 2] = block
    if L.r:
        p[L.i_delta2, L.i_delta2] = data.delta2_curvature
    for i in range(L.h):
        p[L.i_delta3 + i, L.i_delta3 + i] = data.delta3_curvature
    q = np.zeros(L.nz)
    q[: L.nx] = data.q_dx
    q[L.i_delta1: L.i_delta1 + L.m] = data.delta1_cost
    q[L.i_sigma] = data.spacing_cost * sigma_scale
    a = np.zeros((L.row_bounds, L.nz))
    lower = np.full(L.row_bounds, -INFINITY)
    upper = np.full(L.row_bounds, INFINITY)
    a[: L.m, : L.nx] = data.grad_f
    a[np.arange(L.m), L.i_delta1 + np.arange(L.m)] = -1.0
    upper[: L.m] = data.rhs_f
    if L.r:
        a[L.row_risk, : L.nx] = data.grad_g
        a[L.row_risk, L.i_delta2] = -1.0
        upper[L.row_risk] = data.rhs_g
    for i in range(L.h):
        a[L.row_robot_risk + i, 2 * i: 2 * i + 2] = data.grad_log_h[i]
        a[L.row_robot_risk + i, L.i_delta3 + i] = -1.0
        upper[L.row_robot_risk + i] = min(data.rhs_log_h[i], INFINITY)
    for i in range(L.n):
        a[L.row_move + i, 2 * i: 2 * i + 2] = data.move_normal[i]
    upper[L.row_move: L.row_move + L.n] = data.move_rhs
    for q_row, (i, k) in enumerate(L.pairs):
        row = L.row_spacing + q_row
        a[row, 2 * i: 2 * i + 2] = data.spacing_normal[q_row]
        a[row, 2 * k: 2 * k + 2] = -data.spacing_normal[q_row]
        a[row, L.i_sigma] = sigma_scale
    lower[L.row_spacing: L.row_spacing + L.p] = data.spacing_rhs
    z_lo = np.zeros(L.nz)
    z_hi = np.full(L.nz, INFINITY)
    z_lo[: L.nx], z_hi[: L.nx] = data.dx_lower, data.dx_upper
    if L.c:
        q[L.i_sigma_c] = data.spacing_cost * sigma_scale
        for q_row, i in enumerate(L.clearance_robots):
            row = L.row_clearance + q_row
            a[row, 2 * i: 2 * i + 2] = data.clearance_normal[q_row]
            a[row, L.i_sigma_c] = sigma_scale
        lower[L.row_clearance: L.row_clearance + L.c] = data.clearance_rhs
        z_hi[L.i_sigma_c] = data.clearance_cap / sigma_scale
    return p, q, a, lower, upper, z_lo, z_hi


class DaqpSubproblem:
    """The QP by DAQP (``daqp.solve``: a dense dual active-set method, exact up to its
    tolerances, proximal iterations for the slacks' zero curvature), σ unscaled. Each solve
    stands alone."""

    exact = True
    """An exact solver: a solve to a tighter tolerance would give the same answer."""

    def __init__(self, layout: Layout):
        import daqp

        self.layout = layout
        self._daqp = daqp

    def reset(self) -> None:
        """Start a new SCP step (nothing to forget)."""

    def solve(self, data: QPData, *, tight: bool = False) -> QPSolution:
        L = self.layout
        p, q, a, lower, upper, z_lo, z_hi = dense(L, data)
        failed = QPSolution(dx=np.zeros(L.nx), move_duals=np.zeros(L.n), ok=False,
                            status="data out of range", solve_time_s=0.0)
        if not (all(_sane(v, OsqpSubproblem.LARGEST) for v in (p, q, a))
                and all(_sane(v, INFINITY) for v in (lower, upper, z_lo, z_hi))):
            return failed
        z, _, exitflag, info = self._daqp.solve(p, q, a, np.concatenate((z_hi, upper)),
                                                np.concatenate((z_lo, lower)))
        lam = info["lam"]
        ok = exitflag in (1, 2) and bool(np.all(np.isfinite(z))) and bool(
            np.all(np.isfinite(lam)))
        if not ok:
            return QPSolution(dx=failed.dx, move_duals=failed.move_duals, ok=False,
                              status=f"DAQP exit flag {exitflag}",
                              solve_time_s=info["solve_time"])
        rows = lam[L.nz:]
        return QPSolution(dx=np.array(z[: L.nx]),
                          move_duals=np.maximum(0.0, rows[L.row_move: L.row_move + L.n]),
                          model_duals=np.maximum(0.0, rows[: L.row_move]), ok=True,
                          status="solved", solve_time_s=info["solve_time"])


class CvxpySubproblem:
    """The same QP stated once in cvxpy with Parameters (DPP), solved by ``solve()`` with an
    interior-point solver (Clarabel by default): an independent check of the OSQP path."""

    exact = True
    """Solved to the interior-point method's own tight tolerance every time."""

    def __init__(self, layout: Layout, solver: str = "CLARABEL"):
        import cvxpy as cp

        self.solver = solver
        L = self.layout = layout
        self.dx = cp.Variable(L.nx)
        self.d1 = cp.Variable(L.m, nonneg=True)
        self.d2 = cp.Variable(L.r, nonneg=True)
        self.d3 = cp.Variable(L.h, nonneg=True)
        self.sigma = cp.Variable(nonneg=True)
        self.sigma_c = cp.Variable(nonneg=True)
        P = self.par = {
            "root": cp.Parameter((L.nx, L.nx)),
            "q_dx": cp.Parameter(L.nx),
            "c1": cp.Parameter(nonneg=True),
            "c2": cp.Parameter(nonneg=True),
            "grad_f": cp.Parameter((L.m, L.nx)),
            "rhs_f": cp.Parameter(L.m),
            "grad_g": cp.Parameter((L.r, L.nx)),
            "rhs_g": cp.Parameter(L.r),
            "move": cp.Parameter((L.n, L.nx)),
            "move_rhs": cp.Parameter(L.n),
            "spacing": cp.Parameter((max(L.p, 1), L.nx)),
            "spacing_rhs": cp.Parameter(max(L.p, 1)),
            "nu": cp.Parameter(nonneg=True),
            "lo": cp.Parameter(L.nx),
            "hi": cp.Parameter(L.nx),
            "c3": cp.Parameter(nonneg=True),
            "grad_h": cp.Parameter((L.h, L.nx)),
            "rhs_h": cp.Parameter(L.h),
            "clearance": cp.Parameter((L.c, L.nx)),
            "clearance_rhs": cp.Parameter(L.c),
            "clearance_cap": cp.Parameter(nonneg=True),
        }
        objective = (0.5 * cp.sum_squares(P["root"] @ self.dx) + P["q_dx"] @ self.dx
                     + P["c1"] * cp.sum(self.d1) + P["nu"] * self.sigma)
        if L.r:
            objective = objective + P["c2"] * cp.sum_squares(self.d2)
        if L.h:
            objective = objective + P["c3"] * cp.sum_squares(self.d3)
        if L.c:
            objective = objective + P["nu"] * self.sigma_c
        rows = self._rows = {
            "track": P["grad_f"] @ self.dx - self.d1 <= P["rhs_f"],
            "move": P["move"] @ self.dx <= P["move_rhs"]}
        constraints = [rows["track"], rows["move"], P["lo"] <= self.dx, self.dx <= P["hi"]]
        if L.r:
            rows["risk"] = P["grad_g"] @ self.dx - self.d2 <= P["rhs_g"]
            constraints.append(rows["risk"])
        if L.p:
            constraints.append(P["spacing"] @ self.dx + self.sigma >= P["spacing_rhs"])
        if L.h:
            rows["robot_risk"] = P["grad_h"] @ self.dx - self.d3 <= P["rhs_h"]
            constraints.append(rows["robot_risk"])
        if L.c:
            constraints += [P["clearance"] @ self.dx + self.sigma_c >= P["clearance_rhs"],
                            self.sigma_c <= P["clearance_cap"]]
        self.problem = cp.Problem(cp.Minimize(objective), constraints)
        if not self.problem.is_dpp():
            raise AssertionError("the SCP subproblem must be DPP")

    def reset(self) -> None:
        """Start a new SCP step (nothing to forget: each solve stands alone)."""

    def solve(self, data: QPData, *, tight: bool = False) -> QPSolution:
        """The QP by the interior-point solver (always to its own tolerance: ``tight`` is
        accepted for the OSQP path's signature)."""
        L = self.layout
        root = np.zeros((L.nx, L.nx))
        for i, block in enumerate(data.hessian):
            root[2 * i: 2 * i + 2, 2 * i: 2 * i + 2] = np.linalg.cholesky(block).T
        move = np.zeros((L.n, L.nx))
        for i in range(L.n):
            move[i, 2 * i: 2 * i + 2] = data.move_normal[i]
        spacing = np.zeros((max(L.p, 1), L.nx))
        for q, (i, k) in enumerate(L.pairs):
            spacing[q, 2 * i: 2 * i + 2] = data.spacing_normal[q]
            spacing[q, 2 * k: 2 * k + 2] = -data.spacing_normal[q]
        values = {
            "root": root, "q_dx": data.q_dx, "c1": data.delta1_cost,
            "c2": data.delta2_curvature / 2.0, "grad_f": data.grad_f, "rhs_f": data.rhs_f,
            "grad_g": (data.grad_g[None] if L.r else np.zeros((0, L.nx))),
            "rhs_g": np.atleast_1d(data.rhs_g)[: L.r], "move": move,
            "move_rhs": np.minimum(data.move_rhs, INFINITY), "spacing": spacing,
            "spacing_rhs": (data.spacing_rhs if L.p else np.zeros(1)),
            "nu": data.spacing_cost, "lo": data.dx_lower, "hi": data.dx_upper,
            "c3": data.delta3_curvature / 2.0, "grad_h": np.zeros((L.h, L.nx)),
            "rhs_h": (np.minimum(data.rhs_log_h, INFINITY) if L.h else np.zeros(0)),
            "clearance": np.zeros((L.c, L.nx)),
            "clearance_rhs": data.clearance_rhs if L.c else np.zeros(0),
            "clearance_cap": data.clearance_cap,
        }
        for i in range(L.h):
            values["grad_h"][i, 2 * i: 2 * i + 2] = data.grad_log_h[i]
        for k, i in enumerate(L.clearance_robots):
            values["clearance"][k, 2 * i: 2 * i + 2] = data.clearance_normal[k]
        for name, value in values.items():
            self.par[name].value = value
        # cvxpy's warm start would keep Clarabel's solver and update its data; an update whose
        # sparsity differs (a robot that lost its last sensor) fails, and so would every solve
        # after it: each QP gets a solver of its own.
        self.problem.solve(solver=self.solver, warm_start=False)
        ok = self.problem.status in ("optimal", "optimal_inaccurate")
        rows = self._rows
        duals = np.maximum(0.0, rows["move"].dual_value) if ok else np.zeros(L.n)
        model = np.zeros(L.m + L.r + L.h)
        if ok:
            model[: L.m] = rows["track"].dual_value
            if L.r:
                model[L.m] = rows["risk"].dual_value[0]
            if L.h:
                model[L.m + L.r:] = rows["robot_risk"].dual_value
        return QPSolution(dx=np.array(self.dx.value) if ok else np.zeros(L.nx),
                          move_duals=duals, model_duals=np.maximum(0.0, model), ok=ok,
                          finished=self.problem.status == "optimal",
                          status=self.problem.status,
                          solve_time_s=self.problem.solver_stats.solve_time or 0.0)
