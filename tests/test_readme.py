"""The README's Quick start is exactly two commands, CI runs the second, and the first works."""

import re
import subprocess

import imageio_ffmpeg
from conftest import ROOT


def test_quick_start_is_make_demo_and_make_test():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    commands = [line.split("#")[0].strip() for line in block.splitlines() if line.strip()]
    assert commands == ["make demo", "make test"]
    ci = (ROOT / ".ci" / "run").read_text()
    assert [line for line in ci.splitlines() if line and not line.startswith(("#", "set ",
                                                                              "cd "))] == [
        "make test"]


def test_make_demo_runs_the_main_job(tmp_path):
    run = subprocess.run(["make", "demo"], cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    out = ROOT / "renders" / "paper-exp1"
    for name in ("episode.npz", "summary.json", "trails.png"):
        assert (out / name).stat().st_size > 0
    assert "ran 150 steps" in run.stdout
    video = ROOT / "renders" / "paper-exp1.mp4"
    assert imageio_ffmpeg.count_frames_and_secs(str(video))[0] == 451
    assert f"video {video.relative_to(ROOT)}: 451 frames, 1280x720" in run.stdout
