"""Closed-form algebra of symmetric 2×2 matrices, the only size the model has (p = 2).

A symmetric S = [[a, b], [b, c]] is held as its components (…, 3) = (a, b, c). Inverse,
determinant, trace, eigenvalues and products are a few flops each in this form, where numpy's
general ``inv``/``eigvalsh`` pay microseconds of call overhead per matrix.
"""

import numpy as np


def pack(a, b, c) -> np.ndarray:
    """The components (…×3) of [[a, b], [b, c]] (broadcast; faster than ``np.stack``)."""
    out = np.empty(np.broadcast(a, b, c).shape + (3,))
    out[..., 0] = a
    out[..., 1] = b
    out[..., 2] = c
    return out


def components(matrices: np.ndarray) -> np.ndarray:
    """(a, b, c) of symmetric S = [[a, b], [b, c]] (…×2×2 → …×3); b is the mean of S01, S10."""
    m = np.asarray(matrices, dtype=float)
    return pack(m[..., 0, 0], 0.5 * (m[..., 0, 1] + m[..., 1, 0]), m[..., 1, 1])


def matrix(s: np.ndarray) -> np.ndarray:
    """The …×2×2 matrices of components s (…×3)."""
    out = np.empty(s.shape[:-1] + (2, 2))
    out[..., 0, 0] = s[..., 0]
    out[..., 0, 1] = s[..., 1]
    out[..., 1, 0] = s[..., 1]
    out[..., 1, 1] = s[..., 2]
    return out


def det(s: np.ndarray) -> np.ndarray:
    """det S = a·c − b²."""
    return s[..., 0] * s[..., 2] - s[..., 1] * s[..., 1]


def trace(s: np.ndarray) -> np.ndarray:
    """Tr S = a + c."""
    return s[..., 0] + s[..., 2]


def inverse(s: np.ndarray) -> np.ndarray:
    """S⁻¹ = [[c, −b], [−b, a]] / det S, components."""
    d = det(s)
    return pack(s[..., 2] / d, -s[..., 1] / d, s[..., 0] / d)


def square(s: np.ndarray) -> np.ndarray:
    """S² = [[a² + b², b(a + c)], [b(a + c), b² + c²]], components."""
    a, b, c = s[..., 0], s[..., 1], s[..., 2]
    bb = b * b
    return pack(a * a + bb, b * (a + c), bb + c * c)


def pairing(s: np.ndarray) -> np.ndarray:
    """The weights (a, 2b, c) that turn a dot product with T's components into Tr(S T)."""
    return s * np.array([1.0, 2.0, 1.0])


def eigenvalues(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(λ_min, λ_max) = (a + c)/2 ∓ sqrt(((a − c)/2)² + b²)."""
    mean = 0.5 * (s[..., 0] + s[..., 2])
    radius = np.hypot(0.5 * (s[..., 0] - s[..., 2]), s[..., 1])
    return mean - radius, mean + radius


def outer(v: np.ndarray) -> np.ndarray:
    """v vᵀ, components, for vectors v (…×2)."""
    x, y = v[..., 0], v[..., 1]
    return pack(x * x, x * y, y * y)


def congruence(s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """S T S, components (symmetric for symmetric S and T)."""
    a, b, c = s[..., 0], s[..., 1], s[..., 2]
    p, q, r = t[..., 0], t[..., 1], t[..., 2]
    row0 = a * p + b * q, a * q + b * r
    row1 = b * p + c * q, b * q + c * r
    return pack(row0[0] * a + row0[1] * b, row0[0] * b + row0[1] * c,
                row1[0] * b + row1[1] * c)


def psd_part(s: np.ndarray) -> np.ndarray:
    """S with its negative eigenvalue(s) set to 0, components: S itself when λ_min ≥ 0, 0 when
    λ_max ≤ 0, else λ_max·v vᵀ = λ_max (S − λ_min I)/(λ_max − λ_min) (v the top eigenvector)."""
    low, high = eigenvalues(s)
    gap = np.where(high > low, high - low, 1.0)
    scale = np.where(low >= 0.0, 1.0, np.where(high <= 0.0, 0.0, high / gap))
    shift = np.where((low < 0.0) & (high > 0.0), low, 0.0)
    out = s * scale[..., None]
    out[..., 0] -= scale * shift
    out[..., 2] -= scale * shift
    return out
