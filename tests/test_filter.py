"""The team Kalman filter against a hand-written update and the program's information form."""

import numpy as np

from mjtrack.estimation import TeamKalmanFilter
from mjtrack.generate import random_problem
from mjtrack.model.sensors import SensorCatalogue, measurements
from mjtrack.model.tracking import posterior_covariance

SENSORS = SensorCatalogue(h=np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]),
                          w=np.array([1.8, 1.2, 0.9]), lam=np.array([0.1, 0.2, 0.05]))


def hand_update(mean, cov, z, gamma, robots, sensors):
    """Textbook Kalman update, written out without filterpy: K = P Hᵀ (H P Hᵀ + R)⁻¹."""
    rows, variances = [], []
    for i, row in enumerate(gamma):
        r = np.linalg.norm(robots[i] - mean)
        for kind in np.flatnonzero(row):
            rows.append(sensors.h[kind])
            variances.append(1.0 / (sensors.w[kind] * np.exp(-sensors.lam[kind] * r)))
    if not rows:
        return mean, cov
    h, big_r = np.array(rows), np.diag(variances)
    gain = cov @ h.T @ np.linalg.inv(h @ cov @ h.T + big_r)
    return mean + gain @ (z - h @ mean), (np.eye(2) - gain @ h) @ cov


def make_filter(mean, cov, q=0.5):
    m = len(mean)
    return TeamKalmanFilter(mean, cov, np.tile(np.eye(2), (m, 1, 1)),
                            np.tile(q * np.eye(2), (m, 1, 1)), SENSORS)


def test_predict_matches_hand_computation():
    transition = np.array([[[1.0, 0.1], [0.0, 0.9]]])
    filt = TeamKalmanFilter([[1.0, 2.0]], [np.diag([0.5, 0.7])], transition,
                            [0.2 * np.eye(2)], SENSORS)
    mean, cov = filt.predicted()
    a = transition[0]
    assert np.allclose(mean[0], a @ [1.0, 2.0], atol=1e-14)
    assert np.allclose(cov[0], a @ np.diag([0.5, 0.7]) @ a.T + 0.2 * np.eye(2), atol=1e-14)
    assert np.allclose(filt.mean, [[1.0, 2.0]])


def sample(gamma, sensors, robots, targets, rng):
    """Measurements with a fresh standard normal for every (robot, target, type)."""
    noise = rng.standard_normal((len(robots), len(targets), sensors.count))
    return measurements(gamma, sensors, robots, targets, noise)


def test_measurements_are_the_model_written_out():
    gamma = np.array([[1, 0, 1], [0, 1, 0]], dtype=np.int8)
    robots, truth = np.array([[3.0, 4.0], [-1.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 2.0]])
    noise = np.arange(12.0).reshape(2, 2, 3) / 10.0
    y = measurements(gamma, SENSORS, robots, truth, noise)
    for j in range(2):
        rows = []
        for i in range(2):
            r = np.hypot(*(robots[i] - truth[j]))
            for kind in np.flatnonzero(gamma[i]):
                variance = 1.0 / (SENSORS.w[kind] * np.exp(-SENSORS.lam[kind] * r))
                rows.append(SENSORS.h[kind] @ truth[j] + noise[i, j, kind] * np.sqrt(variance))
        assert np.allclose(y[j], rows, rtol=0, atol=1e-14)


def test_update_matches_hand_written_kalman_update_with_failed_sensors(rng):
    robots = np.array([[-3.0, -4.0], [3.0, -4.0], [0.0, 5.0]])
    gamma = np.array([[1, 1, 1], [0, 1, 0], [0, 0, 0]], dtype=np.int8)
    truth = np.array([[0.2, 0.1], [4.0, 0.5]])
    filt = make_filter([[0.0, 0.0], [4.2, 0.4]], [np.eye(2), 2 * np.eye(2)])
    filt.predict()
    prior_mean, prior_cov = filt.mean.copy(), filt.cov.copy()
    z = sample(gamma, SENSORS, robots, truth, rng)
    assert all(len(zj) == 4 for zj in z)
    assert filt.update(gamma, robots, z)
    for j in range(2):
        mean, cov = hand_update(prior_mean[j], prior_cov[j], z[j], gamma, robots, SENSORS)
        assert np.allclose(filt.mean[j], mean, atol=1e-12)
        assert np.allclose(filt.cov[j], cov, atol=1e-12)
        assert np.allclose(filt.cov[j], filt.cov[j].T, atol=0)
        assert np.all(np.linalg.eigvalsh(filt.cov[j]) > 0)


def test_no_working_sensor_is_prediction_only(rng):
    robots = np.array([[0.0, 0.0]])
    gamma = np.zeros((1, 3), dtype=np.int8)
    filt = make_filter([[1.0, 1.0]], [np.eye(2)])
    filt.predict()
    before = filt.mean.copy(), filt.cov.copy()
    assert not filt.update(gamma, robots, sample(gamma, SENSORS, robots, np.zeros((1, 2)),
                                                  rng))
    assert np.array_equal(filt.mean, before[0]) and np.array_equal(filt.cov, before[1])
    assert np.allclose(filt.cov, 1.5 * np.eye(2))


def test_a_sensor_whose_noise_leaves_double_precision_is_left_out(rng):
    """A robot 20 km from the estimate has R = 1/(w·e^{−λr}) beyond double precision for
    every sensor: its rows carry no information (R → ∞, K → 0), and the update is the
    hand-written one from the near robot alone, finite (it was NaN, a divergence at step 0
    of a run with a large initial_cov)."""
    near, far = np.array([[0.0, 1.0]]), np.array([[20000.0, 0.0]])
    robots = np.vstack([near, far])
    gamma = np.array([[0, 0, 1], [1, 1, 1]], dtype=np.int8)
    filt = make_filter([[0.0, 0.0]], [np.eye(2)])
    filt.predict()
    prior_mean, prior_cov = filt.mean.copy(), filt.cov.copy()
    with np.errstate(divide="ignore"):
        z = sample(gamma, SENSORS, robots, np.zeros((1, 2)), rng)
    assert filt.update(gamma, robots, z)
    mean, cov = hand_update(prior_mean[0], prior_cov[0], z[0][:1], gamma[:1], near, SENSORS)
    assert np.all(np.isfinite(filt.cov)) and np.all(np.isfinite(filt.mean))
    assert np.allclose(filt.mean[0], mean, atol=1e-12)
    assert np.allclose(filt.cov[0], cov, atol=1e-12)
    only_far = make_filter([[0.0, 0.0]], [np.eye(2)])
    only_far.predict()
    assert not only_far.update(gamma[1:], far, [z[0][1:]])
    assert np.array_equal(only_far.cov[0], prior_cov[0])


def test_information_form_equals_filter_covariance(rng):
    for _ in range(20):
        problem = random_problem(rng, int(rng.integers(1, 6)), int(rng.integers(1, 4)),
                                 paper_sensors=False, failed_fraction=0.3)
        filt = TeamKalmanFilter(problem.target_mean, problem.target_cov, problem.transition,
                                np.zeros_like(problem.target_cov), problem.sensors)
        x = problem.robots + rng.normal(size=problem.robots.shape)
        z = sample(problem.gamma, problem.sensors, x, problem.target_mean, rng)
        filt.update(problem.gamma, x, z)
        expected = posterior_covariance(x, problem.gamma, problem.sensors, problem.target_mean,
                                        problem.prior_information)
        assert np.allclose(filt.cov, expected, atol=1e-10, rtol=0)


def test_measurement_noise_has_the_model_variance():
    rng = np.random.default_rng(7)
    gamma = np.array([[1, 0, 1]], dtype=np.int8)
    robots, truth = np.array([[3.0, 4.0]]), np.array([[0.0, 0.0]])
    samples = np.array([sample(gamma, SENSORS, robots, truth, rng)[0]
                        for _ in range(20000)])
    expected = 1.0 / (SENSORS.w[[0, 2]] * np.exp(-SENSORS.lam[[0, 2]] * 5.0))
    assert np.allclose(samples.mean(axis=0), 0.0, atol=4 * np.sqrt(expected / 20000).max())
    assert np.allclose(samples.var(axis=0), expected, rtol=0.05)


def test_a_kept_prediction_is_never_stale(rng):
    """The prediction is kept for the posterior it was made from: after an update, or after
    the estimate is changed in place or replaced, it is made again from the new posterior."""
    robots = np.array([[-3.0, -4.0], [3.0, -4.0]])
    gamma = np.array([[1, 1, 1], [0, 1, 0]], dtype=np.int8)
    filt = make_filter([[0.0, 0.0], [4.2, 0.4]], [np.eye(2), 2 * np.eye(2)])

    def fresh():
        other = make_filter(filt.mean, filt.cov)
        return other.predicted()

    first = filt.predicted()
    assert not first[0].flags.writeable and not first[1].flags.writeable
    filt.predict()
    assert np.array_equal(filt.mean, first[0]) and np.array_equal(filt.cov, first[1])
    filt.update(gamma, robots, sample(gamma, SENSORS, robots, np.zeros((2, 2)), rng))
    for change in (lambda: None, lambda: filt.mean.__setitem__((0, 0), 9.0),
                   lambda: setattr(filt, "cov", 3.0 * filt.cov)):
        change()
        for got, expected in zip(filt.predicted(), fresh(), strict=True):
            assert np.array_equal(got, expected)
