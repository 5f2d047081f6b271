"""Closed-loop controller time per step and steps per second of headless episodes, each
scenario run with every controller named (default scp, scp-exact and snopt) in the same
process, so that the ratios are measured on one machine state.

    python benchmarks/simulation.py [SCENARIO ...] [--controllers scp scp-exact snopt]
                                    [--steps K]

Per scenario and controller: the median and 95th percentile of the controller's time per
step (``decide``: warm start, plan() with its checks and exact evaluation), its mean, physics
and filter time per step, the whole step's rate (set-up excluded: a first, untimed episode
builds the controller's per-team-size structures and loads the compiled kernels), QP solves
per step where the controller reports them, and the median's ratio to the last controller
named (SNOPT by default).
"""

import argparse
import time

import numpy as np

from mjtrack import controllers
from mjtrack import scenario as scenarios
from mjtrack.sim.episode import run_episode

DEFAULT = ("paper-exp1", "paper-exp2", "team-30x10")
CONTROLLERS = ("scp", "scp-exact", "snopt")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenarios", nargs="*", default=list(DEFAULT))
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    parser.add_argument("--steps", type=int, default=None)
    args = parser.parse_args()
    last = args.controllers[-1]
    print(f"{'scenario':12s} {'controller':10s} {'med ms':>7s} {'p95 ms':>7s} {'mean ms':>8s} "
          f"{'phys ms':>8s} {'filt ms':>8s} {'steps/s':>8s} {'QPs/step':>8s}  med / {last}")
    for name in args.scenarios:
        sc = scenarios.load(name).with_options(steps=args.steps)
        rows = []
        for controller_name in args.controllers:
            controller = QPCounting(controllers.create(controller_name, sc.n_robots,
                                                       sc.n_targets))
            run_episode(sc.with_options(steps=min(5, sc.steps)), controller, controller_name)
            controller.qp_solves.clear()
            start = time.perf_counter()
            log = run_episode(sc, controller, controller_name)
            wall = time.perf_counter() - start
            rows.append((controller_name, log, wall, controller.qp_solves))
        base = float(np.median(rows[-1][1].controller_time))
        for controller_name, log, wall, qp_solves in rows:
            times = log.controller_time
            qps = f"{np.mean(qp_solves):8.2f}" if qp_solves else f"{'-':>8s}"
            print(f"{name:12s} {controller_name:10s} {1e3 * np.median(times):7.3f} "
                  f"{1e3 * np.percentile(times, 95):7.3f} {1e3 * times.mean():8.3f} "
                  f"{1e3 * log.physics_time.mean():8.3f} {1e3 * log.filter_time.mean():8.3f} "
                  f"{log.steps / wall:8.0f} {qps}  {np.median(times) / base:.3f}")


class QPCounting:
    """A controller passed through, keeping each step's ``qp_solves`` diagnostic (the episode
    log does not keep diagnostics)."""

    def __init__(self, controller):
        self._controller = controller
        self.qp_solves: list[int] = []

    def __getattr__(self, name):
        return getattr(self._controller, name)

    def plan(self, problem):
        result = self._controller.plan(problem)
        if "qp_solves" in result.diagnostics:
            self.qp_solves.append(result.diagnostics["qp_solves"])
        return result


if __name__ == "__main__":
    main()
