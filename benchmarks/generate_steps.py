"""Write a seeded set of step files (STEP_FORMAT.md) for the controller benchmark.

N from 2 to 30, M from 1 to 10, heterogeneous and partly failed Γ, both paper parameter sets,
fixed Δ, risk-aware and no-risk, robots starting too close.

    python benchmarks/generate_steps.py [OUT_DIR] [--seed S]
"""

import argparse
from pathlib import Path

import numpy as np

from mjtrack.generate import random_problem

SIZES = [(2, 1), (2, 2), (3, 2), (4, 2), (6, 3), (10, 4), (15, 5), (20, 8), (30, 10)]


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


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out", nargs="?", default="renders/bench-steps")
    parser.add_argument("--seed", type=int, default=2026)
    args = parser.parse_args()
    print(f"wrote {len(generate(Path(args.out), args.seed))} step files to {args.out}")
