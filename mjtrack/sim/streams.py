"""The random streams of one run (MODEL.md §9, paired runs).

A run's seed is split once with ``numpy.random.SeedSequence(seed).spawn`` into independent,
named streams. No stream's number of draws depends on what the robots do, so two runs with the
same seed and different controllers see the same targets and the same noise (common random
numbers) and differ only by what the controllers decide.
"""

from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class RandomStreams:
    """One generator per source of randomness, each a child of the run's seed."""

    initial_estimates: np.random.Generator
    """ê_j(0) ~ N(e_j(0), P_j(0))."""
    target_motion: np.random.Generator
    """The targets' process noise w_j and their random-walk inputs."""
    measurement_noise: np.random.Generator
    """ν of every (robot, sensor type, target), working or not."""
    failures: np.random.Generator
    """One detection draw and one lost-sensor draw per (robot, target)."""

    @classmethod
    def from_seed(cls, seed: int) -> "RandomStreams":
        """One generator per stream, spawned from ``SeedSequence(seed)`` in field order, so
        that each stream's draws do not depend on how many the others make (MODEL.md §9)."""
        children = np.random.SeedSequence(seed).spawn(len(fields(cls)))
        return cls(*(np.random.default_rng(child) for child in children))
