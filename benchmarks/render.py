"""Frames per second of rendering + encoding an episode video, and where the time goes.

    python benchmarks/render.py [SCENARIO] [--sizes 640x480 1280x720] [--fps 30]

Runs the scenario's episode once, then for each size writes its whole video (timed end to
end) and replays every frame once more without encoding, timing MuJoCo's GL render apart
from the scene decorations and the text panel."""

import argparse
import os
import tempfile
import time
from pathlib import Path

from mjtrack import controllers
from mjtrack import scenario as scenarios
from mjtrack.cli import parse_size
from mjtrack.render import EpisodeVideo
from mjtrack.render.backend import open_renderer, scene_option
from mjtrack.render.overlay import draw_panel
from mjtrack.sim.episode import run_episode


def split(video: EpisodeVideo) -> dict:
    replay, framing = video.replays[0], video.framing
    model = replay.world.model
    parts = {"state + scene": 0.0, "GL render": 0.0, "text panel": 0.0}
    with open_renderer(model, framing.width, framing.height, replay.max_geom()) as renderer:
        camera, option = framing.camera(model), scene_option()
        for k in range(replay.n_frames):
            started = time.perf_counter()
            renderer.update_scene(replay.pose(k), camera, option)
            replay.decorate(renderer.scene, k)
            scened = time.perf_counter()
            frame = renderer.render()
            rendered = time.perf_counter()
            draw_panel(frame, replay.caption(k), legend=True)
            parts["state + scene"] += scened - started
            parts["GL render"] += rendered - scened
            parts["text panel"] += time.perf_counter() - rendered
    return parts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenario", nargs="?", default="paper-exp1")
    parser.add_argument("--sizes", nargs="+", default=["640x480", "1280x720"])
    parser.add_argument("--fps", type=float, default=30.0)
    args = parser.parse_args()
    sc = scenarios.load(args.scenario)
    log = run_episode(sc, controllers.create("scp", sc.n_robots, sc.n_targets), "scp")
    print(f"{args.scenario}: {log.steps} steps, MUJOCO_GL={os.environ.get('MUJOCO_GL')}, "
          f"{os.cpu_count()} cores")
    for size in args.sizes:
        video = EpisodeVideo([log], fps=args.fps, size=parse_size(size))
        with tempfile.TemporaryDirectory() as folder:
            started = time.perf_counter()
            out = video.write(Path(folder) / "video.mp4")
            wall = time.perf_counter() - started
            megabytes = out.stat().st_size / 1e6
        print(f"  {size:>9s}: {video.n_frames} frames in {wall:5.1f} s = "
              f"{video.n_frames / wall:5.1f} frames/s written ({megabytes:.1f} MB)")
        parts = split(video)
        total = sum(parts.values())
        print("             without encoding "
              + ", ".join(f"{name} {1e3 * seconds / video.n_frames:.1f} ms"
                          for name, seconds in parts.items())
              + f" per frame ({video.n_frames / total:.1f} frames/s)")


if __name__ == "__main__":
    main()
