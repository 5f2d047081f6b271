"""The tracking-error quantity of the program: the posterior the team would get at x (MODEL.md §4).

    P_j(x) = ( (P_j⁻)⁻¹ + Σ_i H_ijᵀ R_ij⁻¹(x_i, ê_j⁻) H_ij )⁻¹,     f_j(x) = Tr P_j(x).

Among obstacles (MODEL.md §13) each pair's information is weighted by the soft visibility
v_ij(x_i) of :mod:`mjtrack.model.visibility`: R⁻¹_ijl ← v_ij·R⁻¹_ijl. A robot flying at a
height z_i above the targets (MODEL.md §14) measures over the 3-D slant range
ρ_ij = √(‖x_i − ê_j‖² + z_i²) (:func:`mjtrack.model.sensors.slant_range`); for ground robots
(z_i = 0) ρ_ij is the planar distance, bit for bit.

2×2 matrices are held as symmetric components (:mod:`mjtrack.model.sym2`): the posterior of
every target is a few vectorised flops, not M calls of a general inverse.
"""

from dataclasses import dataclass

import numpy as np

from mjtrack.model import sym2
from mjtrack.model.sensors import SensorCatalogue, measurement_information


def robot_target_geometry(x: np.ndarray, target_mean: np.ndarray,
                          height: np.ndarray | None = None):
    """Ranges r_ij = ‖x_i − ê_j‖ (N×M) and their gradients u_ij = ∂r_ij/∂x_i =
    (x_i − ê_j)/r_ij (N×M×p, unit offsets); with ``height`` (z_i, N) the slant ranges
    ρ_ij = √(‖x_i − ê_j‖² + z_i²) of MODEL.md §14 and u_ij = (x_i − ê_j)/ρ_ij, of length
    ‖x_i − ê_j‖/ρ_ij ≤ 1.

    Where the range is 0 (a ground robot exactly on an estimate) u_ij is 0: MODEL.md §8 takes
    the subgradient 0 of exp(−λ r) there, and nothing downstream may divide by r.
    """
    offsets = x[:, None, :] - target_mean[None, :, :]
    return distances_and_units(offsets, height)


def distances_and_units(offsets: np.ndarray, height: np.ndarray | None = None):
    """r_ij and u_ij (as :func:`robot_target_geometry`) from the offsets x_i − ê_j (N×M×p)
    and, for robots above the targets, their heights z_i (N; None: ground robots)."""
    squares = offsets[..., 0] * offsets[..., 0] + offsets[..., 1] * offsets[..., 1]
    distances = np.sqrt(squares if height is None else squares + (height * height)[:, None])
    safe = np.where(distances > 0.0, distances, 1.0)
    units = offsets / safe[..., None]
    return distances, units


def posterior(distances: np.ndarray, gain: np.ndarray, lam: np.ndarray, outer: np.ndarray,
              prior: np.ndarray, visibility: np.ndarray | None = None):
    """P_j(x) as components (M×3) and the information weights W_ijl (N×M×U).

    ``distances`` are the ranges r_ij (N×M; slant ranges for robots above the targets),
    ``gain`` is Γ_il·w_l (N×U), ``outer`` h_lᵀh_l (U×3) and ``prior`` (P_j⁻)⁻¹ (M×3), all in
    :mod:`~mjtrack.model.sym2` components; W_ijl = Γ_il·w_l·exp(−λ_l r_ij), times v_ij
    (N×M) when ``visibility`` is given (MODEL.md §13).
    """
    weights = measurement_information(gain[:, None, :], lam, distances[:, :, None])
    if visibility is not None:
        weights = weights * visibility[:, :, None]
    return sym2.inverse(prior + weights.sum(axis=0) @ outer), weights


@dataclass(frozen=True)
class TrackingTerms:
    """What f_j, its gradient and its Hessian blocks share at one x: the ranges r_ij and their
    gradients u_ij (N×M, N×M×p; :func:`robot_target_geometry`), P_j(x) as components (M×3)
    and the information weights W_ijl (N×M×U)."""

    distances: np.ndarray
    units: np.ndarray
    cov: np.ndarray
    weights: np.ndarray

    @property
    def f(self) -> np.ndarray:
        """f_j(x) = Tr P_j(x) (M)."""
        return sym2.trace(self.cov)


def tracking_terms(offsets: np.ndarray, gain: np.ndarray, lam: np.ndarray, outer: np.ndarray,
                   prior: np.ndarray, visibility: np.ndarray | None = None,
                   height: np.ndarray | None = None) -> TrackingTerms:
    """The :class:`TrackingTerms` at the offsets x_i − ê_j (N×M×p) for robots at heights
    ``height`` above the targets (N; None: ground robots); the other arguments as
    :func:`posterior`."""
    distances, units = distances_and_units(offsets, height)
    cov, weights = posterior(distances, gain, lam, outer, prior, visibility)
    return TrackingTerms(distances, units, cov, weights)


def tracking_gradient(terms: TrackingTerms, lam: np.ndarray, outer: np.ndarray,
                      grad_log_visibility: np.ndarray | None = None) -> np.ndarray:
    """∂f_j/∂x_i (M×N×p). From dP = −P dΛ P and ∂W_ijl/∂x_i = −λ_l W_ijl u_ij (u_ij = ∂r_ij/∂x_i,
    the unit offset, or for a robot above the targets the slant range's gradient):

        ∂f_j/∂x_i = Σ_l λ_l · W_ijl · (h_l P_j² h_lᵀ) · u_ij,   h_l P² h_lᵀ = Tr(P² h_lᵀh_l);

    with visibility (MODEL.md §13), ∂W_ijl/∂x_i gains W_ijl ∇log v_ij, and with
    ``grad_log_visibility`` (∇_{x_i} log v_ij, N×M×p) the gradient gains
    −Σ_l W_ijl (h_l P_j² h_lᵀ) ∇log v_ij.
    """
    sensitivity = sym2.pairing(sym2.square(terms.cov)) @ outer.T
    scale = np.einsum("ijl,jl->ji", terms.weights * lam, sensitivity)
    grad = scale[:, :, None] * terms.units.transpose(1, 0, 2)
    if grad_log_visibility is None:
        return grad
    seen = visibility_sensitivity(terms, outer, sensitivity)
    return grad + seen[:, :, None] * grad_log_visibility.transpose(1, 0, 2)


def visibility_sensitivity(terms: TrackingTerms, outer: np.ndarray,
                           sensitivity: np.ndarray | None = None) -> np.ndarray:
    """∂f_j/∂log v_ij = −Σ_l W_ijl (h_l P_j² h_lᵀ) (M×N), how f_j answers robot i's soft
    visibility of target j (MODEL.md §13; W_ijl carries v_ij): with ∂log v_ij/∂d_ijo =
    κ(1 − σ_ijo), what a controller that linearises d rather than v needs. ``sensitivity``
    is h_l P_j² h_lᵀ (M×U) when the caller has it."""
    if sensitivity is None:
        sensitivity = sym2.pairing(sym2.square(terms.cov)) @ outer.T
    return -np.einsum("ijl,jl->ji", terms.weights, sensitivity)


def tracking_hessian(terms: TrackingTerms, lam: np.ndarray, outer: np.ndarray, *,
                     floor: float = 0.0, grad_log_visibility: np.ndarray | None = None,
                     visibility_curvature: np.ndarray | None = None) -> np.ndarray:
    """The diagonal blocks ∂²f_j/∂x_i² (M×N×3 components); with ``floor`` > 0 the
    tangential term below uses max(r_ij, floor) (f_j is a cone in x_i at r_ij = 0, whose
    tangential curvature s/r has no meaning for a step longer than r).

    With A_ij = Σ_l λ_l W_ijl h_lᵀh_l, B_ij = Σ_l λ_l² W_ijl h_lᵀh_l, ∂f_j/∂x_i = s_ij·u_ij,
    s_ij = Tr(P_j² A_ij) = ∂f_j/∂r_ij, and ∂P_j/∂x_i = u_ij·P_j A_ij P_j:

        ∂²f_j/∂x_i² = (s_ij / r_ij)(I − u_ij u_ijᵀ) + t_ij u_ij u_ijᵀ,
        t_ij = 2 Tr(P_j A_ij P_j² A_ij) − Tr(P_j² B_ij) = ∂²f_j/∂r_ij²,

    the chain rule through r_ij with ∇²r_ij = (I − u_ij u_ijᵀ)/r_ij, which holds for the slant
    range of a robot above the targets as for the planar distance (there |u_ij| < 1);
    0 where the range is 0 (a ground robot on an estimate, where the gradient's subgradient
    is 0).

    Among obstacles (MODEL.md §13) the weights W_ijl carry v_ij, and with g_ij = ∇log v_ij
    (``grad_log_visibility``, N×M×2) and K_ij = −∂²log v_ij/∂x_i² taken with the sight-line
    clearances d linear (``visibility_curvature``, N×M×3, :func:`~mjtrack.model.visibility.
    visibility_curvature`) the blocks gain, with C_ij = Σ_l W_ijl h_lᵀh_l,

        c_ij (u gᵀ + g uᵀ) + e_ij g gᵀ + Tr(P_j² C_ij) K_ij,
        c_ij = Tr(P_j² A_ij) − 2 Tr(P_j² A_ij P_j C_ij),
        e_ij = 2 Tr(P_j² C_ij P_j C_ij) − Tr(P_j² C_ij):

    the Hessian of f_j through log W_ijl = log Γ_il w_l − λ_l r_ij + log v_ij with d_ijo
    linear in x_i (a linearising controller linearises d, not v), not the Hessian of f_j.
    """
    cov, weights, distances = terms.cov, terms.weights, terms.distances
    a = (weights * lam) @ outer
    b = (weights * lam * lam) @ outer
    square = sym2.pairing(sym2.square(cov))
    s = np.einsum("ijc,jc->ij", a, square)
    # Tr(P A P² A) = Tr(P² · A P A)
    t = np.einsum("ijc,jc->ij", 2.0 * sym2.congruence(a, cov[None]) - b, square)
    on = distances > 0.0
    radial = np.where(on, s / np.where(on, np.maximum(distances, floor), 1.0), 0.0)
    uu = sym2.outer(terms.units)
    identity = np.array([1.0, 0.0, 1.0])
    blocks = radial[..., None] * (identity - uu) + t[..., None] * uu
    if grad_log_visibility is not None:
        c = weights @ outer
        apa, cpc = sym2.congruence(a, cov[None]), sym2.congruence(c, cov[None])
        # Tr(P² A P C) with A P C + C P A = (A + C) P (A + C) − A P A − C P C
        mixed = 0.5 * (sym2.congruence(a + c, cov[None]) - apa - cpc)
        cross = s - 2.0 * np.einsum("ijc,jc->ij", mixed, square)
        edge = np.einsum("ijc,jc->ij", 2.0 * cpc - c, square)
        seen = np.einsum("ijc,jc->ij", c, square)
        u, g = terms.units, grad_log_visibility
        symmetric = sym2.pack(2.0 * u[..., 0] * g[..., 0], u[..., 0] * g[..., 1]
                              + u[..., 1] * g[..., 0], 2.0 * u[..., 1] * g[..., 1])
        blocks = (blocks + cross[..., None] * symmetric + edge[..., None] * sym2.outer(g)
                  + seen[..., None] * visibility_curvature)
    return blocks.transpose(1, 0, 2)


def team_tracking_error(offsets: np.ndarray, gain: np.ndarray, lam: np.ndarray,
                        outer: np.ndarray, prior: np.ndarray, *, gradient: bool = False):
    """f_j(x) = Tr P_j(x) (M), and with ``gradient`` also ∂f_j/∂x_i (M×N×p,
    :func:`tracking_gradient`), from the offsets x_i − ê_j (N×M×p) and the components of
    :func:`posterior`."""
    terms = tracking_terms(offsets, gain, lam, outer, prior)
    if not gradient:
        return terms.f
    return terms.f, tracking_gradient(terms, lam, outer)


def posterior_covariance(
    x: np.ndarray,
    gamma: np.ndarray,
    sensors: SensorCatalogue,
    target_mean: np.ndarray,
    prior_information: np.ndarray,
    height: np.ndarray | None = None,
) -> np.ndarray:
    """P_j(x) for every target (M×p×p); ``prior_information`` is (P_j⁻)⁻¹ (M×p×p), ``height``
    the robots' heights above the targets (N; None: ground robots)."""
    distances, _ = robot_target_geometry(x, target_mean, height)
    cov, _ = posterior(distances, gamma * sensors.w, sensors.lam, sensors.outer_components,
                       sym2.components(prior_information))
    return sym2.matrix(cov)


def tracking_error(
    x: np.ndarray,
    gamma: np.ndarray,
    sensors: SensorCatalogue,
    target_mean: np.ndarray,
    prior_information: np.ndarray,
    *,
    gradient: bool = False,
):
    """f_j(x) = Tr P_j(x) (M), and with ``gradient`` also ∂f_j/∂x_i (M×N×p): see
    :func:`team_tracking_error`."""
    return team_tracking_error(x[:, None, :] - target_mean[None, :, :], gamma * sensors.w,
                               sensors.lam, sensors.outer_components,
                               sym2.components(prior_information), gradient=gradient)
