"""The sensing margin Δ (MODEL.md §7).

    Δ = ‖Γ‖_F − ‖Γ_min‖_F,   ‖Γ‖_F = sqrt(number of working sensors) for a 0/1 matrix,

Γ_min a smallest set of working sensors that observes every target. Duplicated types add
nothing to rank, so the search runs over the distinct working types (2^U subsets).
"""

from itertools import combinations

import numpy as np

from mjtrack.model.gramian import observable


def minimal_observable_count(types: np.ndarray, outer: np.ndarray, powers: np.ndarray):
    """The size of the smallest subset of the sensor types ``types`` (indices) that observes
    every target, or None when even all of them cannot. ``outer`` holds h_lᵀh_l (U×p×p)."""
    for size in range(1, len(types) + 1):
        for subset in combinations(types, size):
            if observable(outer[list(subset)].sum(axis=0), powers):
                return size
    return None


def sensing_margin(
    gamma: np.ndarray, gamma_deploy: np.ndarray, outer: np.ndarray, powers: np.ndarray
) -> float:
    """Δ for the working sensors Γ, with Γ⁰ = ``gamma_deploy``.

    Observable now: Δ = ‖Γ‖_F − ‖Γ_min‖_F ≥ 0. Not observable: Δ = min(0, ‖Γ‖_F − ‖Γ_min⁰‖_F)
    ≤ 0, Γ_min⁰ taken over the deployment types (the min keeps duplicated types from making an
    unobservable team look as if it had a margin).
    """
    norm = np.sqrt(gamma.sum())
    needed = minimal_observable_count(np.flatnonzero(gamma.any(axis=0)), outer, powers)
    if needed is not None:
        return float(norm - np.sqrt(needed))
    needed_deploy = minimal_observable_count(
        np.flatnonzero(gamma_deploy.any(axis=0)), outer, powers
    )
    if needed_deploy is None:
        raise ValueError("the deployment sensors Γ⁰ cannot observe the targets")
    return float(min(0.0, norm - np.sqrt(needed_deploy)))


def effective_margin(delta: float, delta_floor: float) -> float:
    """Δ_eff = max(Δ, Δ_floor), which keeps w1·Δ and w2/Δ defined."""
    return max(delta, delta_floor)
