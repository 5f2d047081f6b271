"""The bounds that keep every command finite in memory and time, checked before anything is
allocated. Each is far beyond what a study of the paper's kind uses (its runs have 150 steps,
2–4 robots, 2 targets, 3 sensor types, horizon 1, 50 physics steps per control step), and
docs/limits.md ("Limits and exit statuses") states them."""

import numbers

import numpy as np

from mjtrack.errors import InputError

STEPS = 100_000
"""Control steps of one run (``steps``, ``--steps``)."""
HORIZON = 100
"""The SOG's horizon T."""
ROBOTS = 200
"""Team size N."""
TARGETS = 100
"""Targets M."""
SENSOR_TYPES = 50
"""Sensor types U."""
OBSTACLES = 1000
"""Obstacles of a scenario or a step file (MODEL.md §13)."""
WAYPOINTS = 10_000
"""Points of one ``waypoints`` path."""
SUBSTEPS = 10_000
"""Physics steps per control step (control_period / timestep)."""
PERIOD = (1e-9, 1e4)
"""Seconds of a physics timestep and of a control period."""
PHYSICS_STEPS = 100_000_000
"""Physics steps of a whole run (steps × substeps)."""
SEED = 2**63 - 1
"""The largest seed."""
SEEDS = 10_000
"""Runs per arm of an ensemble (``--seeds``)."""
WORKERS = 1024
"""Local worker processes (``--workers``)."""
DELTAS = 1000
"""Fixed Δ values of a trade-off study (``--deltas``)."""
MAGNITUDE = 1e9
"""The largest absolute value of any number in a scenario (its seed excepted) or a step file:
coordinates (metres), covariances (m²), weights, bounds. Beyond it the products and squares
the filter and the program form leave double precision."""
VARIANCE = 1.0 / MAGNITUDE
"""The smallest eigenvalue of a covariance (m²: P_j, Q_j, the true process noise, Σ_j): below
it P⁻¹ and the 2×2 determinants the model forms leave double precision (a P_j of 1e-300·I
evaluates to NaN)."""
GROWTH = 1e6
"""The most a target's transition A_j may scale its state over a run, ρ(A_j)^steps: beyond
it the filter's covariance leaves double precision."""
EXPONENT = 300.0
"""The largest λ·r across the arena: w·e^{−λr} must stay a representable number."""
VIDEO_SIDE = 7680
"""A video's largest width or height in pixels (8K)."""
VIDEO_PIXELS = 7680 * 4320
"""A video's largest width × height."""
FPS = (1.0, 240.0)
"""Frames per second of a video."""
SPEED = (1e-3, 1e4)
"""Simulated seconds per video second."""
TRAIL = 10_000
"""Control steps of trail behind each body in a video."""
FRAMES = 1_000_000
"""Frames of one video."""
FILE_BYTES = 64 * 2**20
"""The largest scenario or step file read."""
ITEMS = 1_000_000
"""Values in one decoded file, aliases expanded (a YAML alias counts what it repeats)."""
DEPTH = 32
"""Nesting depth of a decoded file."""
DIGITS = 30
"""Digits of an integer in a file (a 400-digit integer is no count and no coordinate)."""


def check_magnitudes(value, field: str, skip=()) -> None:
    """Refuse any finite number under ``value`` (nested mappings and lists) whose absolute
    value exceeds :data:`MAGNITUDE`; non-numbers, NaN and infinity are left to the field's own
    validation. Keys in ``skip`` (at the top level) are not looked at."""
    stack = [(value, field)]
    while stack:
        node, where = stack.pop()
        if isinstance(node, dict):
            stack.extend(reversed([(item, f"{where}.{key}" if where else str(key))
                                   for key, item in node.items()
                                   if not (where == field and key in skip)]))
        elif isinstance(node, list | tuple):
            stack.extend(reversed([(item, f"{where}[{k}]") for k, item in enumerate(node)]))
        elif isinstance(node, numbers.Real) and not isinstance(node, bool | np.bool_):
            try:
                size = abs(float(node))
            except OverflowError:
                size = float("inf")
            if size != size or (size == float("inf") and isinstance(node, float)):
                continue
            if size > MAGNITUDE:
                raise InputError(where, f"{_shown(node)} exceeds the limit of {MAGNITUDE:g} "
                                        "in absolute value (see docs/limits.md)")


def _shown(number) -> str:
    """``number`` as given (its shortest repr), so that one just past the limit does not
    read as the limit itself; an integer too long to print by its count of digits."""
    if isinstance(number, float):
        return repr(float(number))
    if abs(number) < 10**20:
        return repr(int(number))
    return f"an integer of {len(str(abs(number)))} digits"


def check_growth(matrix, periods: int, field: str) -> None:
    """Refuse a transition A_j (p×p) whose spectral radius ρ makes ρ^periods exceed
    :data:`GROWTH`: over that many steps the state and covariance it propagates would
    overflow."""
    radius = float(np.max(np.abs(np.linalg.eigvals(np.asarray(matrix, dtype=float)))))
    if radius > 1.0 and periods * np.log(radius) > np.log(GROWTH):
        raise InputError(field, f"spectral radius {radius:.4g} grows the state by "
                                f"{radius:.4g}^{periods} over {periods} steps, beyond the limit "
                                f"of {GROWTH:g} (see docs/limits.md)")


def at_most(value, limit, field: str, what: str = "") -> None:
    """Refuse ``value`` above ``limit`` with a line that states the limit."""
    if value > limit:
        raise InputError(field, f"{what or f'{value:g}'} exceeds the limit of {limit:g} "
                                "(see docs/limits.md)")


def within(value, bounds: tuple[float, float], field: str) -> None:
    low, high = bounds
    if not low <= value <= high:
        raise InputError(field, f"must be between {low:g} and {high:g} (see docs/limits.md), "
                                f"got {value:g}")


def check_step_file(data) -> None:
    """The bounds on a decoded ``mjtrack-step/1`` document, before it is validated: team size,
    targets, sensor types, horizon, and every number's magnitude."""
    if not isinstance(data, dict):
        return
    check_magnitudes(data, "")
    for key, inner, limit in (("robots", None, ROBOTS), ("targets", "mean", TARGETS),
                              ("sensors", "h", SENSOR_TYPES), ("obstacles", None, OBSTACLES)):
        value = data.get(key)
        if inner is not None:
            value = value.get(inner) if isinstance(value, dict) else None
        if isinstance(value, list):
            at_most(len(value), limit, f"{key}.{inner}" if inner else key,
                    f"{len(value)} entries")
    params = data.get("params")
    horizon = params.get("horizon") if isinstance(params, dict) else None
    if isinstance(horizon, int | float) and not isinstance(horizon, bool):
        at_most(horizon, HORIZON, "params.horizon")
