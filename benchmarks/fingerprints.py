"""One fingerprint per closed-loop episode: the SHA-1 of every array of its EpisodeLog except
the timings (positions, estimates, covariances, Γ, Δ, failures, objective, f_j, g, statuses,
MuJoCo states, motion, and where the solve time is NaN), so that a change meant to leave the
closed loop bit-identical can be checked by diffing the output before and after it.

    python benchmarks/fingerprints.py [SCENARIO ...] [--controllers hold scp] [--seeds 0 1]
"""

import argparse
import hashlib

import numpy as np

from mjtrack import controllers
from mjtrack import scenario as scenarios
from mjtrack.sim.episode import run_episode
from mjtrack.sim.log import ARRAYS

TIMINGS = ("solve_time", "physics_time", "filter_time", "controller_time")
DEFAULT = ("paper-exp1", "paper-exp2", "team-30x10")


def fingerprint(log) -> str:
    digest = hashlib.sha1()
    for name in ARRAYS:
        if name not in TIMINGS:
            array = np.ascontiguousarray(getattr(log, name))
            digest.update(f"{name}{array.dtype.str}{array.shape}".encode())
            digest.update(array.tobytes())
    digest.update(np.isnan(log.solve_time).tobytes())
    return digest.hexdigest()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenarios", nargs="*", default=list(DEFAULT))
    parser.add_argument("--controllers", nargs="+", default=["hold", "scp"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    args = parser.parse_args()
    for name in args.scenarios:
        for controller_name in args.controllers:
            for seed in args.seeds:
                sc = scenarios.load(name).with_options(seed=seed)
                log = run_episode(sc, controllers.create(controller_name, sc.n_robots,
                                                         sc.n_targets))
                print(f"{name} {controller_name} seed {seed}: {fingerprint(log)}")


if __name__ == "__main__":
    main()
