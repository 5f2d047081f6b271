"""The targets' scripted motion: the input u_j of MODEL.md §3, per control step.

e_j(t+1) = A_j e_j(t) + B_j u_j(t) + w_j(t); a path gives B_j u_j(t) as the displacement of
its nominal trajectory c(t) from step t to t+1, so that a target with no process noise follows
c exactly.
"""

import numpy as np


def nominal_trajectory(target, steps: int) -> np.ndarray:
    """c(0..steps) of a deterministic path (steps+1 × p); ``random_walk`` stays at its start."""
    path = target.path
    start = np.asarray(target.start, dtype=float)
    t = np.arange(steps + 1, dtype=float)
    if path.kind == "line":
        return start + t[:, None] * np.asarray(path.velocity)
    if path.kind == "circle":
        centre = np.asarray(path.center)
        offset = start - centre
        radius = float(np.hypot(*offset))
        phase = float(np.arctan2(offset[1], offset[0]))
        sign = -1.0 if path.clockwise else 1.0
        angle = phase + sign * 2.0 * np.pi * t / path.period
        return centre + radius * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    if path.kind == "waypoints":
        return _waypoint_trajectory(start, np.asarray(path.points), path.speed, path.loop, steps)
    return np.repeat(start[None], steps + 1, axis=0)


def _waypoint_trajectory(start, points, speed, loop, steps) -> np.ndarray:
    corners = np.vstack([start, points, start] if loop else [start, points])
    lengths = np.linalg.norm(np.diff(corners, axis=0), axis=1)
    cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
    travelled = speed * np.arange(steps + 1, dtype=float)
    if loop and cumulative[-1] > 0:
        travelled = np.mod(travelled, cumulative[-1])
    travelled = np.minimum(travelled, cumulative[-1])
    return np.stack([np.interp(travelled, cumulative, corners[:, a]) for a in range(2)], axis=1)


def scripted_inputs(target, steps: int, rng: np.random.Generator) -> np.ndarray:
    """B_j u_j(t) for t = 0..steps−1 (steps × p); a random walk draws its steps from ``rng``."""
    if target.path.kind == "random_walk":
        return target.path.step_std * rng.standard_normal((steps, 2))
    return np.diff(nominal_trajectory(target, steps), axis=0)


def path_extent(target, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Corners of the box the nominal path covers over ``steps`` steps."""
    trajectory = nominal_trajectory(target, steps)
    return trajectory.min(axis=0), trajectory.max(axis=0)
