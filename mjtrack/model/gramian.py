"""The safety-aware observability Gramian (SOG) and its trace-inverse (MODEL.md §6).

    O_j(x) = Σ_{k=0}^{T−1} (A_jᵀ)^k [ Σ_i π_j(x_i; ê_j⁻) H_ijᵀ H_ij ] A_j^k,
    g(x)   = Tr(O_Π(x)⁻¹) = Σ_j Tr(O_j(x)⁻¹).
"""

import numpy as np

from mjtrack.model.risk import immunity, immunity_gradient

RANK_TOLERANCE = 1e-9


def transition_powers(transition: np.ndarray, horizon: int) -> np.ndarray:
    """A_j^k for k = 0..T−1 (M×T×p×p)."""
    m, p, _ = transition.shape
    powers = np.empty((m, horizon, p, p))
    powers[:, 0] = np.eye(p)
    for k in range(1, horizon):
        powers[:, k] = powers[:, k - 1] @ transition
    return powers


def horizon_sum(matrices: np.ndarray, powers: np.ndarray) -> np.ndarray:
    """Σ_k (A_jᵀ)^k S A_j^k for S of shape (…, M, p, p) broadcast against M targets."""
    return np.einsum("jkba,...jbc,jkcd->...jad", powers, matrices, powers)


def is_positive_definite(matrix: np.ndarray) -> bool:
    """MODEL.md §7's rank test: smallest eigenvalue > 1e-9·max(1, largest)."""
    eigenvalues = np.linalg.eigvalsh(matrix)
    return bool(eigenvalues[0] > RANK_TOLERANCE * max(1.0, eigenvalues[-1]))


def observable(type_outer_sum: np.ndarray, powers: np.ndarray) -> bool:
    """Whether sensors with Σ hᵀh = ``type_outer_sum`` (p×p) observe every target.

    The unweighted Gramian Σ_k (A_jᵀ)^k (Σ hᵀh) A_j^k must pass the rank test for every j.
    """
    m = powers.shape[0]
    gramians = horizon_sum(np.broadcast_to(type_outer_sum, (m, *type_outer_sum.shape)), powers)
    return all(is_positive_definite(g) for g in gramians)


def sog(
    x: np.ndarray,
    target_mean: np.ndarray,
    risk_c: np.ndarray,
    risk_sigma: np.ndarray,
    weighted_gram: np.ndarray,
) -> np.ndarray:
    """O_j(x) for every target (M×p×p).

    ``weighted_gram`` is Σ_k (A_jᵀ)^k H_iᵀH_i A_j^k per target and robot (M×N×p×p): it does not
    depend on x, so a problem computes it once.
    """
    pi = immunity(x, target_mean, risk_c, risk_sigma)
    return np.einsum("ij,jiab->jab", pi, weighted_gram)


def sog_trace_inverse(
    x: np.ndarray,
    target_mean: np.ndarray,
    risk_c: np.ndarray,
    risk_sigma: np.ndarray,
    weighted_gram: np.ndarray,
    *,
    gradient: bool = False,
):
    """g(x) = Σ_j Tr(O_j(x)⁻¹), and with ``gradient`` also ∂g/∂x_i (N×p).

    From d(O⁻¹) = −O⁻¹ dO O⁻¹ and ∂π_j/∂x_i = Σ_j⁻¹ (x_i − ê_j):

        ∂g/∂x_i = −Σ_j Tr(O_j⁻² G_ji) · Σ_j⁻¹ (x_i − ê_j),   G_ji = Σ_k (A_jᵀ)^k H_iᵀH_i A_j^k.

    A Gramian that is not positive definite makes g = +∞ (gradient 0): the caller decides
    what an unobservable step means; nothing here produces NaN.
    """
    gramians = sog(x, target_mean, risk_c, risk_sigma, weighted_gram)
    if not all(is_positive_definite(o) for o in gramians):
        return (np.inf, np.zeros_like(x)) if gradient else np.inf
    inverse = np.linalg.inv(gramians)
    g = float(np.trace(inverse, axis1=1, axis2=2).sum())
    if not gradient:
        return g
    squared = inverse @ inverse
    coupling = np.einsum("jab,jiba->ij", squared, weighted_gram)
    grad = -np.einsum("ij,ija->ia", coupling, immunity_gradient(x, target_mean, risk_sigma))
    return g, grad
