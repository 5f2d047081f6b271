"""f_j, g and log h_i with their gradients and diagonal Hessian blocks at one x, compiled
(numba, ``cache=True``): MODEL.md §4, §6 and §12, written as the loops over robots i, targets j
and sensor types l that the numpy reference (:mod:`mjtrack.model.tracking`,
:mod:`~mjtrack.model.gramian`, :mod:`~mjtrack.model.robot_risk`) vectorises; among obstacles
(MODEL.md §13) the sight-line clearances d_ijo, the soft visibilities log v_ij (margin +m, in
f_j) and log v⁻_ij (margin −m, in log h_i) and the clearance rows' sd_o(x_i), each with its
gradient (:mod:`.obstacles`, as :mod:`mjtrack.model.visibility`); for robots above the targets
the 3-D slant range of MODEL.md §14. 2×2 symmetric matrices are components (a, b, c) as in
:mod:`mjtrack.model.sym2`.

Every kernel writes into arrays the caller owns (nothing is allocated per call), so that the
SCP step (:mod:`mjtrack.controllers.scp_kernel`) can keep an iterate's terms in one slot of its
workspace and accept a trial point by swapping slots. The inputs that do not depend on x (the
team's constants, computed once by :class:`~mjtrack.model.problem.StepProblem`) come as a
:class:`Model` tuple of plain, writable float64 arrays.
"""

from typing import NamedTuple

import numpy as np
from numba import njit

from .obstacles import log_sigmoid, sight_clearance, signed_distance

RANK_TOLERANCE = 1e-9
"""MODEL.md §7's rank test, as :data:`mjtrack.model.gramian.RANK_TOLERANCE`."""


class Model(NamedTuple):
    """The x-independent inputs: ê_j⁻ (M×2), Γ_il·w_l (N×U), λ_l (U), h_lᵀh_l (U×3),
    (P_j⁻)⁻¹ (M×3), log(c_j/(2π√det Σ_j)) (M), Σ_j⁻¹ (M×3), G_ji (M×N×3), and
    ``flags`` = [observable, SOG constraint on, per-robot bound on, obstacles]; ``scale`` =
    [s]; the robots' heights z_i above the targets (N, 0 for ground robots). The obstacles
    (O = 0 without): the footprints' centres (O×2), half-sizes (O×2), radii (O) and axes R
    (O×2×2), which count for which robot (N×O), ``visibility`` = [κ, m], and the clearance
    rows' robots, obstacles and bounds (K each)."""

    mean: np.ndarray
    gain: np.ndarray
    lam: np.ndarray
    outer: np.ndarray
    prior: np.ndarray
    log_peak: np.ndarray
    sigma_inv: np.ndarray
    gram: np.ndarray
    flags: np.ndarray
    scale: np.ndarray
    height: np.ndarray
    center: np.ndarray
    half: np.ndarray
    radius: np.ndarray
    axes: np.ndarray
    counts: np.ndarray
    visibility: np.ndarray
    row_robot: np.ndarray
    row_obstacle: np.ndarray
    row_bound: np.ndarray


class Terms(NamedTuple):
    """What the values, gradients and Hessian blocks at one x share, with a leading slot
    axis (S points kept at once): r_ij (S×N×M), u_ij (S×N×M×2), W_ijl (S×N×M×U), P_j(x)
    (S×M×3), f_j (S×M), ∂f_j/∂x_i (S×M×N×2), π_ij (S×N×M), v_ij = Σ_j⁻¹(x_i − ê_j)
    (S×N×M×2), O_j(x)⁻¹ (S×M×3), g (S), ∂g/∂x_i (S×N×2), log h_i (S×N), the softmax
    weights w_ij (S×N×M) and ∇log h_i (S×N×2); among obstacles d_ijo (S×N×M×O), ∇d_ijo
    (S×N×M×O×2), log v_ij and log v⁻_ij (S×N×M each) with their gradients (S×N×M×2 each),
    ∇(π_ij − log v⁻_ij) (S×N×M×2), and the clearance rows' sd_o(x_i) (S×K) and ∇sd_o
    (S×K×2)."""

    distance: np.ndarray
    unit: np.ndarray
    weight: np.ndarray
    cov: np.ndarray
    f: np.ndarray
    grad_f: np.ndarray
    immunity: np.ndarray
    v: np.ndarray
    sog_inv: np.ndarray
    g: np.ndarray
    grad_g: np.ndarray
    log_h: np.ndarray
    risk_weight: np.ndarray
    grad_log_h: np.ndarray
    sight: np.ndarray
    grad_sight: np.ndarray
    log_v: np.ndarray
    grad_log_v: np.ndarray
    log_v_minus: np.ndarray
    grad_log_v_minus: np.ndarray
    exposure_gradient: np.ndarray
    clearance: np.ndarray
    grad_clearance: np.ndarray


@njit(cache=True)
def allocate_terms(slots, n, m, u, o, k):
    """Zeroed :class:`Terms` for ``slots`` points of N robots, M targets, U sensor types, O
    obstacles and K clearance rows."""
    z = np.zeros
    return Terms(z((slots, n, m)), z((slots, n, m, 2)), z((slots, n, m, u)), z((slots, m, 3)),
                 z((slots, m)), z((slots, m, n, 2)), z((slots, n, m)), z((slots, n, m, 2)),
                 z((slots, m, 3)), z(slots), z((slots, n, 2)), z((slots, n)), z((slots, n, m)),
                 z((slots, n, 2)), z((slots, n, m, o)), z((slots, n, m, o, 2)),
                 z((slots, n, m)), z((slots, n, m, 2)), z((slots, n, m)), z((slots, n, m, 2)),
                 z((slots, n, m, 2)), z((slots, k)), z((slots, k, 2)))


@njit(cache=True)
def evaluate_into(model, x, t, s):
    """f_j, g, log h_i and their gradients at x (N×2) into slot ``s`` of the terms ``t``:

        P_j = ((P_j⁻)⁻¹ + Σ_il W_ijl h_lᵀh_l)⁻¹,  W_ijl = Γ_il w_l exp(−λ_l r_ij) [· v_ij],
        ∂f_j/∂x_i = Σ_l λ_l W_ijl Tr(P_j² h_lᵀh_l) u_ij
                    [− Σ_l W_ijl Tr(P_j² h_lᵀh_l) ∇log v_ij]                 (MODEL.md §4, §13)
        π_ij = ½ d_ijᵀΣ_j⁻¹d_ij − log peak_j,  O_j = Σ_i π_ij G_ji,  g = Σ_j Tr O_j⁻¹,
        ∂g/∂x_i = −Σ_j Tr(O_j⁻² G_ji) v_ij                                  (MODEL.md §6)
        log h_i = log s + logsumexp_j(−π_ij [+ log v⁻_ij]),
        ∇log h_i = −Σ_j w_ij (v_ij [− ∇log v⁻_ij])                          (MODEL.md §12, §13)

    r_ij = √(‖x_i − ê_j‖² + z_i²) (the slant range of MODEL.md §14, the planar distance for
    z_i = 0) and u_ij = (x_i − ê_j)/r_ij, 0 where r_ij = 0; the bracketed visibility terms
    and the clearance rows' sd_o(x_i) only among obstacles (:func:`visibility_into`); g = +∞
    (and ∂g = 0) where the working sensors do not observe the targets or some O_j fails the
    rank test; log h_i = −∞ (w = 0) for s = 0. log h_i is computed only while the per-robot
    bound is on."""
    mean, gain, lam, outer = model.mean, model.gain, model.lam, model.outer
    n, m, u = x.shape[0], mean.shape[0], lam.shape[0]
    dist, unit, weight = t.distance[s], t.unit[s], t.weight[s]
    cov, f, grad_f = t.cov[s], t.f[s], t.grad_f[s]
    pi, v = t.immunity[s], t.v[s]
    sigma_inv, log_peak, height = model.sigma_inv, model.log_peak, model.height
    obstacles = model.flags[3] != 0
    if obstacles:
        visibility_into(model, x, t, s)
    log_v = t.log_v[s]
    for j in range(m):
        ia, ib, ic = model.prior[j, 0], model.prior[j, 1], model.prior[j, 2]
        ea, eb = mean[j, 0], mean[j, 1]
        sa, sb, sc = sigma_inv[j, 0], sigma_inv[j, 1], sigma_inv[j, 2]
        for i in range(n):
            dx, dy = x[i, 0] - ea, x[i, 1] - eb
            r = np.sqrt(dx * dx + dy * dy + height[i] * height[i])
            safe = r if r > 0.0 else 1.0
            dist[i, j] = r
            unit[i, j, 0] = dx / safe
            unit[i, j, 1] = dy / safe
            seen = np.exp(log_v[i, j]) if obstacles else 1.0
            for k in range(u):
                w = gain[i, k] * np.exp(-lam[k] * r)
                if obstacles:
                    w = w * seen
                weight[i, j, k] = w
                ia += w * outer[k, 0]
                ib += w * outer[k, 1]
                ic += w * outer[k, 2]
            pi[i, j] = 0.5 * (sa * dx * dx + 2.0 * sb * dx * dy + sc * dy * dy) - log_peak[j]
            v[i, j, 0] = sa * dx + sb * dy
            v[i, j, 1] = sb * dx + sc * dy
        det = ia * ic - ib * ib
        pa, pb, pc = ic / det, -ib / det, ia / det
        cov[j, 0], cov[j, 1], cov[j, 2] = pa, pb, pc
        f[j] = pa + pc
        qa, qb, qc = pa * pa + pb * pb, pb * (pa + pc), pb * pb + pc * pc
        for i in range(n):
            scale = 0.0
            total = 0.0
            for k in range(u):
                sens = qa * outer[k, 0] + 2.0 * qb * outer[k, 1] + qc * outer[k, 2]
                scale += weight[i, j, k] * lam[k] * sens
                total += weight[i, j, k] * sens
            grad_f[j, i, 0] = scale * unit[i, j, 0]
            grad_f[j, i, 1] = scale * unit[i, j, 1]
            if obstacles:
                # ∂f_j/∂log v_ij = −Σ_l W_ijl Tr(P_j² h_lᵀh_l), times ∇log v_ij
                grad_f[j, i, 0] += -total * t.grad_log_v[s, i, j, 0]
                grad_f[j, i, 1] += -total * t.grad_log_v[s, i, j, 1]

    _sog_into(model, t, s, n, m)
    if model.flags[2]:
        _log_risk_into(model, t, s, n, m)


@njit(cache=True)
def _sog_into(model, t, s, n, m):
    grad_g, inv = t.grad_g[s], t.sog_inv[s]
    grad_g[:] = 0.0
    t.g[s] = np.inf
    if not model.flags[0]:
        return
    pi, v, gram = t.immunity[s], t.v[s], model.gram
    total = 0.0
    for j in range(m):
        oa = ob = oc = 0.0
        for i in range(n):
            oa += pi[i, j] * gram[j, i, 0]
            ob += pi[i, j] * gram[j, i, 1]
            oc += pi[i, j] * gram[j, i, 2]
        mid = 0.5 * (oa + oc)
        radius = np.hypot(0.5 * (oa - oc), ob)
        if not mid - radius > RANK_TOLERANCE * max(1.0, mid + radius):
            return
        det = oa * oc - ob * ob
        inv[j, 0], inv[j, 1], inv[j, 2] = oc / det, -ob / det, oa / det
        total += inv[j, 0] + inv[j, 2]
    t.g[s] = total
    for j in range(m):
        qa, qb, qc = inv[j, 0], inv[j, 1], inv[j, 2]
        sa, sb, sc = qa * qa + qb * qb, qb * (qa + qc), qb * qb + qc * qc
        for i in range(n):
            coupling = sa * gram[j, i, 0] + 2.0 * sb * gram[j, i, 1] + sc * gram[j, i, 2]
            grad_g[i, 0] -= coupling * v[i, j, 0]
            grad_g[i, 1] -= coupling * v[i, j, 1]


@njit(cache=True)
def _log_risk_into(model, t, s, n, m):
    """log h_i, its softmax weights and gradient; among obstacles on the exponents
    π_ij − log v⁻_ij, whose gradients go to ``exposure_gradient``."""
    v = t.v[s]
    log_h, w, grad = t.log_h[s], t.risk_weight[s], t.grad_log_h[s]
    scale = model.scale[0]
    obstacles = model.flags[3] != 0
    if obstacles:
        exposure, minus = t.exposure_gradient[s], t.grad_log_v_minus[s]
        for i in range(n):
            for j in range(m):
                exposure[i, j, 0] = v[i, j, 0] - minus[i, j, 0]
                exposure[i, j, 1] = v[i, j, 1] - minus[i, j, 1]
        v = exposure
    for i in range(n):
        grad[i, 0] = 0.0
        grad[i, 1] = 0.0
        if scale == 0.0:
            log_h[i] = -np.inf
            for j in range(m):
                w[i, j] = 0.0
            continue
        top = -_exponent(t, s, obstacles, i, 0)
        for j in range(1, m):
            top = max(top, -_exponent(t, s, obstacles, i, j))
        total = 0.0
        for j in range(m):
            w[i, j] = np.exp(-_exponent(t, s, obstacles, i, j) - top)
            total += w[i, j]
        log_h[i] = np.log(scale) + (top + np.log(total))
        for j in range(m):
            w[i, j] /= total
            grad[i, 0] -= w[i, j] * v[i, j, 0]
            grad[i, 1] -= w[i, j] * v[i, j, 1]


@njit(cache=True)
def _exponent(t, s, obstacles, i, j):
    """π_ij, or among obstacles π_ij − log v⁻_ij: −log of robot i's exposure to target j."""
    if obstacles:
        return t.immunity[s, i, j] - t.log_v_minus[s, i, j]
    return t.immunity[s, i, j]


@njit(cache=True)
def visibility_into(model, x, t, s):
    """Among obstacles, at x into slot ``s``: d_ijo and ∇_{x_i} d_ijo for every robot, target
    estimate and obstacle, the soft visibilities (MODEL.md §13) over the obstacles that count
    for robot i,

        log v_ij = Σ_o log σ(κ(d_ijo − m)),  ∇log v_ij = Σ_o κ(1 − σ(κ(d_ijo − m))) ∇d_ijo,

    and log v⁻_ij, its gradient, with −m; and the clearance rows' sd_o(x_i), ∇sd_o(x_i)."""
    mean, counts = model.mean, model.counts
    center, half, radius, axes = model.center, model.half, model.radius, model.axes
    kappa, margin = model.visibility[0], model.visibility[1]
    n, m, count = x.shape[0], mean.shape[0], center.shape[0]
    sight, grad_sight = t.sight[s], t.grad_sight[s]
    log_v, grad_v = t.log_v[s], t.grad_log_v[s]
    log_vm, grad_vm = t.log_v_minus[s], t.grad_log_v_minus[s]
    for i in range(n):
        for j in range(m):
            lv = lvm = gx = gy = gmx = gmy = 0.0
            for o in range(count):
                d, dx, dy = sight_clearance(center, half, radius, axes, o, x[i, 0], x[i, 1],
                                            mean[j, 0], mean[j, 1])
                sight[i, j, o] = d
                grad_sight[i, j, o, 0] = dx
                grad_sight[i, j, o, 1] = dy
                if counts[i, o]:
                    z = kappa * (d - margin)
                    lv += log_sigmoid(z)
                    w = kappa * np.exp(log_sigmoid(-z))
                    gx += w * dx
                    gy += w * dy
                    z = kappa * (d + margin)
                    lvm += log_sigmoid(z)
                    w = kappa * np.exp(log_sigmoid(-z))
                    gmx += w * dx
                    gmy += w * dy
            log_v[i, j] = lv
            grad_v[i, j, 0] = gx
            grad_v[i, j, 1] = gy
            log_vm[i, j] = lvm
            grad_vm[i, j, 0] = gmx
            grad_vm[i, j, 1] = gmy
    rows, grad = t.clearance[s], t.grad_clearance[s]
    for k in range(model.row_robot.shape[0]):
        i = model.row_robot[k]
        rows[k], grad[k, 0], grad[k, 1] = signed_distance(center, half, radius, axes,
                                                          model.row_obstacle[k], x[i, 0],
                                                          x[i, 1])


@njit(cache=True)
def tracking_hessian_into(model, t, s, floor, out):
    """∂²f_j/∂x_i² (M×N×3 into ``out``) at slot ``s``, as
    :func:`mjtrack.model.tracking.tracking_hessian`: with A_ij = Σ_l λ_l W_ijl h_lᵀh_l,
    B_ij = Σ_l λ_l² W_ijl h_lᵀh_l, s_ij = Tr(P_j² A_ij), t_ij = 2 Tr(P_j A_ij P_j² A_ij) −
    Tr(P_j² B_ij),

        ∂²f_j/∂x_i² = (s_ij / max(r_ij, floor))(I − u_ij u_ijᵀ) + t_ij u_ij u_ijᵀ,

    0 where r_ij = 0; among obstacles plus the soft visibility's terms with d linear
    (:func:`_visibility_hessian`)."""
    lam, outer = model.lam, model.outer
    cov, weight, dist, unit = t.cov[s], t.weight[s], t.distance[s], t.unit[s]
    m, n, u = cov.shape[0], dist.shape[0], lam.shape[0]
    obstacles = model.flags[3] != 0
    for j in range(m):
        pa, pb, pc = cov[j, 0], cov[j, 1], cov[j, 2]
        qa, qb, qc = pa * pa + pb * pb, pb * (pa + pc), pb * pb + pc * pc
        for i in range(n):
            aa = ab = ac = ba = bb = bc = 0.0
            for k in range(u):
                lw = lam[k] * weight[i, j, k]
                aa += lw * outer[k, 0]
                ab += lw * outer[k, 1]
                ac += lw * outer[k, 2]
                llw = lam[k] * lw
                ba += llw * outer[k, 0]
                bb += llw * outer[k, 1]
                bc += llw * outer[k, 2]
            s_ij = aa * qa + 2.0 * ab * qb + ac * qc
            r0, r1 = aa * pa + ab * pb, aa * pb + ab * pc
            r2, r3 = ab * pa + ac * pb, ab * pb + ac * pc
            ca, cb, cc = r0 * aa + r1 * ab, r0 * ab + r1 * ac, r2 * ab + r3 * ac
            t_ij = ((2.0 * ca - ba) * qa + 2.0 * (2.0 * cb - bb) * qb + (2.0 * cc - bc) * qc)
            r = dist[i, j]
            radial = s_ij / max(r, floor) if r > 0.0 else 0.0
            ux, uy = unit[i, j, 0], unit[i, j, 1]
            out[j, i, 0] = radial * (1.0 - ux * ux) + t_ij * ux * ux
            out[j, i, 1] = radial * (0.0 - ux * uy) + t_ij * ux * uy
            out[j, i, 2] = radial * (1.0 - uy * uy) + t_ij * uy * uy
            if obstacles:
                _visibility_hessian(model, t, s, i, j, pa, pb, pc, qa, qb, qc, aa, ab, ac,
                                    ca, cb, cc, s_ij, out)


@njit(cache=True)
def _congruence(xa, xb, xc, pa, pb, pc):
    """X P X of symmetric X and P, components (as :func:`mjtrack.model.sym2.congruence`)."""
    r0, r1 = xa * pa + xb * pb, xa * pb + xb * pc
    r2, r3 = xb * pa + xc * pb, xb * pb + xc * pc
    return r0 * xa + r1 * xb, r0 * xb + r1 * xc, r2 * xb + r3 * xc


@njit(cache=True)
def _visibility_hessian(model, t, s, i, j, pa, pb, pc, qa, qb, qc, aa, ab, ac, apa, apb, apc,
                        s_ij, out):
    """Adds to ``out[j, i]`` the soft visibility's part of ∂²f_j/∂x_i² with d linear, as
    :func:`mjtrack.model.tracking.tracking_hessian`: c_ij (u gᵀ + g uᵀ) + e_ij g gᵀ +
    Tr(P_j² C_ij) K_ij, with g = ∇log v_ij, C_ij = Σ_l W_ijl h_lᵀh_l and
    K_ij = Σ_o κ² σ(1 − σ) ∇d_ijo ∇d_ijoᵀ. (P_j and P_j² come as components, A_ij and
    A_ij P_j A_ij too.)"""
    outer, weight = model.outer, t.weight[s]
    wa = wb = wc = 0.0
    for k in range(outer.shape[0]):
        wa += weight[i, j, k] * outer[k, 0]
        wb += weight[i, j, k] * outer[k, 1]
        wc += weight[i, j, k] * outer[k, 2]
    cpa, cpb, cpc = _congruence(wa, wb, wc, pa, pb, pc)
    xa, xb, xc = _congruence(aa + wa, ab + wb, ac + wc, pa, pb, pc)
    ma, mb, mc = 0.5 * (xa - apa - cpa), 0.5 * (xb - apb - cpb), 0.5 * (xc - apc - cpc)
    cross = s_ij - 2.0 * (ma * qa + mb * (2.0 * qb) + mc * qc)
    edge = ((2.0 * cpa - wa) * qa + (2.0 * cpb - wb) * (2.0 * qb) + (2.0 * cpc - wc) * qc)
    seen = wa * qa + wb * (2.0 * qb) + wc * qc
    ka, kb, kc = _visibility_curvature(model, t, s, i, j, model.visibility[1])
    ux, uy = t.unit[s, i, j, 0], t.unit[s, i, j, 1]
    gx, gy = t.grad_log_v[s, i, j, 0], t.grad_log_v[s, i, j, 1]
    out[j, i, 0] += cross * (2.0 * ux * gx)
    out[j, i, 1] += cross * (ux * gy + uy * gx)
    out[j, i, 2] += cross * (2.0 * uy * gy)
    out[j, i, 0] += edge * (gx * gx)
    out[j, i, 1] += edge * (gx * gy)
    out[j, i, 2] += edge * (gy * gy)
    out[j, i, 0] += seen * ka
    out[j, i, 1] += seen * kb
    out[j, i, 2] += seen * kc


@njit(cache=True)
def _visibility_curvature(model, t, s, i, j, margin):
    """K_ij = Σ_o κ² σ_ijo (1 − σ_ijo) ∇d_ijo ∇d_ijoᵀ over the obstacles that count, σ with
    the margin ``margin`` (as :func:`mjtrack.model.visibility.visibility_curvature`)."""
    kappa = model.visibility[0]
    sight, grad = t.sight[s], t.grad_sight[s]
    ka = kb = kc = 0.0
    for o in range(sight.shape[2]):
        if not model.counts[i, o]:
            continue
        z = kappa * (sight[i, j, o] - margin)
        w = kappa * kappa * np.exp(log_sigmoid(z) + log_sigmoid(-z))
        gx, gy = grad[i, j, o, 0], grad[i, j, o, 1]
        ka += w * (gx * gx)
        kb += w * (gx * gy)
        kc += w * (gy * gy)
    return ka, kb, kc


@njit(cache=True)
def sog_hessian_into(model, t, s, out):
    """∂²g/∂x_i² (N×3 into ``out``) at slot ``s``, as
    :func:`mjtrack.model.gramian.sog_hessian` (0 where g = +∞): with Q_j = O_j⁻¹,

        ∂²g/∂x_i² = Σ_j 2 Tr(Q_j G_ji Q_j² G_ji) v_ij v_ijᵀ − Tr(Q_j² G_ji) Σ_j⁻¹."""
    out[:] = 0.0
    if not np.isfinite(t.g[s]):
        return
    inv, v, gram, sigma_inv = t.sog_inv[s], t.v[s], model.gram, model.sigma_inv
    m, n = inv.shape[0], v.shape[0]
    for j in range(m):
        qa, qb, qc = inv[j, 0], inv[j, 1], inv[j, 2]
        sa, sb, sc = qa * qa + qb * qb, qb * (qa + qc), qb * qb + qc * qc
        for i in range(n):
            ga, gb, gc = gram[j, i, 0], gram[j, i, 1], gram[j, i, 2]
            coupling = sa * ga + 2.0 * sb * gb + sc * gc
            r0, r1 = ga * qa + gb * qb, ga * qb + gb * qc
            r2, r3 = gb * qa + gc * qb, gb * qb + gc * qc
            ca, cb, cc = r0 * ga + r1 * gb, r0 * gb + r1 * gc, r2 * gb + r3 * gc
            outer_weight = 2.0 * (ca * sa + 2.0 * cb * sb + cc * sc)
            vx, vy = v[i, j, 0], v[i, j, 1]
            out[i, 0] += outer_weight * vx * vx - coupling * sigma_inv[j, 0]
            out[i, 1] += outer_weight * vx * vy - coupling * sigma_inv[j, 1]
            out[i, 2] += outer_weight * vy * vy - coupling * sigma_inv[j, 2]


@njit(cache=True)
def log_risk_hessian_into(model, t, s, out):
    """∂²log h_i/∂x_i² (N×3 into ``out``) at slot ``s``, as
    :func:`mjtrack.model.robot_risk.log_robot_risk_hessian_from_terms`:

        Σ_j w_ij (v_ij v_ijᵀ − Σ_j⁻¹) − ∇log h_i ∇log h_iᵀ,

    among obstacles with v_ij = ∇(π_ij − log v⁻_ij) and less Σ_j w_ij K⁻_ij, the curvature of
    −log v⁻_ij with d linear (as the numpy model)."""
    w, grad, sigma_inv = t.risk_weight[s], t.grad_log_h[s], model.sigma_inv
    obstacles = model.flags[3] != 0
    v = t.exposure_gradient[s] if obstacles else t.v[s]
    n, m = w.shape[0], w.shape[1]
    for i in range(n):
        a = b = c = 0.0
        for j in range(m):
            vx, vy = v[i, j, 0], v[i, j, 1]
            a += w[i, j] * (vx * vx - sigma_inv[j, 0])
            b += w[i, j] * (vx * vy - sigma_inv[j, 1])
            c += w[i, j] * (vy * vy - sigma_inv[j, 2])
        gx, gy = grad[i, 0], grad[i, 1]
        out[i, 0] = a - gx * gx
        out[i, 1] = b - gx * gy
        out[i, 2] = c - gy * gy
        if obstacles:
            ea = eb = ec = 0.0
            for j in range(m):
                ka, kb, kc = _visibility_curvature(model, t, s, i, j, -model.visibility[1])
                ea += w[i, j] * ka
                eb += w[i, j] * kb
                ec += w[i, j] * kc
            out[i, 0] -= ea
            out[i, 1] -= eb
            out[i, 2] -= ec
