"""f_j, g and log h_i with their gradients and diagonal Hessian blocks at one x, compiled
(numba, ``cache=True``): MODEL.md §4, §6 and §12, written as the loops over robots i, targets j
and sensor types l that the numpy reference (:mod:`mjtrack.model.tracking`,
:mod:`~mjtrack.model.gramian`, :mod:`~mjtrack.model.robot_risk`) vectorises. 2×2 symmetric
matrices are components (a, b, c) as in :mod:`mjtrack.model.sym2`.

Every kernel writes into arrays the caller owns (nothing is allocated per call), so that the
SCP step (:mod:`mjtrack.controllers.scp_kernel`) can keep an iterate's terms in one slot of its
workspace and accept a trial point by swapping slots. The inputs that do not depend on x (the
team's constants, computed once by :class:`~mjtrack.model.problem.StepProblem`) come as a
:class:`Model` tuple of plain, writable float64 arrays.
"""

from typing import NamedTuple

import numpy as np
from numba import njit

RANK_TOLERANCE = 1e-9
"""MODEL.md §7's rank test, as :data:`mjtrack.model.gramian.RANK_TOLERANCE`."""


class Model(NamedTuple):
    """The x-independent inputs: ê_j⁻ (M×2), Γ_il·w_l (N×U), λ_l (U), h_lᵀh_l (U×3),
    (P_j⁻)⁻¹ (M×3), log(c_j/(2π√det Σ_j)) (M), Σ_j⁻¹ (M×3), G_ji (M×N×3), and
    ``flags`` = [observable, SOG constraint on, per-robot bound on]; ``scale`` = [s]."""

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


class Terms(NamedTuple):
    """What the values, gradients and Hessian blocks at one x share, with a leading slot
    axis (S points kept at once): r_ij (S×N×M), u_ij (S×N×M×2), W_ijl (S×N×M×U), P_j(x)
    (S×M×3), f_j (S×M), ∂f_j/∂x_i (S×M×N×2), π_ij (S×N×M), v_ij = Σ_j⁻¹(x_i − ê_j)
    (S×N×M×2), O_j(x)⁻¹ (S×M×3), g (S), ∂g/∂x_i (S×N×2), log h_i (S×N), the softmax
    weights w_ij (S×N×M) and ∇log h_i (S×N×2)."""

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


def allocate_terms(slots: int, n: int, m: int, u: int) -> Terms:
    """Zeroed :class:`Terms` for ``slots`` points of N robots, M targets, U sensor types."""
    z = np.zeros
    return Terms(z((slots, n, m)), z((slots, n, m, 2)), z((slots, n, m, u)), z((slots, m, 3)),
                 z((slots, m)), z((slots, m, n, 2)), z((slots, n, m)), z((slots, n, m, 2)),
                 z((slots, m, 3)), z(slots), z((slots, n, 2)), z((slots, n)), z((slots, n, m)),
                 z((slots, n, 2)))


@njit(cache=True)
def evaluate_into(model, x, t, s):
    """f_j, g, log h_i and their gradients at x (N×2) into slot ``s`` of the terms ``t``:

        P_j = ((P_j⁻)⁻¹ + Σ_il W_ijl h_lᵀh_l)⁻¹,  W_ijl = Γ_il w_l exp(−λ_l r_ij),
        ∂f_j/∂x_i = Σ_l λ_l W_ijl Tr(P_j² h_lᵀh_l) u_ij                      (MODEL.md §4)
        π_ij = ½ d_ijᵀΣ_j⁻¹d_ij − log peak_j,  O_j = Σ_i π_ij G_ji,  g = Σ_j Tr O_j⁻¹,
        ∂g/∂x_i = −Σ_j Tr(O_j⁻² G_ji) v_ij                                  (MODEL.md §6)
        log h_i = log s + logsumexp_j(−π_ij),  ∇log h_i = −Σ_j w_ij v_ij    (MODEL.md §12)

    u_ij = 0 where a robot sits on an estimate; g = +∞ (and ∂g = 0) where the working sensors
    do not observe the targets or some O_j fails the rank test; log h_i = −∞ (w = 0) for
    s = 0. log h_i is computed only while the per-robot bound is on."""
    mean, gain, lam, outer = model.mean, model.gain, model.lam, model.outer
    n, m, u = x.shape[0], mean.shape[0], lam.shape[0]
    dist, unit, weight = t.distance[s], t.unit[s], t.weight[s]
    cov, f, grad_f = t.cov[s], t.f[s], t.grad_f[s]
    pi, v = t.immunity[s], t.v[s]
    sigma_inv, log_peak = model.sigma_inv, model.log_peak
    for j in range(m):
        ia, ib, ic = model.prior[j, 0], model.prior[j, 1], model.prior[j, 2]
        ea, eb = mean[j, 0], mean[j, 1]
        sa, sb, sc = sigma_inv[j, 0], sigma_inv[j, 1], sigma_inv[j, 2]
        for i in range(n):
            dx, dy = x[i, 0] - ea, x[i, 1] - eb
            r = np.sqrt(dx * dx + dy * dy)
            safe = r if r > 0.0 else 1.0
            dist[i, j] = r
            unit[i, j, 0] = dx / safe
            unit[i, j, 1] = dy / safe
            for k in range(u):
                w = gain[i, k] * np.exp(-lam[k] * r)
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
            for k in range(u):
                sens = qa * outer[k, 0] + 2.0 * qb * outer[k, 1] + qc * outer[k, 2]
                scale += weight[i, j, k] * lam[k] * sens
            grad_f[j, i, 0] = scale * unit[i, j, 0]
            grad_f[j, i, 1] = scale * unit[i, j, 1]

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
    pi, v = t.immunity[s], t.v[s]
    log_h, w, grad = t.log_h[s], t.risk_weight[s], t.grad_log_h[s]
    scale = model.scale[0]
    for i in range(n):
        grad[i, 0] = 0.0
        grad[i, 1] = 0.0
        if scale == 0.0:
            log_h[i] = -np.inf
            for j in range(m):
                w[i, j] = 0.0
            continue
        top = -pi[i, 0]
        for j in range(1, m):
            top = max(top, -pi[i, j])
        total = 0.0
        for j in range(m):
            w[i, j] = np.exp(-pi[i, j] - top)
            total += w[i, j]
        log_h[i] = np.log(scale) + (top + np.log(total))
        for j in range(m):
            w[i, j] /= total
            grad[i, 0] -= w[i, j] * v[i, j, 0]
            grad[i, 1] -= w[i, j] * v[i, j, 1]


@njit(cache=True)
def tracking_hessian_into(model, t, s, floor, out):
    """∂²f_j/∂x_i² (M×N×3 into ``out``) at slot ``s``, as
    :func:`mjtrack.model.tracking.tracking_hessian`: with A_ij = Σ_l λ_l W_ijl h_lᵀh_l,
    B_ij = Σ_l λ_l² W_ijl h_lᵀh_l, s_ij = Tr(P_j² A_ij), t_ij = 2 Tr(P_j A_ij P_j² A_ij) −
    Tr(P_j² B_ij),

        ∂²f_j/∂x_i² = (s_ij / max(r_ij, floor))(I − u_ij u_ijᵀ) + t_ij u_ij u_ijᵀ,

    0 where r_ij = 0."""
    lam, outer = model.lam, model.outer
    cov, weight, dist, unit = t.cov[s], t.weight[s], t.distance[s], t.unit[s]
    m, n, u = cov.shape[0], dist.shape[0], lam.shape[0]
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

        Σ_j w_ij (v_ij v_ijᵀ − Σ_j⁻¹) − ∇log h_i ∇log h_iᵀ."""
    w, v, grad, sigma_inv = t.risk_weight[s], t.v[s], t.grad_log_h[s], model.sigma_inv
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
