"""Episode videos: frames replayed from one log, or from several side by side, streamed into
an H.264 MP4 (yuv420p, even width and height: it plays in browsers and common players)."""

import os
import tempfile
from collections.abc import Callable, Sequence
from contextlib import ExitStack, contextmanager
from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from mjtrack.errors import InputError
from mjtrack.render.backend import open_renderer, scene_option
from mjtrack.render.camera import Framing, frame_region
from mjtrack.render.replay import Replay
from mjtrack.sim.log import EpisodeLog

MIN_SIDE = 16
SEPARATOR = (60, 60, 60)  # the rule between side-by-side panes


@contextmanager
def video_writer(path: Path, fps: float):
    """An imageio writer whose file appears at ``path`` only once it is complete: frames go
    to a temporary file beside it, renamed into place on success and deleted on any error or
    interruption, so a broken video never sits where the video should be."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-",
                                         suffix=".mp4")
    os.close(handle)
    writer = imageio.get_writer(temporary, format="FFMPEG", fps=fps, codec="libx264",
                                pixelformat="yuv420p", macro_block_size=2, quality=7,
                                ffmpeg_log_level="error")
    try:
        yield writer
        writer.close()
        os.replace(temporary, path)
    except BaseException:
        writer.close()
        Path(temporary).unlink(missing_ok=True)
        raise


def check_options(fps: float, size: tuple[int, int], trail: int, speed: float,
                  panes: int) -> None:
    if not (np.isfinite(fps) and fps > 0):
        raise InputError("fps", f"must be a positive number, got {fps!r}")
    if not (np.isfinite(speed) and speed > 0):
        raise InputError("speed", f"must be a positive number, got {speed!r}")
    if not (isinstance(trail, int) and trail >= 0):
        raise InputError("trail", f"must be a whole number of steps >= 0, got {trail!r}")
    width, height = size
    if width % 2 or height % 2 or min(width, height) < MIN_SIDE:
        raise InputError("size", f"width and height must be even and at least {MIN_SIDE} "
                                 f"(H.264 in yuv420p), got {width}x{height}")
    if width % (2 * panes):
        raise InputError("size", f"width {width} does not split into {panes} panes of even "
                                 f"width")


class EpisodeVideo:
    """A video of one or more episode logs, side by side in panes of one shared framing.

    ``fps`` frames per video second, ``speed`` simulated seconds per video second, ``size``
    (width, height) of the whole video, ``trail`` control steps of fading trail. Panes that
    end sooner hold their last frame."""

    def __init__(self, logs: Sequence[EpisodeLog], fps: float = 30, size=(1280, 720),
                 trail: int = 40, speed: float = 1.0, labels: Sequence[str] | None = None):
        if not logs:
            raise InputError("logs", "give at least one episode log")
        check_options(fps, size, trail, speed, len(logs))
        labels = list(labels) if labels else [""] * len(logs)
        if len(labels) != len(logs):
            raise InputError("labels", f"give one label per log ({len(logs)}), got "
                                       f"{len(labels)}")
        for k, log in enumerate(logs):
            if log.steps == 0:
                raise InputError(f"logs[{k}]", "the episode has no steps to show")
        self.fps = fps
        self.size = size
        self.replays = [Replay(log, fps, speed, trail, label)
                        for log, label in zip(logs, labels, strict=True)]
        pane_width = size[0] // len(logs)
        self.framing: Framing = frame_region(
            np.concatenate([r.region() for r in self.replays]),
            max(r.margin() for r in self.replays), pane_width, size[1])

    @property
    def n_frames(self) -> int:
        return max(r.n_frames for r in self.replays)

    def write(self, out, progress: Callable[[int], None] | None = None) -> Path:
        """Render every frame into the MP4 ``out``; ``progress`` is called after each."""
        out = Path(out)
        option = scene_option()
        with ExitStack() as stack:
            renderers, cameras = [], []
            for replay in self.replays:
                model = replay.world.model
                renderers.append(stack.enter_context(open_renderer(
                    model, self.framing.width, self.framing.height, replay.max_geom())))
                cameras.append(self.framing.camera(model))
            writer = stack.enter_context(video_writer(out, self.fps))
            for k in range(self.n_frames):
                panes = [replay.render(renderer, camera, option,
                                       min(k, replay.n_frames - 1), legend=p == 0)
                         for p, (replay, renderer, camera)
                         in enumerate(zip(self.replays, renderers, cameras, strict=True))]
                for pane in panes[1:]:
                    pane[:, :2] = SEPARATOR
                writer.append_data(np.concatenate(panes, axis=1))
                if progress is not None:
                    progress(k + 1)
        return out

