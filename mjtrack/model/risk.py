"""Target risk fields φ_j and immunity π_j (MODEL.md §5).

φ_j is written once, as π_j: φ_j = exp(−π_j) with π_j in closed form (exact far from the
target, where φ underflows). The fast forms take Σ_j⁻¹ as symmetric 2×2 components
(:mod:`mjtrack.model.sym2`) and the offsets x_i − e_j, so that a problem computes them once.
"""

import numpy as np

from mjtrack.model import sym2


def risk_peak(c: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """The largest value of φ_j, c_j / (2π·sqrt(det Σ_j)); it must not exceed 1."""
    return c / (2.0 * np.pi * np.sqrt(sym2.det(sym2.components(sigma))))


def offsets(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """d_ij = x_i − e_j (N×M×p)."""
    return points[:, None, :] - centres[None, :, :]


def mahalanobis(d: np.ndarray, sigma_inv: np.ndarray) -> np.ndarray:
    """d_ijᵀ Σ_j⁻¹ d_ij (N×M) for offsets d (N×M×2) and Σ_j⁻¹ components (M×3)."""
    dx, dy = d[..., 0], d[..., 1]
    return sigma_inv[:, 0] * dx * dx + 2.0 * sigma_inv[:, 1] * dx * dy + sigma_inv[:, 2] * dy * dy


def immunity_from_offsets(d: np.ndarray, log_peak: np.ndarray,
                          sigma_inv: np.ndarray) -> np.ndarray:
    """π_ij = −log(peak_j) + ½ d_ijᵀ Σ_j⁻¹ d_ij (N×M), ``log_peak`` = log(c_j/(2π√det Σ_j))."""
    return 0.5 * mahalanobis(d, sigma_inv) - log_peak


def immunity_gradient_from_offsets(d: np.ndarray, sigma_inv: np.ndarray) -> np.ndarray:
    """∇_{x_i} π_j = Σ_j⁻¹ d_ij (N×M×p)."""
    dx, dy = d[..., 0], d[..., 1]
    out = np.empty(d.shape)
    out[..., 0] = sigma_inv[:, 0] * dx + sigma_inv[:, 1] * dy
    out[..., 1] = sigma_inv[:, 1] * dx + sigma_inv[:, 2] * dy
    return out


def immunity(
    points: np.ndarray, centres: np.ndarray, c: np.ndarray, sigma: np.ndarray
) -> np.ndarray:
    """π_j(x_i) = −log φ_j(x_i) = −log(c_j / (2π·sqrt(det Σ_j))) + ½ dᵀ Σ_j⁻¹ d, d = x_i − e_j.

    Computed in this closed form rather than as −log(φ) so that it stays exact far from the
    target, where φ underflows. N×M.
    """
    sigma_inv = sym2.inverse(sym2.components(sigma))
    return immunity_from_offsets(offsets(points, centres), np.log(risk_peak(c, sigma)),
                                 sigma_inv)


def risk_field(
    points: np.ndarray, centres: np.ndarray, c: np.ndarray, sigma: np.ndarray
) -> np.ndarray:
    """φ_j(x_i) = c_j / (2π·sqrt(det Σ_j)) · exp(−½ (x_i − e_j)ᵀ Σ_j⁻¹ (x_i − e_j)) = exp(−π_ij).

    ``points`` N×p, ``centres`` M×p (the target positions e_j); the result is N×M, the
    probability that target j detects a robot at x_i.
    """
    return np.exp(-immunity(points, centres, c, sigma))


def immunity_gradient(points: np.ndarray, centres: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """∇_{x_i} π_j = Σ_j⁻¹ (x_i − e_j), N×M×p."""
    return immunity_gradient_from_offsets(offsets(points, centres),
                                          sym2.inverse(sym2.components(sigma)))
