"""Closed-form algebra of symmetric 2×2 matrices, the only size the model has (p = 2).

A symmetric S = [[a, b], [b, c]] is held as its components (…, 3) = (a, b, c). Inverse,
determinant, trace, eigenvalues and products are a few flops each in this form, where numpy's
general ``inv``/``eigvalsh`` pay microseconds of call overhead per matrix.
"""

import numpy as np


def components(matrices: np.ndarray) -> np.ndarray:
    """(a, b, c) of symmetric S = [[a, b], [b, c]] (…×2×2 → …×3); b is the mean of S01, S10."""
    m = np.asarray(matrices, dtype=float)
    return np.stack([m[..., 0, 0], 0.5 * (m[..., 0, 1] + m[..., 1, 0]), m[..., 1, 1]], axis=-1)


def matrix(s: np.ndarray) -> np.ndarray:
    """The …×2×2 matrices of components s (…×3)."""
    a, b, c = s[..., 0], s[..., 1], s[..., 2]
    return np.stack([np.stack([a, b], axis=-1), np.stack([b, c], axis=-1)], axis=-2)


def det(s: np.ndarray) -> np.ndarray:
    """det S = a·c − b²."""
    return s[..., 0] * s[..., 2] - s[..., 1] * s[..., 1]


def trace(s: np.ndarray) -> np.ndarray:
    """Tr S = a + c."""
    return s[..., 0] + s[..., 2]


def inverse(s: np.ndarray) -> np.ndarray:
    """S⁻¹ = [[c, −b], [−b, a]] / det S, components."""
    d = det(s)
    return np.stack([s[..., 2] / d, -s[..., 1] / d, s[..., 0] / d], axis=-1)


def square(s: np.ndarray) -> np.ndarray:
    """S² = [[a² + b², b(a + c)], [b(a + c), b² + c²]], components."""
    a, b, c = s[..., 0], s[..., 1], s[..., 2]
    bb = b * b
    return np.stack([a * a + bb, b * (a + c), bb + c * c], axis=-1)


def pairing(s: np.ndarray) -> np.ndarray:
    """The weights (a, 2b, c) that turn a dot product with T's components into Tr(S T)."""
    return s * np.array([1.0, 2.0, 1.0])


def eigenvalues(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(λ_min, λ_max) = (a + c)/2 ∓ sqrt(((a − c)/2)² + b²)."""
    mean = 0.5 * (s[..., 0] + s[..., 2])
    radius = np.hypot(0.5 * (s[..., 0] - s[..., 2]), s[..., 1])
    return mean - radius, mean + radius
