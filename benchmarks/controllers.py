"""scp against SNOPT on step files, per class: generated files (classes by team size), the
steps of closed-loop episodes (``--episodes``, classes by scenario and arm) or of obstacle
episodes (``--obstacles``: cluttered-exp1 and street-grid, MODEL.md §13, classes by scenario
and arm, and the distribution of the objective gap over all of them).

    python benchmarks/controllers.py [--files DIR] [--repeat R] [--controller scp-exact]
    python benchmarks/controllers.py --episodes [--files DIR] [--every K]
    python benchmarks/controllers.py --obstacles [--files DIR] [--every K] [--seeds S ...]

Prints, per size class: median and max solve time, the median ratio to SNOPT's time on the same
file, the worst objective gap to SNOPT ((obj − obj_snopt)/max(1, |obj_snopt|)), the share of
files within the quality target, the largest max_violation, status counts, median SCP
iterations and QP solves per step and the share of the SCP's time spent inside OSQP itself.
"""

import argparse
import sys
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from generate_steps import (  # noqa: E402
    OBSTACLE_EPISODES,
    from_episodes,
    from_obstacle_episodes,
    generate,
)

from mjtrack import controllers  # noqa: E402
from mjtrack.model.problem import StepProblem  # noqa: E402

SIZE_CLASSES = [("N<=6", lambda path, n: n <= 6), ("N=10-30", lambda path, n: n >= 10)]
EPISODE_CLASSES = [(f"{s}-{arm}", lambda path, n, prefix=f"{s}-{arm}-": path.name.startswith(
    prefix)) for s in ("paper-exp1", "paper-exp2", "team-30x10")
    for arm in ("risk", "norisk", "robotrisk")]
OBSTACLE_CLASSES = [(f"{s}-{arm}", lambda path, n, prefix=f"{s}-{arm}-": path.name.startswith(
    prefix)) for s, arm, _ in OBSTACLE_EPISODES]
GAP_EDGES = (-1e-6, 1e-6, 1e-5, 1e-4, 1e-3)


def max_violation_where_snopt_feasible(rows) -> float:
    """The largest max_violation of scp's x on files where SNOPT found a feasible point (from
    a start that breaks spacing neither can be feasible)."""
    return max((r[1].evaluation.max_violation for r in rows
                if r[2].evaluation.max_violation <= 1e-7), default=0.0)


def best_of(controller, problem, repeat):
    results = [controller.plan(problem) for _ in range(repeat)]
    return min(results, key=lambda r: r.solve_time_s)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--files", default=None)
    parser.add_argument("--repeat", type=int, default=3, help="solves per file; fastest kept")
    parser.add_argument("--episodes", action="store_true",
                        help="step files dumped from episodes of the bundled scenarios")
    parser.add_argument("--every", type=int, default=5, help="with --episodes: every K-th step")
    parser.add_argument("--obstacles", action="store_true",
                        help="step files dumped from the obstacle episodes")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0],
                        help="with --obstacles: the episodes' seeds")
    parser.add_argument("--controller", default="scp",
                        help="the SCP to time against SNOPT (scp or scp-exact)")
    args = parser.parse_args()
    folder = Path(args.files or ("renders/obstacle-steps" if args.obstacles
                                 else "renders/episode-steps" if args.episodes
                                 else "renders/bench-steps"))
    files = sorted(folder.glob("*.json"))
    if not files and args.obstacles:
        files = from_obstacle_episodes(folder, args.seeds, args.every)
    elif not files:
        files = (from_episodes(folder, ("paper-exp1", "paper-exp2", "team-30x10"), args.every)
                 if args.episodes else generate(folder, 2026))
    rows = []
    for path in files:
        problem = StepProblem.load(path)
        size = (problem.n_robots, problem.n_targets)
        snopt = best_of(controllers.create("snopt", *size), problem, args.repeat)
        scp_controller = controllers.create(args.controller, *size)
        scp_controller.plan(problem)  # the one-off set-up of this size's QP
        scp = best_of(scp_controller, problem, args.repeat)
        rows.append((path, problem, scp, snopt))

    print(f"{len(rows)} step files from {folder}, {args.controller} against snopt\n")
    header = (f"{'class':20s} {'files':>5s} {'scp med ms':>10s} {'scp max ms':>10s} "
              f"{'snopt med ms':>12s} {'ratio med':>9s} {'gap max':>9s} {'in target':>9s} "
              f"{'viol max':>9s} {'iters med':>9s} {'QPs med':>7s} {'in OSQP':>8s}  statuses")
    print(header)
    classes = (OBSTACLE_CLASSES if args.obstacles else EPISODE_CLASSES if args.episodes
               else SIZE_CLASSES)
    for label, member in classes:
        chosen = [(problem, scp, snopt) for path, problem, scp, snopt in rows
                  if member(path, problem.n_robots)]
        if not chosen:
            continue
        scp_t = np.array([r[1].solve_time_s for r in chosen])
        snopt_t = np.array([r[2].solve_time_s for r in chosen])
        gaps = np.array([(r[1].evaluation.objective - r[2].evaluation.objective)
                         / max(1.0, abs(r[2].evaluation.objective)) for r in chosen])
        osqp = sum(r[1].diagnostics.get("osqp_time_s", 0.0) for r in chosen)
        statuses = Counter(r[1].status for r in chosen)
        print(f"{label:20s} {len(chosen):5d} {1e3 * np.median(scp_t):10.2f} "
              f"{1e3 * scp_t.max():10.2f} {1e3 * np.median(snopt_t):12.2f} "
              f"{np.median(scp_t / snopt_t):9.3f} {gaps.max():9.1e} "
              f"{np.mean(gaps <= 1e-6):9.0%} "
              f"{max_violation_where_snopt_feasible(chosen):9.1e} "
              f"{np.median([r[1].iterations for r in chosen]):9.0f} "
              f"{np.median([r[1].diagnostics.get('qp_solves', 0) for r in chosen]):7.0f} "
              f"{osqp / scp_t.sum():8.0%}  {dict(statuses)}")
    if args.obstacles:
        print_gaps(rows)
    if args.episodes or args.obstacles:
        return
    print("\nper size (N, M): scp median ms / snopt median ms")
    sizes = sorted({(p.n_robots, p.n_targets) for _, p, _, _ in rows})
    for n, m in sizes:
        group = [r for r in rows if (r[1].n_robots, r[1].n_targets) == (n, m)]
        print(f"  ({n:2d}, {m:2d}): {1e3 * np.median([r[2].solve_time_s for r in group]):7.2f} / "
              f"{1e3 * np.median([r[3].solve_time_s for r in group]):7.2f}")


def print_gaps(rows) -> None:
    """The distribution of (obj − obj_snopt)/max(1, |obj_snopt|) over every file."""
    gaps = np.array([(scp.evaluation.objective - snopt.evaluation.objective)
                     / max(1.0, abs(snopt.evaluation.objective)) for _, _, scp, snopt in rows])
    print(f"\nobjective gap to snopt over {len(gaps)} files:")
    print(f"  better by more than 1e-6: {np.mean(gaps < GAP_EDGES[0]):.1%}")
    print(f"  within ±1e-6:             {np.mean(np.abs(gaps) <= GAP_EDGES[1]):.1%}")
    for low, high in zip(GAP_EDGES[1:], GAP_EDGES[2:], strict=False):
        print(f"  worse by ({low:.0e}, {high:.0e}]: {np.mean((gaps > low) & (gaps <= high)):.1%}")
    print(f"  worse by more than 1e-3:  {np.mean(gaps > GAP_EDGES[-1]):.1%}")
    print(f"  within 1e-6 or better:    {np.mean(gaps <= GAP_EDGES[1]):.1%}; worst "
          f"{gaps.max():.2e}, best {gaps.min():.2e}")


if __name__ == "__main__":
    main()
