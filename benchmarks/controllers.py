"""Every controller on every generated step file, against SNOPT, per size class.

    python benchmarks/controllers.py [--files DIR] [--repeat R]

Prints, per size class: median and max solve time, the median ratio to SNOPT's time on the same
file, the worst objective gap to SNOPT ((obj − obj_snopt)/max(1, |obj_snopt|)), the share of
files within the quality target, the largest max_violation, status counts, median SCP
iterations and the share of the SCP's time spent inside OSQP itself.
"""

import argparse
import sys
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from generate_steps import generate  # noqa: E402

from mjtrack import controllers  # noqa: E402
from mjtrack.model.problem import StepProblem  # noqa: E402

CLASSES = [("N<=6", lambda n: n <= 6), ("N=10-30", lambda n: n >= 10)]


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
    parser.add_argument("--files", default="renders/bench-steps")
    parser.add_argument("--repeat", type=int, default=3, help="solves per file; fastest kept")
    args = parser.parse_args()
    folder = Path(args.files)
    files = sorted(folder.glob("*.json")) or generate(folder, 2026)
    problems = [StepProblem.load(f) for f in files]
    rows = {}
    for problem in problems:
        size = (problem.n_robots, problem.n_targets)
        snopt = best_of(controllers.create("snopt", *size), problem, args.repeat)
        scp_controller = controllers.create("scp", *size)
        scp_controller.plan(problem)  # the one-off set-up of this size's QP
        scp = best_of(scp_controller, problem, args.repeat)
        rows.setdefault(problem.n_robots, []).append((problem, scp, snopt))

    print(f"{len(problems)} step files from {folder}\n")
    header = (f"{'class':8s} {'files':>5s} {'scp med ms':>10s} {'scp max ms':>10s} "
              f"{'snopt med ms':>12s} {'ratio med':>9s} {'gap max':>9s} {'in target':>9s} "
              f"{'viol max':>9s} {'iters med':>9s} {'in OSQP':>8s}  statuses")
    print(header)
    for label, member in CLASSES:
        chosen = [r for n, group in rows.items() if member(n) for r in group]
        if not chosen:
            continue
        scp_t = np.array([r[1].solve_time_s for r in chosen])
        snopt_t = np.array([r[2].solve_time_s for r in chosen])
        gaps = np.array([(r[1].evaluation.objective - r[2].evaluation.objective)
                         / max(1.0, abs(r[2].evaluation.objective)) for r in chosen])
        osqp = sum(r[1].diagnostics.get("osqp_time_s", 0.0) for r in chosen)
        statuses = Counter(r[1].status for r in chosen)
        print(f"{label:8s} {len(chosen):5d} {1e3 * np.median(scp_t):10.2f} "
              f"{1e3 * scp_t.max():10.2f} {1e3 * np.median(snopt_t):12.2f} "
              f"{np.median(scp_t / snopt_t):9.3f} {gaps.max():9.1e} "
              f"{np.mean(gaps <= 1e-3):9.0%} "
              f"{max_violation_where_snopt_feasible(chosen):9.1e} "
              f"{np.median([r[1].iterations for r in chosen]):9.0f} {osqp / scp_t.sum():8.0%}  "
              f"{dict(statuses)}")
    print("\nper size (N, M): scp median ms / snopt median ms")
    for n, group in sorted(rows.items()):
        m = group[0][0].n_targets
        print(f"  ({n:2d}, {m:2d}): {1e3 * np.median([r[1].solve_time_s for r in group]):7.2f} / "
              f"{1e3 * np.median([r[2].solve_time_s for r in group]):7.2f}")


if __name__ == "__main__":
    main()
