"""How much of the SCP's iteration count comes from inexact QP answers: every step problem
of one closed-loop episode per scenario, solved again by the SCP with each QP backend:

- ``osqp-raw``: the Python loop on OSQP's own answers (the scp before its step was compiled);
- ``osqp``: the compiled step, OSQP's answers made exact from their active set (``scp``);
- ``daqp``: the compiled step on DAQP, an exact active-set solver (``scp-exact``);
- ``cvxpy``: the Python loop on cvxpy's Clarabel, an interior-point method that solves each
  QP to its own tight tolerance (the reference).

    python benchmarks/qp_accuracy.py [SCENARIO ...] [--steps K]

Per scenario and backend: SCP iterations per step (mean, 95th percentile, max) and QP
solves per step; for OSQP, ADMM iterations per QP solve and the share of them spent in
solves run to the tight tolerance; and on how many steps the backend's objective is lower,
and higher, than the reference's by more than 1e-6·max(1, |obj|). Counts, not times: they do
not drift with the machine.
"""

import argparse

import numpy as np
from mjtrack.controllers.scp import SCPController

from mjtrack import scenario as scenarios
from mjtrack.sim.episode import run_episode

DEFAULT = ("paper-exp1", "paper-exp2")


class RecordingSCP(SCPController):
    """``scp`` that keeps every problem it is asked to solve."""

    def __init__(self, n_robots, n_targets):
        super().__init__(n_robots, n_targets)
        self.problems = []

    def solve(self, problem):
        self.problems.append(problem)
        return super().solve(problem)


BACKENDS = {"osqp-raw": dict(backend="osqp", compiled=False), "osqp": dict(backend="osqp"),
            "daqp": dict(backend="daqp"), "cvxpy": dict(backend="cvxpy")}


def replay(problems, backend: str):
    controller = SCPController(problems[0].n_robots, problems[0].n_targets,
                               **BACKENDS[backend])
    results = [controller.plan(problem) for problem in problems]
    counts = {key: np.array([r.diagnostics.get(key, 0) for r in results], dtype=float)
              for key in ("qp_solves", "admm_iterations", "tight_admm_iterations")}
    counts["iterations"] = np.array([r.iterations for r in results], dtype=float)
    counts["objective"] = np.array([r.evaluation.objective for r in results])
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenarios", nargs="*", default=list(DEFAULT))
    parser.add_argument("--steps", type=int, default=None)
    args = parser.parse_args()
    print(f"{'scenario':12s} {'backend':8s} {'iters mean':>10s} {'p95':>5s} {'max':>5s} "
          f"{'QPs/step':>8s} {'ADMM/QP':>8s} {'in tight':>8s} {'lower':>6s} {'higher':>6s}")
    for name in args.scenarios:
        sc = scenarios.load(name).with_options(steps=args.steps)
        recorder = RecordingSCP(sc.n_robots, sc.n_targets)
        run_episode(sc, recorder)
        runs = {backend: replay(recorder.problems, backend) for backend in BACKENDS}
        reference = runs["cvxpy"]["objective"]
        margin = 1e-6 * np.maximum(1.0, np.abs(reference))
        for backend, c in runs.items():
            lower = int(np.sum(c["objective"] < reference - margin))
            higher = int(np.sum(c["objective"] > reference + margin))
            admm = c["admm_iterations"].sum()
            per_qp = f"{admm / max(1.0, c['qp_solves'].sum()):8.0f}" if admm else f"{'-':>8s}"
            tight = (f"{100 * c['tight_admm_iterations'].sum() / admm:7.0f}%" if admm
                     else f"{'-':>8s}")
            print(f"{name:12s} {backend:8s} {c['iterations'].mean():10.1f} "
                  f"{np.percentile(c['iterations'], 95):5.0f} {c['iterations'].max():5.0f} "
                  f"{c['qp_solves'].mean():8.1f} {per_qp} {tight} {lower:6d} {higher:6d}")


if __name__ == "__main__":
    main()
