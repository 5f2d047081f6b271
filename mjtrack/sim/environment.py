"""The closed loop's environment (MODEL.md §10): the MuJoCo world and the tracking task behind
``reset(seed)`` and ``step(x)``, each returning what the controller sees next. It knows nothing
of controllers: whoever drives it (``run_episode``, the Gymnasium wrapper, a user's script)
decides x."""

import time
from dataclasses import dataclass

import numpy as np

from mjtrack import provenance
from mjtrack.controllers.base import inadmissible
from mjtrack.errors import DivergenceError, InputError
from mjtrack.model.problem import StepProblem
from mjtrack.scenario import Scenario
from mjtrack.sim.log import LogHeader, State
from mjtrack.sim.streams import RandomStreams
from mjtrack.sim.task import Observation, TrackingTask
from mjtrack.sim.world import World


@dataclass(frozen=True)
class Transition:
    """One control step: the observation x was planned on, the state after it, the failures
    it caused (robot, sensor type, target), the time the physics and failures took, and the
    next observation (None once the episode is over, or when the next filter step diverged:
    then ``divergence`` says where); which bodies touched an obstacle (N+M: robots, then
    targets) and the pairs detected and those whose detection an obstacle blocked (N×M each,
    MODEL.md §13); which robots touched another robot (N, MODEL.md §14)."""

    observation: Observation
    after: State
    failures: tuple[tuple[int, int, int], ...]
    physics_time: float
    next: Observation | None
    divergence: DivergenceError | None = None
    contacts: np.ndarray | None = None
    detected: np.ndarray | None = None
    blocked: np.ndarray | None = None
    robot_contacts: np.ndarray | None = None


class Environment:
    """One scenario's world and task. ``reset(seed)`` starts an episode (the scenario's own
    seed when None) and returns step 0's program; ``step(x)`` drives the robots to x and
    returns the :class:`Transition`, whose ``next.problem`` is the next program."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.world = World(scenario.n_robots, scenario.n_targets, scenario.timestep,
                           scenario.obstacles, scenario.platforms)
        self.task = TrackingTask(scenario)
        self.team = self.task.team
        self.streams: RandomStreams | None = None
        self.observation: Observation | None = None
        self.initial: State | None = None
        self.seed = scenario.seed

    def reset(self, seed: int | None = None) -> StepProblem:
        """Start an episode from ``seed`` (the scenario's when None): fresh random streams, the
        world and the task at time zero; returns the first step's program."""
        self.seed = self.scenario.seed if seed is None else int(seed)
        self.streams = RandomStreams.from_seed(self.seed)
        self.task.initialize_episode(self.world, self.streams)
        data = self.world.data
        self.initial = self._state(data.qpos[None].copy(), np.array([data.time]))
        self.observation = self.task.observe(self.world, self.streams)
        return self.observation.problem

    @property
    def done(self) -> bool:
        """Whether the scenario's steps are all taken."""
        return self.task.t >= self.scenario.steps

    def step(self, x: np.ndarray) -> Transition:
        """MODEL.md §10 steps 3–5 (drive to x while the targets move, failures, Δ), then
        step 1 of the next control step (the filter). An x that is not N×2, finite and within
        d_m,i of x0 is refused (InputError ``x``) before anything moves. x is each robot's
        plan: a platform steers to it with its own controller, and the next x0 is where it
        arrives (MODEL.md §14)."""
        if self.observation is None:
            raise RuntimeError("reset() the environment before step(), and not after the end")
        # MuJoCo answers a non-finite or huge command by resetting its whole state (the
        # targets back at their start), so the episode would go on from there
        problem = self.observation.problem
        refused = inadmissible(problem, x)
        if refused:
            raise InputError("x", f"{refused.removeprefix('x ')} (N×2 positions within d_m,i "
                                  f"of x0, docs/model.md §8, §14)")
        started = time.perf_counter()
        goals = self.task.target_goals(self.world, self.streams)
        motion = self.world.drive(np.asarray(x, dtype=float), goals, self.scenario.substeps)
        detections = self.task.after_step(self.world, self.streams)
        after = self._state(motion.qpos, motion.times)
        physics_time = time.perf_counter() - started
        planned_on, self.observation, divergence = self.observation, None, None
        if not self.done:
            try:
                self.observation = self.task.observe(self.world, self.streams)
            except DivergenceError as error:
                divergence = error
        return Transition(planned_on, after, detections.failures, physics_time,
                          self.observation, divergence, contacts=motion.contacts,
                          detected=detections.detected, blocked=detections.blocked,
                          robot_contacts=motion.robot_contacts)

    def header(self, controller: str) -> LogHeader:
        """The log header of the episode since the last reset."""
        sc = self.scenario
        # The team model is kept as a step file (the program at the start), so that a log
        # is read back through the step file's own validation.
        document = self.team.problem(self.initial.robots, self.initial.gamma,
                                     sc.target_starts(), self.task.prior_cov).to_dict()
        return LogHeader(scenario=sc.name, controller=controller, seed=self.seed,
                         risk_aware=sc.program.risk_aware, team=self.team,
                         team_document=document, config=sc.as_record(), mjcf=self.world.mjcf,
                         control_period=sc.control_period, timestep=sc.timestep,
                         obstacles=sc.obstacles, versions=provenance.versions([controller]))

    def _state(self, motion: np.ndarray, motion_time: np.ndarray) -> State:
        return State(robots=self.world.robot_positions(), targets=self.world.target_positions(),
                     gamma=self.task.gamma.copy(), delta=self.task.delta,
                     physics=self.world.get_state(), motion=motion, motion_time=motion_time)
