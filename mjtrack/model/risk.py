"""Target risk fields φ_j and immunity π_j (MODEL.md §5)."""

import numpy as np


def risk_peak(c: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """The largest value of φ_j, c_j / (2π·sqrt(det Σ_j)); it must not exceed 1."""
    return c / (2.0 * np.pi * np.sqrt(np.linalg.det(sigma)))


def _offsets(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    return points[:, None, :] - centres[None, :, :]


def _mahalanobis(offsets: np.ndarray, sigma_inv: np.ndarray) -> np.ndarray:
    return np.einsum("ija,jab,ijb->ij", offsets, sigma_inv, offsets)


def risk_field(
    points: np.ndarray, centres: np.ndarray, c: np.ndarray, sigma: np.ndarray
) -> np.ndarray:
    """φ_j(x_i) = c_j / (2π·sqrt(det Σ_j)) · exp(−½ (x_i − e_j)ᵀ Σ_j⁻¹ (x_i − e_j)).

    ``points`` N×p, ``centres`` M×p (the target positions e_j); the result is N×M, the
    probability that target j detects a robot at x_i.
    """
    quad = _mahalanobis(_offsets(points, centres), np.linalg.inv(sigma))
    return risk_peak(c, sigma)[None, :] * np.exp(-0.5 * quad)


def immunity(
    points: np.ndarray, centres: np.ndarray, c: np.ndarray, sigma: np.ndarray
) -> np.ndarray:
    """π_j(x_i) = −log φ_j(x_i) = −log(c_j / (2π·sqrt(det Σ_j))) + ½ dᵀ Σ_j⁻¹ d, d = x_i − e_j.

    Computed in this closed form rather than as −log(φ) so that it stays exact far from the
    target, where φ underflows. N×M.
    """
    quad = _mahalanobis(_offsets(points, centres), np.linalg.inv(sigma))
    return -np.log(risk_peak(c, sigma))[None, :] + 0.5 * quad


def immunity_gradient(points: np.ndarray, centres: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """∇_{x_i} π_j = Σ_j⁻¹ (x_i − e_j), N×M×p."""
    return np.einsum("jab,ijb->ija", np.linalg.inv(sigma), _offsets(points, centres))
