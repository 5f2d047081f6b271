"""The views of a video: the top-down orthographic view (:class:`Framing`, the default) and
a tilted perspective view of the same episode (:class:`Perspective`, ``--camera
perspective``, MODEL.md §14), each framed on the region an episode covers, with the
projection from the world to pixels that it renders with and the parts of its frustum that
hold single tiles of the image.

A view is what the video's layers and MuJoCo's tiles are drawn through: ``width``,
``height``, ``pixels`` (world to image: floor points, or 3-D points whose height a top-down
view ignores), ``plane`` (image to floor), ``pixel_box`` (the pixels a floor region covers),
``box_pixels`` (the pixels a 3-D box covers: a geom's tile), ``floor_ellipse`` (an ellipse
on the floor as the image shows it), ``camera`` and ``project`` (MuJoCo's GL cameras, for
the whole image or one tile), and ``pixels_per_metre`` (everywhere for the top-down view,
at its focus for the perspective one: the scale bar reads it)."""

from dataclasses import dataclass

import mujoco
import numpy as np

MIN_SPAN = 4.0
BORDER = 0.03
CAMERA_HEIGHT = 100.0
"""Metres above the floor: above any body, well inside the far plane."""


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

    def camera(self) -> mujoco.MjvCamera:
        """A free camera above the view's centre, looking straight down, for
        ``mujoco.mjv_updateScene``; :meth:`project` then fixes its projection."""
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.lookat[:] = (*self.center, 0.0)
        camera.distance = CAMERA_HEIGHT
        camera.azimuth = 90.0
        camera.elevation = -90.0
        return camera

    def project(self, scene: mujoco.MjvScene, box=None) -> None:
        """Set the scene's GL cameras to exactly this view, orthographic, +x to the right and
        +y up: the whole image, or only the pixels of ``box`` (left, top, right, bottom;
        integers, row 0 at the top) so that a viewport of the box's shape renders that tile.

        MuJoCo derives a free camera's frustum from ``fovy`` differently across releases
        (3.x: perspective unless the model says orthographic; 4.0: an orthographic height of
        ``fovy``; 4.1: ``distance``·tan(``fovy``/2) as if ``fovy`` were an angle), so the
        frustum that ``mjv_updateScene`` computed is overwritten here, after it, on every
        release alike; ``mjr_render`` draws from these fields alone."""
        left, top, right, bottom = (0, 0, self.width, self.height) if box is None else box
        metre = 1.0 / self.pixels_per_metre
        for view in scene.camera:
            view.pos[:] = (*self.center, CAMERA_HEIGHT)
            view.forward[:] = (0.0, 0.0, -1.0)
            view.up[:] = (0.0, 1.0, 0.0)
            view.orthographic = 1
            view.frustum_center = ((left + right) / 2 - self.width / 2) * metre
            view.frustum_width = (right - left) / 2 * metre
            view.frustum_bottom = (self.height / 2 - bottom) * metre
            view.frustum_top = (self.height / 2 - top) * metre
            view.frustum_near = 1.0
            view.frustum_far = 2.0 * CAMERA_HEIGHT

    def pixels(self, points: np.ndarray) -> np.ndarray:
        """(column, row) of each plane point (…×2, or …×3 whose height is ignored: the view
        looks straight down) in the image, row 0 at the top."""
        points = np.asarray(points, dtype=float)
        scale = self.pixels_per_metre
        column = self.width / 2 + (points[..., 0] - self.center[0]) * scale
        row = self.height / 2 - (points[..., 1] - self.center[1]) * scale
        return np.stack([column, row], axis=-1)

    def plane(self, pixels: np.ndarray) -> np.ndarray:
        """The plane point (x, y) under each image position (…×2, column and row): the
        inverse of :meth:`pixels`."""
        pixels = np.asarray(pixels, dtype=float)
        metre = 1.0 / self.pixels_per_metre
        x = self.center[0] + (pixels[..., 0] - self.width / 2) * metre
        y = self.center[1] - (pixels[..., 1] - self.height / 2) * metre
        return np.stack([x, y], axis=-1)

    def pixel_box(self, centre: np.ndarray, reach) -> tuple[float, float, float, float]:
        """(left, top, right, bottom) of the pixels covered by what reaches ``reach`` metres
        from ``centre`` (one number, or one along x and one along y)."""
        column, row = self.pixels(np.asarray(centre, dtype=float)[:2])
        rx, ry = np.broadcast_to(np.asarray(reach, dtype=float), (2,)) * self.pixels_per_metre
        return column - rx, row - ry, column + rx, row + ry

    def box_pixels(self, centre: np.ndarray, extent: np.ndarray) -> tuple[float, ...]:
        """The pixel box of a 3-D box of half extents ``extent`` about ``centre``: seen from
        above, its footprint."""
        return self.pixel_box(centre, np.asarray(extent)[:2])

    def floor_ellipse(self, centre, axes, vectors):
        """The image of the floor ellipse about ``centre`` with semi-axes ``axes`` (metres)
        along the columns of ``vectors``: its centre, semi-axes and directions in pixels."""
        return (self.pixels(centre), np.asarray(axes) * self.pixels_per_metre,
                np.diag([1.0, -1.0]) @ vectors)


def frame_region(points: np.ndarray, margin: float, width: int, height: int,
                 inside=None) -> Framing:
    """The view of ``width``×``height`` pixels that shows every point (…×2) with ``margin``
    metres around it, plus a thin border, as large as it fits in the pixel rectangle
    ``inside`` (left, top, right, bottom; the whole image when None), centred there, at
    least ``MIN_SPAN`` metres tall. Points that are not finite (a diverged estimate) are left
    out of the view."""
    low, high = region_bounds(points, margin)
    left, top, right, bottom = (0, 0, width, height) if inside is None else inside
    room_w, room_h = max(right - left, 1), max(bottom - top, 1)
    extent = np.maximum(high - low, 1e-9) * (1 + 2 * BORDER)
    scale = min(room_w / extent[0], room_h / extent[1], height / MIN_SPAN)
    middle = (low + high) / 2
    # the region's middle at the middle of the rectangle
    center_x = middle[0] - ((left + right) / 2 - width / 2) / scale
    center_y = middle[1] + ((top + bottom) / 2 - height / 2) / scale
    return Framing((float(center_x), float(center_y)), float(height / scale), width, height)


def region_bounds(points: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """The lower and upper corners (metres) of the finite ``points`` with ``margin`` around
    them (the origin when none is finite)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    points = points[np.all(np.isfinite(points), axis=1)]
    if not len(points):
        points = np.zeros((1, 2))
    return points.min(axis=0) - margin, points.max(axis=0) + margin


PERSPECTIVE_ELEVATION = np.radians(50.0)
"""How far below the horizontal a perspective view looks (rad)."""
PERSPECTIVE_AZIMUTH = np.radians(90.0)
"""The direction it looks in the plane (rad from +x): from the south, north up the image."""
PERSPECTIVE_FOVY = np.radians(40.0)
"""Its vertical field of view (rad)."""
NEAR = 0.05
"""The near plane's distance, as a fraction of the camera's distance to its focus."""


@dataclass(frozen=True)
class Perspective:
    """A tilted perspective view of ``width``×``height`` pixels: a camera ``distance`` metres
    from the floor point ``focus``, looking at it ``elevation`` below the horizontal from the
    direction ``azimuth`` (both rad), with a vertical field of view ``fovy``; its optical
    axis meets the image at ``principal`` (the centre of the rectangle the scene fills)."""

    focus: tuple[float, float]
    distance: float
    width: int
    height: int
    principal: tuple[float, float]
    elevation: float = PERSPECTIVE_ELEVATION
    azimuth: float = PERSPECTIVE_AZIMUTH
    fovy: float = PERSPECTIVE_FOVY

    @property
    def focal(self) -> float:
        """The focal length in pixels."""
        return 0.5 * self.height / np.tan(0.5 * self.fovy)

    @property
    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The camera's right, up and forward unit vectors in the world."""
        c, s = np.cos(self.elevation), np.sin(self.elevation)
        forward = np.array([c * np.cos(self.azimuth), c * np.sin(self.azimuth), -s])
        up = np.array([s * np.cos(self.azimuth), s * np.sin(self.azimuth), c])
        return np.cross(forward, up), up, forward

    @property
    def position(self) -> np.ndarray:
        return np.array([*self.focus, 0.0]) - self.distance * self.basis[2]

    @property
    def pixels_per_metre(self) -> float:
        """At the focus, across the line of sight."""
        return self.focal / self.distance

    def pixels(self, points: np.ndarray) -> np.ndarray:
        """(column, row) of each point (…×2 on the floor, or …×3) in the image."""
        points = np.asarray(points, dtype=float)
        if points.shape[-1] == 2:
            points = np.concatenate([points, np.zeros((*points.shape[:-1], 1))], axis=-1)
        right, up, forward = self.basis
        offset = points - self.position
        depth = np.maximum(offset @ forward, 1e-9)
        column = self.principal[0] + self.focal * (offset @ right) / depth
        row = self.principal[1] - self.focal * (offset @ up) / depth
        return np.stack([column, row], axis=-1)

    def plane(self, pixels: np.ndarray) -> np.ndarray:
        """The floor point seen at each image position (…×2): where its ray meets z = 0 (far
        away towards the horizon)."""
        pixels = np.asarray(pixels, dtype=float)
        right, up, forward = self.basis
        ray = (forward + ((pixels[..., :1] - self.principal[0]) * right
                          - (pixels[..., 1:] - self.principal[1]) * up) / self.focal)
        down = np.minimum(ray[..., 2], -1e-9)
        reach = -self.position[2] / down
        return self.position[:2] + reach[..., None] * ray[..., :2]

    def pixel_box(self, centre: np.ndarray, reach) -> tuple[float, float, float, float]:
        """The pixel box of the floor rectangle ``reach`` metres about ``centre``."""
        return self.box_pixels(np.append(np.asarray(centre, dtype=float)[:2], 0.0),
                               np.append(np.broadcast_to(np.asarray(reach, float), (2,)), 0.0))

    def box_pixels(self, centre: np.ndarray, extent: np.ndarray) -> tuple[float, ...]:
        """The pixel box of the 3-D box of half extents ``extent`` about ``centre``."""
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        corners = self.pixels(np.asarray(centre, dtype=float)[:3] + signs * extent)
        low, high = corners.min(axis=0), corners.max(axis=0)
        return low[0], low[1], high[0], high[1]

    def floor_ellipse(self, centre, axes, vectors):
        """The floor ellipse through the projection's local linear map at ``centre`` (exact
        to first order: an estimate's one-sigma ellipse is small beside the distance)."""
        centre = np.asarray(centre, dtype=float)
        step = 1e-3 * self.distance
        here = self.pixels(centre)
        jacobian = np.stack([(self.pixels(centre + [step, 0.0]) - here) / step,
                             (self.pixels(centre + [0.0, step]) - here) / step], axis=1)
        mapped = jacobian @ (np.asarray(vectors) * np.asarray(axes))
        directions, semi, _ = np.linalg.svd(mapped)
        if np.linalg.det(directions) < 0:
            directions[:, 1] = -directions[:, 1]
        return here, semi, directions

    def camera(self) -> mujoco.MjvCamera:
        """A free camera at the view's pose, for ``mujoco.mjv_updateScene``; :meth:`project`
        then fixes its frustum."""
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.lookat[:] = (*self.focus, 0.0)
        camera.distance = self.distance
        camera.azimuth = np.degrees(self.azimuth)
        camera.elevation = -np.degrees(self.elevation)
        return camera

    def project(self, scene: mujoco.MjvScene, box=None) -> None:
        """Set the scene's GL cameras to exactly this view, in perspective: the whole image,
        or only the pixels of ``box`` (left, top, right, bottom), as an off-axis frustum
        whose edges on the near plane are those pixels' (as :meth:`Framing.project`, every
        release alike)."""
        left, top, right, bottom = (0, 0, self.width, self.height) if box is None else box
        near = NEAR * self.distance
        scale = near / self.focal
        right_vector, up, forward = self.basis
        x0, x1 = (left - self.principal[0]) * scale, (right - self.principal[0]) * scale
        for view in scene.camera:
            view.pos[:] = self.position
            view.forward[:] = forward
            view.up[:] = up
            view.orthographic = 0
            view.frustum_center = 0.5 * (x0 + x1)
            view.frustum_width = 0.5 * (x1 - x0)
            view.frustum_bottom = (self.principal[1] - bottom) * scale
            view.frustum_top = (self.principal[1] - top) * scale
            view.frustum_near = near
            view.frustum_far = 4.0 * self.distance


def perspective_region(points: np.ndarray, margin: float, width: int, height: int,
                       inside=None, top: float = 0.0) -> Perspective:
    """The perspective view of ``width``×``height`` pixels that shows every floor point
    (…×2) with ``margin`` metres around it, and everything up to ``top`` metres above them,
    as large as it fits in the pixel rectangle ``inside`` with a thin border: its focus and
    distance found by a few fixed-point steps (the projection is near enough linear in
    both)."""
    low, high = region_bounds(points, margin)
    left, top_px, right, bottom = (0, 0, width, height) if inside is None else inside
    principal = ((left + right) / 2, (top_px + bottom) / 2)
    room = np.array([max(right - left, 1), max(bottom - top_px, 1)]) * (1 - 2 * BORDER) / 2
    corners = np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                        for z in (0.0, top)])
    view = Perspective(tuple((low + high) / 2), 1.0, width, height, principal)
    size = float(np.max(high - low))
    view = Perspective(view.focus, size / (2 * np.tan(PERSPECTIVE_FOVY / 2)), width, height,
                       principal)
    for _ in range(12):
        seen = view.pixels(corners)
        lo, hi = seen.min(axis=0), seen.max(axis=0)
        middle = view.plane((lo + hi) / 2)
        focus = np.asarray(view.focus) + middle - view.plane(np.asarray(principal))
        spread = float(np.max((hi - lo) / 2 / room))
        view = Perspective(tuple(focus), max(view.distance * spread, 1e-3), width, height,
                           principal)
    return view
