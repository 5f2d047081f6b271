"""Heterogeneous, distance-degraded sensors (MODEL.md §1–2), measuring over the 3-D slant range
for robots above the targets (MODEL.md §14)."""

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mjtrack.model import sym2


@dataclass(frozen=True, eq=False)
class SensorCatalogue:
    """The U sensor types of a team.

    ``h`` (U×p) holds the rows h_l, ``w`` and ``lam`` (U) the noise parameters w_l, λ_l of
    R_ijl⁻¹ = w_l · exp(−λ_l ‖x_i − e_j‖).
    """

    h: np.ndarray
    w: np.ndarray
    lam: np.ndarray

    @property
    def count(self) -> int:
        return self.h.shape[0]

    @cached_property
    def outer(self) -> np.ndarray:
        """h_lᵀ h_l for every type (U×p×p)."""
        return np.einsum("la,lb->lab", self.h, self.h)

    @cached_property
    def outer_components(self) -> np.ndarray:
        """h_lᵀ h_l as symmetric 2×2 components (U×3, :mod:`mjtrack.model.sym2`), read-only:
        every step problem of the team shares it."""
        components = sym2.components(self.outer)
        components.setflags(write=False)
        return components


def measurement_information(w, lam, distances):
    """R⁻¹ = w · exp(−λ · r), the information of one scalar measurement at distance r
    (MODEL.md §2); the one place this formula is written. Broadcasts."""
    return w * np.exp(-lam * distances)


def slant_range(distances: np.ndarray, height: np.ndarray | None = None) -> np.ndarray:
    """The range each sensor measures over: the planar distances r_ij = ‖x_i − e_j‖ (N×M)
    themselves for ground robots (``height`` None), else the 3-D slant range
    √(r_ij² + z_i²) of a sensor at height z_i (N) above the targets (MODEL.md §14)."""
    if height is None:
        return distances
    return np.sqrt(distances * distances + (np.asarray(height, dtype=float) ** 2)[:, None])


def robot_gram(gamma: np.ndarray, sensors: SensorCatalogue) -> np.ndarray:
    """H_ijᵀ H_ij = Σ_{l∈γ_i} h_lᵀ h_l for every robot (N×p×p); it does not depend on j."""
    return np.einsum("il,lab->iab", gamma.astype(float), sensors.outer)


def measurements(
    gamma: np.ndarray,
    sensors: SensorCatalogue,
    robots: np.ndarray,
    targets: np.ndarray,
    noise: np.ndarray,
    height: np.ndarray | None = None,
) -> np.ndarray:
    """y_ijl = h_l e_j + ν_ijl, ν_ijl = z_ijl·sqrt(R_ijl), with the TRUE positions (MODEL.md §2):
    R_ijl at the true range, the 3-D slant range for sensors at heights ``height`` above the
    targets (N; None: ground robots, the planar distance; MODEL.md §14).

    ``noise`` holds one standard normal z_ijl for every robot, target and sensor type (N×M×U),
    working or not (MODEL.md §9: the draws must not depend on what the robots do); only the
    working sensors' are used. Row j holds target j's stacked y_ij: robots in order, each
    robot's types in γ_i order, the layout :meth:`TeamKalmanFilter.measurement_model`
    expects (M × number of working sensors).
    """
    distances = slant_range(np.linalg.norm(robots[:, None, :] - targets[None, :, :], axis=2),
                            height)
    information = measurement_information(sensors.w, sensors.lam, distances[:, :, None])
    robot_index, type_index = np.nonzero(gamma)
    clean = (targets @ sensors.h.T)[:, type_index]
    spread = noise[robot_index, :, type_index] / np.sqrt(information[robot_index, :, type_index])
    return clean + spread.T
