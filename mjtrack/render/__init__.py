"""Videos of episodes: a log's physics replayed offscreen in MuJoCo, decorated with trails,
estimates, risk fields and failures, and encoded as MP4."""

from mjtrack.render.camera import Framing, frame_region
from mjtrack.render.video import EpisodeVideo, video_writer

__all__ = ["EpisodeVideo", "Framing", "frame_region", "video_writer"]
