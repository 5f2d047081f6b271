"""One episode of the paper's closed loop (MODEL.md §10, Algorithm 1), in MuJoCo.

Per control step t:
1. filter: predict, then update with measurements of the TRUE targets from x_t (MODEL.md §2);
2. controller: the program of §8 from x0 = x_t with ê⁻, P⁻ predicted for t+1, Γ and Δ → x;
3. robots drive to x while the targets move along their paths, both through velocity
   actuators over one control period → x_{t+1}, e_{t+1} as MuJoCo reports them;
4. failures (§9) at (x_{t+1}, e_{t+1}) → Γ;
5. Δ recomputed.
One seeded ``numpy.random.Generator`` drives measurement noise, failures and target motion.
"""

import time
from collections.abc import Callable

import numpy as np

from mjtrack.controllers.base import Controller
from mjtrack.estimation import TeamKalmanFilter
from mjtrack.model.margin import sensing_margin
from mjtrack.model.risk import risk_field
from mjtrack.model.sensors import sample_measurements
from mjtrack.paths import scripted_inputs
from mjtrack.scenario import Scenario
from mjtrack.sim.log import EpisodeLog
from mjtrack.sim.world import World

MOVE_TOLERANCE = 1e-7


def apply_failures(gamma: np.ndarray, robots: np.ndarray, targets: np.ndarray,
                   scenario: Scenario, rng: np.random.Generator, step: int) -> list:
    """MODEL.md §9: target j detects robot i with probability min(1, s·φ_j(x_i; e_j)); each
    detection disables one of robot i's working sensors, chosen uniformly. Mutates ``gamma``;
    returns the events (step, robot, sensor, target)."""
    c = np.array([t.risk_c for t in scenario.targets])
    sigma = np.array([t.risk_sigma for t in scenario.targets])
    probability = np.minimum(1.0, scenario.failure_scale * risk_field(robots, targets, c, sigma))
    detected = rng.random(probability.shape) < probability
    events = []
    for i, j in zip(*np.nonzero(detected), strict=True):
        working = np.flatnonzero(gamma[i])
        if working.size:
            lost = int(rng.choice(working))
            gamma[i, lost] = 0
            events.append((step, int(i), lost, int(j)))
    return events


def admissible(problem, x) -> str:
    """'' when x is a usable answer, else why not."""
    x = np.asarray(x)
    if x.shape != problem.robots.shape:
        return f"x has shape {x.shape}, expected {problem.robots.shape}"
    if not np.all(np.isfinite(x)):
        return "x holds NaN or infinity"
    excess = float(problem.move_excess(x).max())
    if excess > MOVE_TOLERANCE:
        return f"x breaks the move limit by {excess:.3g}"
    return ""


def run_episode(scenario: Scenario, controller: Controller, controller_name: str = "",
                progress: Callable[[int], None] | None = None) -> EpisodeLog:
    """Run ``scenario.steps`` control steps; Ctrl-C stops cleanly and keeps the steps done."""
    rng = np.random.default_rng(scenario.seed)
    n, m, k_steps = scenario.n_robots, scenario.n_targets, scenario.steps
    sensors = scenario.catalogue()
    world = World(n, m, scenario.timestep)
    world.reset(scenario.robot_starts(), scenario.target_starts())
    prior_cov = np.tile(scenario.initial_cov * np.eye(2), (m, 1, 1))
    initial_mean = np.array([rng.multivariate_normal(e, p) for e, p in
                             zip(scenario.target_starts(), prior_cov, strict=True)])
    transition = np.array([t.transition for t in scenario.targets])
    kalman = TeamKalmanFilter(initial_mean, prior_cov, transition,
                              np.array([t.filter_q for t in scenario.targets]), sensors)
    inputs = np.stack([scripted_inputs(t, k_steps, rng) for t in scenario.targets], axis=1)
    noise_root = np.array([np.linalg.cholesky(t.process_noise) for t in scenario.targets])
    gamma_deploy = scenario.gamma_deploy()
    gamma = gamma_deploy.copy()
    controller.reset()

    record = {name: [] for name in ("robots", "targets", "planned", "estimate", "covariance",
                                    "predicted_mean", "predicted_cov", "gamma", "delta",
                                    "objective", "trace_P", "trace_Oinv", "solve_time",
                                    "physics_time", "filter_time", "controller_time",
                                    "states", "status", "error", "motion", "motion_time")}
    failures: list = []
    template = None

    def observe():
        record["robots"].append(world.robot_positions())
        record["targets"].append(world.target_positions())
        record["gamma"].append(gamma.copy())
        record["states"].append(world.get_state())

    observe()
    record["motion"].append(world.data.qpos[None].copy())
    record["motion_time"].append(np.array([world.data.time]))
    powers = None
    interrupted = False
    try:
        for t in range(k_steps):
            x_t, e_t = record["robots"][-1], record["targets"][-1]
            started = time.perf_counter()
            kalman.predict()
            kalman.update(gamma, x_t, sample_measurements(gamma, sensors, x_t, e_t, rng))
            mean, cov = kalman.predicted()
            filtered = time.perf_counter()

            problem = scenario.step_problem(x_t, gamma.copy(), mean, cov)
            if template is None:
                template = problem.to_dict()
                powers = problem.transition_powers
            if t == 0:
                record["delta"].append(problem.sensing_margin)
            error = ""
            try:
                result = controller.plan(problem)
                error = result.error or admissible(problem, result.x)
            except Exception as exc:  # noqa: BLE001 - a controller's fault must not stop the run
                result, error = None, f"{type(exc).__name__}: {exc}"
            if error:
                planned = problem.robots.copy()
                evaluation = problem.evaluate(planned)
                status, solve_time = "controller_error", float("nan")
            else:
                planned, evaluation = result.x, result.evaluation
                status, solve_time = result.status, result.solve_time_s
            planned_at = time.perf_counter()

            target_goals = (np.einsum("jab,jb->ja", transition, e_t) + inputs[t]
                            + np.einsum("jab,jb->ja", noise_root, rng.standard_normal((m, 2))))
            motion_time, motion = world.drive(planned, target_goals, scenario.substeps)
            driven = time.perf_counter()

            record["planned"].append(planned)
            record["estimate"].append(kalman.mean.copy())
            record["covariance"].append(kalman.cov.copy())
            record["predicted_mean"].append(mean)
            record["predicted_cov"].append(cov)
            record["objective"].append(evaluation.objective)
            record["trace_P"].append(evaluation.trace_P)
            record["trace_Oinv"].append(evaluation.trace_Oinv)
            record["solve_time"].append(solve_time)
            record["status"].append(status)
            record["error"].append(error)
            record["motion"].append(motion)
            record["motion_time"].append(motion_time)
            failures += apply_failures(gamma, world.robot_positions(), world.target_positions(),
                                       scenario, rng, t)
            observe()
            record["delta"].append(
                scenario.program.delta if scenario.program.delta is not None
                else sensing_margin(gamma, gamma_deploy, sensors.outer, powers))
            record["filter_time"].append(filtered - started)
            record["controller_time"].append(planned_at - filtered)
            record["physics_time"].append(driven - planned_at)
            if progress is not None:
                progress(t + 1)
    except KeyboardInterrupt:
        interrupted = True
        done = len(record["planned"])
        for name in ("robots", "targets", "gamma", "states"):
            del record[name][done + 1:]
        for name in ("estimate", "covariance", "predicted_mean", "predicted_cov",
                     "objective", "trace_P", "trace_Oinv", "solve_time", "status", "error",
                     "filter_time", "controller_time", "physics_time"):
            del record[name][done:]
        del record["delta"][done + 1:]
        del record["motion"][done + 1:]
        del record["motion_time"][done + 1:]

    if template is None:
        template = scenario.step_problem(scenario.robot_starts(), gamma_deploy,
                                         initial_mean, prior_cov).to_dict()
    record["motion"] = np.concatenate(record["motion"])
    record["motion_time"] = np.concatenate(record["motion_time"])
    arrays = {name: np.asarray(values) for name, values in record.items()
              if name not in ("status", "error")}
    empty = {"planned": (0, n, 2), "estimate": (0, m, 2), "covariance": (0, m, 2, 2),
             "predicted_mean": (0, m, 2), "predicted_cov": (0, m, 2, 2), "trace_P": (0, m)}
    for name, shape in empty.items():
        if arrays[name].size == 0:
            arrays[name] = np.zeros(shape)
    return EpisodeLog(
        scenario=scenario.name, controller=controller_name or controller.name,
        seed=scenario.seed, risk_aware=scenario.program.risk_aware, **arrays,
        failures=np.array(failures, dtype=np.int64).reshape(-1, 4),
        status=np.array(record["status"], dtype=str), error=np.array(record["error"], dtype=str),
        problem_template=template, control_period=scenario.control_period,
        timestep=scenario.timestep, interrupted=interrupted)
