"""The 3-D slant range of MODEL.md §14: a sensor at height z_i above the targets measures over
√(‖x_i − e_j‖² + z_i²), in the program (f_j, its gradient and Hessian blocks; the kernels are
held to these in test_kernels.py), in the simulator's noise and in the filter's R; the risk
fields stay planar; ground robots answer bit for bit as before heights existed."""

from dataclasses import replace

import numpy as np
import pytest
from test_gradients import central_difference, relative_error
from test_hessians import jacobian_blocks

from mjtrack import scenario as scenarios
from mjtrack.estimation import TeamKalmanFilter
from mjtrack.generate import random_problem
from mjtrack.model import sym2
from mjtrack.model.sensors import measurements, slant_range
from mjtrack.sim.streams import RandomStreams
from mjtrack.sim.task import TrackingTask
from mjtrack.sim.world import World


def aloft(seed: int, n: int = 3, m: int = 2, **options):
    rng = np.random.default_rng(seed)
    return random_problem(rng, n, m, robot_height=rng.uniform(0.5, 5.0, n), rho3=1e-2,
                          **options)


def by_hand(problem, x):
    """f_j with R⁻¹ = w·exp(−λ ρ), ρ the slant range, from the information form."""
    sensors, out = problem.sensors, []
    for j in range(problem.n_targets):
        information = np.linalg.inv(problem.target_cov[j])
        for i in range(problem.n_robots):
            rho = np.sqrt(np.sum((x[i] - problem.target_mean[j]) ** 2)
                          + problem.robot_height[i] ** 2)
            for kind in np.flatnonzero(problem.gamma[i]):
                h = sensors.h[kind][:, None]
                information = information + (sensors.w[kind] * np.exp(-sensors.lam[kind] * rho)
                                             * (h @ h.T))
        out.append(np.trace(np.linalg.inv(information)))
    return np.array(out)


@pytest.mark.parametrize("seed", range(6))
def test_tracking_error_measures_over_the_slant_range(seed):
    problem = aloft(seed)
    x = problem.robots + np.random.default_rng(seed).normal(scale=0.3, size=problem.robots.shape)
    assert np.allclose(problem.tracking_error(x), by_hand(problem, x), rtol=1e-12)
    ground = replace(problem, team=replace(problem.team, robot_height=None))
    assert np.all(problem.tracking_error(x) > ground.tracking_error(x))


@pytest.mark.parametrize("seed", range(6))
def test_slant_range_gradient_and_hessian_blocks_against_finite_differences(seed):
    problem = aloft(seed)
    x = problem.robots + np.random.default_rng(seed).normal(scale=0.3, size=problem.robots.shape)
    _, grad = problem.tracking_error(x, gradient=True)
    numeric = central_difference(lambda y: problem.tracking_error(y), x)
    assert relative_error(grad, numeric.transpose(2, 0, 1)) <= 1e-6
    blocks = problem.hessian_blocks(problem.linearise(x))[0]
    numeric = jacobian_blocks(lambda y: problem.tracking_error(y, gradient=True)[1], x)
    assert relative_error(sym2.matrix(blocks), numeric) <= 1e-5


def test_a_robot_right_above_an_estimate_is_smooth_there():
    """Planar distance 0: the slant range is z_i, f_j is smooth (no cone as on the ground),
    its gradient 0 and its Hessian block the isotropic (s/z)·I."""
    problem = aloft(3, n=2, m=1)
    x = problem.robots.copy()
    x[0] = problem.target_mean[0]
    _, grad = problem.tracking_error(x, gradient=True)
    assert np.all(grad[0, 0] == 0.0)
    blocks = sym2.matrix(problem.hessian_blocks(problem.linearise(x))[0])
    numeric = jacobian_blocks(lambda y: problem.tracking_error(y, gradient=True)[1], x)
    assert relative_error(blocks, numeric) <= 1e-5
    assert blocks[0, 0, 0, 1] == 0.0 and blocks[0, 0, 0, 0] == blocks[0, 0, 1, 1] > 0.0


def test_the_risk_fields_stay_planar():
    problem = aloft(4)
    ground = replace(problem, team=replace(problem.team, robot_height=None))
    x = problem.robots + 0.2
    for name in ("robot_risk", "trace_Oinv", "delta3"):
        assert np.array_equal(getattr(problem.evaluate(x), name), getattr(ground.evaluate(x), name))


def test_ground_robots_are_the_planar_program_bit_for_bit():
    problem = random_problem(np.random.default_rng(5), 3, 2, rho3=1e-2)
    zero = replace(problem, team=replace(problem.team, robot_height=np.zeros(3)))
    x = problem.robots + 0.1
    assert problem.evaluate(x).to_json() == zero.evaluate(x).to_json()
    a, b = problem.linearise(x), zero.linearise(x)
    assert np.array_equal(a.grad_f, b.grad_f)
    assert all(np.array_equal(p, q) for p, q in zip(problem.hessian_blocks(a)[:1],
                                                     zero.hessian_blocks(b)[:1], strict=True))


@pytest.mark.parametrize("backend", ["osqp", "daqp"])
def test_scp_and_snopt_agree_on_robots_aloft(backend):
    snopt = pytest.importorskip("mjtrack.controllers.snopt")
    from mjtrack.controllers.scp import SCPController

    for seed in range(4):
        problem = aloft(10 + seed, n=3, m=2)
        mine = SCPController(3, 2, backend=backend).plan(problem)
        theirs = snopt.SnoptController(3, 2).plan(problem)
        reference = theirs.evaluation.objective
        assert mine.status == "optimal"
        assert mine.evaluation.objective <= reference + 1e-6 * max(1.0, abs(reference))


def test_the_simulators_noise_and_the_filters_r_take_the_slant_range():
    rng = np.random.default_rng(6)
    problem = aloft(6)
    sensors, gamma, height = problem.sensors, problem.gamma, problem.robot_height
    robots, targets = problem.robots, problem.target_mean + rng.normal(size=(2, 2))
    noise = np.ones((3, 2, sensors.count))
    y = measurements(gamma, sensors, robots, targets, noise, height)
    planar = np.linalg.norm(robots[:, None] - targets[None], axis=2)
    rho = np.sqrt(planar ** 2 + height[:, None] ** 2)
    assert np.allclose(slant_range(planar, height), rho, rtol=1e-15)
    robot_index, type_index = np.nonzero(gamma)
    for row, (i, kind) in enumerate(zip(robot_index, type_index, strict=True)):
        for j in range(2):
            std = 1.0 / np.sqrt(sensors.w[kind] * np.exp(-sensors.lam[kind] * rho[i, j]))
            assert y[j, row] - sensors.h[kind] @ targets[j] == pytest.approx(std, rel=1e-12)
    kalman = TeamKalmanFilter(problem.target_mean, problem.target_cov, problem.transition,
                              np.tile(np.eye(2), (2, 1, 1)), sensors)
    _, variance, _ = kalman.measurement_model(gamma, robots, height)
    at_estimate = np.sqrt(np.linalg.norm(robots[:, None] - problem.target_mean[None], axis=2) ** 2
                          + height[:, None] ** 2)
    expected = 1.0 / (sensors.w[type_index][:, None]
                      * np.exp(-sensors.lam[type_index][:, None] * at_estimate[robot_index]))
    assert np.allclose(variance, expected, rtol=1e-12)
    assert np.array_equal(measurements(gamma, sensors, robots, targets, noise),
                          measurements(gamma, sensors, robots, targets, noise, None))


def test_the_task_measures_and_filters_at_the_teams_heights():
    """One observation of a team flying 3 m above the targets: the filter's posterior is the
    Kalman update with R at the slant range, computed here by hand."""
    sc = scenarios.load("paper-exp1").with_options(steps=2)
    task = TrackingTask(sc)
    task.team = replace(task.team, robot_height=np.array([3.0, 3.0]))
    world = World(sc.n_robots, sc.n_targets, sc.timestep)
    streams = RandomStreams.from_seed(0)
    task.initialize_episode(world, streams)
    prior_mean, prior_cov = (a.copy() for a in task.filter.predicted())
    check = RandomStreams.from_seed(0)
    noise = check.measurement_noise.standard_normal((2, 2, 3))
    observation = task.observe(world, streams)
    robots, targets = world.robot_positions(), world.target_positions()
    for j in range(2):
        h_rows, values, variances = [], [], []
        for i in range(2):
            truth = np.sqrt(np.sum((robots[i] - targets[j]) ** 2) + 9.0)
            guess = np.sqrt(np.sum((robots[i] - prior_mean[j]) ** 2) + 9.0)
            for kind in range(3):
                h = sc.catalogue().h[kind]
                h_rows.append(h)
                values.append(h @ targets[j] + noise[i, j, kind] / np.sqrt(
                    1.8 * np.exp(-0.1 * truth)))
                variances.append(1.0 / (1.8 * np.exp(-0.1 * guess)))
        h, r = np.array(h_rows), np.diag(variances)
        gain = prior_cov[j] @ h.T @ np.linalg.inv(h @ prior_cov[j] @ h.T + r)
        mean = prior_mean[j] + gain @ (np.array(values) - h @ prior_mean[j])
        assert np.allclose(observation.estimate[j], mean, rtol=1e-9, atol=1e-12)
        cov = (np.eye(2) - gain @ h) @ prior_cov[j]
        assert np.allclose(observation.covariance[j], cov, rtol=1e-9, atol=1e-12)
