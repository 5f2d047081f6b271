"""The SCP step of :mod:`.scp`, compiled (numba): the same iteration as
:meth:`.scp.SCPController._iterate`, the readable reference it is tested against, with the
model's terms from :mod:`mjtrack.model.kernels.terms` and the QP solved by OSQP or DAQP from
compiled code (:mod:`.qp_kernel`). One call is one step; nothing returns to Python between
its iterations.

Per robot i the move radius is its own, d_m,i (``move_limit``; MODEL.md §14 lets platforms
differ, today every entry is d_m). The QP's rows are written block by block in
:func:`assemble` (tracking, SOG, per-robot risk, move, spacing, clearance) with their
structure in :func:`structure`; a new kind of linear row is one more block in both.

Among obstacles (MODEL.md §13) the step is :mod:`.scp`'s: the clearance rows hard while the
iterate keeps them (σ_c at most its own violation), trials pulled back into their
half-planes (:func:`trial_into`), the merit with ν times the rows' worst violation, starts
that break them more than x0 none, robots whose clearance is out of reach started at their
best point and pinned there (``escape_robot``, ``escape_point``: :func:`.scp._escapes`), and
the trust region at most 1/κ while a visibility term is in transition
(:func:`in_transition`).
"""

from typing import NamedTuple

import numpy as np
from numba import njit

from mjtrack.model.kernels.obstacles import signed_distance
from mjtrack.model.kernels.terms import (
    allocate_terms,
    evaluate_into,
    log_risk_hessian_into,
    sog_hessian_into,
    tracking_hessian_into,
)

from .qp_kernel import (
    FAILED,
    FINISHED,
    INFINITY,
    INTERRUPTED,
    REFUSED,
    UNFINISHED,
    daqp_solve_qp,
    osqp_release,
    osqp_solve_qp,
    pattern,
)

OSQP, DAQP = 0, 1
"""The QP backends (:attr:`Solver.backend`)."""
CONVERGED, MAX_ITERATIONS, SOLVER_ERROR, BAD_START, INTERRUPTED_STEP = 0, 1, 2, 3, 4
"""What a step returns: converged, stopped unconverged (iteration limit or a collapsed trust
region), three failed QPs, a start whose merit is not finite, and Ctrl-C inside OSQP."""

W1, W2, W3, RHO2, LOG_RHO3, D_N, DELTA, TIE, TOL, SPREAD = range(10)
"""Indices of :attr:`Program.params`: w1, w2, w3, ρ2, log ρ3 (0 while the bound is off), d_n,
Δ_eff, the tie-break ε, the SCP's tolerance and the largest standard deviation of any Σ_j."""
HAS_SOG, HAS_ROBOT_RISK, ROBOT_RISK_ROWS, MAX_ITER, HAS_START = range(5)
"""Indices of :attr:`Program.flags`: the SOG constraint is in the program, the per-robot bound
is, the QP carries its rows (some robot is bounded), the iteration limit and whether
``x_start`` is given."""


class Program(NamedTuple):
    """One step's program as plain arrays: the model's constants (:class:`~mjtrack.model.
    kernels.terms.Model`), x0 and the warm start (N×2), ρ1 (M), which robots the per-robot
    bound covers (N), d_m,i (N), ``params`` and ``flags`` (indices above); among obstacles
    the robots whose clearance is out of reach this step and their best points (E, E×2;
    E = 0 without)."""

    model: tuple
    x0: np.ndarray
    x_start: np.ndarray
    rho1: np.ndarray
    bounded: np.ndarray
    move_limit: np.ndarray
    params: np.ndarray
    flags: np.ndarray
    escape_robot: np.ndarray
    escape_point: np.ndarray


@njit(cache=True)
def _terms(pr, slots):
    model = pr.model
    return allocate_terms(slots, pr.x0.shape[0], pr.rho1.shape[0], model.lam.shape[0],
                          model.center.shape[0], model.row_robot.shape[0])


@njit(cache=True)
def project(pr, y, out):
    """Each y_i pulled radially onto its disc ‖y_i − x_i0‖ ≤ d_m,i (as
    :func:`.base.project_to_move_limit`), into ``out``."""
    x0 = pr.x0
    for i in range(x0.shape[0]):
        ox, oy = y[i, 0] - x0[i, 0], y[i, 1] - x0[i, 1]
        length = np.sqrt(ox * ox + oy * oy)
        limit = pr.move_limit[i] * (1.0 - 1e-12)
        scale = limit / max(length, 1e-300) if length > limit else 1.0
        out[i, 0] = x0[i, 0] + ox * scale
        out[i, 1] = x0[i, 1] + oy * scale


@njit(cache=True)
def spacing_violation(pr, x):
    """max(0, max_{i<k} d_n − ‖x_i − x_k‖)."""
    worst = 0.0
    d_n = pr.params[D_N]
    for i in range(x.shape[0]):
        for k in range(i + 1, x.shape[0]):
            gx, gy = x[i, 0] - x[k, 0], x[i, 1] - x[k, 1]
            worst = max(worst, d_n - np.sqrt(gx * gx + gy * gy))
    return worst


@njit(cache=True)
def _robot_slack(pr, t, s, i):
    if not pr.bounded[i]:
        return 0.0
    return max(0.0, t.log_h[s, i] - pr.params[LOG_RHO3])


@njit(cache=True)
def objective(pr, t, s):
    """k1 + k2 + k3 at slot ``s`` (:meth:`~mjtrack.model.problem.StepProblem.objective_terms`)."""
    prm = pr.params
    f = t.f[s]
    total = 0.0
    for j in range(f.shape[0]):
        total += max(0.0, f[j] - pr.rho1[j])
    value = prm[W1] * prm[DELTA] * total
    if pr.flags[HAS_SOG]:
        d2 = max(0.0, t.g[s] - prm[RHO2])
        value += prm[W2] / prm[DELTA] * d2 * d2
    if pr.flags[HAS_ROBOT_RISK]:
        squares = 0.0
        for i in range(t.log_h.shape[1]):
            d3 = _robot_slack(pr, t, s, i)
            squares += d3 * d3
        value += prm[W3] / prm[DELTA] * squares
    return value


@njit(cache=True)
def clearance_violation(pr, t, s):
    """max(0, max_k b_k − sd_o(x_i)) over the clearance rows at slot ``s`` (as
    :func:`.scp._clearance_violation`)."""
    bound = pr.model.row_bound
    worst = 0.0
    for k in range(bound.shape[0]):
        worst = max(worst, bound[k] - t.clearance[s, k])
    return worst


@njit(cache=True)
def merit(pr, t, s, x, nu):
    """The exact merit at x (its terms in slot ``s``): objective + ε‖x − x0‖² + ν·spacing
    [+ ν·clearance among obstacles]."""
    moved = 0.0
    for i in range(x.shape[0]):
        ox, oy = x[i, 0] - pr.x0[i, 0], x[i, 1] - pr.x0[i, 1]
        moved += ox * ox + oy * oy
    value = objective(pr, t, s) + pr.params[TIE] * moved + nu * spacing_violation(pr, x)
    if pr.model.flags[3] != 0:
        value += nu * clearance_violation(pr, t, s)
    return value


@njit(cache=True)
def objective_gradient(pr, t, s, out):
    """∂(k1 + k2 + k3)/∂x where the slacks are positive (N×2 into ``out``)."""
    prm = pr.params
    n, m = out.shape[0], t.f.shape[1]
    out[:] = 0.0
    for j in range(m):
        if t.f[s, j] > pr.rho1[j]:
            out += t.grad_f[s, j]
    out *= prm[W1] * prm[DELTA]
    if pr.flags[HAS_SOG] and t.g[s] > prm[RHO2]:
        out += 2.0 * prm[W2] / prm[DELTA] * (t.g[s] - prm[RHO2]) * t.grad_g[s]
    if pr.flags[HAS_ROBOT_RISK]:
        for i in range(n):
            weight = 2.0 * prm[W3] / prm[DELTA] * _robot_slack(pr, t, s, i)
            out[i, 0] += weight * t.grad_log_h[s, i, 0]
            out[i, 1] += weight * t.grad_log_h[s, i, 1]


@njit(cache=True)
def curvature(pr, t, s, trust, duals, use_duals, out):
    """Each robot's 2×2 block of the Hessian of the Lagrangian (N×3 components into ``out``),
    clipped to PSD, as :meth:`.scp.SCPController._objective_curvature`: the multipliers of the
    last QP's tracking, SOG and per-robot risk rows (``use_duals``) or, before the first QP,
    the slacks' own prices; f_j's tangential term floored at the trust region's length."""
    prm, flags = pr.params, pr.flags
    m, n = t.f.shape[1], pr.x0.shape[0]
    hess_f = np.empty((m, n, 3))
    tracking_hessian_into(pr.model, t, s, trust, hess_f)
    for i in range(n):
        for c in range(3):
            out[i, c] = 0.0
    for j in range(m):
        if use_duals:
            weight = duals[j]
        else:
            weight = prm[W1] * prm[DELTA] if t.f[s, j] > pr.rho1[j] else 0.0
        for i in range(n):
            for c in range(3):
                out[i, c] += weight * hess_f[j, i, c]
    r = 1 if flags[HAS_SOG] else 0
    if flags[HAS_SOG]:
        hess_g = np.empty((n, 3))
        sog_hessian_into(pr.model, t, s, hess_g)
        weight = (duals[m] if use_duals
                  else 2.0 * prm[W2] / prm[DELTA] * max(0.0, t.g[s] - prm[RHO2]))
        out += weight * hess_g
    if flags[HAS_ROBOT_RISK] and (flags[ROBOT_RISK_ROWS] or not use_duals):
        hess_h = np.empty((n, 3))
        log_risk_hessian_into(pr.model, t, s, hess_h)
        for i in range(n):
            weight = (duals[m + r + i] if use_duals
                      else 2.0 * prm[W3] / prm[DELTA] * _robot_slack(pr, t, s, i))
            for c in range(3):
                out[i, c] += weight * hess_h[i, c]
    for i in range(n):
        a, b, c = out[i, 0], out[i, 1], out[i, 2]
        mid = 0.5 * (a + c)
        radius = np.hypot(0.5 * (a - c), b)
        low, high = mid - radius, mid + radius
        gap = high - low if high > low else 1.0
        scale = 1.0 if low >= 0.0 else (0.0 if high <= 0.0 else high / gap)
        shift = low if (low < 0.0 and high > 0.0) else 0.0
        out[i, 0] = a * scale - scale * shift
        out[i, 1] = b * scale
        out[i, 2] = c * scale - scale * shift


class Layout(NamedTuple):
    """Offsets of z's blocks and of the general rows (as :class:`.subproblem.Layout`)."""

    nx: int
    delta1: int
    delta2: int
    delta3: int
    sigma: int
    sigma_c: int
    nz: int
    row_risk: int
    row_robot_risk: int
    row_move: int
    row_spacing: int
    row_clearance: int
    rows: int


@njit(cache=True)
def layout(n, m, r, h, p, c):
    nx = 2 * n
    delta2 = nx + m
    delta3 = delta2 + r
    sigma = delta3 + h
    row_robot_risk = m + r
    row_move = row_robot_risk + h
    row_spacing = row_move + n
    row_clearance = row_spacing + p
    return Layout(nx, nx, delta2, delta3, sigma, sigma + 1, sigma + 1 + (1 if c else 0), m,
                  row_robot_risk, row_move, row_spacing, row_clearance, row_clearance + c)


@njit(cache=True)
def structure(lay, n, m, r, h, pairs, clearance_robots):
    """The structural nonzeros of the general rows (rows × nz) and of P (nz × nz): what OSQP's
    fixed sparsity is built from (:func:`.qp_kernel.pattern`)."""
    mask_a = np.zeros((lay.rows, lay.nz), np.bool_)
    mask_p = np.zeros((lay.nz, lay.nz), np.bool_)
    for j in range(m):
        mask_a[j, :lay.nx] = True
        mask_a[j, lay.delta1 + j] = True
    if r:
        mask_a[lay.row_risk, :lay.nx] = True
        mask_a[lay.row_risk, lay.delta2] = True
        mask_p[lay.delta2, lay.delta2] = True
    for i in range(h):
        mask_a[lay.row_robot_risk + i, 2 * i: 2 * i + 2] = True
        mask_a[lay.row_robot_risk + i, lay.delta3 + i] = True
        mask_p[lay.delta3 + i, lay.delta3 + i] = True
    for i in range(n):
        mask_a[lay.row_move + i, 2 * i: 2 * i + 2] = True
        mask_p[2 * i: 2 * i + 2, 2 * i: 2 * i + 2] = True
    for q in range(pairs.shape[0]):
        row = lay.row_spacing + q
        i, k = pairs[q, 0], pairs[q, 1]
        mask_a[row, 2 * i: 2 * i + 2] = True
        mask_a[row, 2 * k: 2 * k + 2] = True
        mask_a[row, lay.sigma] = True
    for q in range(clearance_robots.shape[0]):
        row = lay.row_clearance + q
        i = clearance_robots[q]
        mask_a[row, 2 * i: 2 * i + 2] = True
        mask_a[row, lay.sigma_c] = True
    return pattern(mask_a, mask_p)


@njit(cache=True)
def assemble(pr, t, s, x, lay, pairs, mu, trust, nu, reach, curv, normals_at, shift, scaled,
             pinned, p, q, a, lower, upper, z_lo, z_hi):
    """The QP at x (terms in slot ``s``) into dense P, q, A, its row bounds and z's bounds, as
    :meth:`.scp.SCPController._qp_data` and :class:`.subproblem.OsqpSubproblem` lay it out;
    ``scaled``: σ̃ = ν·σ in the spacing and clearance rows (OSQP's tolerances then stay at the
    scale of the objective's gradients); ``pinned`` robots (N) do not move; ``shift`` (N×2,
    zeros but in a correction) moves the spacing and clearance rows by the radial pull it
    stands for."""
    prm, flags = pr.params, pr.flags
    n, m = x.shape[0], t.f.shape[1]
    tie = prm[TIE]
    p[:] = 0.0
    q[:] = 0.0
    a[:] = 0.0
    lower[:] = -INFINITY
    upper[:] = INFINITY
    z_lo[:] = 0.0
    z_hi[:] = INFINITY
    for i in range(n):
        ox, oy = x[i, 0] - pr.x0[i, 0], x[i, 1] - pr.x0[i, 1]
        radius = np.sqrt(ox * ox + oy * oy)
        on = radius > 1e-9
        safe = radius if on else 1.0
        ux, uy = (ox / safe, oy / safe) if on else (0.0, 0.0)
        c = mu[i] / safe if on else 0.0
        p[2 * i, 2 * i] = c * (1.0 - ux * ux) + 2.0 * tie + curv[i, 0]
        p[2 * i, 2 * i + 1] = c * (0.0 - ux * uy) + curv[i, 1]
        p[2 * i + 1, 2 * i] = p[2 * i, 2 * i + 1]
        p[2 * i + 1, 2 * i + 1] = c * (1.0 - uy * uy) + 2.0 * tie + curv[i, 2]
        q[2 * i] = 2.0 * tie * ox
        q[2 * i + 1] = 2.0 * tie * oy
        row = lay.row_move + i
        a[row, 2 * i] = ux
        a[row, 2 * i + 1] = uy
        upper[row] = reach[i] - radius if on else INFINITY
        z_lo[2 * i] = max(-trust, -reach[i] - ox)
        z_lo[2 * i + 1] = max(-trust, -reach[i] - oy)
        z_hi[2 * i] = min(trust, reach[i] - ox)
        z_hi[2 * i + 1] = min(trust, reach[i] - oy)
        if pinned[i]:
            z_lo[2 * i] = z_lo[2 * i + 1] = z_hi[2 * i] = z_hi[2 * i + 1] = 0.0
    for j in range(m):
        for i in range(n):
            a[j, 2 * i] = t.grad_f[s, j, i, 0]
            a[j, 2 * i + 1] = t.grad_f[s, j, i, 1]
        a[j, lay.delta1 + j] = -1.0
        upper[j] = pr.rho1[j] - t.f[s, j]
        q[lay.delta1 + j] = prm[W1] * prm[DELTA]
    if flags[HAS_SOG]:
        row = lay.row_risk
        for i in range(n):
            a[row, 2 * i] = t.grad_g[s, i, 0]
            a[row, 2 * i + 1] = t.grad_g[s, i, 1]
        a[row, lay.delta2] = -1.0
        upper[row] = prm[RHO2] - t.g[s]
        p[lay.delta2, lay.delta2] = 2.0 * prm[W2] / prm[DELTA]
    if flags[ROBOT_RISK_ROWS]:
        for i in range(n):
            row = lay.row_robot_risk + i
            a[row, 2 * i] = t.grad_log_h[s, i, 0]
            a[row, 2 * i + 1] = t.grad_log_h[s, i, 1]
            a[row, lay.delta3 + i] = -1.0
            upper[row] = (min(prm[LOG_RHO3] - t.log_h[s, i], INFINITY) if pr.bounded[i]
                          else INFINITY)
            p[lay.delta3 + i, lay.delta3 + i] = 2.0 * prm[W3] / prm[DELTA]
    for k in range(pairs.shape[0]):
        i, j = pairs[k, 0], pairs[k, 1]
        sx = normals_at[i, 0] - normals_at[j, 0]
        sy = normals_at[i, 1] - normals_at[j, 1]
        length = np.sqrt(sx * sx + sy * sy)
        if length > 1e-12:
            nx_, ny_ = sx / max(length, 1e-12), sy / max(length, 1e-12)
        else:
            nx_, ny_ = 1.0, 0.0
        row = lay.row_spacing + k
        a[row, 2 * i] = nx_
        a[row, 2 * i + 1] = ny_
        a[row, 2 * j] = -nx_
        a[row, 2 * j + 1] = -ny_
        a[row, lay.sigma] = 1.0 / nu if scaled else 1.0
        current = nx_ * (x[i, 0] - x[j, 0]) + ny_ * (x[i, 1] - x[j, 1])
        lower[row] = prm[D_N] - current
        if pr.model.flags[3] != 0:
            lower[row] -= nx_ * (shift[i, 0] - shift[j, 0]) + ny_ * (shift[i, 1] - shift[j, 1])
    q[lay.sigma] = 1.0 if scaled else nu
    rows = pr.model.row_robot
    if rows.shape[0]:
        cap = 0.0
        for k in range(rows.shape[0]):
            i = rows[k]
            row = lay.row_clearance + k
            a[row, 2 * i] = t.grad_clearance[s, k, 0]
            a[row, 2 * i + 1] = t.grad_clearance[s, k, 1]
            a[row, lay.sigma_c] = 1.0 / nu if scaled else 1.0
            lower[row] = pr.model.row_bound[k] - t.clearance[s, k]
            lower[row] -= (t.grad_clearance[s, k, 0] * shift[i, 0]
                           + t.grad_clearance[s, k, 1] * shift[i, 1])
            cap = max(cap, lower[row])
        q[lay.sigma_c] = 1.0 if scaled else nu
        z_hi[lay.sigma_c] = cap * nu if scaled else cap


@njit(cache=True)
def predicted_decrease(pr, t, s, lay, pairs, p, a, lower, upper, dx, nu, x):
    """m(0) − m(dx) for the QP's own model of the merit (its Hessian less the tie-break, plus
    the exact tie-break), as :meth:`.scp.SCPController._predicted_decrease`."""
    prm, flags = pr.params, pr.flags
    n, m = x.shape[0], t.f.shape[1]
    tie = prm[TIE]
    before = after = 0.0
    for j in range(m):
        f_new = t.f[s, j] + a[j, :lay.nx] @ dx
        before += max(0.0, t.f[s, j] - pr.rho1[j])
        after += max(0.0, f_new - pr.rho1[j])
    value = prm[W1] * prm[DELTA] * (before - after)
    if flags[HAS_SOG]:
        g = t.g[s]
        g_new = g + a[lay.row_risk, :lay.nx] @ dx
        value += prm[W2] / prm[DELTA] * (max(0.0, g - prm[RHO2]) ** 2
                                         - max(0.0, g_new - prm[RHO2]) ** 2)
    if flags[ROBOT_RISK_ROWS]:
        total = 0.0
        for i in range(n):
            row = lay.row_robot_risk + i
            rhs = upper[row]
            lhs = a[row, 2 * i] * dx[2 * i] + a[row, 2 * i + 1] * dx[2 * i + 1]
            b, c = max(0.0, -rhs), max(0.0, lhs - rhs)
            total += b * b - c * c
        value += (2.0 * prm[W3] / prm[DELTA]) / 2.0 * total
    if pairs.shape[0]:
        worst_before = -np.inf
        worst_after = -np.inf
        for k in range(pairs.shape[0]):
            row = lay.row_spacing + k
            i, j = pairs[k, 0], pairs[k, 1]
            lhs = (a[row, 2 * i] * (dx[2 * i] - dx[2 * j])
                   + a[row, 2 * i + 1] * (dx[2 * i + 1] - dx[2 * j + 1]))
            worst_before = max(worst_before, lower[row])
            worst_after = max(worst_after, lower[row] - lhs)
        value += nu * (max(0.0, worst_before) - max(0.0, worst_after))
    rows = pr.model.row_robot
    if rows.shape[0]:
        worst_before = -np.inf
        worst_after = -np.inf
        for k in range(rows.shape[0]):
            row = lay.row_clearance + k
            i = rows[k]
            lhs = a[row, 2 * i] * dx[2 * i] + a[row, 2 * i + 1] * dx[2 * i + 1]
            worst_before = max(worst_before, lower[row])
            worst_after = max(worst_after, lower[row] - lhs)
        value += nu * (max(0.0, worst_before) - max(0.0, worst_after))
    quad = 0.0
    steps = 0.0
    offsets = 0.0
    moved = 0.0
    for i in range(n):
        d0, d1 = dx[2 * i], dx[2 * i + 1]
        quad += (d0 * (p[2 * i, 2 * i] * d0 + p[2 * i, 2 * i + 1] * d1)
                 + d1 * (p[2 * i + 1, 2 * i] * d0 + p[2 * i + 1, 2 * i + 1] * d1))
        steps += d0 * d0 + d1 * d1
        ox, oy = x[i, 0] - pr.x0[i, 0], x[i, 1] - pr.x0[i, 1]
        offsets += ox * ox + oy * oy
        moved += (ox + d0) ** 2 + (oy + d1) ** 2
    curvature_term = quad - 2.0 * tie * steps
    return value - 0.5 * curvature_term + tie * (offsets - moved)


@njit(cache=True)
def reach_of(pr):
    """d_m,i capped where a robot could reach past every target and robot with room to spare
    (as :meth:`.scp.SCPController._reach`)."""
    x0, mean = pr.x0, pr.model.mean
    span = 0.0
    for c in range(2):
        low = min(x0[:, c].min(), mean[:, c].min())
        high = max(x0[:, c].max(), mean[:, c].max())
        span = max(span, high - low)
    n = x0.shape[0]
    cap = 2.0 * span + n * pr.params[D_N] + 20.0 * pr.params[SPREAD] + 100.0
    reach = np.empty(n)
    for i in range(n):
        reach[i] = min(pr.move_limit[i], cap)
    return reach


@njit(cache=True)
def screened_pairs(pr, reach):
    """Pairs i < k that can come within d_n this step."""
    x0 = pr.x0
    n = x0.shape[0]
    count = 0
    keep = np.zeros((n * (n - 1) // 2, 2), np.int64)
    for i in range(n):
        for k in range(i + 1, n):
            gx, gy = x0[i, 0] - x0[k, 0], x0[i, 1] - x0[k, 1]
            if np.sqrt(gx * gx + gy * gy) < pr.params[D_N] + (reach[i] + reach[k]) + 1e-9:
                keep[count, 0] = i
                keep[count, 1] = k
                count += 1
    return keep[:count].copy()


@njit(cache=True)
def trial_into(pr, t, s, x, dx, moved, out):
    """x + dx pulled radially onto the move disc, into ``out``; among obstacles each robot
    that this leaves breaking a clearance row that x (its terms in slot ``s``) keeps, to
    rounding, pulled back towards x_i along its step into every half-plane of its rows that
    x keeps (as :meth:`.scp.SCPController._trial`)."""
    n = x.shape[0]
    for i in range(n):
        moved[i, 0] = x[i, 0] + dx[2 * i]
        moved[i, 1] = x[i, 1] + dx[2 * i + 1]
    project(pr, moved, out)
    model = pr.model
    rows, bound = model.row_robot, model.row_bound
    if rows.shape[0] == 0:
        return
    rounding = 1e-12 * max(1.0, np.max(np.abs(pr.x0)))
    broken = np.zeros(n, np.bool_)
    for k in range(rows.shape[0]):
        i = rows[k]
        if t.clearance[s, k] - bound[k] >= -rounding:
            value, _, _ = signed_distance(model.center, model.half, model.radius, model.axes,
                                          model.row_obstacle[k], out[i, 0], out[i, 1])
            if value < bound[k]:
                broken[i] = True
    for i in range(n):
        if not broken[i]:
            continue
        sx, sy = out[i, 0] - x[i, 0], out[i, 1] - x[i, 1]
        fraction = 1.0
        for k in range(rows.shape[0]):
            margin = t.clearance[s, k] - bound[k]
            if rows[k] != i or margin < -rounding:
                continue
            slope = t.grad_clearance[s, k, 0] * sx + t.grad_clearance[s, k, 1] * sy
            if slope < 0.0:
                fraction = min(fraction, max(margin, 0.0) / -slope)
        out[i, 0] = x[i, 0] + fraction * sx
        out[i, 1] = x[i, 1] + fraction * sy


@njit(cache=True)
def in_transition(pr, t, s):
    """Whether a visibility term of the program is in transition at slot ``s`` (as
    :meth:`.scp.SCPController._in_transition`): |κ(d_ijo − m)| below log 19 for a robot with
    a working sensor, or |κ(d_ijo + m)| for a bounded robot while the per-robot risk rows are
    on, over the obstacles that count for it."""
    model = pr.model
    kappa, margin, edge = model.visibility[0], model.visibility[1], model.visibility[2]
    sight, counts, gain = t.sight[s], model.counts, model.gain
    n, m, count = sight.shape[0], sight.shape[1], sight.shape[2]
    risk_rows = pr.flags[ROBOT_RISK_ROWS] != 0
    for i in range(n):
        seeing = False
        for k in range(gain.shape[1]):
            seeing = seeing or gain[i, k] > 0.0
        risky = risk_rows and pr.bounded[i]
        if not (seeing or risky):
            continue
        for j in range(m):
            for o in range(count):
                if not counts[i, o]:
                    continue
                d = sight[i, j, o]
                if seeing and abs(kappa * (d - margin)) < edge:
                    return True
                if risky and abs(kappa * (d + margin)) < edge:
                    return True
    return False


class Solver(NamedTuple):
    """The QP backend and its settings: OSQP's loose and tight settings structs and DAQP's."""

    backend: int
    osqp_loose: np.ndarray
    osqp_tight: np.ndarray
    daqp: np.ndarray


@njit(cache=True)
def scp_step(pr, solver, out_x, info):
    """One step of the SCP (:meth:`.scp.SCPController._iterate`): x into ``out_x``; ``info`` =
    [iterations, QP solves, time in OSQP, ADMM iterations, of them tight, screened pairs,
    clearance rows]; returns CONVERGED, MAX_ITERATIONS, SOLVER_ERROR, BAD_START or
    INTERRUPTED_STEP."""
    prm, flags = pr.params, pr.flags
    x0 = pr.x0
    n, m = x0.shape[0], pr.rho1.shape[0]
    r = 1 if flags[HAS_SOG] else 0
    h = n if flags[ROBOT_RISK_ROWS] else 0
    rows = pr.model.row_robot
    obstacles = pr.model.flags[3] != 0
    t = _terms(pr, 4)
    nu = 10.0 * (1.0 + prm[W1] * prm[DELTA] * m + prm[W2] / prm[DELTA]
                 + (prm[W3] / prm[DELTA] if flags[ROBOT_RISK_ROWS] else 0.0))
    reach = reach_of(pr)
    widest = reach.max()
    pairs = screened_pairs(pr, reach)
    info[:] = 0.0
    info[5] = pairs.shape[0]
    info[6] = rows.shape[0]
    first = np.int64(0)  # a literal argument would compile every callee once more
    evaluate_into(pr.model, x0, t, first)
    best = merit(pr, t, first, x0, nu)
    out_x[:] = x0
    if best == 0.0:
        return CONVERGED  # slacks, spacing violation and tie-break all 0: a global optimum

    # The start: the best by merit of x0, the warm start and the steepest-descent point;
    # among obstacles, x0 and each of them with the robots whose clearance is out of reach at
    # their best points, and none that breaks the clearance rows more than x0 does.
    cur = first
    grad = np.empty((n, 2))
    objective_gradient(pr, t, first, grad)
    candidates = np.empty((4, n, 2))
    candidates[0] = x0
    slots = 1
    if flags[HAS_START]:
        project(pr, pr.x_start, candidates[1])
        slots = 2
    for i in range(n):
        norm = np.sqrt(grad[i, 0] ** 2 + grad[i, 1] ** 2)
        step = reach[i] / (norm if norm > 0 else 1.0)
        candidates[slots, i, 0] = x0[i, 0] - step * grad[i, 0]
        candidates[slots, i, 1] = x0[i, 1] - step * grad[i, 1]
    project(pr, candidates[slots], candidates[slots])
    slots += 1
    escapes = pr.escape_robot
    if escapes.shape[0]:
        for c in range(slots - 1, -1, -1):
            candidates[c + 1] = candidates[c]
            for e in range(escapes.shape[0]):
                candidates[c + 1, escapes[e]] = pr.escape_point[e]
        slots += 1
    limit = clearance_violation(pr, t, first) if obstacles else 0.0
    for c in range(1, slots):
        evaluate_into(pr.model, candidates[c], t, c)
        value = merit(pr, t, c, candidates[c], nu)
        if obstacles and clearance_violation(pr, t, c) > limit:
            value = np.inf
        if value < best:
            best, cur = value, c
    x = candidates[cur].copy()
    if not np.isfinite(best):
        return BAD_START
    pinned = np.zeros(n, np.bool_)
    if escapes.shape[0] and cur > 0:
        for e in range(escapes.shape[0]):
            pinned[escapes[e]] = True
    spare = [c for c in range(4) if c != cur]
    tri, alt = spare[0], spare[1]

    lay = layout(n, m, r, h, pairs.shape[0], rows.shape[0])
    shape = structure(lay, n, m, r, h, pairs, rows)
    p = np.zeros((lay.nz, lay.nz))
    q = np.zeros(lay.nz)
    a = np.zeros((lay.rows, lay.nz))
    lower, upper = np.zeros(lay.rows), np.zeros(lay.rows)
    z_lo, z_hi = np.zeros(lay.nz), np.zeros(lay.nz)
    z = np.zeros(lay.nz)
    y = np.zeros(lay.rows + lay.nz)
    z2 = np.zeros(lay.nz)
    y2 = np.zeros(lay.rows + lay.nz)
    state = np.array([0, 1], np.int64)
    counters = np.zeros(3)
    duals = np.zeros(lay.row_move)
    move_duals = np.zeros(n)
    mu = np.zeros(n)
    curv = np.zeros((n, 3))
    have_curvature = False
    trust = widest
    trial = np.empty((n, 2))
    alternative = np.empty((n, 2))
    moved = np.empty((n, 2))
    still = np.zeros((n, 2))
    pull = np.zeros((n, 2))
    solver_error = converged = stalled = interrupted = False
    failures = iterations = qp_solves = 0
    tolerance = prm[TOL]
    NO, YES = np.bool_(False), np.bool_(True)  # not literals (see ``first``)
    cap = 1.0 / pr.model.visibility[0]

    for iteration in range(1, flags[MAX_ITER] + 1):
        iterations = iteration
        if obstacles and trust > cap and in_transition(pr, t, cur):
            trust = cap
        if not np.any(mu):
            objective_gradient(pr, t, cur, grad)
            for i in range(n):
                ox, oy = x[i, 0] - x0[i, 0], x[i, 1] - x0[i, 1]
                radius = max(np.sqrt(ox * ox + oy * oy), 1e-12)
                mu[i] = max(0.0, -(ox / radius * grad[i, 0] + oy / radius * grad[i, 1]))
        if not have_curvature:
            curvature(pr, t, cur, trust, duals, NO, curv)
            have_curvature = True
        code = _qp(pr, t, cur, x, lay, pairs, shape, mu, trust, nu, reach, curv, x, still,
                   solver, state, counters, NO, pinned, p, q, a, lower, upper, z_lo, z_hi, z, y)
        qp_solves += 1
        ok = code == FINISHED or code == UNFINISHED
        predicted = 0.0
        if ok:
            predicted = predicted_decrease(pr, t, cur, lay, pairs, p, a, lower, upper,
                                           z[:lay.nx], nu, x)
            if predicted < -tolerance * max(1.0, abs(best)) and solver.backend == OSQP:
                # Worse than dx = 0 in its own model: solved again to the tight tolerance.
                code = _qp(pr, t, cur, x, lay, pairs, shape, mu, trust, nu, reach, curv, x,
                           still, solver, state, counters, YES, pinned, p, q, a, lower, upper,
                           z_lo, z_hi, z, y)
                qp_solves += 1
                ok = code == FINISHED or code == UNFINISHED
                if ok:
                    predicted = predicted_decrease(pr, t, cur, lay, pairs, p, a, lower, upper,
                                                   z[:lay.nx], nu, x)
        if code == INTERRUPTED:
            interrupted = True
            break
        if not ok:
            failures += 1
            if failures >= 3:
                solver_error = True
                break
            trust *= 0.25
            continue
        if predicted <= tolerance * max(1.0, abs(best)):
            if code == FINISHED:
                converged = True
                break
            trust *= 0.25
            if trust < 1e-10:
                stalled = True
                break
            continue
        for k in range(lay.row_move):
            duals[k] = max(0.0, y[k])
        for i in range(n):
            move_duals[i] = max(0.0, y[lay.row_move + i])
        trial_into(pr, t, cur, x, z, moved, trial)
        evaluate_into(pr.model, trial, t, tri)
        trial_merit = merit(pr, t, tri, trial, nu)
        broken = obstacles and (
            spacing_violation(pr, trial) > max(spacing_violation(pr, x), 1e-12)
            or clearance_violation(pr, t, tri) > max(clearance_violation(pr, t, cur), 1e-12))
        correct = broken or (not obstacles and pairs.shape[0] > 0 and (
            spacing_violation(pr, trial) > max(spacing_violation(pr, x), 1e-12)))
        if correct:
            # Among obstacles the rows are moved by the radial pull onto the move disc (the
            # QP's point kept them); else the spacing rows are linearised at the trial.
            if broken:
                for i in range(n):
                    moved[i, 0] = x[i, 0] + z[2 * i]
                    moved[i, 1] = x[i, 1] + z[2 * i + 1]
                project(pr, moved, pull)
                pull -= moved
            code = _qp(pr, t, cur, x, lay, pairs, shape, mu, trust, nu, reach, curv,
                       x if broken else trial, pull if broken else still, solver, state,
                       counters, NO, pinned, p, q, a, lower, upper, z_lo, z_hi, z2, y2)
            qp_solves += 1
            if code == INTERRUPTED:
                interrupted = True
                break
            if code == FINISHED or code == UNFINISHED:
                trial_into(pr, t, cur, x, z2, moved, alternative)
                evaluate_into(pr.model, alternative, t, alt)
                alternative_merit = merit(pr, t, alt, alternative, nu)
                if alternative_merit < trial_merit:
                    trial, alternative = alternative, trial
                    tri, alt = alt, tri
                    trial_merit = alternative_merit
        ratio = (best - trial_merit) / predicted
        step_length = np.max(np.abs(trial - x))
        if ratio >= 0.1:
            x, trial = trial, x
            best = trial_merit
            cur, tri = tri, cur
            curvature(pr, t, cur, trust, duals, YES, curv)
            mu[:] = move_duals
            if ratio > 0.75 and step_length >= 0.5 * trust:
                trust = min(2.0 * trust, 2.0 * widest)
            if step_length < 1e-10:
                converged = True
                break
        else:
            trust = 0.25 * min(trust, max(step_length, 1e-3 * trust))
            if trust < 1e-10:
                stalled = True
                break

    osqp_release(state)
    out_x[:] = x
    info[0] = iterations
    info[1] = qp_solves
    info[2] = counters[0]
    info[3] = counters[1]
    info[4] = counters[2]
    if interrupted:
        return INTERRUPTED_STEP
    if solver_error:
        return SOLVER_ERROR
    if stalled or not converged:
        return MAX_ITERATIONS
    return CONVERGED


@njit(cache=True)
def _qp(pr, t, s, x, lay, pairs, shape, mu, trust, nu, reach, curv, normals_at, shift, solver,
        state, counters, tight, pinned, p, q, a, lower, upper, z_lo, z_hi, z, y):
    """Assemble and solve one QP; an OSQP solve that does not finish with σ scaled is set up
    afresh with σ itself (:meth:`.subproblem.OsqpSubproblem.solve`)."""
    scaled = solver.backend == OSQP and state[1] == 1
    assemble(pr, t, s, x, lay, pairs, mu, trust, nu, reach, curv, normals_at, shift, scaled,
             pinned, p, q, a, lower, upper, z_lo, z_hi)
    if solver.backend == DAQP:
        return daqp_solve_qp(solver.daqp, p, q, a, lower, upper, z_lo, z_hi, z, y,
                             np.zeros(lower.size + z_lo.size, np.int64))
    code = osqp_solve_qp(state, counters, solver.osqp_loose, solver.osqp_tight, solver.daqp,
                         shape, p, q, a, lower, upper, z_lo, z_hi, tight, z, y)
    if code == FINISHED or code == INTERRUPTED or code == REFUSED or not scaled:
        return FAILED if code == REFUSED else code
    osqp_release(state)
    state[1] = 0
    assemble(pr, t, s, x, lay, pairs, mu, trust, nu, reach, curv, normals_at, shift,
             state[1] == 1, pinned, p, q, a, lower, upper, z_lo, z_hi)
    code = osqp_solve_qp(state, counters, solver.osqp_loose, solver.osqp_tight, solver.daqp,
                         shape, p, q, a, lower, upper, z_lo, z_hi, tight, z, y)
    return FAILED if code == REFUSED else code
