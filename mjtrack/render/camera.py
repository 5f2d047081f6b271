"""The top-down view of a video: an orthographic free camera framed on the region an episode
covers, and the projection from the plane to pixels that it renders with."""

from dataclasses import dataclass

import mujoco
import numpy as np

MIN_SPAN = 4.0
BORDER = 0.06


@dataclass(frozen=True)
class Framing:
    """A top-down orthographic view of ``width``×``height`` pixels: ``center`` (x, y) at the
    image centre and ``span`` metres of the plane from the bottom edge to the top edge."""

    center: tuple[float, float]
    span: float
    width: int
    height: int

    @property
    def pixels_per_metre(self) -> float:
        return self.height / self.span

    def camera(self, model: mujoco.MjModel) -> mujoco.MjvCamera:
        """The free camera that shows this view: looking straight down, +x to the right, +y
        up. An orthographic free camera takes its view height from ``model.vis.global_.fovy``
        (a length, not an angle), so the model is set too."""
        model.vis.global_.fovy = self.span
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.orthographic = 1
        camera.lookat[:] = (*self.center, 0.0)
        camera.distance = 2.0 * self.span
        camera.azimuth = 90.0
        camera.elevation = -90.0
        return camera

    def pixels(self, points: np.ndarray) -> np.ndarray:
        """(column, row) of each plane point (…×2) in the image, row 0 at the top."""
        points = np.asarray(points, dtype=float)
        scale = self.pixels_per_metre
        column = self.width / 2 + (points[..., 0] - self.center[0]) * scale
        row = self.height / 2 - (points[..., 1] - self.center[1]) * scale
        return np.stack([column, row], axis=-1)


def frame_region(points: np.ndarray, margin: float, width: int, height: int) -> Framing:
    """The smallest view of the given aspect that holds every point (…×2) with ``margin``
    metres around it, plus a thin border; at least ``MIN_SPAN`` metres tall. Points that are
    not finite (a diverged estimate) are left out of the view."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    points = points[np.all(np.isfinite(points), axis=1)]
    if not len(points):
        points = np.zeros((1, 2))
    low, high = points.min(axis=0) - margin, points.max(axis=0) + margin
    extent = high - low
    span = max(extent[1], extent[0] * height / width, MIN_SPAN) * (1 + 2 * BORDER)
    center = (low + high) / 2
    return Framing((float(center[0]), float(center[1])), float(span), width, height)
