"""The README's picture, ``docs/images/readme.png``: one frame of a real run's video.

    .venv/bin/python docs/tools/readme_picture.py [--scenario mixed-team] [--time 8] [--width 960]

Runs ``mjtrack run SCENARIO --render`` (seed 0, the video at its default size) into
``renders/readme-picture/``, takes the frame at ``--time`` seconds of the video, scales it to
``--width`` pixels and writes it as an optimised PNG (full colour: a palette bands the risk
fields). Rerun it whenever the videos
change; the README and the docs show whatever the file holds.
"""

import argparse
import subprocess
import sys
from pathlib import Path

import imageio.v2 as imageio
from PIL import Image

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "docs" / "images" / "readme.png"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="mixed-team", help="a bundled scenario")
    parser.add_argument("--time", type=float, default=8.0, help="seconds into the video")
    parser.add_argument("--width", type=int, default=960, help="the picture's width in pixels")
    args = parser.parse_args()
    log = ROOT / "renders" / "readme-picture"
    video = log.with_suffix(".mp4")
    subprocess.run([sys.executable, "-m", "mjtrack", "run", args.scenario, "--out", str(log),
                    "--render", str(video), "--quiet"], check=True)
    reader = imageio.get_reader(video)
    frame = reader.get_data(round(args.time * reader.get_meta_data()["fps"]))
    image = Image.fromarray(frame)
    image = image.resize((args.width, round(image.height * args.width / image.width)),
                         Image.Resampling.LANCZOS)
    image.save(OUT, optimize=True)
    print(f"{OUT.relative_to(ROOT)}: {image.width}x{image.height}, frame at {args.time:g} s "
          f"of {video.relative_to(ROOT)}, {OUT.stat().st_size // 1024} KiB")


if __name__ == "__main__":
    main()
