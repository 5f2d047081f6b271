"""The obstacle terms of MODEL.md §13 compiled (numba, ``cache=True``): the signed distance sd_o
of a point to a footprint and the sight-line clearance d_ijo of a segment past one, each with
its gradient, and log σ, written for one point, segment and footprint at a time as the loops
that :mod:`mjtrack.model.obstacles` and :mod:`mjtrack.model.visibility` (the readable
reference, tested against) vectorise. A footprint is a box |z_k| ≤ h_k in its own frame
z = Rᵀ(x − c), grown by a radius ρ (a disc: h = 0); ``axes`` is R (2×2, its columns u1, u2).
Every function returns scalars; nothing is allocated.
"""

import numpy as np
from numba import njit


@njit(cache=True)
def to_local(axes, cx, cy, x, y):
    """z = Rᵀ(p − c) of the point p = (x, y)."""
    ox, oy = x - cx, y - cy
    return ox * axes[0, 0] + oy * axes[1, 0], ox * axes[0, 1] + oy * axes[1, 1]


@njit(cache=True)
def to_world(axes, vx, vy):
    """R v of a vector v given in the footprint's frame."""
    return axes[0, 0] * vx + axes[0, 1] * vy, axes[1, 0] * vx + axes[1, 1] * vy


@njit(cache=True)
def _sign(value):
    return 1.0 if value >= 0.0 else -1.0


@njit(cache=True)
def box_signed_distance(zx, zy, hx, hy):
    """The signed distance of the local point z to the box |z_k| ≤ h_k and its gradient in z:
    outside, the unit vector from the box's nearest point; inside and on the boundary ±e_k
    towards the nearest side (sign +1 at 0, the first side on a tie), as
    :func:`mjtrack.model.obstacles.box_signed_distance`."""
    qx, qy = abs(zx) - hx, abs(zy) - hy
    ox, oy = max(qx, 0.0), max(qy, 0.0)
    length = np.sqrt(ox * ox + oy * oy)
    distance = length + min(max(qx, qy), 0.0)
    sx, sy = _sign(zx), _sign(zy)
    if length > 0.0:
        return distance, ox * sx / length, oy * sy / length
    if qx >= qy:
        return distance, sx, 0.0
    return distance, 0.0, sy


@njit(cache=True)
def signed_distance(center, half, radius, axes, o, x, y):
    """sd_o(p) of the point p = (x, y) to footprint o and its gradient (a subgradient at the
    kinks), as :func:`mjtrack.model.obstacles.signed_distance`: (sd, ∂x, ∂y)."""
    zx, zy = to_local(axes[o], center[o, 0], center[o, 1], x, y)
    distance, gx, gy = box_signed_distance(zx, zy, half[o, 0], half[o, 1])
    wx, wy = to_world(axes[o], gx, gy)
    return distance - radius[o], wx, wy


@njit(cache=True)
def _crosses(ax, ay, dx, dy, hx, hy):
    """Whether the local segment a + τ·δ, τ ∈ [0, 1], meets the box (the slab test)."""
    low, high = 0.0, 1.0
    for start, step, h in ((ax, dx, hx), (ay, dy, hy)):
        if step != 0.0:
            first, second = (-h - start) / step, (h - start) / step
            low = max(low, min(first, second))
            high = min(high, max(first, second))
        elif abs(start) > h:
            return False
    return low <= high


@njit(cache=True)
def segment_box_distance(ax, ay, dx, dy, hx, hy):
    """The distance between the local segment a + τ·δ (τ ∈ [0, 1]) and the box |z_k| ≤ h_k,
    0 where they meet, and its gradient in the START point a, (1 − τ*)·e/|e| with e the gap
    between the closest points, as :func:`mjtrack.model.visibility.segment_box_distance`:
    the nearest of the segment's ends to the box and the box's corners to the segment (the
    first of them on a tie). Returns (distance, ∂ax, ∂ay)."""
    ex, ey = ax + dx, ay + dy
    gx, gy = ax - min(max(ax, -hx), hx), ay - min(max(ay, -hy), hy)
    best = np.sqrt(gx * gx + gy * gy)
    weight = 1.0
    bx, by = gx, gy
    gx, gy = ex - min(max(ex, -hx), hx), ey - min(max(ey, -hy), hy)
    distance = np.sqrt(gx * gx + gy * gy)
    if distance < best:
        best, weight, bx, by = distance, 0.0, gx, gy
    length2 = dx * dx + dy * dy
    scale = length2 if length2 > 0.0 else 1.0
    for k in range(4):
        cx = hx if k == 0 or k == 3 else -hx
        cy = hy if k < 2 else -hy
        reach = (cx - ax) * dx + (cy - ay) * dy
        tau = min(max(reach / scale, 0.0), 1.0)
        gx, gy = ax + tau * dx - cx, ay + tau * dy - cy
        distance = np.sqrt(gx * gx + gy * gy)
        if distance < best:
            best, weight, bx, by = distance, 1.0 - tau, gx, gy
    if _crosses(ax, ay, dx, dy, hx, hy):
        return 0.0, 0.0, 0.0
    divide = best if best > 0.0 else 1.0
    return best, bx * (weight / divide), by * (weight / divide)


@njit(cache=True)
def sight_clearance(center, half, radius, axes, o, x, y, tx, ty):
    """d_ijo, the sight-line clearance of the segment from a robot at (x, y) to a target
    estimate at (tx, ty) past footprint o, and ∇_{x_i} d_ijo (a subgradient at kinks), as
    :func:`mjtrack.model.visibility.sight_clearance`: the segment's distance from the
    footprint where it misses it, else the signed lateral separation |n·a| − h_o(n) of the
    line through it (n its unit normal; sign(n·a) taken +1 at 0); a segment of length 0
    gives sd_o of its point. Returns (d, ∂x, ∂y)."""
    axes_o = axes[o]
    ax, ay = to_local(axes_o, center[o, 0], center[o, 1], x, y)
    bx, by = to_local(axes_o, center[o, 0], center[o, 1], tx, ty)
    dx, dy = bx - ax, by - ay
    hx, hy, rho = half[o, 0], half[o, 1], radius[o]
    gap, gap_x, gap_y = segment_box_distance(ax, ay, dx, dy, hx, hy)
    if gap > rho:
        wx, wy = to_world(axes_o, gap_x, gap_y)
        return gap - rho, wx, wy
    length = np.sqrt(dx * dx + dy * dy)
    if not length > 0.0:
        point, px, py = box_signed_distance(ax, ay, hx, hy)
        wx, wy = to_world(axes_o, px, py)
        return point - rho, wx, wy
    ux, uy = dx / length, dy / length
    nx, ny = -uy, ux
    side = nx * ax + ny * ay
    sign = _sign(side)
    line = abs(side) - (hx * abs(nx) + hy * abs(ny) + rho)
    # ∇(s·n·a − h(n)) with dn/da = u nᵀ/|S|: n·[s + u·(s·a − ∇h(n))/|S|]
    along = (ux * (sign * ax - hx * _sign(nx)) + uy * (sign * ay - hy * _sign(ny))) / length
    wx, wy = to_world(axes_o, nx * (sign + along), ny * (sign + along))
    return line, wx, wy


@njit(cache=True)
def log_sigmoid(z):
    """log σ(z) = −log(1 + e^{−z}) as numpy's −logaddexp(0, −z), exact at both ends."""
    if z == 0.0:
        return -np.log(2.0)
    if z > 0.0:
        return -np.log1p(np.exp(-z))
    return z - np.log1p(np.exp(z))
