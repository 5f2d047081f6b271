"""Steps per second of a headless episode, split into physics, filter and controller time.

    python benchmarks/simulation.py [SCENARIO] [--controller NAME]
"""

import argparse
import time

from mjtrack import controllers
from mjtrack import scenario as scenarios
from mjtrack.sim.episode import run_episode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenario", nargs="?", default="paper-exp2")
    parser.add_argument("--controller", default="scp")
    args = parser.parse_args()
    sc = scenarios.load(args.scenario)
    start = time.perf_counter()
    log = run_episode(sc, controllers.create(args.controller, sc.n_robots, sc.n_targets))
    wall = time.perf_counter() - start
    parts = {"physics": log.physics_time.sum(), "filter": log.filter_time.sum(),
             "controller": log.controller_time.sum()}
    total = sum(parts.values())
    print(f"{args.scenario} with {args.controller}: {log.steps} steps in {wall:.2f} s "
          f"({log.steps / wall:.0f} steps/s, set-up included)")
    for name, seconds in parts.items():
        print(f"  {name:10s} {1e3 * seconds / log.steps:7.3f} ms/step  {seconds / total:6.1%}")


if __name__ == "__main__":
    main()
