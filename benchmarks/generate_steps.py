"""Write step files (STEP_FORMAT.md) for the controller benchmark, generated or from episodes.

Generated (default): a seeded set with N from 2 to 30, M from 1 to 10, heterogeneous and
partly failed Γ, both paper parameter sets, fixed Δ, risk-aware and no-risk, robots starting
too close.

From episodes (``--episodes``): run headless episodes of the bundled scenarios (risk-aware,
no-risk and per-robot risk with reproduce's ρ3, ``scp``) and save the program of every
``--every``-th step, ``log.step_problem(t)``: the problems an episode really poses.

    python benchmarks/generate_steps.py [OUT_DIR] [--seed S]
    python benchmarks/generate_steps.py OUT_DIR --episodes [--scenarios A B ...] [--every K]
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


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out", nargs="?", default="renders/bench-steps")
    parser.add_argument("--seed", type=int, default=None,
                        help="generator seed (default 2026) or episode seed (default 0)")
    parser.add_argument("--episodes", action="store_true",
                        help="dump the steps of closed-loop episodes instead")
    parser.add_argument("--scenarios", nargs="+", default=list(EPISODE_SCENARIOS))
    parser.add_argument("--every", type=int, default=5, help="keep every K-th step")
    args = parser.parse_args()
    if args.episodes:
        files = from_episodes(Path(args.out), args.scenarios, args.every,
                              seed=0 if args.seed is None else args.seed)
    else:
        files = generate(Path(args.out), 2026 if args.seed is None else args.seed)
    print(f"wrote {len(files)} step files to {args.out}")
