"""The tracking task of one episode (MODEL.md §9–10): the filter, the targets' motion, the
sensor failures, Γ and Δ. It knows the world only through positions and the team only through
its :class:`TeamModel`; every hook takes the world and the run's random streams, the way
dm_control's tasks take ``(physics, random_state)``."""

import math
import time
from dataclasses import dataclass

import numpy as np

from mjtrack.errors import DivergenceError
from mjtrack.estimation import TeamKalmanFilter
from mjtrack.model import sym2
from mjtrack.model.problem import StepProblem
from mjtrack.model.risk import immunity_from_offsets, offsets, risk_peak
from mjtrack.model.sensors import measurements
from mjtrack.paths import scripted_inputs
from mjtrack.scenario import Scenario
from mjtrack.sim.streams import RandomStreams
from mjtrack.sim.world import World


@dataclass(frozen=True)
class Observation:
    """What the filter knows after step t's measurements: the posterior ê_j, P_j, the
    program the controller is asked to solve with ê⁻, P⁻ predicted for t+1, and which robots
    saw which targets when they measured (N×M, MODEL.md §13)."""

    estimate: np.ndarray
    covariance: np.ndarray
    problem: StepProblem
    filter_time: float
    visible: np.ndarray


@dataclass(frozen=True)
class Detections:
    """What the failure draws of one step did (MODEL.md §9, §13): the failures as (robot,
    sensor type, target), the pairs detected (N×M: the draw fell under min(1, s·φ_j) and the
    target saw the robot) and the pairs whose draw fell under it but whose sight line an
    obstacle blocked (N×M)."""

    failures: tuple[tuple[int, int, int], ...]
    detected: np.ndarray
    blocked: np.ndarray


def apply_failures(gamma: np.ndarray, probability: np.ndarray, detect: np.ndarray,
                   pick: np.ndarray) -> list[tuple[int, int, int]]:
    """MODEL.md §9: robot i is detected by target j when ``detect[i, j]`` < min(1, s·φ_j(x_i))
    (``probability``); each detection disables one of robot i's working sensors, the
    ``pick[i, j]``-th quantile of them, i.e. uniformly. ``detect`` and ``pick`` are uniforms
    drawn for every pair, used or not. Mutates ``gamma``; returns (robot, sensor, target)."""
    events = []
    for i, j in zip(*np.nonzero(detect < probability), strict=True):
        working = np.flatnonzero(gamma[i])
        if working.size:
            lost = int(working[min(int(pick[i, j] * working.size), working.size - 1)])
            gamma[i, lost] = 0
            events.append((int(i), lost, int(j)))
    return events


class TrackingTask:
    """Filter, failures, Γ and Δ of ``scenario`` over one episode."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.team = scenario.team_model()
        self.prior_cov = np.tile(scenario.initial_cov * np.eye(2), (scenario.n_targets, 1, 1))
        self.noise_root = np.linalg.cholesky(
            np.array([t.process_noise for t in scenario.targets]))
        # φ_j's x-independent pieces (log of its peak, Σ_j⁻¹), for the failures of every step.
        self.risk_pieces = (np.log(risk_peak(self.team.risk_c, self.team.risk_sigma)),
                            sym2.inverse(sym2.components(self.team.risk_sigma)))
        self.t = 0

    def initialize_episode(self, world: World, streams: RandomStreams) -> None:
        """Bodies at their starts, ê_j(0) ~ N(e_j(0), P_j(0)), Γ = Γ⁰, the targets' inputs."""
        sc = self.scenario
        world.reset(sc.robot_starts(), sc.target_starts())
        noise = streams.initial_estimates.standard_normal((sc.n_targets, 2))
        root = np.linalg.cholesky(self.prior_cov)
        mean = sc.target_starts() + np.einsum("jab,jb->ja", root, noise)
        self.filter = TeamKalmanFilter(mean, self.prior_cov, self.team.transition,
                                       self.team.process_noise, self.team.sensors)
        self.inputs = np.stack([scripted_inputs(target, sc.steps, streams.target_motion)
                                for target in sc.targets], axis=1)
        self.gamma = self.team.gamma_deploy.copy()
        self.delta = self.team.sensing_margin(self.gamma)
        self.t = 0

    def observe(self, world: World, streams: RandomStreams) -> Observation:
        """MODEL.md §10 step 1: predict, update with measurements of the TRUE targets from
        the robots' positions, then the program of step t with ê⁻, P⁻ for t+1."""
        started = time.perf_counter()
        robots, targets = world.robot_positions(), world.target_positions()
        noise = streams.measurement_noise.standard_normal(
            (len(robots), len(targets), self.team.sensors.count))
        # a blocked pair measures nothing (R⁻¹ = 0); its noise is drawn all the same (§9)
        visible = world.line_of_sight()
        # sensors above the targets measure over the 3-D slant range (MODEL.md §14): the
        # noise at the true one, the filter's R at the estimate's
        height = self.team.robot_height
        self.filter.predict()
        self.filter.update(self.gamma, robots,
                           measurements(self.gamma, self.team.sensors, robots, targets, noise,
                                        height),
                           visible if world.has_obstacles else None, height)
        mean, cov = self.filter.predicted()
        self._check_finite(mean, cov)
        # The problem keeps its own read-only copies of Γ, ê⁻ and P⁻.
        problem = self.team.problem(robots, self.gamma, mean, cov, margin=self.delta)
        return Observation(self.filter.mean.copy(), self.filter.cov.copy(), problem,
                           time.perf_counter() - started, visible)

    def target_goals(self, world: World, streams: RandomStreams) -> np.ndarray:
        """e_j(t+1) = A_j e_j(t) + B_j u_j(t) + w_j(t), w_j ~ N(0, Q_j^true) (MODEL.md §3)."""
        targets = world.target_positions()
        noise = streams.target_motion.standard_normal(targets.shape)
        return (np.einsum("jab,jb->ja", self.team.transition, targets) + self.inputs[self.t]
                + np.einsum("jab,jb->ja", self.noise_root, noise))

    def after_step(self, world: World, streams: RandomStreams) -> Detections:
        """MODEL.md §10 steps 4–5: failures at (x_{t+1}, e_{t+1}), then Δ; t ← t+1. A target
        detects only the robots it sees (MODEL.md §13: to be seen is to see); the draws are
        made for every pair all the same (§9)."""
        robots, targets = world.robot_positions(), world.target_positions()
        self._check_finite_positions(robots, targets)
        shape = (len(robots), len(targets))
        detect = streams.failures.random(shape)
        pick = streams.failures.random(shape)
        # φ_j(x_i) = exp(−π_j(x_i)), as mjtrack.model.risk.risk_field, its pieces made once.
        phi = np.exp(-immunity_from_offsets(offsets(robots, targets), *self.risk_pieces))
        probability = np.minimum(1.0, self.scenario.failure_scale * phi)
        drawn = detect < probability
        visible = world.line_of_sight()
        if world.has_obstacles:
            probability = np.where(visible, probability, 0.0)
        events = apply_failures(self.gamma, probability, detect, pick)
        if events:
            self.delta = self.team.sensing_margin(self.gamma)
        self.t += 1
        return Detections(tuple(events), drawn & visible, drawn & ~visible)

    def _check_finite(self, mean: np.ndarray, cov: np.ndarray) -> None:
        """The first target, in order, whose posterior or prediction is not finite."""
        trace = np.trace(self.filter.cov, axis1=1, axis2=2)
        if math.isfinite(sum(float(a.sum()) for a in (self.filter.mean, mean, cov, trace))):
            return  # a NaN or an infinity anywhere would have made the sum one
        bad_mean = ~(np.isfinite(self.filter.mean).all(axis=1) & np.isfinite(mean).all(axis=1))
        bad_cov = ~(np.isfinite(cov).all(axis=(1, 2)) & np.isfinite(trace))
        bad = bad_mean | bad_cov
        if bad.any():
            j = int(np.argmax(bad))
            raise DivergenceError(self.t, f"the estimate of target {j + 1}" if bad_mean[j]
                                  else f"Tr(P_{j + 1})")

    def _check_finite_positions(self, robots: np.ndarray, targets: np.ndarray) -> None:
        if not np.isfinite(robots).all():
            raise DivergenceError(self.t, "a robot's position")
        if not np.isfinite(targets).all():
            raise DivergenceError(self.t, "a target's position")
