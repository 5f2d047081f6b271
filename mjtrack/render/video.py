"""Episode videos: frames replayed from one log, or from several side by side, streamed into
an H.264 MP4 (yuv420p, even width and height: it plays in browsers and common players)."""

import os
import re
import tempfile
from collections.abc import Callable, Sequence
from contextlib import ExitStack, contextmanager
from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from mjtrack import limits
from mjtrack.errors import InputError
from mjtrack.render import overlay
from mjtrack.render.bodies import Bodies
from mjtrack.render.camera import (
    BORDER,
    PERSPECTIVE_ELEVATION,
    Framing,
    Perspective,
    frame_region,
    perspective_region,
    region_bounds,
)
from mjtrack.render.canvas import Canvas
from mjtrack.render.layout import arrange
from mjtrack.render.replay import Replay
from mjtrack.sim.log import EpisodeLog

MIN_SIDE = 16
SEPARATOR = (60, 60, 60)  # the rule between side-by-side panes
CAMERAS = ("top", "perspective")
"""The views a video may take: top-down (orthographic) or a tilted perspective."""
GRID = (226, 225, 220)
"""The perspective view's floor grid (on the plain floor, for depth)."""
ENCODER_OPTIONS = ("-preset", "veryfast")
"""x264's 'veryfast' preset: flat drawn frames compress as small as with 'medium' (quality
7 is constant rate factor 15 either way) for ~40% less of the encoder's CPU time."""


@contextmanager
def video_writer(path: Path, fps: float, frames: int):
    """An imageio writer whose file appears at ``path`` only once it is complete: frames go
    to a temporary file beside it, which is checked (the encoder's output must hold a video
    stream of ``frames`` frames) and renamed into place with the user's usual permissions;
    on any error or interruption it is deleted, so a broken video never sits where the video
    should be."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-",
                                         suffix=".mp4")
    os.close(handle)
    try:
        writer = imageio.get_writer(temporary, format="FFMPEG", fps=fps, codec="libx264",
                                    pixelformat="yuv420p", macro_block_size=2, quality=7,
                                    output_params=list(ENCODER_OPTIONS),
                                    ffmpeg_log_level="error")
        try:
            yield writer
        finally:
            writer.close()
        check_video(Path(temporary), frames)
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def check_video(path: Path, frames: int) -> None:
    """Raise RuntimeError unless ``path`` is an MP4 whose video stream holds ``frames``
    frames, as ffmpeg reads it back (stream copy: nothing is decoded)."""
    import subprocess

    import imageio_ffmpeg

    command = [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-nostdin", "-i", str(path),
               "-map", "0:v:0", "-c", "copy", "-f", "null", "-"]
    run = subprocess.run(command, capture_output=True, text=True, errors="replace")
    counts = re.findall(r"frame=\s*(\d+)", run.stderr)
    if run.returncode != 0 or not counts or int(counts[-1]) != frames:
        last = (run.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"the video encoder did not write a complete video ({frames} "
                           f"frames expected, ffmpeg reads {counts[-1] if counts else 'none'}: "
                           f"{last})")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def check_options(fps: float, size: tuple[int, int], trail: int, speed: float,
                  panes: int, camera: str = "top") -> None:
    """The video options within :mod:`mjtrack.limits`, before anything is rendered."""
    if camera not in CAMERAS:
        raise InputError("camera", f"must be one of {', '.join(CAMERAS)}, got {camera!r}")
    if not (np.isfinite(fps) and fps > 0):
        raise InputError("fps", f"must be a positive number, got {fps!r}")
    limits.within(fps, limits.FPS, "fps")
    if not (np.isfinite(speed) and speed > 0):
        raise InputError("speed", f"must be a positive number, got {speed!r}")
    limits.within(speed, limits.SPEED, "speed")
    if not (isinstance(trail, int) and trail >= 0):
        raise InputError("trail", f"must be a whole number of steps >= 0, got {trail!r}")
    limits.at_most(trail, limits.TRAIL, "trail", f"{trail} steps")
    width, height = size
    if width % 2 or height % 2 or min(width, height) < MIN_SIDE:
        raise InputError("size", f"width and height must be even and at least {MIN_SIDE} "
                                 f"(H.264 in yuv420p), got {width}x{height}")
    limits.at_most(max(width, height), limits.VIDEO_SIDE, "size", f"{width}x{height}")
    limits.at_most(width * height, limits.VIDEO_PIXELS, "size", f"{width}x{height} pixels")
    if width % (2 * panes):
        raise InputError("size", f"width {width} does not split into {panes} panes of even "
                                 f"width")


class EpisodeVideo:
    """A video of one or more episode logs, side by side in panes of one shared framing,
    each pane with its own info panel and legend, laid out so that the scene fills the pane
    clear of both (:mod:`mjtrack.render.layout`).

    ``fps`` frames per video second, ``speed`` simulated seconds per video second, ``size``
    (width, height) of the whole video, ``trail`` control steps of fading trail, ``camera``
    the view: ``top`` (top-down, orthographic) or ``perspective`` (tilted, looking north
    from the south, MODEL.md §14). Panes that end sooner hold their last frame."""

    def __init__(self, logs: Sequence[EpisodeLog], fps: float = 30, size=(1280, 720),
                 trail: int = 40, speed: float = 1.0, labels: Sequence[str] | None = None,
                 camera: str = "top"):
        if not logs:
            raise InputError("logs", "give at least one episode log")
        check_options(fps, size, trail, speed, len(logs), camera)
        labels = list(labels) if labels else [""] * len(logs)
        if len(labels) != len(logs):
            raise InputError("labels", f"give one label per log ({len(logs)}), got "
                                       f"{len(labels)}")
        for k, log in enumerate(logs):
            if log.steps == 0:
                raise InputError(f"logs[{k}]", "the episode has no steps to show")
            frames = np.ceil(log.steps * log.control_period * fps / speed) + 1
            limits.at_most(frames, limits.FRAMES, "fps",
                           f"{frames:.3g} frames ({log.steps} steps at --fps {fps:g} and "
                           f"--speed {speed:g})")
        self.fps = fps
        self.size = size
        self.replays = [Replay(log, fps, speed, trail, label)
                        for log, label in zip(logs, labels, strict=True)]
        pane_width, height = size[0] // len(logs), size[1]
        self.text_size = overlay.text_size(height)
        self.panel_box = tuple(np.max([overlay.panel_size(
            [r.caption(k) for k in range(r.n_frames)], self.text_size)
            for r in self.replays], axis=0))
        legends = [overlay.Legend([e for layer in r.layers for e in layer.legend],
                                  self.text_size) for r in self.replays]
        shapes = [tuple(np.max([legend.shaped(c).box for legend in legends], axis=0))
                  for c in overlay.Legend.SHAPES]
        points = np.concatenate([r.region() for r in self.replays])
        margin = max(r.margin() for r in self.replays)
        low, high = region_bounds(points, margin)
        pad = max(4, self.text_size // 2)
        extent = (high - low) * (1 + 2 * BORDER)
        top = max(r.top() for r in self.replays)
        if camera == "perspective":
            # the floor seen at a slant: foreshortened along the view, tall things rising
            extent = (extent[0], extent[1] * np.sin(PERSPECTIVE_ELEVATION)
                      + top * np.cos(PERSPECTIVE_ELEVATION))
        self.layout = arrange(pane_width, height, self.panel_box, shapes, tuple(extent), pad)
        columns = overlay.Legend.SHAPES[self.layout.legend_shape]
        self.framing: Framing | Perspective = (
            perspective_region(points, margin, pane_width, height, inside=self.layout.content,
                               top=top) if camera == "perspective"
            else frame_region(points, margin, pane_width, height, inside=self.layout.content))
        self.legends = [legend.shaped(columns).image(self.framing.pixels_per_metre)
                        for legend in legends]
        self.floor = Canvas.plain(pane_width, height, overlay.FLOOR)
        if camera == "perspective":
            floor_grid(self.floor, self.framing, low, high)

    @property
    def n_frames(self) -> int:
        return max(r.n_frames for r in self.replays)


    @contextmanager
    def frames(self):
        """A function of k that gives frame k of the video (height×width×3, uint8), with
        MuJoCo's offscreen contexts open until the block ends."""
        with ExitStack() as stack:
            bodies = [stack.enter_context(Bodies(r.world.model, self.framing.width,
                                                 self.framing.height, r.max_geom()))
                      for r in self.replays]

            def frame(k: int) -> np.ndarray:
                panes = [self.pane(p, bodies[p], min(k, replay.n_frames - 1))
                         for p, replay in enumerate(self.replays)]
                for pane in panes[1:]:
                    pane[:, :2] = SEPARATOR
                return np.concatenate(panes, axis=1) if len(panes) > 1 else panes[0]

            yield frame

    def pane(self, p: int, bodies: Bodies, k: int) -> np.ndarray:
        """Frame k of pane p: the scene, the info panel, the legend."""
        replay = self.replays[p]
        canvas = replay.scene(self.floor.copy(), bodies, self.framing, k)
        overlay.draw_panel(canvas, replay.caption(k), self.layout.panel, self.text_size,
                           self.panel_box)
        canvas.paste(self.legends[p], self.layout.legend)
        return np.array(canvas.image)

    def write(self, out, progress: Callable[[int], None] | None = None) -> Path:
        """Render every frame into the MP4 ``out``; ``progress`` is called after each."""
        out = Path(out)
        with self.frames() as frame, video_writer(out, self.fps, self.n_frames) as writer:
            for k in range(self.n_frames):
                writer.append_data(frame(k))
                if progress is not None:
                    progress(k + 1)
        return out


def floor_grid(canvas: Canvas, view: Perspective, low, high) -> None:
    """Lines on the floor of a perspective view every round number of metres (the scale
    bar's), over the region shown and a little beyond, so that the floor reads as one."""
    spacing = overlay.scale_length(view.pixels_per_metre, 6 * overlay.text_size(view.height))
    start = np.floor((np.asarray(low) - 2 * spacing) / spacing) * spacing
    stop = np.ceil((np.asarray(high) + 2 * spacing) / spacing) * spacing
    width = max(1.0, overlay.unit(view))
    for x in np.arange(start[0], stop[0] + spacing / 2, spacing):
        canvas.polyline(view.pixels(np.array([[x, start[1]], [x, stop[1]]])), GRID, width)
    for y in np.arange(start[1], stop[1] + spacing / 2, spacing):
        canvas.polyline(view.pixels(np.array([[start[0], y], [stop[0], y]])), GRID, width)
