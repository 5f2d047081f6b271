"""The figures of one run, from its log: per-step series, per-run figures (what an ensemble
aggregates) and the run's summary (``summary.json``)."""

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from mjtrack.sim.log import EpisodeLog

FIGURES = ("failures", "final_delta", "mean_trace_P", "mean_distance", "closest_robot_distance",
           "farthest_robot_distance", "first_unobservable_step", "first_failure_step",
           "tracking_quality", "safety", "robots_lost", "unseen_steps", "longest_unseen",
           "obstacle_contacts", "target_contacts", "blocked_detection_share",
           "arrival_error_mean", "arrival_error_p95", "arrival_error_max", "robot_contacts")
SERIES = ("trace_P", "team_trace_P", "delta", "failures", "distance", "tracking_quality",
          "safety", "robot_sensors", "unseen_targets", "obstacle_contacts", "target_contacts",
          "detections", "blocked_detections", "arrival_error", "robot_contacts")


def nearest_target_distance(robots: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """min_j ‖x_i − e_j‖ per step and robot, from true positions (…×N×2, …×M×2) → …×N."""
    gaps = robots[..., :, None, :] - targets[..., None, :, :]
    return np.linalg.norm(gaps, axis=-1).min(axis=-1)


def configuration_quality(log: "EpisodeLog") -> tuple[np.ndarray, np.ndarray]:
    """Per step, of the configuration x the controller generated: the team tracking quality
    Tr(P(x))⁻¹ = 1 / Σ_j f_j(x) and the safety Tr(O_Π(x)), each at that step's program (its
    Γ, predicted targets and Δ), as in the paper's trade-off figure."""
    quality = 1.0 / log.trace_P.sum(axis=1)
    safety = np.array([log.step_problem(t).sog_trace(log.planned[t]) for t in range(log.steps)])
    return quality, safety


def unseen_targets(log: "EpisodeLog") -> np.ndarray:
    """Per step, the targets that no robot with a working sensor had in sight when it
    measured (MODEL.md §13; K)."""
    working = log.gamma[:-1].any(axis=2)
    seen = (log.visible & working[:, :, None]).any(axis=1)
    return (~seen).sum(axis=1).astype(float)


def longest_run(flags: np.ndarray) -> int:
    """The most consecutive True entries of a 1-D array."""
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return int((ends - starts).max()) if starts.size else 0


def run_series(log: "EpisodeLog") -> dict[str, np.ndarray]:
    """Per-step series of one run. Per step t = 0..K−1: ``trace_P`` Tr(P_j) of the filter's
    posterior (K×M), ``team_trace_P`` their sum, ``tracking_quality`` and ``safety`` of the
    generated configuration, ``unseen_targets`` (:func:`unseen_targets`),
    ``obstacle_contacts`` the robots that touched an obstacle, ``detections`` the pairs
    detected and ``blocked_detections`` those an obstacle hid, ``arrival_error`` how far each
    robot arrived from its plan (×N, MODEL.md §14) and ``robot_contacts`` the robots that
    touched another robot. Per state t = 0..K: ``delta``
    Δ, ``failures`` sensors lost so far, ``distance`` each robot's distance to its nearest
    true target and ``robot_sensors`` its working sensors Σ_l Γ_il (×N)."""
    trace = log.filter_trace()
    lost = np.zeros(log.steps + 1)
    for step in log.failures[:, 0]:
        lost[step + 1:] += 1
    quality, safety = configuration_quality(log)
    n = log.team.n_robots
    return {"trace_P": trace, "team_trace_P": trace.sum(axis=1), "delta": log.delta.copy(),
            "failures": lost, "distance": nearest_target_distance(log.robots, log.targets),
            "tracking_quality": quality, "safety": safety,
            "robot_sensors": log.gamma.sum(axis=2).astype(float),
            "unseen_targets": unseen_targets(log),
            "obstacle_contacts": log.contacts[:, :n].sum(axis=1).astype(float),
            "target_contacts": log.contacts[:, n:].sum(axis=1).astype(float),
            "detections": log.detected.sum(axis=(1, 2)).astype(float),
            "blocked_detections": log.blocked.sum(axis=(1, 2)).astype(float),
            "arrival_error": log.arrival_error(),
            "robot_contacts": log.robot_contacts.sum(axis=1).astype(float)}


def run_figures(series: dict[str, np.ndarray]) -> dict:
    """The per-run figures a summary aggregates: ``failures`` sensors lost over the run,
    ``final_delta``, ``mean_trace_P`` the team Tr(P) averaged over steps, ``mean_distance``
    the robot-to-nearest-target distance averaged over robots and steps, and of the robots
    the ``closest_robot_distance`` and ``farthest_robot_distance`` (each robot's distance
    averaged over steps, the least and the largest), ``first_unobservable_step`` the first t
    with Δ ≤ 0 and ``first_failure_step`` the first t with a sensor lost (None when never),
    the trade-off's ``tracking_quality`` and ``safety`` averaged over steps,
    ``robots_lost`` the robots deployed with a sensor (Σ_l Γ⁰_il > 0) that end with none,
    and among obstacles (MODEL.md §13): ``unseen_steps`` the steps with a target seen by no
    robot, ``longest_unseen`` the longest stretch of them, ``obstacle_contacts`` the
    (robot, step) pairs in which a robot touched an obstacle (``target_contacts`` the same
    of the targets) and ``blocked_detection_share`` the share of the detection draws that
    fell under the detection probability whose detection an obstacle blocked (None when
    none fell under it); and of the platforms (MODEL.md §14): ``arrival_error_mean``,
    ``_p95`` and ``_max``, how far robots arrived from their plans (m, over every robot and
    step), and ``robot_contacts``, the (robot, step) pairs in which a robot touched
    another."""
    unobservable = np.flatnonzero(series["delta"] <= 0)
    failed = np.flatnonzero(series["failures"] > 0)
    per_robot = series["distance"].mean(axis=0)
    sensors = series["robot_sensors"]
    return {
        "failures": int(series["failures"][-1]),
        "final_delta": float(series["delta"][-1]),
        "mean_trace_P": float(series["team_trace_P"].mean()),
        "mean_distance": float(series["distance"].mean()),
        "closest_robot_distance": float(per_robot.min()),
        "farthest_robot_distance": float(per_robot.max()),
        "first_unobservable_step": int(unobservable[0]) if unobservable.size else None,
        "first_failure_step": int(failed[0]) if failed.size else None,
        "tracking_quality": float(series["tracking_quality"].mean()),
        "safety": float(series["safety"].mean()),
        "robots_lost": int(np.sum((sensors[0] > 0) & (sensors[-1] == 0))),
        "unseen_steps": int(np.sum(series["unseen_targets"] > 0)),
        "longest_unseen": longest_run(series["unseen_targets"] > 0),
        "obstacle_contacts": int(series["obstacle_contacts"].sum()),
        "target_contacts": int(series["target_contacts"].sum()),
        "blocked_detection_share": blocked_share(series),
        "arrival_error_mean": float(series["arrival_error"].mean()),
        "arrival_error_p95": float(np.percentile(series["arrival_error"], 95)),
        "arrival_error_max": float(series["arrival_error"].max()),
        "robot_contacts": int(series["robot_contacts"].sum()),
    }


def blocked_share(series: dict[str, np.ndarray]) -> float | None:
    """Of the detection draws that fell under the detection probability, the share whose
    detection an obstacle blocked; None when none fell under it."""
    blocked, detected = series["blocked_detections"].sum(), series["detections"].sum()
    return float(blocked / (blocked + detected)) if blocked + detected else None


def episode_summary(log: "EpisodeLog") -> dict:
    """``summary.json`` of one run: who ran what, :func:`run_figures` (None where a run of
    no step has none), the controller's statuses, its median solve time and the mean time
    of each part of a step."""
    figures = (run_figures(run_series(log)) if log.steps
               else {**dict.fromkeys(FIGURES), "failures": 0, "robots_lost": 0,
                     "unseen_steps": 0, "longest_unseen": 0, "obstacle_contacts": 0,
                     "target_contacts": 0, "robot_contacts": 0})
    solved = log.solve_time[np.isfinite(log.solve_time)]

    def mean(values):
        return float(values.mean()) if log.steps else None

    return {
        "scenario": log.scenario, "controller": log.controller, "seed": log.seed,
        "risk_aware": log.risk_aware, "steps": log.steps, "interrupted": log.interrupted,
        **figures,
        "final_delta": float(log.delta[-1]),
        "statuses": {str(s): int(c) for s, c in zip(*np.unique(log.status, return_counts=True),
                                               strict=True)},
        "solve_time_median_s": float(np.median(solved)) if solved.size else None,
        "step_time_s": {"physics": mean(log.physics_time), "filter": mean(log.filter_time),
                        "controller": mean(log.controller_time)},
    }
