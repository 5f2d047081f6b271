"""report.html of reproduce and compare: self-contained (no network, relative links to the
folder's own files), every figure and video loads in headless Chromium, the video's duration
is the episode's; reproduce --no-video makes none."""

import html
import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest

from mjtrack.cli import add_run_options
from mjtrack.experiments.compare import Comparison, parse_arms
from mjtrack.experiments.ensemble import format_stat
from mjtrack.experiments.reproduce import Reproduction

pytestmark = pytest.mark.vector_figures


STEPS = 6
CHROMIUM = shutil.which("chromium")

CHECKS = """<script>
(async () => {
  if (document.readyState !== "complete") await new Promise(ok => addEventListener("load", ok));
  const out = {images: [], videos: []};
  for (const img of document.images)
    out.images.push({src: img.getAttribute("src"), width: img.naturalWidth});
  for (const v of document.querySelectorAll("video")) {
    if (v.readyState < 1) await new Promise(ok => { v.onloadedmetadata = ok; v.onerror = ok; });
    let played;
    try { await v.play(); played = true; } catch (e) { played = String(e); }
    out.videos.push({src: v.getAttribute("src"), duration: v.duration, played: played,
                     error: v.error && v.error.code, width: v.videoWidth});
  }
  const pre = document.createElement("pre");
  pre.id = "checks";
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
})();
</script>"""


class Links(HTMLParser):
    """Every src and href of a page, and whether it has a script or a style sheet link."""

    def __init__(self):
        super().__init__()
        self.links, self.scripts, self.sheets = [], 0, 0

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.links += [attrs[key] for key in ("src", "href") if key in attrs]
        self.scripts += tag == "script"
        self.sheets += tag == "link"


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    Reproduction(out, seeds=1, steps=STEPS, deltas=[0.5], video_size=(384, 240), workers=1,
                 say=lambda _: None).run(["exp1", "tradeoff", "obstacles"])
    return out


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    arms = parse_arms(["paper=", "plain=--no-risk"], add_run_options)
    Comparison(["paper-exp1"], arms, out, seeds=2, steps=STEPS, video=True, workers=1,
               say=lambda _: None).run()
    return out


def assert_self_contained(folder: Path) -> Links:
    page = (folder / "report.html").read_text()
    links = Links()
    links.feed(page)
    assert links.scripts == 0 and links.sheets == 0
    assert not re.search(r"(https?:|//|url\()", page.split("<style>")[1].split("</style>")[0])
    for link in links.links:
        assert not re.match(r"[a-z]+:|/", link), link
        assert (folder / link).is_file(), link
    return links


def test_reproduce_report_links_the_folders_tables_figures_and_video(reproduced):
    links = assert_self_contained(reproduced)
    names = {Path(link).name for link in links.links}
    for figure in ("ensemble", "trails", "comparison", "trace_P", "distance", "tradeoff",
                   "unseen"):
        assert {f"{figure}.png", f"{figure}.svg", f"{figure}.pdf"} <= names
    assert {"exp1/side_by_side.mp4", "obstacles/side_by_side.mp4",
            "obstacles/trails.png"} <= set(links.links)
    page = (reproduced / "report.html").read_text()
    summary = json.loads((reproduced / "summary.json").read_text())
    for experiment in ("exp1", "obstacles"):
        for arm, figures in summary[experiment].items():
            assert f"<td>{html.escape(arm)}</td><td>{figures['seeds']}</td>" in page
    assert "Obstacles: cluttered-exp1" in page and "steps with a target unseen" in page
    unseen = summary["obstacles"]["visibility"]["unseen_steps"]
    assert f"<td>{format_stat(unseen)}</td>" in page
    versions = summary["meta"]["versions"]
    assert f"mjtrack {versions['mjtrack']}" in page and f"MuJoCo {versions['mujoco']}" in page


def test_compare_report_has_a_row_per_arm_and_the_video(compared):
    links = assert_self_contained(compared)
    names = {Path(link).name for link in links.links}
    assert {"paper-exp1-bands.png", "paper-exp1-side_by_side.mp4"} <= names
    page = (compared / "report.html").read_text()
    assert "<td>paper</td><td>2</td>" in page and "<td>plain</td><td>2</td>" in page


def chromium_checks(folder: Path, tmp_path: Path) -> dict:
    """What headless Chromium finds on report.html: the checks' script is added to a copy
    beside it (same relative links) and writes its findings into the page it dumps."""
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed: make setup installs Debian's chromium")
        pytest.skip("Debian's chromium is not installed (make setup installs it)")
    page = (folder / "report.html").read_text().replace("</body>", CHECKS + "</body>")
    check = folder / "check.html"
    check.write_text(page)
    try:
        run = subprocess.run(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
             "--disable-background-networking", "--no-first-run", "--disable-component-update",
             "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
             "--virtual-time-budget=20000", "--dump-dom", check.as_uri()],
            capture_output=True, text=True, timeout=120)
    finally:
        check.unlink()
    found = re.search(r'<pre id="checks">(.*?)</pre>', run.stdout, re.S)
    assert found, run.stderr[-2000:]
    return json.loads(found.group(1).replace("&quot;", '"').replace("&amp;", "&"))


@pytest.mark.parametrize("which", ["reproduced", "compared"])
def test_every_figure_loads_and_the_video_plays_in_chromium(which, request, tmp_path):
    folder = request.getfixturevalue(which)
    checks = chromium_checks(folder, tmp_path)
    assert checks["images"] and all(image["width"] > 0 for image in checks["images"]), checks
    assert len(checks["videos"]) == (2 if which == "reproduced" else 1)
    for video in checks["videos"]:
        assert video["played"] is True and video["error"] is None and video["width"] > 0, video
        # frames at 30 fps from t = 0 to the episode's end inclusive: one frame longer
        episode = STEPS * 0.1
        assert episode <= video["duration"] <= episode + 1.5 / 30, video


def test_reproduce_no_video_makes_none(tmp_path, capsys, monkeypatch):
    from mjtrack import style
    from mjtrack.cli import main

    monkeypatch.setattr(style, "save", lambda fig, path: path)  # figures: not the point here
    out = tmp_path / "out"
    assert main(["reproduce", "exp1", "obstacles", "--seeds", "1", "--steps", "3",
                 "--no-video", "--workers", "1",
                 "--out", str(out), "--quiet"]) == 0
    assert not list(out.rglob("*.mp4"))
    assert (out / "exp1" / "risk-aware-run0" / "episode.npz").exists()
    assert (out / "obstacles" / "visibility-run0" / "episode.npz").exists()
    assert "<video" not in (out / "report.html").read_text()
    assert "report.html" in capsys.readouterr().out
