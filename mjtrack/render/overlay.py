"""What a video draws over the bodies. Risk discs, trails, estimates and failure marks are
extra geoms added to the scene each frame (never to the model); the text panel and the
legend are drawn onto the rendered frame."""

import unicodedata
from pathlib import Path

import matplotlib
import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

RISK_LEVELS = (0.8, 0.5, 0.25, 0.1)
ROBOT_TRAIL = (0.1, 0.1, 0.1)
TARGET_TRAIL = (0.85, 0.1, 0.1)
RISK = (0.85, 0.15, 0.1, 0.11)
ESTIMATE = (0.1, 0.35, 0.95, 0.8)
ESTIMATE_SPREAD = (0.1, 0.35, 0.95, 0.25)
FAILURE = (1.0, 0.55, 0.0, 1.0)
ESTIMATE_HALF_SIZE = 0.18
MIN_SPREAD = 0.12
MAX_SPREAD = 3.0
TRAIL_RADIUS = 0.06
FLASH_RADIUS = 0.6
MARK_ARM = 0.28
FLAT = 0.002
IDENTITY = np.eye(3).ravel()


def add_geom(scene: mujoco.MjvScene, kind, size, pos, rgba, mat=IDENTITY, label="") -> None:
    if scene.ngeom >= scene.maxgeom:
        raise RuntimeError(f"the scene holds at most {scene.maxgeom} geoms")
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, kind, np.asarray(size, dtype=float),
                        np.asarray(pos, dtype=float), np.asarray(mat, dtype=float),
                        np.asarray(rgba, dtype=np.float32))
    if label:
        geom.label = label
    scene.ngeom += 1


def ellipse_axes(cov: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Semi-axes and rotation (3×3, row-major) of the ellipse dᵀ cov⁻¹ d = radius²."""
    values, vectors = np.linalg.eigh(cov)
    if np.linalg.det(vectors) < 0:
        vectors[:, 1] = -vectors[:, 1]
    rotation = np.eye(3)
    rotation[:2, :2] = vectors
    return radius * np.sqrt(np.maximum(values, 0.0)), rotation.ravel()


def risk_level_radius(fraction: float) -> float:
    """The Mahalanobis radius r of the level set φ_j(x) = fraction · max φ_j: from MODEL.md
    §5, φ_j falls off as exp(−½ dᵀΣ_j⁻¹d), so r = sqrt(−2 ln fraction)."""
    return float(np.sqrt(-2.0 * np.log(fraction)))


def risk_margin(sigma: np.ndarray) -> float:
    """How far (metres) the outermost risk disc reaches from its target."""
    largest = max(float(np.linalg.eigvalsh(s).max()) for s in sigma) if len(sigma) else 0.0
    return risk_level_radius(min(RISK_LEVELS)) * np.sqrt(largest)


def add_risk_discs(scene, centres: np.ndarray, sigma: np.ndarray) -> None:
    """Each target's risk field φ_j as translucent discs at ``RISK_LEVELS`` of its peak, the
    inner ones stacked above the outer ones so the shading deepens towards the target."""
    for centre, sigma_j in zip(centres, sigma, strict=True):
        for k, fraction in enumerate(sorted(RISK_LEVELS)):
            axes, rotation = ellipse_axes(sigma_j, risk_level_radius(fraction))
            add_geom(scene, mujoco.mjtGeom.mjGEOM_ELLIPSOID, (*axes, FLAT),
                     (*centre, FLAT * (k + 1)), RISK, rotation)


def add_trail(scene, points: np.ndarray, rgb, height: float) -> None:
    """Dots at ``points`` (oldest first) that fade out with age."""
    for alpha, point in zip(np.linspace(0.08, 0.7, len(points)), points, strict=True):
        add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, (TRAIL_RADIUS,) * 3, (*point, height),
                 (*rgb, alpha))


def add_estimate(scene, mean: np.ndarray, cov: np.ndarray) -> None:
    """The filter's estimate of a target: a translucent blue square at the mean over its
    one-sigma covariance ellipse, whose semi-axes are kept within [MIN_SPREAD, MAX_SPREAD]
    metres so that it stays visible and a diverged filter does not cover the scene (the
    panel gives Tr(P_j) in numbers)."""
    axes, rotation = ellipse_axes(cov, 1.0)
    add_geom(scene, mujoco.mjtGeom.mjGEOM_ELLIPSOID,
             (*np.clip(axes, MIN_SPREAD, MAX_SPREAD), FLAT),
             (*mean, 0.03), ESTIMATE_SPREAD, rotation)
    add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, (ESTIMATE_HALF_SIZE, ESTIMATE_HALF_SIZE, 0.04),
             (*mean, 0.16), ESTIMATE)


def add_failure_mark(scene, where: np.ndarray) -> None:
    """An orange cross where a robot lost a sensor."""
    for angle in (np.pi / 4, -np.pi / 4):
        rotation = np.array([[np.cos(angle), -np.sin(angle), 0],
                             [np.sin(angle), np.cos(angle), 0], [0, 0, 1.0]]).ravel()
        add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, (MARK_ARM, 0.045, 0.01), (*where, 0.2),
                 FAILURE, rotation)


def add_flash(scene, where: np.ndarray, strength: float) -> None:
    """An orange ring-like disc under a robot that has just lost a sensor, fading out."""
    add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, (FLASH_RADIUS, 0.01, 0),
             (*where, 0.02), (*FAILURE[:3], 0.75 * strength))


# DejaVu Sans ships with matplotlib and, unlike Pillow's default font, has Greek (Δ).
FONT_FILE = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"
_FONTS: dict[int, ImageFont.FreeTypeFont] = {}


def _font(size: int):
    if size not in _FONTS:
        _FONTS[size] = ImageFont.truetype(str(FONT_FILE), size)
    return _FONTS[size]


LEGEND = (("robots", (25, 25, 25)), ("targets", (215, 25, 25)),
          ("estimates", (40, 100, 240)), ("risk field", (230, 150, 140)),
          ("sensor lost", (255, 140, 0)))


LINE_BREAKING = ("Cc", "Zl", "Zp")
"""Unicode categories that break or control a line (newline, tab, NUL, U+2028, U+2029);
format characters (Cf: the joiners of emoji and of Persian script) are kept."""


def _one_line(text: str) -> str:
    """``text`` with every line-breaking or control character (a newline in a label or a
    scenario's name) as a space: Pillow cannot lay out text of several lines."""
    return "".join(" " if unicodedata.category(ch) in LINE_BREAKING else ch for ch in text)


def draw_panel(frame: np.ndarray, lines: list[str], legend: bool) -> np.ndarray:
    """The frame with ``lines`` of text top left and, when asked, the colour legend bottom
    left, each on a translucent white box."""
    lines = [_one_line(line) for line in lines]
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image, "RGBA")
    size = max(11, frame.shape[0] // 40)
    font = _font(size)
    pad, leading = size // 2, int(size * 1.3)
    if lines:
        width = max(draw.textlength(line, font=font) for line in lines)
        draw.rectangle((pad, pad, 3 * pad + width, 2 * pad + leading * len(lines)),
                       fill=(255, 255, 255, 190))
        for k, line in enumerate(lines):
            draw.text((2 * pad, 1.5 * pad + k * leading), line, font=font, fill=(0, 0, 0))
    if legend:
        top = frame.shape[0] - pad - leading * len(LEGEND) - pad
        width = max(draw.textlength(name, font=font) for name, _ in LEGEND) + 2 * size
        draw.rectangle((pad, top, 3 * pad + width, frame.shape[0] - pad),
                       fill=(255, 255, 255, 190))
        for k, (name, colour) in enumerate(LEGEND):
            y = top + pad + k * leading
            draw.rectangle((2 * pad, y + 2, 2 * pad + size - 2, y + size), fill=colour)
            draw.text((2 * pad + 1.5 * size, y), name, font=font, fill=(0, 0, 0))
    return np.array(image)
