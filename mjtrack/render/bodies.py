"""The bodies of a video frame: MuJoCo renders every geom of the scene but the floor offscreen,
from the logged physics state, and each tile it renders is composited onto the 2-D canvas.

A tile is the pixel box of one geom's bounding sphere, or of several whose boxes touch,
rendered ``SUPERSAMPLE`` times larger through the matching part of the view's frustum
(:meth:`Framing.project` with a box). Averaging its samples gives each pixel the geoms'
coverage (the samples whose depth is not the cleared far value) and their premultiplied
colour, so that a geom's edge is anti-aliased against whatever the canvas drew beneath it
(the heat map, a trail), which multisampling against MuJoCo's own floor could not give; and
only the pixels that hold a body are rendered. Geoms are taken as opaque."""

import mujoco
import numpy as np

from mjtrack.render.backend import Offscreen, scene_option
from mjtrack.render.camera import Framing
from mjtrack.render.canvas import Canvas

SUPERSAMPLE = 4
TILE_SAMPLES = 1 << 20
"""Samples a tile may take: a large one (a long wall) is supersampled less, down to 1."""
TILE_PAD = 2
"""Pixels added around a geom's box, for its anti-aliased edge."""
HIDDEN_GROUP = 5
"""Where the floor planes go: the canvas draws the floor, MuJoCo does not."""


class Bodies:
    """MuJoCo's render of ``model``'s geoms (planes excepted) for frames of ``width``×``height``
    pixels. Rendering changes only what ``model`` shows: its planes go to a hidden geom group
    and its offscreen multisampling is switched off."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int, max_geom: int):
        model.geom_group[model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE] = HIDDEN_GROUP
        self.model = model
        self.option = scene_option()
        # twice the frame: any tile, up to the whole frame, is rendered at least 2× larger
        self.offscreen = Offscreen(model, 2 * width, 2 * height, max_geom)
        self._far = self._cleared_depth(Framing((0.0, 0.0), 1.0, width, height))

    def close(self) -> None:
        self.offscreen.close()

    def __enter__(self) -> "Bodies":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _cleared_depth(self, view: Framing) -> float:
        """The depth value that a pixel no geom covers reads back as (it depends on MuJoCo's
        depth mapping, reversed or not)."""
        self.offscreen.make_current()
        scene = self.offscreen.scene
        scene.ngeom = 0
        view.project(scene)
        rect = mujoco.MjrRect(0, 0, 1, 1)
        depth = np.empty((1, 1), dtype=np.float32)
        mujoco.mjr_render(rect, scene, self.offscreen.context)
        mujoco.mjr_readPixels(None, depth, rect, self.offscreen.context)
        return float(depth[0, 0])

    def draw(self, canvas: Canvas, data: mujoco.MjData, view: Framing) -> None:
        """Composite the geoms of ``data``'s state, seen through ``view``, onto ``canvas``."""
        self.offscreen.make_current()
        scene = self.offscreen.scene
        mujoco.mjv_updateScene(self.model, data, self.option, None, view.camera(),
                               mujoco.mjtCatBit.mjCAT_ALL, scene)
        for box in tiles(scene, view):
            self._tile(canvas, box, view)

    def _tile(self, canvas: Canvas, box, view: Framing) -> None:
        left, top, right, bottom = box
        w, h = right - left, bottom - top
        s = max(1, min(SUPERSAMPLE, int(np.sqrt(TILE_SAMPLES / (w * h))),
                       self.offscreen.width // w, self.offscreen.height // h))
        scene, context = self.offscreen.scene, self.offscreen.context
        view.project(scene, box)
        rect = mujoco.MjrRect(0, 0, w * s, h * s)
        rgb = np.empty((h * s, w * s, 3), dtype=np.uint8)
        depth = np.empty((h * s, w * s), dtype=np.float32)
        mujoco.mjr_render(rect, scene, context)
        mujoco.mjr_readPixels(rgb, depth, rect, context)
        covered = depth[::-1] != self._far  # GL's rows run bottom to top
        samples = np.where(covered[..., None], rgb[::-1], 0).astype(np.uint32)
        coverage = covered.reshape(h, s, w, s).sum(axis=(1, 3))
        colour = samples.reshape(h, s, w, s, 3).sum(axis=(1, 3))
        straight = colour // np.maximum(coverage, 1)[..., None]
        canvas.blend(straight.astype(np.uint8), coverage / (s * s), (left, top))


HALF_EXTENTS = {
    mujoco.mjtGeom.mjGEOM_BOX: lambda size: size,
    mujoco.mjtGeom.mjGEOM_ELLIPSOID: lambda size: size,
    mujoco.mjtGeom.mjGEOM_CYLINDER: lambda size: (size[0], size[0], size[1]),
    mujoco.mjtGeom.mjGEOM_CAPSULE: lambda size: (size[0], size[0], size[1] + size[0]),
    mujoco.mjtGeom.mjGEOM_SPHERE: lambda size: (size[0],) * 3,
}
"""A geom's half extents along its own axes, by type; other types (meshes) take their
bounding sphere."""


def geom_extent(geom) -> np.ndarray:
    """How far (metres) the geom reaches from its centre along the world's x, y and z: its
    box rotated into the world, or its bounding sphere."""
    extents = HALF_EXTENTS.get(geom.type)
    if extents is None:
        radius = geom.modelrbound if geom.modelrbound > 0 else float(np.linalg.norm(geom.size))
        return np.array([radius, radius, radius])
    rotation = np.asarray(geom.mat, dtype=float).reshape(3, 3)
    return np.abs(rotation) @ np.asarray(extents(np.asarray(geom.size)), dtype=float)


def tiles(scene: mujoco.MjvScene, view: Framing) -> list[tuple[int, int, int, int]]:
    """The pixel boxes (left, top, right, bottom) to render: each geom's box in the view
    (:func:`geom_extent`; seen from above, its footprint), padded, clipped to the image,
    and boxes that overlap merged into one."""
    boxes = []
    for k in range(scene.ngeom):
        geom = scene.geoms[k]
        left, top, right, bottom = view.box_pixels(geom.pos, geom_extent(geom))
        box = (max(int(np.floor(left)) - TILE_PAD, 0), max(int(np.floor(top)) - TILE_PAD, 0),
               min(int(np.ceil(right)) + TILE_PAD, view.width),
               min(int(np.ceil(bottom)) + TILE_PAD, view.height))
        if box[2] > box[0] and box[3] > box[1]:
            boxes.append(box)
    return merge_boxes(boxes)


def merge_boxes(boxes: list) -> list:
    """``boxes`` with every pair that overlaps replaced by the box around both, until none
    overlap (a pixel is then rendered by one tile only)."""
    boxes = list(boxes)
    k = 0
    while k < len(boxes):
        a = boxes[k]
        for j in range(k + 1, len(boxes)):
            b = boxes[j]
            if a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]:
                boxes[k] = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                del boxes[j]
                k = 0
                break
        else:
            k += 1
    return boxes
