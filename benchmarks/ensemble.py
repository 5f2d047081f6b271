"""Wall time of one ensemble with 1 and 2 local workers and on a Dask LocalCluster of 2.

    python benchmarks/ensemble.py [SCENARIO] [--seeds 10]

The ensemble is the scenario's risk-aware and no-risk arms over ``--seeds`` seeds; the three
runs must agree exactly, and the script says so."""

import argparse
import time

from mjtrack import scenario as scenarios
from mjtrack.experiments import Arm, run_ensemble

ARMS = (Arm.of("risk-aware"), Arm.of("no-risk", risk_aware=False))


def timed(label: str, baseline: float | None, **where):
    started = time.perf_counter()
    ensemble = run_ensemble(SCENARIO, ARMS, SEEDS, **where)
    wall = time.perf_counter() - started
    speedup = f"  speed-up {baseline / wall:.2f}x" if baseline else ""
    print(f"  {label:28s} {wall:6.1f} s{speedup}")
    return ensemble, wall


def main() -> None:
    global SCENARIO, SEEDS
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenario", nargs="?", default="paper-exp2")
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    SCENARIO, SEEDS = scenarios.load(args.scenario), args.seeds
    print(f"{args.scenario}: {len(ARMS)} arms x {SEEDS} seeds = {len(ARMS) * SEEDS} runs of "
          f"{SCENARIO.steps} steps")
    one, base = timed("1 worker (in process)", None, workers=1)
    two, _ = timed("2 workers (process pool)", base, workers=2)
    from distributed import LocalCluster

    started = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        print(f"  (LocalCluster of 2 started in {time.perf_counter() - started:.1f} s)")
        on_dask, _ = timed("Dask LocalCluster, 2 workers", base, dask=cluster.scheduler_address)
    same = all(one.summary(a.name) == other.summary(a.name)
               for other in (two, on_dask) for a in ARMS)
    print(f"  identical summaries across the three: {same}")


if __name__ == "__main__":
    main()
