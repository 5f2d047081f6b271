"""Soft visibility (MODEL.md §13, an extension beyond the paper): the sight-line clearance of
the segment S from a robot x_i to a target's predicted estimate ê⁻_j past each footprint, and
the visibility the program predicts from it,

    d_ijo = dist(S, F_o) ≥ 0                      where S misses F_o,
    d_ijo = |n·(x_i − c_o)| − h_o(n) ≤ 0          where S crosses F_o (n the unit normal of S),

    log v_ij = Σ_o log σ(κ(d_ijo − m)),           ∇_{x_i} log v_ij = Σ_o κ(1 − σ_ijo) ∇d_ijo.

Crossing, d is the signed lateral separation of the LINE through S from the footprint: its
gradient moves the robot sideways out of the shadow, never through the obstacle. d is
continuous in x_i wherever x_i lies outside the footprint (where a robot must stay), with
kinks where the sight line passes a centre (sign(n·(x_i − c)) is taken +1 at 0), runs along
an edge, or its closest feature changes; the gradients are subgradients there. Its Lipschitz
constant is 1 for a disc with both ends outside it, and 1 + 2‖h‖/|S| at most for a rectangle.

Everything broadcasts over robots × targets × obstacles (N×M×O) and is computed in each
footprint's frame, then turned back into the world's.
"""

import numpy as np

from mjtrack.model.obstacles import Footprints, box_signed_distance, support, unit_sign


def _perp(v: np.ndarray) -> np.ndarray:
    """v turned by +90°: (−v_y, v_x)."""
    out = np.empty(v.shape)
    out[..., 0] = -v[..., 1]
    out[..., 1] = v[..., 0]
    return out


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def _norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(a, a))


CORNER_SIGNS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])


def segment_crosses_box(start: np.ndarray, delta: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Whether the segments start + τ·delta, τ ∈ [0, 1] (…×O×2, local frames) meet the boxes
    |z_k| ≤ h_k (O×2): the slab test, both axes at once."""
    moving = delta != 0.0
    step = np.where(moving, delta, 1.0)
    first, second = (-half - start) / step, (half - start) / step
    inside = np.abs(start) <= half
    low = np.where(moving, np.minimum(first, second), np.where(inside, -np.inf, np.inf))
    high = np.where(moving, np.maximum(first, second), np.where(inside, np.inf, -np.inf))
    return (np.maximum(np.maximum(low[..., 0], low[..., 1]), 0.0)
            <= np.minimum(np.minimum(high[..., 0], high[..., 1]), 1.0))


def segment_box_distance(start: np.ndarray, delta: np.ndarray, half: np.ndarray, *,
                         gradient: bool = False):
    """The distance between the segments start + τ·delta (…×O×2, local frames) and the boxes
    |z_k| ≤ h_k (O×2), 0 where they meet; with ``gradient`` also its gradient in the START
    point (…×O×2), (1 − τ*)·e/|e| with e the gap between the closest points and τ* where the
    segment's lies (0 where they meet). Two disjoint convex polygons are closest between a
    vertex of one and the other, so the candidates are the segment's ends to the box and the
    box's corners to the segment (the first of them on a tie)."""
    start, delta = np.broadcast_arrays(start, delta)
    near_start = start - np.clip(start, -half, half)
    near_end = start + delta - np.clip(start + delta, -half, half)
    corners = (CORNER_SIGNS[:, None, :] * half).swapaxes(0, 1)  # O×4×2
    length2 = _dot(delta, delta)[..., None]
    reach = _dot(corners - start[..., None, :], delta[..., None, :])
    tau = np.clip(reach / np.where(length2 > 0.0, length2, 1.0), 0.0, 1.0)
    gaps = np.concatenate([near_start[..., None, :], near_end[..., None, :],
                           start[..., None, :] + tau[..., None] * delta[..., None, :]
                           - corners], axis=-2)
    distances = _norm(gaps)
    nearest = np.argmin(distances, axis=-1)[..., None]
    best = np.take_along_axis(distances, nearest, axis=-1)[..., 0]
    crossing = segment_crosses_box(start, delta, half)
    best = np.where(crossing, 0.0, best)
    if not gradient:
        return best
    # the weight (1 − τ) of each candidate's gap in the start point: 1, 0 and the corners'
    weight = np.concatenate([np.ones(tau.shape[:-1] + (1,)), np.zeros(tau.shape[:-1] + (1,)),
                             1.0 - tau], axis=-1)
    scale = weight / np.where(distances > 0.0, distances, 1.0)
    grad = np.take_along_axis(gaps * scale[..., None], nearest[..., None], axis=-2)[..., 0, :]
    return best, np.where(crossing[..., None], 0.0, grad)


def sight_clearance(robots: np.ndarray, targets: np.ndarray, footprints: Footprints, *,
                    gradient: bool = False):
    """d_ijo, the sight-line clearance of the segment from robot x_i (N×2) to target estimate
    ê_j (M×2) past footprint o (N×M×O, see the module's docstring), and with ``gradient``
    ∇_{x_i} d_ijo (N×M×O×2, a subgradient at kinks). Where x_i = ê_j the segment is a point:
    d is then sd_o(x_i)."""
    a = footprints.to_local(np.asarray(robots, dtype=float))[:, None]
    b = footprints.to_local(np.asarray(targets, dtype=float))[None, :]
    delta = b - a
    half, radius = footprints.half, footprints.radius
    if gradient:
        gap, gap_grad = segment_box_distance(a, delta, half, gradient=True)
    else:
        gap = segment_box_distance(a, delta, half)
    length = _norm(delta)
    on = length > 0.0
    direction = delta / np.where(on, length, 1.0)[..., None]
    normal = _perp(direction)
    side = _dot(normal, a)
    sign = unit_sign(side)
    line = np.abs(side) - support(normal, footprints)
    point, point_grad = box_signed_distance(a, half, gradient=True)
    point = point - radius
    misses = gap > radius
    clearance = np.where(misses, gap - radius, np.where(on, line, point))
    if not gradient:
        return clearance
    # ∇(s·n·A − h(n)) with dn/dA = u nᵀ/|S|: n·[s + u·(s·A − ∇h(n))/|S|]
    support_grad = half * unit_sign(normal)
    along = _dot(direction, sign[..., None] * a - support_grad) / np.where(on, length, 1.0)
    line_grad = normal * (sign + along)[..., None]
    local = np.where(misses[..., None], gap_grad,
                     np.where(on[..., None], line_grad, point_grad))
    return clearance, footprints.to_world(local)


def log_sigmoid(z: np.ndarray) -> np.ndarray:
    """log σ(z) = −log(1 + e^{−z}), without overflow or underflow at either end."""
    return -np.logaddexp(0.0, -z)


def log_visibility(clearance: np.ndarray, kappa: float, margin: float,
                   counts: np.ndarray | None = None):
    """log v_ij = Σ_o log σ(κ(d_ijo − m)) (N×M) from the clearances d (N×M×O), and the weights
    κ(1 − σ_ijo) (N×M×O) of :func:`log_visibility_gradient`. ``margin`` is m, signed: +m counts
    a pair seen only clear of the edge (tracking), −m counts it exposed until m inside the
    shadow (per-robot risk). ``counts`` (N×O) leaves out the obstacles lower than a robot."""
    z = kappa * (clearance - margin)
    terms = log_sigmoid(z)
    weights = kappa * np.exp(log_sigmoid(-z))
    if counts is not None:
        terms = np.where(counts[:, None, :], terms, 0.0)
        weights = np.where(counts[:, None, :], weights, 0.0)
    return over_obstacles(terms), weights


def log_visibility_gradient(weights: np.ndarray, clearance_gradient: np.ndarray) -> np.ndarray:
    """∇_{x_i} log v_ij = Σ_o κ(1 − σ_ijo) ∇d_ijo (N×M×2) from the weights of
    :func:`log_visibility` and ∇d (N×M×O×2)."""
    return over_obstacles(weights[..., None] * clearance_gradient, axis=2)


def over_obstacles(terms: np.ndarray, axis: int = -1) -> np.ndarray:
    """The sum of ``terms`` over the obstacles' ``axis``, added in order (o = 0, 1, …), as the
    compiled kernels add them (numpy's pairwise sum would round differently from eight
    obstacles on, and the kernels are held to this model to the last bits)."""
    if terms.shape[axis] == 0:
        return np.zeros(np.delete(terms.shape, axis % terms.ndim))
    return np.take(np.cumsum(terms, axis=axis), -1, axis=axis)


def visibility_curvature(clearance: np.ndarray, clearance_gradient: np.ndarray, kappa: float,
                         margin: float, counts: np.ndarray | None = None) -> np.ndarray:
    """K_ij = −∂²log v_ij/∂x_i² with the clearances d_ijo taken linear in x_i (N×M×3
    components, positive semidefinite): Σ_o κ² σ_ijo (1 − σ_ijo) ∇d_ijo ∇d_ijoᵀ, σ_ijo =
    σ(κ(d_ijo − m)), over the obstacles that count (``counts``, N×O); from d (N×M×O) and ∇d
    (N×M×O×2), ``margin`` m signed as in :func:`log_visibility`. What a controller that
    linearises d, not v, keeps of v's curvature."""
    z = kappa * (clearance - margin)
    weight = kappa * kappa * np.exp(log_sigmoid(z) + log_sigmoid(-z))
    if counts is not None:
        weight = np.where(counts[:, None, :], weight, 0.0)
    g = clearance_gradient
    return np.stack([over_obstacles(weight * (g[..., 0] * g[..., 0])),
                     over_obstacles(weight * (g[..., 0] * g[..., 1])),
                     over_obstacles(weight * (g[..., 1] * g[..., 1]))], axis=-1)


TRANSITION = 0.05
"""A visibility term σ(κ(d − m)) is in transition while it lies strictly between this and
1 − this (MODEL.md §13): there v changes by orders of magnitude over a few 1/κ, and a
linearising controller keeps its trust region at most 1/κ."""
TRANSITION_EDGE = float(np.log((1.0 - TRANSITION) / TRANSITION))
"""|κ(d − m)| below this (log 19): σ in (0.05, 0.95)."""


def in_transition(clearance: np.ndarray, kappa: float, margin: float,
                  counts: np.ndarray | None = None) -> np.ndarray:
    """Per robot (N), whether some term σ(κ(d_ijo − m)) of its soft visibility is in
    transition, 0.05 < σ < 0.95, from the clearances d (N×M×O); ``margin`` m signed as in
    :func:`log_visibility`, ``counts`` (N×O) the obstacles that count."""
    inside = np.abs(kappa * (clearance - margin)) < TRANSITION_EDGE
    if counts is not None:
        inside &= counts[:, None, :]
    return inside.any(axis=(1, 2))
