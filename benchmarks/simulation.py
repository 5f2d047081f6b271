"""Closed-loop controller time per step and steps per second of headless episodes, each
scenario run with every controller named (default scp and snopt) in the same process, so that
the ratios are measured on one machine state.

    python benchmarks/simulation.py [SCENARIO ...] [--controllers scp snopt] [--steps K]

Per scenario and controller: the median and 95th percentile of the controller's time per
step, its mean, physics and filter time per step, and the whole step's rate (set-up excluded:
a first, untimed episode builds the controller's per-team-size structures).
"""

import argparse
import time

import numpy as np

from mjtrack import controllers
from mjtrack import scenario as scenarios
from mjtrack.sim.episode import run_episode

DEFAULT = ("paper-exp1", "paper-exp2", "team-30x10")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenarios", nargs="*", default=list(DEFAULT))
    parser.add_argument("--controllers", nargs="+", default=["scp", "snopt"])
    parser.add_argument("--steps", type=int, default=None)
    args = parser.parse_args()
    print(f"{'scenario':12s} {'controller':10s} {'med ms':>7s} {'p95 ms':>7s} {'mean ms':>8s} "
          f"{'phys ms':>8s} {'filt ms':>8s} {'steps/s':>8s}  med ratio to {args.controllers[0]}")
    for name in args.scenarios:
        sc = scenarios.load(name).with_options(steps=args.steps)
        medians = {}
        for controller_name in args.controllers:
            controller = controllers.create(controller_name, sc.n_robots, sc.n_targets)
            run_episode(sc.with_options(steps=min(5, sc.steps)), controller)
            start = time.perf_counter()
            log = run_episode(sc, controller)
            wall = time.perf_counter() - start
            times = log.controller_time
            medians[controller_name] = float(np.median(times))
            ratio = medians[controller_name] / medians[args.controllers[0]]
            print(f"{name:12s} {controller_name:10s} {1e3 * np.median(times):7.3f} "
                  f"{1e3 * np.percentile(times, 95):7.3f} {1e3 * times.mean():8.3f} "
                  f"{1e3 * log.physics_time.mean():8.3f} {1e3 * log.filter_time.mean():8.3f} "
                  f"{log.steps / wall:8.0f}  {ratio:.2f}")


if __name__ == "__main__":
    main()
