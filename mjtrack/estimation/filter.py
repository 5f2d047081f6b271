"""The team Kalman filter (MODEL.md §4): one filter per target, P = P_1 ⊕ … ⊕ P_M.

Built on filterpy's functional ``predict``/``update``; filterpy's update is the Joseph form
P = (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ, which keeps P symmetric positive definite.
"""

import numpy as np
from filterpy.kalman import predict as kf_predict
from filterpy.kalman import update as kf_update

from mjtrack.model.sensors import SensorCatalogue, measurement_information, slant_range
from mjtrack.signals import held


class TeamKalmanFilter:
    """Estimates ê_j, P_j of M planar targets from a team's heterogeneous measurements.

    ``transition`` A_j and ``process_noise`` Q_j (M×p×p) are the filter's motion model; the
    scripted input u_j is unknown to the team (MODEL.md §3), so prediction uses u_j = 0.
    """

    def __init__(self, mean, cov, transition, process_noise, sensors: SensorCatalogue):
        self.mean = np.array(mean, dtype=float)
        self.cov = np.array(cov, dtype=float)
        self.transition = _frozen(transition)
        self.process_noise = _frozen(process_noise)
        self.sensors = sensors
        self._prediction: tuple[bytes, np.ndarray, np.ndarray] | None = None

    @property
    def n_targets(self) -> int:
        return self.mean.shape[0]

    def predicted(self) -> tuple[np.ndarray, np.ndarray]:
        """ê_j⁻ = A_j ê_j, P_j⁻ = A_j P_j A_jᵀ + Q_j, without changing the filter (read-only
        arrays). A closed loop asks twice for the same prediction, for the program of step t
        and as the prior of step t+1: the last one is kept, for the posterior it was made
        from (compared by value, so that any change of ``mean`` or ``cov`` makes a new one)."""
        key = self.mean.tobytes() + self.cov.tobytes()
        if self._prediction is None or self._prediction[0] != key:
            mean = np.empty_like(self.mean)
            cov = np.empty_like(self.cov)
            for j in range(self.n_targets):
                mean[j], cov[j] = kf_predict(self.mean[j], self.cov[j], F=self.transition[j],
                                             Q=self.process_noise[j])
            self._prediction = (key, _frozen(mean), _frozen(cov))
        return self._prediction[1], self._prediction[2]

    def predict(self) -> None:
        mean, cov = self.predicted()
        self.mean, self.cov = mean.copy(), cov.copy()

    def measurement_model(self, gamma: np.ndarray, robots: np.ndarray,
                          height: np.ndarray | None = None):
        """Stacked H and the variances of every working sensor, for every target: R_j is
        diag(``variance[:, j]``), evaluated at the robots' positions and the current estimate
        ê_j (the team does not know e_j).

        Rows are the working (robot i, type l) pairs in row-major order of Γ: robots in
        order, each robot's types in γ_i order (MODEL.md §2), R_ijl = 1 / (w_l·exp(−λ_l·r_ij)),
        r_ij the 3-D slant range for sensors at heights ``height`` above the targets (N; None:
        ground robots, the planar distance; MODEL.md §14).
        Also returns which rows carry information for which target (rows × M): a row whose
        R_ijl is beyond double precision (an estimate so far away that w·e^{−λr} underflows)
        is left out, as R → ∞ leaves it, K → 0. None, None, None without a working sensor.
        """
        robot_index, type_index = np.nonzero(gamma)
        if robot_index.size == 0:
            return None, None, None
        distances = np.linalg.norm(robots[robot_index][:, None, :] - self.mean[None], axis=2)
        if height is not None:
            distances = slant_range(distances, np.asarray(height, dtype=float)[robot_index])
        information = measurement_information(self.sensors.w[type_index][:, None],
                                              self.sensors.lam[type_index][:, None], distances)
        with np.errstate(divide="ignore", over="ignore"):
            variance = 1.0 / information
        return self.sensors.h[type_index], variance, np.isfinite(variance)

    def update(self, gamma: np.ndarray, robots: np.ndarray, measurements,
               visible: np.ndarray | None = None, height: np.ndarray | None = None) -> bool:
        """Fuse ``measurements[j]`` (stacked y_ij, ordered as :meth:`measurement_model`).

        ``visible`` (N×M, None: every pair) says which robots see which targets (MODEL.md
        §13): a blocked pair's rows carry no information (R⁻¹ = 0) and are left out.
        ``height`` (N, None: ground robots) are the sensors' heights above the targets, R
        then taken at the slant range (MODEL.md §14). With no working sensor, or nothing in
        sight, the update is skipped (prediction only); returns whether an update happened.
        """
        h, variance, usable = self.measurement_model(gamma, robots, height)
        if h is None:
            return False
        if visible is not None:
            usable = usable & np.asarray(visible, dtype=bool)[np.nonzero(gamma)[0]]
        updated = False
        # filterpy's update wraps inv(S) in a bare ``except:`` (meant for a scalar S): a Ctrl-C
        # landing there would be lost and the update would go on with K = P Hᵀ ⊘ S, element by
        # element. Held, the Ctrl-C is raised once every target is updated.
        with held():
            for j in range(self.n_targets):
                used, z = usable[:, j], np.asarray(measurements[j])
                if used.all():
                    r, h_j = variance[:, j], h
                elif used.any():
                    z, r, h_j = z[used], variance[used, j], h[used]
                else:
                    continue
                mean, cov = kf_update(self.mean[j], self.cov[j], z, np.diag(r), h_j)
                self.mean[j] = mean
                self.cov[j] = 0.5 * (cov + cov.T)
                updated = True
        return updated


def _frozen(array) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array
