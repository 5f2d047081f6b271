"""Per-robot risk (MODEL.md §12, an extension beyond the paper).

Robot i's expected detections in one step, h_i(x_i) = s · Σ_j φ_j(x_i; ê⁻_j, Σ_j), and the
bound on its logarithm, a smooth minimum of the robot's immunities π_j = −log φ_j:

    log h_i(x_i) = log s + logsumexp_j(−π_j(x_i))  ≤  log ρ3 + δ3_i.

Everything is computed from the immunities (never as the log of a sum of φ_j, which underflows
to 0 far from the targets), so log h_i and its gradient stay exact at any distance.
"""

import numpy as np

from mjtrack.model import sym2
from mjtrack.model.risk import immunity, immunity_gradient


def log_robot_risk(points: np.ndarray, centres: np.ndarray, c: np.ndarray, sigma: np.ndarray,
                   scale: float, *, gradient: bool = False):
    """log h_i(x_i) = log s + logsumexp_j(−π_j(x_i)) per robot (N), and with ``gradient``
    ∇_{x_i} log h_i (N×p): :func:`log_robot_risk_terms` from the immunities of ``points``
    (N×p) to the targets at ``centres`` (M×p)."""
    log_h, weights = log_robot_risk_terms(immunity(points, centres, c, sigma), scale)
    if not gradient:
        return log_h
    return log_h, log_robot_risk_gradient(weights, immunity_gradient(points, centres, sigma))


def log_robot_risk_terms(pi: np.ndarray, scale: float):
    """log h_i = log s + logsumexp_j(−π_ij) (N) and the softmax weights
    w_ij = φ_j(x_i) / Σ_k φ_k(x_i) (N×M) from the immunities π_ij (N×M), with the largest
    exponent taken out so that nothing underflows. With s = 0 nothing is ever detected:
    log h_i = −∞ and the weights are 0."""
    if scale == 0.0:
        return np.full(pi.shape[0], -np.inf), np.zeros(pi.shape)
    exponent = -pi
    top = exponent.max(axis=1, keepdims=True)
    shifted = np.exp(exponent - top)
    total = shifted.sum(axis=1)
    return np.log(scale) + (top[:, 0] + np.log(total)), shifted / total[:, None]


def log_robot_risk_gradient(weights: np.ndarray, v: np.ndarray) -> np.ndarray:
    """∇_{x_i} log h_i = −Σ_j w_ij Σ_j⁻¹ (x_i − e_j) (N×p; h_i depends on x_i alone), from
    the weights of :func:`log_robot_risk_terms` and v_ij = Σ_j⁻¹ (x_i − e_j) (N×M×p)."""
    return -np.einsum("ij,ija->ia", weights, v)


def robot_risk(log_h: np.ndarray) -> np.ndarray:
    """h_i, the expected detections per step, from log h_i (0 where log h_i = −∞)."""
    return np.exp(log_h)


def robot_risk_slack(log_h: np.ndarray, rho3: float, bounded: np.ndarray) -> np.ndarray:
    """The least slacks δ3_i = max(0, log h_i − log ρ3); 0 where robot i is not ``bounded``
    (no working sensor: nothing left to lose) and where log h_i = −∞ (s = 0)."""
    excess = np.where(bounded, log_h - np.log(rho3), -np.inf)
    return np.maximum(0.0, excess)


def log_robot_risk_hessian_from_terms(weights: np.ndarray, v: np.ndarray, grad: np.ndarray,
                                      sigma_inv: np.ndarray) -> np.ndarray:
    """∂²log h_i/∂x_i² (N×3 symmetric components, :mod:`~mjtrack.model.sym2`), the Hessian of
    a log-sum-exp of −π_j: with the weights w_ij, v_ij = Σ_j⁻¹ (x_i − e_j) (N×M×p), the
    gradient ∇log h_i (N×p) and Σ_j⁻¹ (M×3),

        ∂²log h_i/∂x_i² = Σ_j w_ij (v_ij v_ijᵀ − Σ_j⁻¹) − ∇log h_i ∇log h_iᵀ

    (0 with s = 0, where the weights and the gradient are 0)."""
    return np.einsum("ij,ijc->ic", weights, sym2.outer(v) - sigma_inv[None]) - sym2.outer(grad)
