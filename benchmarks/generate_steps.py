"""Write step files (STEP_FORMAT.md) for the controller benchmark, generated or from episodes.

Generated (default): a seeded set with N from 2 to 30, M from 1 to 10, heterogeneous and
partly failed Γ, both paper parameter sets, fixed Δ, risk-aware and no-risk, robots starting
too close.

From episodes (``--episodes``): run headless episodes of the bundled scenarios (risk-aware,
no-risk and per-robot risk with reproduce's ρ3, ``scp``) and save the program of every
``--every``-th step, ``log.step_problem(t)``: the problems an episode really poses.

From obstacle episodes (``--obstacles``, MODEL.md §13): ``cluttered-exp1`` in the three arms
of ``mjtrack reproduce obstacles`` (the obstacle-blind program, soft visibility without the
per-robot bound, the §13 program) and ``street-grid`` in the same three arms, ``scp``. The
blind arms' own programs have no obstacles (they are the paper's program); their files pose
the §13 program at the states the blind run reached (in street-grid robots pressed against
walls, starts that break clearance), without a warm start.

    python benchmarks/generate_steps.py [OUT_DIR] [--seed S]
    python benchmarks/generate_steps.py OUT_DIR --episodes [--scenarios A B ...] [--every K]
    python benchmarks/generate_steps.py OUT_DIR --obstacles [--seeds S ...] [--every K]
"""

import argparse
from pathlib import Path

import numpy as np

from mjtrack.experiments.reproduce import DEFAULT_RHO3 as ROBOT_RISK_RHO3
from mjtrack.generate import random_problem

SIZES = [(2, 1), (2, 2), (3, 2), (4, 2), (6, 3), (10, 4), (15, 5), (20, 8), (30, 10)]
EPISODE_SCENARIOS = ("paper-exp1", "paper-exp2")


def generate(out: Path, seed: int, per_size: int = 6) -> list[Path]:
    rng = np.random.default_rng(seed)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for n, m in SIZES:
        for k in range(per_size):
            problem = random_problem(
                rng, n, m, paper="exp1" if k % 2 == 0 else "exp2",
                paper_sensors=k % 3 != 2, failed_fraction=0.25 if k % 3 == 1 else 0.0,
                risk_aware=k % 4 != 3, delta=0.5 if k == 4 else None,
                close_start=k == 5, spread=2.0 + 0.6 * n)
            path = out / f"n{n:02d}-m{m:02d}-{k}.json"
            problem.save(path)
            written.append(path)
    return written


def from_episodes(out: Path, scenario_names=EPISODE_SCENARIOS, every: int = 5,
                  seed: int = 0, steps: int | None = None) -> list[Path]:
    """Step files ``<scenario>-<arm>-s<seed>-t<step>.json`` of closed-loop episodes."""
    from mjtrack import controllers
    from mjtrack import scenario as scenarios
    from mjtrack.sim.episode import run_episode

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in scenario_names:
        for options, arm in (({}, "risk"), ({"risk_aware": False}, "norisk"),
                             ({"robot_risk": ROBOT_RISK_RHO3}, "robotrisk")):
            sc = scenarios.load(name).with_options(seed=seed, steps=steps, **options)
            log = run_episode(sc, controllers.create("scp", sc.n_robots, sc.n_targets))
            for t in range(0, log.steps, every):
                path = out / f"{name}-{arm}-s{seed}-t{t:04d}.json"
                log.step_problem(t).save(path)
                written.append(path)
    return written


OBSTACLE_EPISODES = (
    ("cluttered-exp1", "blind", {"obstacle_blind": True}),
    ("cluttered-exp1", "softvis", {"robot_risk": "off"}),
    ("cluttered-exp1", "program", {}),
    ("street-grid", "blind", {"obstacle_blind": True}),
    ("street-grid", "softvis", {"robot_risk": "off"}),
    ("street-grid", "program", {}),
)
"""(scenario, arm, run options) of the obstacle episodes (``--obstacles``)."""


def from_obstacle_episodes(out: Path, seeds=(0,), every: int = 25,
                           steps: int | None = None) -> list[Path]:
    """Step files ``<scenario>-<arm>-s<seed>-t<step>.json`` of :data:`OBSTACLE_EPISODES`."""
    from mjtrack import controllers
    from mjtrack import scenario as scenarios
    from mjtrack.sim.episode import run_episode

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, arm, options in OBSTACLE_EPISODES:
        for seed in seeds:
            sc = scenarios.load(name).with_options(seed=seed, steps=steps, **options)
            log = run_episode(sc, controllers.create("scp", sc.n_robots, sc.n_targets))
            posed = scenarios.load(name).with_options(**{k: v for k, v in options.items()
                                                         if k != "obstacle_blind"})
            team = posed.team_model()
            for t in range(every - 1, log.steps, every):
                problem = (team.problem(log.robots[t], log.gamma[t], log.predicted_mean[t],
                                        log.predicted_cov[t], margin=float(log.delta[t]))
                           if sc.program.obstacle_blind else log.step_problem(t))
                path = out / f"{name}-{arm}-s{seed}-t{t:04d}.json"
                problem.save(path)
                written.append(path)
    return written


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out", nargs="?", default="renders/bench-steps")
    parser.add_argument("--seed", type=int, default=None,
                        help="generator seed (default 2026) or episode seed (default 0)")
    parser.add_argument("--episodes", action="store_true",
                        help="dump the steps of closed-loop episodes instead")
    parser.add_argument("--scenarios", nargs="+", default=list(EPISODE_SCENARIOS))
    parser.add_argument("--obstacles", action="store_true",
                        help="dump the steps of the obstacle episodes instead")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0],
                        help="the obstacle episodes' seeds")
    parser.add_argument("--every", type=int, default=None,
                        help="keep every K-th step (default 5; 25 for --obstacles)")
    args = parser.parse_args()
    if args.obstacles:
        files = from_obstacle_episodes(Path(args.out), args.seeds, args.every or 25)
    elif args.episodes:
        files = from_episodes(Path(args.out), args.scenarios, args.every or 5,
                              seed=0 if args.seed is None else args.seed)
    else:
        files = generate(Path(args.out), 2026 if args.seed is None else args.seed)
    print(f"wrote {len(files)} step files to {args.out}")
