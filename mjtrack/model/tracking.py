"""The tracking-error quantity of the program: the posterior the team would get at x (MODEL.md §4).

    P_j(x) = ( (P_j⁻)⁻¹ + Σ_i H_ijᵀ R_ij⁻¹(x_i, ê_j⁻) H_ij )⁻¹,     f_j(x) = Tr P_j(x).
"""

import numpy as np

from mjtrack.model.sensors import SensorCatalogue, information_weights


def robot_target_geometry(x: np.ndarray, target_mean: np.ndarray):
    """Distances r_ij = ‖x_i − ê_j‖ (N×M) and unit offsets u_ij = (x_i − ê_j)/r_ij (N×M×p).

    Where a robot sits exactly on an estimate u_ij is 0: MODEL.md §8 takes the subgradient 0 of
    exp(−λ r) there, and nothing downstream may divide by r.
    """
    offsets = x[:, None, :] - target_mean[None, :, :]
    distances = np.sqrt(np.einsum("ija,ija->ij", offsets, offsets))
    safe = np.where(distances > 0.0, distances, 1.0)
    units = np.where(distances[..., None] > 0.0, offsets / safe[..., None], 0.0)
    return distances, units


def team_information(weights: np.ndarray, sensors: SensorCatalogue) -> np.ndarray:
    """Σ_i H_ijᵀ R_ij⁻¹ H_ij = Σ_i Σ_l W_ijl h_lᵀ h_l for every target (M×p×p)."""
    return np.einsum("ijl,lab->jab", weights, sensors.outer)


def posterior_covariance(
    x: np.ndarray,
    gamma: np.ndarray,
    sensors: SensorCatalogue,
    target_mean: np.ndarray,
    prior_information: np.ndarray,
) -> np.ndarray:
    """P_j(x) for every target (M×p×p); ``prior_information`` is (P_j⁻)⁻¹ (M×p×p)."""
    distances, _ = robot_target_geometry(x, target_mean)
    weights = information_weights(gamma, sensors, distances)
    return np.linalg.inv(prior_information + team_information(weights, sensors))


def tracking_error(
    x: np.ndarray,
    gamma: np.ndarray,
    sensors: SensorCatalogue,
    target_mean: np.ndarray,
    prior_information: np.ndarray,
    *,
    gradient: bool = False,
):
    """f_j(x) = Tr P_j(x) (M), and with ``gradient`` also ∂f_j/∂x_i (M×N×p).

    From dP = −P dΛ P and ∂W_ijl/∂x_i = −λ_l W_ijl u_ij:

        ∂f_j/∂x_i = Σ_l λ_l · W_ijl · (h_l P_j² h_lᵀ) · u_ij.
    """
    distances, units = robot_target_geometry(x, target_mean)
    weights = information_weights(gamma, sensors, distances)
    posterior = np.linalg.inv(prior_information + team_information(weights, sensors))
    f = np.trace(posterior, axis1=1, axis2=2)
    if not gradient:
        return f
    squared = posterior @ posterior
    sensitivity = np.einsum("la,jab,lb->jl", sensors.h, squared, sensors.h)
    scale = np.einsum("ijl,l,jl->ji", weights, sensors.lam, sensitivity)
    return f, scale[:, :, None] * units.transpose(1, 0, 2)
