"""Seeded random instances of the per-step program, for tests and benchmarks.

Every instance is valid input (it passes the step file's validation): Γ ⊆ Γ⁰, Γ⁰ observes
the targets, covariances are positive definite, risk peaks are at most 1.
"""

import numpy as np

from mjtrack.model.gramian import observable, transition_powers
from mjtrack.model.margin import minimal_observable_count
from mjtrack.model.obstacles import Footprints, signed_distance
from mjtrack.model.problem import CLEARANCE, ProgramParameters, StepProblem, TeamModel
from mjtrack.model.sensors import SensorCatalogue, robot_gram

PAPER_TYPES = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])

PAPER_PARAMETERS = {
    "exp1": {"d_m": 0.33, "d_n": 2.0, "rho1": 0.5, "rho2": 0.1, "w1": 1.0, "w2": 100.0},
    "exp2": {"d_m": 0.33, "d_n": 2.0, "rho1": 0.45, "rho2": 0.1, "w1": 1.0, "w2": 500.0},
}
PAPER_RISK = {"exp1": (3.0, 2.0), "exp2": (1.0, 4.0)}


def random_spd(rng: np.random.Generator, scale: float) -> np.ndarray:
    root = rng.normal(size=(2, 2))
    return scale * (root @ root.T / 2.0 + 0.3 * np.eye(2))


def random_problem(
    rng: np.random.Generator,
    n_robots: int,
    n_targets: int,
    *,
    paper: str = "exp1",
    paper_sensors: bool = True,
    horizon: int = 1,
    identity_transition: bool = True,
    failed_fraction: float = 0.0,
    risk_aware: bool = True,
    delta: float | None = None,
    close_start: bool = False,
    near_start: bool = False,
    spread: float = 6.0,
    unobservable: bool = False,
    rho3: float | None = None,
    w3: float | None = None,
    failure_scale: float = 1.0,
    obstacles: int = 0,
    close_obstacle: bool = False,
    robot_height=None,
    own_reach: bool = False,
) -> StepProblem:
    """One step problem with N robots and M targets, drawn from ``rng``.

    ``paper`` picks the printed parameter set (MODEL.md §11); ``failed_fraction`` of the
    deployed sensors are failed (Γ may then be unobservable); ``close_start`` places two robots
    closer than d_n, ``near_start`` two robots d_n + d_m apart (spacing holds at x0, and one
    move can break it); ``unobservable`` then fails working sensors one at a time, at random,
    until Γ no longer observes the targets (MODEL.md §6); ``rho3``, ``w3`` turn on the
    per-robot risk bound of MODEL.md §12. ``obstacles`` discs and rectangles (MODEL.md §13)
    are scattered among the robots and targets, each clear of every robot's start by more
    than r_c unless ``close_obstacle`` makes the first a disc r_c/2 from robot 0 (a start
    that breaks clearance; another obstacle may come as close to it); ``robot_height`` gives
    z_i (N numbers) and some obstacles a height. ``own_reach`` gives each robot its own reach
    d_m,i (MODEL.md §14), between 0.2 and 1 times the paper's d_m, drawn after everything
    else (so the rest of the problem is the one drawn without it).
    """
    base = PAPER_PARAMETERS[paper]
    h = PAPER_TYPES if paper_sensors else rng.normal(size=(rng.integers(2, 5), 2))
    u = h.shape[0]
    sensors = SensorCatalogue(h=h, w=rng.uniform(1.0, 2.5, u), lam=rng.uniform(0.05, 0.3, u))

    if identity_transition:
        transition = np.tile(np.eye(2), (n_targets, 1, 1))
    else:
        transition = np.eye(2) + 0.15 * rng.normal(size=(n_targets, 2, 2))
    powers = transition_powers(transition, horizon)
    while True:
        gamma_deploy = (rng.random((n_robots, u)) < 0.6).astype(np.int8)
        gamma_deploy[np.arange(n_robots), rng.integers(0, u, n_robots)] = 1
        types = np.flatnonzero(gamma_deploy.any(axis=0))
        if minimal_observable_count(types, sensors.outer, powers) is not None:
            break
    gamma = gamma_deploy * (rng.random(gamma_deploy.shape) >= failed_fraction)
    while unobservable and observable(robot_gram(gamma, sensors).sum(axis=0), powers):
        working = np.argwhere(gamma)
        gamma[tuple(working[rng.integers(len(working))])] = 0

    target_mean = rng.uniform(-spread / 2, spread / 2, (n_targets, 2))
    target_cov = np.array([random_spd(rng, rng.uniform(0.3, 2.0)) for _ in range(n_targets)])
    c0, s0 = PAPER_RISK[paper]
    risk_sigma = np.array([s0 * np.eye(2) + random_spd(rng, 0.3) for _ in range(n_targets)])
    peak_limit = 2.0 * np.pi * np.sqrt(np.linalg.det(risk_sigma))
    risk_c = np.minimum(c0 * rng.uniform(0.5, 1.5, n_targets), 0.95 * peak_limit)

    robots = _spaced_points(rng, n_robots, base["d_n"], spread + 6.0)
    if close_start and n_robots >= 2:
        robots[1] = robots[0] + 0.5 * base["d_n"] * np.array([1.0, 0.0])
    if near_start and n_robots >= 2:
        robots[1] = robots[0] + (base["d_n"] + base["d_m"]) * np.array([1.0, 0.0])

    footprints = None
    if obstacles:
        footprints = _scattered_footprints(rng, obstacles, robots, spread + 6.0,
                                           robot_height is not None)
        if close_obstacle:
            # obstacle 0 becomes a disc whose edge is r_c / 2 from robot 0
            direction = rng.normal(size=2)
            radius = rng.uniform(0.3, 1.2)
            centre = robots[0] + (radius + 0.5 * CLEARANCE) * direction / np.linalg.norm(direction)
            footprints = Footprints(np.vstack([centre, footprints.center[1:]]),
                                    np.vstack([[0.0, 0.0], footprints.half[1:]]),
                                    np.concatenate([[radius], footprints.radius[1:]]),
                                    np.concatenate([[0.0], footprints.yaw[1:]]),
                                    footprints.height)

    d_m = base["d_m"]
    if own_reach:
        d_m = tuple(float(d) for d in base["d_m"] * rng.uniform(0.2, 1.0, n_robots))
    params = ProgramParameters(
        d_m=d_m, d_n=base["d_n"], rho1=(base["rho1"],) * n_targets, rho2=base["rho2"],
        w1=base["w1"], w2=base["w2"], horizon=horizon, delta_floor=0.01, rho3=rho3, w3=w3,
        failure_scale=failure_scale)
    team = TeamModel(sensors=sensors, gamma_deploy=gamma_deploy, transition=transition,
                     risk_c=risk_c, risk_sigma=risk_sigma, params=params, delta=delta,
                     risk_aware=risk_aware, obstacles=footprints, robot_height=robot_height)
    return team.problem(robots, gamma, target_mean, target_cov)


def _scattered_footprints(rng, count, robots, width, with_heights) -> Footprints:
    """``count`` discs and rectangles in a square of side ``width``, each more than r_c + 0.05
    from every robot; with ``with_heights`` some of them 0.5–3 m high."""
    entries = []
    while len(entries) < count:
        center = rng.uniform(-width / 2, width / 2, 2)
        if rng.random() < 0.5:
            shape = Footprints.of(discs=[(center, rng.uniform(0.3, 1.2))])
        else:
            shape = Footprints.of(rects=[(center, rng.uniform(0.2, 1.5, 2),
                                          rng.uniform(-np.pi, np.pi))])
        if signed_distance(robots, shape).min() > CLEARANCE + 0.05:
            entries.append(shape)
    height = np.array([rng.uniform(0.5, 3.0) if with_heights and rng.random() < 0.5
                       else np.inf for _ in entries])
    return Footprints(*(np.concatenate([getattr(e, name) for e in entries])
                        for name in ("center", "half", "radius", "yaw")), height=height)


def _spaced_points(rng, count, spacing, width) -> np.ndarray:
    """``count`` points in a square of side ``width``, pairwise at least 1.2·spacing apart."""
    width = max(width, 1.5 * spacing * np.sqrt(count))
    points: list[np.ndarray] = []
    while len(points) < count:
        candidate = rng.uniform(-width / 2, width / 2, 2)
        if all(np.linalg.norm(candidate - p) >= 1.2 * spacing for p in points):
            points.append(candidate)
    return np.array(points)
