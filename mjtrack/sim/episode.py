"""One episode of the paper's closed loop (MODEL.md §10, Algorithm 1): a short loop of the
controller over the :class:`Environment`, one frozen :class:`StepRecord` appended per step."""

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mjtrack import signals
from mjtrack.controllers.base import Controller, exception_message, inadmissible
from mjtrack.errors import ControllerError, DivergenceError
from mjtrack.model.problem import Evaluation, StepProblem
from mjtrack.scenario import Scenario
from mjtrack.sim.environment import Environment, Transition
from mjtrack.sim.log import EpisodeLog, StepRecord
from mjtrack.validation import real_array


@dataclass(frozen=True)
class Decision:
    """The controller's answer to one step's program, or x0 and why it could not be used."""

    problem: StepProblem
    x: np.ndarray
    status: str
    error: str
    evaluation: Evaluation
    solve_time: float
    controller_time: float


def decide(controller: Controller, problem: StepProblem) -> Decision:
    """Plan from ``problem`` with the controller's warm start written into it. A controller
    that raises or answers an inadmissible x (:meth:`Controller.plan` already refuses those,
    but a plug-in may override it) does not stop the run: the robots hold position and the
    step is a ``controller_error`` with its message."""
    started = time.perf_counter()
    try:
        start = controller.warm_start(problem)
        error = "" if start is None else _bad_start(problem, start)
        if not error:
            problem = problem.with_start(start)
            result = controller.plan(problem)
            error = result.error or inadmissible(problem, result.x)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # noqa: BLE001 - a controller's fault (SystemExit too) is logged
        error = exception_message(exc)
    elapsed = time.perf_counter() - started
    if error:
        x0 = problem.robots.copy()
        return Decision(problem, x0, "controller_error", error, problem.evaluate(x0),
                        float("nan"), elapsed)
    return Decision(problem, result.x, result.status, "", result.evaluation,
                    result.solve_time_s, elapsed)


def _bad_start(problem: StepProblem, start) -> str:
    """'' when ``start`` can be the problem's ``x_start``: N×p finite real numbers, as a step
    file holds it (a dumped step must reproduce the run's answer); else why not."""
    shape = problem.robots.shape
    array, _ = real_array(start)
    if array is None:
        return f"warm_start returned a {type(start).__name__}, not {shape} real numbers"
    start = array
    if start.shape != shape:
        return f"warm_start returned shape {start.shape}, expected {shape}"
    if not np.isfinite(start).all():
        return "warm_start returned NaN or infinity"
    return ""


def record(decision: Decision, transition: Transition) -> StepRecord:
    """One step's row of the log: what the controller decided and what the world then did."""
    seen, evaluation = transition.observation, decision.evaluation
    return StepRecord(
        estimate=seen.estimate, covariance=seen.covariance,
        predicted_mean=np.asarray(seen.problem.target_mean),
        predicted_cov=np.asarray(seen.problem.target_cov), x_start=decision.problem.x_start,
        planned=decision.x, status=decision.status, error=decision.error,
        objective=evaluation.objective, trace_P=evaluation.trace_P,
        trace_Oinv=evaluation.trace_Oinv, solve_time=decision.solve_time,
        after=transition.after, failures=transition.failures, filter_time=seen.filter_time,
        controller_time=decision.controller_time, physics_time=transition.physics_time,
        visible=seen.visible, contacts=transition.contacts, detected=transition.detected,
        blocked=transition.blocked, robot_contacts=transition.robot_contacts)


def run_episode(scenario: Scenario, controller: Controller, controller_name: str = "",
                progress: Callable[[int], None] | None = None, journal=None) -> EpisodeLog:
    """Run ``scenario.steps`` control steps. Ctrl-C (SIGTERM, SIGHUP: :mod:`mjtrack.signals`)
    stops cleanly and keeps the whole steps done, whatever the controller did to the signal
    handlers; a run that diverges raises :class:`DivergenceError` carrying the steps before
    it. ``journal`` (:class:`mjtrack.sim.journal.Journal`), when given, is handed the header
    and initial state, then each step as it finishes."""
    env = Environment(scenario)
    problem = env.reset()
    try:
        controller.reset()
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # noqa: BLE001 - a plug-in's reset (SystemExit too)
        raise ControllerError(f"controller {controller_name or controller.name}: reset() "
                              f"failed ({exception_message(exc)})") from None
    header = env.header(controller_name or controller.name)
    records: list[StepRecord] = []
    interrupted = False
    try:
        if journal is not None:
            journal.begin(header, env.initial)
        while problem is not None:
            decision = decide(controller, problem)
            signals.reclaim()
            transition = env.step(decision.x)
            records.append(record(decision, transition))
            if journal is not None:
                journal.append(records[-1])
            if transition.divergence is not None:
                raise transition.divergence
            problem = transition.next.problem if transition.next else None
            if progress is not None:
                progress(len(records))
    except KeyboardInterrupt:
        interrupted = True
    except DivergenceError as error:
        error.log = EpisodeLog.from_records(header, env.initial, records)
        raise
    return EpisodeLog.from_records(header, env.initial, records, interrupted)
