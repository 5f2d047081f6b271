"""What a video draws in 2-D around MuJoCo's bodies, as layers: the risk field's heat map
and the trails under the bodies; estimates, failures and labels over them; each layer with
its legend entries and its lines of the info panel.

A layer is a small object built from the episode log. ``under(canvas, view, frame)`` paints
on the floor before MuJoCo's bodies are composited, ``over(canvas, view, frame)`` after them,
both through the view's projection (never by scaling on their own, so that another view
serves); ``caption(frame)`` gives lines for the info panel, ``legend`` its legend entries.
:func:`default_layers` lists them in drawing order; a new layer is added there.

Obstacles and platforms (MODEL.md §13, §14): MuJoCo renders the obstacles in its tiles, each
shaded by its height (:func:`obstacle_shades`, set on the replay's model; the legend's entry
is :class:`ObstacleHeights`'); :class:`SightLines` draws a thin line from each robot to each
target it sees and counts the targets no robot sees; and :class:`Labels` draws each robot's
:class:`PlatformGlyph` of :data:`PLATFORM_GLYPHS`: a wheeled base's heading, a quadrotor's
four rotors, a flying robot's drop shadow (its altitude).
"""

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from matplotlib import colormaps
from PIL import Image, ImageDraw

from mjtrack import style
from mjtrack.model.risk import risk_field, risk_peak
from mjtrack.render.camera import Framing
from mjtrack.render.canvas import Canvas, line, sprite, text_width
from mjtrack.sim.log import EpisodeLog
from mjtrack.sim.world import OBSTACLE_RGBA

BILINEAR = Image.Resampling.BILINEAR

FLOOR = (243, 242, 238)
INK = (30, 30, 30)
HALO = (255, 255, 255)
PANEL = (255, 255, 255)
PANEL_OPACITY = 0.88
ROBOT = (30, 30, 30)
TARGET = (214, 32, 32)
"""The legend's swatches: what MuJoCo's lights make of the bundled bodies' rgba seen from
above (robot 0.08 grey, target 0.85, 0.1, 0.1)."""
ROBOT_TRAIL = (70, 70, 78)
TARGET_TRAIL = (210, 60, 50)
ESTIMATE = (21, 101, 192)
FAILURE = (255, 140, 0)

RISK_COLOUR_RANGE = (0.15, style.RISK_TOP)
"""The part of the figures' colour map the heat map spans (it fades to clear below)."""
RISK_OPACITY = 0.8
RISK_GAMMA = 0.8
RISK_FLOOR = 0.05
"""The fraction of the peak below which the heat map is clear."""
RISK_GRID = 4
"""Pixels between the points where the field is evaluated; bilinear between them."""
TRAIL_OPACITY = 0.85
MIN_SPREAD = 0.12
MAX_SPREAD = 3.0
"""Metres: the drawn one-sigma ellipse's semi-axes are kept within these, so that it stays
visible and a diverged filter does not cover the scene (the panel gives Tr(P_j))."""
FLASH_SECONDS = 0.6
FLASH_RADIUS = 0.45
MARK_ARM = 0.28


@dataclass(frozen=True)
class Frame:
    """What one video frame shows: frame ``index``, the control ``step`` whose state it
    shows and the step whose filter estimate it shows (``shown``: the last one at the end),
    its simulated ``time`` (s), and the bodies' positions then (N×2, M×2); each robot's
    heading (rad; 0 for a point) and the height of its body above the floor (m) then (N)."""

    index: int
    step: int
    shown: int
    time: float
    robots: np.ndarray
    targets: np.ndarray
    headings: np.ndarray | None = None
    heights: np.ndarray | None = None

    def robots_3d(self) -> np.ndarray:
        """The robots' bodies in 3-D (N×3): where a perspective view shows them."""
        heights = np.zeros(len(self.robots)) if self.heights is None else self.heights
        return np.column_stack([self.robots, heights])


def unit(view: Framing) -> float:
    """Pixels per point of line width: 1 at 720 rows, in proportion to the frame."""
    return max(view.height / 720, 0.45)


def text_size(height: int) -> int:
    return max(11, round(height / 40))


@dataclass(frozen=True)
class LegendEntry:
    """A row of the legend: ``icon(canvas, box)`` draws the symbol in ``box`` (x0, y0, x1,
    y1), then ``label``."""

    label: str
    icon: Callable[[Canvas, tuple], None]
    order: int = 50
    """Rows go by ``order``: the bodies (0–9), their estimates (10), the fields (20), trails
    (30), events (40)."""


class Layer:
    """One thing the video draws; see the module's docstring."""

    legend: tuple[LegendEntry, ...] = ()

    def under(self, canvas: Canvas, view: Framing, frame: Frame) -> None:
        pass

    def over(self, canvas: Canvas, view: Framing, frame: Frame) -> None:
        pass

    def caption(self, frame: Frame) -> list[str]:
        return []


class RiskField(Layer):
    """The risk field Σ_j φ_j (MODEL.md §5) at the targets' positions of the frame as a heat
    map: colour and opacity grow with the field's fraction of the largest peak
    c_j/(2π√det Σ_j); clear below ``RISK_FLOOR`` of it."""

    def __init__(self, log: EpisodeLog):
        self.c = np.asarray(log.team.risk_c, dtype=float)
        self.sigma = np.asarray(log.team.risk_sigma, dtype=float)
        self.peak = float(np.max(risk_peak(self.c, self.sigma))) if len(self.c) else 1.0
        self.reach = risk_reach(self.sigma)
        colours = colormaps[style.RISK_COLOURS](np.linspace(*RISK_COLOUR_RANGE, 256))[:, :3]
        self.lut = np.round(255 * colours).astype(np.uint8)
        self.legend = (LegendEntry(f"risk φ (peak {self.peak:.2g})", self.icon, 20),)

    def opacity(self, fraction: np.ndarray) -> np.ndarray:
        rising = np.clip((fraction - RISK_FLOOR) / (1 - RISK_FLOOR), 0.0, 1.0)
        return RISK_OPACITY * rising ** RISK_GAMMA

    def colour(self, fraction: np.ndarray) -> np.ndarray:
        return self.lut[np.clip(np.round(255 * fraction), 0, 255).astype(np.intp)]

    def under(self, canvas, view, frame):
        if not len(self.c):
            return
        boxes = np.array([view.pixel_box(centre, reach)
                          for centre, reach in zip(frame.targets, self.reach, strict=True)])
        left = max(int(np.floor(boxes[:, 0].min())), 0)
        top = max(int(np.floor(boxes[:, 1].min())), 0)
        right = min(int(np.ceil(boxes[:, 2].max())), canvas.width)
        bottom = min(int(np.ceil(boxes[:, 3].max())), canvas.height)
        if right <= left or bottom <= top:
            return
        g = RISK_GRID
        columns = left + g * (np.arange(-(-(right - left) // g)) + 0.5)
        rows = top + g * (np.arange(-(-(bottom - top) // g)) + 0.5)
        grid = np.stack(np.meshgrid(columns, rows), axis=-1)
        field = risk_field(view.plane(grid).reshape(-1, 2), frame.targets, self.c, self.sigma)
        fraction = (field.sum(axis=1) / self.peak).reshape(grid.shape[:2])
        size, box = (len(columns) * g, len(rows) * g), (0, 0, right - left, bottom - top)
        rgb = Image.fromarray(self.colour(fraction), "RGB").resize(size, BILINEAR)
        alpha = Image.fromarray(np.round(255 * self.opacity(fraction)).astype(np.uint8),
                                "L").resize(size, BILINEAR)
        canvas.paste_masked(rgb.crop(box), alpha.crop(box), (left, top))

    def icon(self, canvas, box):
        x0, y0, x1, y1 = (int(v) for v in box)
        fraction = np.linspace(0.0, 1.0, x1 - x0)[None, :].repeat(y1 - y0, axis=0)
        rgba = np.dstack([self.colour(fraction),
                          np.round(255 * self.opacity(fraction)).astype(np.uint8)])
        canvas.paste(Image.fromarray(rgba, "RGBA"), (x0, y0))


def risk_reach(sigma: np.ndarray) -> np.ndarray:
    """How far (metres) each target's field reaches above ``RISK_FLOOR`` of its peak: φ_j
    falls off as exp(−½ dᵀΣ_j⁻¹d), so at sqrt(−2 ln RISK_FLOOR · λ_max(Σ_j))."""
    if not len(sigma):
        return np.zeros(0)
    return np.sqrt(-2.0 * np.log(RISK_FLOOR) * np.linalg.eigvalsh(sigma).max(axis=1))


class Trails(Layer):
    """The last ``length`` control steps of each body's path as a line that fades out with
    age, up to where the body is at the frame."""

    def __init__(self, log: EpisodeLog, length: int):
        self.log, self.length = log, length
        seconds = length * log.control_period
        self.legend = ((LegendEntry(f"trail, last {seconds:.3g} s", self.icon, 30),)
                       if length else ())

    def under(self, canvas, view, frame):
        if not self.length:
            return
        first = max(0, frame.step - self.length + 1)
        width = 3 * unit(view)
        for past, now, colour in ((self.log.robots, frame.robots, ROBOT_TRAIL),
                                  (self.log.targets, frame.targets, TARGET_TRAIL)):
            for i in range(now.shape[0]):
                path = view.pixels(np.vstack([past[first:frame.step + 1, i], now[i]]))
                canvas.polyline(path, colour, width, fade(len(path) - 1))

    def icon(self, canvas, box):
        x0, y0, x1, y1 = box
        xs = np.linspace(x0 + 2, x1 - 2, 9)
        points = np.stack([xs, np.full_like(xs, (y0 + y1) / 2)], axis=1)
        canvas.polyline(points, ROBOT_TRAIL, max(2.0, (y1 - y0) / 5), fade(8))


def fade(segments: int) -> np.ndarray:
    """Opacities of a trail's segments, oldest first: from clear to ``TRAIL_OPACITY``."""
    return TRAIL_OPACITY * np.arange(1, segments + 1) / max(segments, 1)


class Estimates(Layer):
    """The filter's estimate of each target: its one-sigma ellipse dᵀP_j⁻¹d = 1 on the floor
    (semi-axes within [MIN_SPREAD, MAX_SPREAD] metres) and a dot over the bodies at the mean,
    blue on a white rim so that both read over the heat map and a target."""

    def __init__(self, log: EpisodeLog):
        self.log = log
        self.legend = (LegendEntry("estimate ± 1σ", self.icon, 10),)

    def under(self, canvas, view, frame):
        u = unit(view)
        for mean, cov in zip(self.log.estimate[frame.shown], self.log.covariance[frame.shown],
                             strict=True):
            centre, scaled, directions = view.floor_ellipse(mean, *spread(cov))
            canvas.ellipse(centre, scaled, directions, HALO, 4 * u, 0.9)
            canvas.ellipse(centre, scaled, directions, ESTIMATE, 1.8 * u)

    def over(self, canvas, view, frame):
        u = unit(view)
        for mean in self.log.estimate[frame.shown]:
            centre = view.pixels(mean)
            canvas.disc(centre, 5 * u + 1, HALO)
            canvas.disc(centre, 3.5 * u + 1, ESTIMATE)

    def icon(self, canvas, box):
        x0, y0, x1, y1 = box
        centre = ((x0 + x1) / 2, (y0 + y1) / 2)
        size = (y1 - y0) / 2
        canvas.ellipse(centre, (1.6 * size, 0.9 * size), np.eye(2), ESTIMATE,
                       max(1.2, size / 5))
        canvas.disc(centre, 0.55 * size, HALO)
        canvas.disc(centre, 0.4 * size, ESTIMATE)


def spread(cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Semi-axes (metres, kept within [MIN_SPREAD, MAX_SPREAD]) and their directions (the
    columns of a 2×2 rotation) of the one-sigma ellipse dᵀ cov⁻¹ d = 1."""
    values, vectors = np.linalg.eigh(np.asarray(cov, dtype=float))
    if np.linalg.det(vectors) < 0:
        vectors[:, 1] = -vectors[:, 1]
    return np.clip(np.sqrt(np.maximum(values, 0.0)), MIN_SPREAD, MAX_SPREAD), vectors


class Failures(Layer):
    """Where and when a robot lost a sensor: from then on an orange cross on the floor where
    it was, and over the robot an orange ring that fades out over ``FLASH_SECONDS``."""

    def __init__(self, log: EpisodeLog):
        self.log = log
        self.when = (log.failures[:, 0] + 1) * log.control_period
        self.where = (log.robots[log.failures[:, 0] + 1, log.failures[:, 1]]
                      if len(log.failures) else np.zeros((0, 2)))
        self.legend = (LegendEntry("sensor lost", self.icon, 40),)

    def lost(self, frame: Frame) -> np.ndarray:
        return self.when <= frame.time + 1e-9

    def under(self, canvas, view, frame):
        u = unit(view)
        arm = max(MARK_ARM * view.pixels_per_metre, 5 * u)
        for where in self.where[self.lost(frame)]:
            cross(canvas, view.pixels(where), arm, 2.6 * u)

    def over(self, canvas, view, frame):
        u = unit(view)
        lost = self.lost(frame)
        for (_, robot, _, _), when in zip(self.log.failures[lost], self.when[lost],
                                          strict=True):
            age = frame.time - when
            if age < FLASH_SECONDS:
                radius = max(FLASH_RADIUS * view.pixels_per_metre, 10 * u)
                canvas.ellipse(view.pixels(frame.robots_3d()[robot]), (radius, radius), np.eye(2),
                               FAILURE, 4 * u, 1 - age / FLASH_SECONDS)

    def icon(self, canvas, box):
        x0, y0, x1, y1 = box
        cross(canvas, ((x0 + x1) / 2, (y0 + y1) / 2), (y1 - y0) / 2.2, max(1.5, (y1 - y0) / 6))


def cross(canvas: Canvas, centre, arm: float, width: float) -> None:
    """An orange × of half-diagonal ``arm`` pixels on a white rim (one sprite per size)."""
    image, (dx, dy) = cross_sprite(round(arm, 1), round(width, 1))
    canvas.paste(image, (centre[0] + dx, centre[1] + dy))


@lru_cache(maxsize=32)
def cross_sprite(arm: float, width: float):
    d = arm / np.sqrt(2)
    strokes = (np.array([(-d, -d), (d, d)]), np.array([(-d, d), (d, -d)]))
    return sprite([*((line(stroke, width + 2.5, 0.9), HALO) for stroke in strokes),
                   *((line(stroke, width), FAILURE) for stroke in strokes)])


class PlatformGlyph:
    """What is drawn for a robot of one platform besides MuJoCo's body (MODEL.md §14):
    ``under`` on the floor, ``over`` on top, for robot ``robot`` of ``frame``. The paper's
    point needs nothing besides its disc, unless it flies: then its drop shadow."""

    def under(self, canvas: Canvas, view: Framing, frame: Frame, robot: int) -> None:
        drop_shadow(canvas, view, frame, robot)

    def over(self, canvas: Canvas, view: Framing, frame: Frame, robot: int) -> None:
        pass


HEADING = (255, 176, 32)
SHADOW = (40, 40, 48)
SHADOW_SLOPE = 0.45
"""The drop shadow falls this many metres aside per metre of height (a sun 66° high, in
the south-east of a top-down view: down and to the right)."""
SHADOW_DIRECTION = np.array([1.0, -1.0]) / np.sqrt(2.0)
FLYING = 0.5
"""Metres above the floor beyond which a body casts a drop shadow."""


def drop_shadow(canvas: Canvas, view, frame: Frame, robot: int) -> None:
    """A flying robot's altitude as a drop shadow: a soft dark disc on the floor, offset from
    the point under the robot in proportion to its height, fainter the higher it flies,
    tied to that point by a thin line."""
    if frame.heights is None or frame.heights[robot] < FLYING:
        return
    height = float(frame.heights[robot])
    under = frame.robots[robot]
    shadow = under + SHADOW_SLOPE * height * SHADOW_DIRECTION
    u = unit(view)
    radius = max(0.35 * view.pixels_per_metre, 6 * u)
    opacity = shadow_opacity(height)
    centre = view.pixels(shadow)
    canvas.polyline(view.pixels(np.array([under, shadow])), SHADOW, 1.2 * u, 0.3)
    canvas.disc(centre, 1.35 * radius, SHADOW, 0.35 * opacity)
    canvas.disc(centre, radius, SHADOW, opacity)


def shadow_opacity(height: float) -> float:
    """A drop shadow fades as its body climbs: 0.35 at 1 m, 0.15 from 5 m up."""
    return float(np.clip(0.4 - 0.05 * height, 0.15, 0.35))


class WheeledGlyph(PlatformGlyph):
    """A differential-drive robot: an arrowhead along its heading, out of its nose, so the
    heading reads at any zoom (MuJoCo draws the chassis and the wheels)."""

    def over(self, canvas, view, frame, robot):
        heading = 0.0 if frame.headings is None else float(frame.headings[robot])
        u = unit(view)
        size = max(0.28 * view.pixels_per_metre, 7 * u)
        ahead = np.array([np.cos(heading), np.sin(heading)])
        side = np.array([-ahead[1], ahead[0]])
        metre = 1.0 / view.pixels_per_metre
        centre = frame.robots[robot]
        tip = centre + 1.7 * size * metre * ahead
        back = centre + 0.75 * size * metre * ahead
        wedge = view.pixels(np.array([tip, back + 0.55 * size * metre * side,
                                      back - 0.55 * size * metre * side]))
        canvas.polyline(np.vstack([wedge, wedge[:1]]), HALO, 2.4 * u, 0.95)
        canvas.polygon(wedge, HEADING)


class RotorGlyph(PlatformGlyph):
    """A quadrotor: its drop shadow on the floor and its four rotors as rings, at least a few
    pixels wide, where its body flies."""

    ROTORS = np.array([[-0.14, -0.18], [-0.14, 0.18], [0.14, 0.18], [0.14, -0.18]])
    RADIUS = 0.13

    def over(self, canvas, view, frame, robot):
        heading = 0.0 if frame.headings is None else float(frame.headings[robot])
        cos, sin = np.cos(heading), np.sin(heading)
        u = unit(view)
        scale = max(1.0, 4.5 * u / (self.RADIUS * view.pixels_per_metre))
        turned = self.ROTORS @ np.array([[cos, sin], [-sin, cos]]) * scale
        body = frame.robots_3d()[robot]
        radius = self.RADIUS * scale * view.pixels_per_metre
        for offset in turned:
            at = view.pixels(body + np.append(offset, 0.0))
            canvas.ellipse(at, (radius, radius), np.eye(2), HALO, 3.2 * u, 0.9)
            canvas.ellipse(at, (radius, radius), np.eye(2), ROBOT, 1.6 * u)


PLATFORM_GLYPHS: dict[str, PlatformGlyph] = {"point": PlatformGlyph(),
                                             "unicycle": WheeledGlyph(),
                                             "quadrotor": RotorGlyph()}
"""The glyph of each platform by its name in the scenario (``point``, ``unicycle``,
``quadrotor``)."""


def platform_kinds(log: EpisodeLog) -> list[str]:
    """Each robot's platform, as the log's configuration records it (``point`` where it
    records none)."""
    robots = log.header.config.get("robots", []) if isinstance(log.header.config, dict) else []
    kinds = []
    for index in range(log.team.n_robots):
        entry = robots[index] if index < len(robots) and isinstance(robots[index], dict) else {}
        platform = entry.get("platform") or {}
        kind = platform.get("kind") if isinstance(platform, dict) else platform
        kinds.append(kind if kind in PLATFORM_GLYPHS else "point")
    return kinds


class Labels(Layer):
    """Each robot's name r1…rN beside it and each target's t1…tM, dark on a white halo, and
    each robot's platform glyph; the legend's entries for the bodies themselves."""

    def __init__(self, log: EpisodeLog, robot_colour=ROBOT, target_colour=TARGET):
        kinds = platform_kinds(log)
        self.glyphs = [PLATFORM_GLYPHS[kind] for kind in kinds]
        self.legend = (
            LegendEntry("robot r1…", lambda c, b: c.disc(centre_of(b), (b[3] - b[1]) / 2.4,
                                                         robot_colour), 0),
            LegendEntry("target t1…", lambda c, b: square(c, b, target_colour), 1))
        if "unicycle" in kinds:
            self.legend += (LegendEntry("wheeled robot, heading", wedge_icon, 2),)
        if "quadrotor" in kinds:
            self.legend += (LegendEntry("quadrotor, drop shadow", rotor_icon, 3),)

    def under(self, canvas, view, frame):
        for i, glyph in enumerate(self.glyphs):
            glyph.under(canvas, view, frame, i)

    def over(self, canvas, view, frame):
        for i, glyph in enumerate(self.glyphs):
            glyph.over(canvas, view, frame, i)
        size = text_size(view.height)
        gap = 0.34 * view.pixels_per_metre + 2
        for names, points in (("r", frame.robots_3d()), ("t", frame.targets)):
            for i, at in enumerate(view.pixels(points)):
                canvas.text((at[0] + gap, at[1] - gap), f"{names}{i + 1}", size, INK,
                            anchor="lb", halo=HALO)


def wedge_icon(canvas: Canvas, box) -> None:
    x, y = centre_of(box)
    half = (box[3] - box[1]) / 2
    canvas.disc((x - 0.3 * half, y), 0.75 * half, ROBOT)
    canvas.polygon(np.array([(x + 1.5 * half, y), (x + 0.4 * half, y - 0.6 * half),
                             (x + 0.4 * half, y + 0.6 * half)]), HEADING)


def rotor_icon(canvas: Canvas, box) -> None:
    x, y = centre_of(box)
    half = (box[3] - box[1]) / 2
    canvas.disc((x + 0.9 * half, y + 0.45 * half), 0.55 * half, SHADOW, 0.45)
    for dx, dy in ((-1, -1), (-1, 1), (1, 1), (1, -1)):
        canvas.ellipse((x - 0.4 * half + 0.45 * half * dx, y - 0.25 * half + 0.45 * half * dy),
                       (0.33 * half, 0.33 * half), np.eye(2), ROBOT, max(1.0, half / 6))


def centre_of(box) -> tuple[float, float]:
    return (box[0] + box[2]) / 2, (box[1] + box[3]) / 2


def square(canvas: Canvas, box, colour) -> None:
    x, y = centre_of(box)
    half = (box[3] - box[1]) / 2.6
    canvas.polygon(np.array([(x - half, y - half), (x + half, y - half), (x + half, y + half),
                             (x - half, y + half)]), colour)


SIGHT = (18, 130, 110)
SIGHT_OPACITY = 0.55


class SightLines(Layer):
    """Among obstacles (MODEL.md §13): a thin line from each robot with a working sensor to
    each TRUE target it saw at the frame's measurement (the log's sight table), and in the
    panel the targets that no robot saw. Without obstacles every robot sees every target,
    and the layer draws nothing."""

    def __init__(self, log: EpisodeLog):
        self.log = log
        self.on = log.header.obstacles is not None
        working = log.gamma[:-1].any(axis=2)
        self.seen = log.visible & working[:, :, None] if log.steps else log.visible
        self.legend = (LegendEntry("sight line", self.icon, 35),) if self.on else ()

    def under(self, canvas, view, frame):
        if not self.on:
            return
        width = 1.3 * unit(view)
        robots = frame.robots_3d()
        for i, j in zip(*np.nonzero(self.seen[frame.shown]), strict=True):
            ends = np.array([robots[i], np.append(frame.targets[j], 0.0)])
            canvas.polyline(view.pixels(ends), SIGHT, width, SIGHT_OPACITY)

    def caption(self, frame):
        if not self.on:
            return []
        unseen = np.flatnonzero(~self.seen[frame.shown].any(axis=0))
        names = ", ".join(f"t{j + 1}" for j in unseen[:LISTED_UNSEEN])
        more = "…" if len(unseen) > LISTED_UNSEEN else ""
        return [f"targets unseen {len(unseen)}/{self.seen.shape[2]}"
                + (f" ({names}{more})" if len(unseen) else "")]

    def icon(self, canvas, box):
        x0, y0, x1, y1 = box
        canvas.polyline(np.array([(x0 + 2, (y0 + y1) / 2), (x1 - 2, (y0 + y1) / 2)]), SIGHT,
                        max(1.5, (y1 - y0) / 7), SIGHT_OPACITY + 0.2)


LISTED_UNSEEN = 4
OBSTACLE_SHADES = (1.55, 0.66)
"""How much lighter than :data:`mjtrack.sim.world.OBSTACLE_RGBA` the lowest obstacle is drawn,
and how much darker one taller than anything (no height): between them in proportion to
the height, a taller obstacle darker. Obstacles of one height keep the model's colour."""


def obstacle_shades(heights: np.ndarray) -> np.ndarray:
    """Each obstacle's colour (K×3, 0–1) by its height H_o (+∞: taller than anything)."""
    heights = np.asarray(heights, dtype=float)
    light, dark = OBSTACLE_SHADES
    factor = np.ones(len(heights))
    finite = heights[np.isfinite(heights)]
    if len(np.unique(heights)) > 1:
        least, most = float(finite.min()), float(finite.max())
        tallest = light + 0.8 * (dark - light) if np.isinf(heights).any() else dark
        fraction = np.clip((heights - least) / max(most - least, 1e-9), 0.0, 1.0)
        factor = np.where(np.isfinite(heights), light + fraction * (tallest - light), dark)
    return np.clip(np.outer(factor, OBSTACLE_RGBA[:3]), 0.0, 1.0)


class ObstacleHeights(Layer):
    """The legend's entry for the obstacles (MuJoCo renders them, coloured by
    :func:`obstacle_shades`): their colours from the lowest to the tallest, with their
    heights."""

    def __init__(self, log: EpisodeLog):
        obstacles = log.header.obstacles
        self.legend = ()
        if obstacles is None:
            return
        heights = np.asarray(obstacles.height, dtype=float)
        order = np.argsort(heights, kind="stable")
        colours = obstacle_shades(heights)[order]
        self.colours = [tuple(int(round(255 * c)) for c in colour)
                        for colour in np.unique(colours, axis=0)[::-1]]
        finite = heights[np.isfinite(heights)]
        if finite.size and finite.min() < finite.max():
            span = f"{finite.min():g}–{finite.max():g} m"
        elif finite.size:
            span = f"{finite.min():g} m"
        else:
            span = "taller than anything"
        if finite.size and np.isinf(heights).any():
            span += " and taller"
        label = (f"obstacle, darker is taller ({span})" if len(self.colours) > 1
                 else f"obstacle ({span})")
        self.legend = (LegendEntry(label, self.icon, 25),)

    def icon(self, canvas, box):
        x0, y0, x1, y1 = box
        step = (x1 - x0) / len(self.colours)
        for k, colour in enumerate(self.colours):
            canvas.polygon(np.array([(x0 + k * step, y0 + 2), (x0 + (k + 1) * step, y0 + 2),
                                     (x0 + (k + 1) * step, y1 - 2), (x0 + k * step, y1 - 2)]),
                           colour)


def default_layers(log: EpisodeLog, trail: int) -> list[Layer]:
    """The layers of a video of ``log`` in drawing order (``under`` and ``over`` alike);
    ``trail`` control steps of trail."""
    return [ObstacleHeights(log), RiskField(log), Trails(log, trail), SightLines(log),
            Failures(log), Estimates(log), Labels(log)]


# --- the info panel and the legend ---------------------------------------------------------

def panel_size(lines: list[list[str]], size: int) -> tuple[int, int]:
    """Width and height of the info panel that holds the longest of ``lines`` (one list of
    lines per frame, the first line bold)."""
    pad, leading = size // 2 + 2, round(size * 1.3)
    widest = 0.0
    for frame_lines in lines:
        for k, text in enumerate(frame_lines):
            widest = max(widest, text_width(text, size, bold=k == 0))
    count = max((len(f) for f in lines), default=0)
    return int(np.ceil(widest)) + 2 * pad, leading * count + 2 * pad - (leading - size) + 2


def draw_panel(canvas: Canvas, lines: list[str], origin, size: int, box_size) -> None:
    """The info panel: ``lines`` (the first bold) on a translucent white box of
    ``box_size`` with its top left at ``origin``."""
    pad, leading = size // 2 + 2, round(size * 1.3)
    x, y = origin
    canvas.box((x, y, x + box_size[0], y + box_size[1]),
               (*PANEL, round(255 * PANEL_OPACITY)), radius=size // 2)
    for k, text in enumerate(lines):
        canvas.text((x + pad, y + pad + k * leading), text, size, INK, bold=k == 0)


SCALE_STEPS = (1, 2, 5)


def scale_length(pixels_per_metre: float, longest: float) -> float:
    """The longest round length (1, 2 or 5 × 10^k metres) whose bar fits in ``longest``
    pixels."""
    limit = longest / pixels_per_metre
    exponent = np.floor(np.log10(limit))
    for step in reversed(SCALE_STEPS):
        if step * 10 ** exponent <= limit:
            return float(step * 10 ** exponent)
    return float(10 ** exponent)


class Legend:
    """The legend of ``entries`` and a scale bar, in rows of ``columns`` cells, drawn once
    into a translucent image."""

    SHAPES = (1, 2, 3)
    """The numbers of columns a layout may choose from."""

    def __init__(self, entries: list[LegendEntry], size: int, columns: int = 1):
        self.entries, self.size = sorted(entries, key=lambda e: e.order), size
        self.columns = columns
        self.pad, self.leading = size // 2 + 2, round(size * 1.45)
        self.icon_width = 2 * size
        self.bar_room = 6 * size
        cells = [self.icon_width + size // 2 + text_width(e.label, size) for e in self.entries]
        cells.append(self.bar_room * 1.3)
        # row-major: cell k is in column k % columns, each column as wide as its widest
        self.widths = [int(np.ceil(max(cells[c::columns]))) + size for c in range(columns)]
        rows = -(-len(cells) // columns)
        self.box = (sum(self.widths) - size + 2 * self.pad, self.leading * rows + 2 * self.pad)

    def shaped(self, columns: int) -> "Legend":
        return Legend(self.entries, self.size, columns)

    def _cell(self, k: int) -> tuple[float, float]:
        """The top left corner of cell k (row-major)."""
        row, column = divmod(k, self.columns)
        return self.pad + sum(self.widths[:column]), self.pad + row * self.leading

    def image(self, pixels_per_metre: float) -> Image.Image:
        """The legend, with a scale bar for ``pixels_per_metre``, as an RGBA image."""
        w, h = self.box
        canvas = Canvas.plain(w, h, PANEL)
        size, leading = self.size, self.leading
        for k, entry in enumerate(self.entries):
            x, y = self._cell(k)
            top = y + (leading - size) // 2
            entry.icon(canvas, (x, top, x + self.icon_width, top + size))
            canvas.text((x + self.icon_width + size // 2, top + size / 2), entry.label, size,
                        INK, anchor="lm")
        metres = scale_length(pixels_per_metre, self.bar_room)
        length = metres * pixels_per_metre
        x, y = self._cell(len(self.entries))
        y += leading / 2
        tick = size / 3
        canvas.polygon(np.array([(x, y - 1.5), (x + length, y - 1.5), (x + length, y + 1.5),
                                 (x, y + 1.5)]), INK)
        for end in (x, x + length):
            canvas.polygon(np.array([(end - 1, y - tick), (end + 1, y - tick),
                                     (end + 1, y + tick), (end - 1, y + tick)]), INK)
        canvas.text((x + length + size // 2, y), f"{metres:g} m", size, INK, anchor="lm")
        mask = Image.new("L", (w, h), 0)
        ImageDraw.Draw(mask).rounded_rectangle((0, 0, w - 1, h - 1), radius=size // 2,
                                               fill=round(255 * PANEL_OPACITY))
        image = canvas.image.convert("RGBA")
        image.putalpha(mask)
        return image
