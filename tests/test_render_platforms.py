"""Videos of platforms and obstacles (MODEL.md §13–14): the perspective view's projection
against MuJoCo's own rendering, each platform's glyph where its pose puts it, the drop
shadow's offset, sight lines of the pairs in sight only, obstacles coloured by height."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from mjtrack import controllers
from mjtrack import scenario as scenarios
from mjtrack.cli import main
from mjtrack.render import EpisodeVideo, overlay
from mjtrack.render.camera import Framing, Perspective, perspective_region
from mjtrack.render.canvas import Canvas
from mjtrack.sim.episode import run_episode
from mjtrack.sim.metrics import unseen_targets
from mjtrack.sim.world import OBSTACLE_RGBA


def centroid(mask) -> np.ndarray:
    rows, columns = np.nonzero(mask)
    return np.array([columns.mean(), rows.mean()])


@pytest.fixture(scope="module")
def mixed_log():
    sc = scenarios.load("mixed-team").with_options(steps=25)
    return run_episode(sc, controllers.create("scp", 4, 2))


@pytest.fixture(scope="module")
def paper_log():
    sc = scenarios.load("paper-exp1").with_options(steps=6)
    return run_episode(sc, controllers.create("scp", 2, 2))


VIEW = Perspective((2.0, 1.0), 25.0, 1280, 720, (800.0, 360.0))


@settings(deadline=None, max_examples=60)
@given(st.floats(-20, 20), st.floats(-20, 20))
def test_the_perspective_views_plane_inverts_its_pixels_on_the_floor(x, y):
    assert VIEW.plane(VIEW.pixels(np.array([x, y]))) == pytest.approx([x, y], abs=1e-6)


def test_the_perspective_view_is_a_camera_looking_down_at_its_focus():
    """The focus lands on the principal point; a point above the floor appears higher in
    the image; a metre across the line of sight at the focus spans pixels_per_metre
    pixels; a box's pixel box holds its corners."""
    assert VIEW.pixels(np.array(VIEW.focus)) == pytest.approx(VIEW.principal, abs=1e-9)
    # on the vertical plane of the line of sight, straight up the image
    x = VIEW.focus[0]
    floor, raised = VIEW.pixels(np.array([[x, 3.0, 0.0], [x, 3.0, 2.0]]))
    assert raised[1] < floor[1] and raised[0] == pytest.approx(floor[0], abs=1e-6)
    across = VIEW.pixels(np.array([[VIEW.focus[0] + 0.5, VIEW.focus[1]],
                                   [VIEW.focus[0] - 0.5, VIEW.focus[1]]]))
    assert abs(across[0, 0] - across[1, 0]) == pytest.approx(VIEW.pixels_per_metre, rel=1e-3)
    left, top, right, bottom = VIEW.box_pixels(np.array([1.0, 1.0, 1.0]), np.array([1, 2, 1]))
    corners = VIEW.pixels(np.array([[0, -1, 0], [2, 3, 2], [0, 3, 2], [2, -1, 0]], float))
    assert np.all((corners >= [left - 1e-9, top - 1e-9]) & (corners <= [right + 1e-9,
                                                                         bottom + 1e-9]))


def test_a_perspective_region_holds_every_point_and_its_tops_inside_the_box():
    points = np.array([[-5.0, -5.0], [10.0, 8.0]])
    view = perspective_region(points, 1.0, 1280, 720, inside=(300, 0, 1280, 720), top=3.0)
    corners = np.array([[x, y, z] for x in (-6, 11) for y in (-6, 9) for z in (0, 3)], float)
    seen = view.pixels(corners)
    assert np.all(seen[:, 0] >= 300) and np.all(seen[:, 0] <= 1280)
    assert np.all(seen[:, 1] >= 0) and np.all(seen[:, 1] <= 720)
    # as large as fits: the view is tight on one axis
    assert max(np.ptp(seen[:, 0]) / 980, np.ptp(seen[:, 1]) / 720) > 0.9


def test_mujoco_draws_the_bodies_where_the_perspective_view_projects_them(paper_log):
    """The robots' dark discs and the targets' red boxes of a perspective frame, found in
    the pixels, at the projection of their bodies' centres (MuJoCo's frusta are the view's
    own); and the floor ellipse through the view's local map stays on the estimate."""
    video = EpisodeVideo([paper_log], size=(640, 480), trail=0, camera="perspective")
    with video.frames() as frame:
        image = frame(0)
    view = video.framing
    for centre in paper_log.robots[0]:
        expected = view.pixels(np.array([*centre, 0.06]))
        mask = image.max(axis=2) < 70
        labels, _ = ndimage.label(mask)
        found = labels[int(round(expected[1])), int(round(expected[0]))]
        assert found, "no dark body where the robot should be"
        assert np.linalg.norm(centroid(labels == found) - expected) < 2.0
    red = (image[..., 0] > 150) & (image[..., 1] < 90) & (image[..., 2] < 90)
    labels, _ = ndimage.label(red)
    for centre in paper_log.targets[0]:
        expected = view.pixels(np.array([*centre, 0.06]))
        found = labels[int(round(expected[1])), int(round(expected[0]))]
        assert found and np.linalg.norm(centroid(labels == found) - expected) < 2.5


def test_a_wheeled_robots_arrowhead_points_along_its_heading(mixed_log):
    """The amber arrowhead of each unicycle lies ahead of it along the logged heading."""
    video = EpisodeVideo([mixed_log], size=(960, 720), trail=0)
    replay = video.replays[0]
    k = replay.n_frames - 1
    with video.frames() as frame:
        image = frame(k)
    amber = ((np.abs(image[..., 0].astype(int) - overlay.HEADING[0]) < 25)
             & (np.abs(image[..., 1].astype(int) - overlay.HEADING[1]) < 25)
             & (image[..., 2] < 90))
    labels, _ = ndimage.label(amber)
    view = video.framing
    for i in range(3):
        here = view.pixels(replay.robots[k, i])
        heading = replay.headings[k, i]
        ahead = here + np.array([math.cos(heading), -math.sin(heading)]) * 12
        near = np.unique(labels[int(ahead[1]) - 3: int(ahead[1]) + 4,
                                int(ahead[0]) - 3: int(ahead[0]) + 4])
        near = near[near > 0]
        assert near.size, f"no arrowhead ahead of robot {i}"
        direction = centroid(np.isin(labels, near)) - here
        assert direction @ (ahead - here) / (np.linalg.norm(direction) * 12) > 0.95


def test_the_drop_shadow_falls_aside_in_proportion_to_the_height():
    view = Framing((0.0, 0.0), 10.0, 400, 400)
    for height in (0.2, 1.5, 3.0):
        canvas = Canvas.plain(400, 400, (255, 255, 255))
        frame = overlay.Frame(0, 0, 0, 0.0, np.array([[0.0, 0.0]]), np.zeros((0, 2)),
                              np.zeros(1), np.array([height]))
        overlay.drop_shadow(canvas, view, frame, 0)
        shaded = np.array(canvas.image).max(axis=2) < 235
        if height < overlay.FLYING:
            assert not shaded.any()
            continue
        expected = view.pixels(overlay.SHADOW_SLOPE * height * overlay.SHADOW_DIRECTION)
        # the disc, without the faint line that ties it to the point under the robot
        labels, _ = ndimage.label(np.array(canvas.image).max(axis=2) < 225)
        found = labels[int(round(expected[1])), int(round(expected[0]))]
        assert found
        assert np.linalg.norm(centroid(labels == found) - expected) < 1.5


def test_the_rotor_glyph_rings_sit_at_the_rotors_turned_by_the_heading():
    view = Framing((0.0, 0.0), 2.0, 400, 400)
    heading = 0.7
    canvas = Canvas.plain(400, 400, (255, 255, 255))
    frame = overlay.Frame(0, 0, 0, 0.0, np.array([[0.0, 0.0]]), np.zeros((0, 2)),
                          np.array([heading]), np.array([2.5]))
    overlay.RotorGlyph().over(canvas, view, frame, 0)
    ink = ndimage.binary_fill_holes(np.array(canvas.image).max(axis=2) < 200)
    labels, count = ndimage.label(ink)
    assert count == 4
    centres = np.array([centroid(labels == k) for k in range(1, 5)])
    turn = np.array([[math.cos(heading), -math.sin(heading)],
                     [math.sin(heading), math.cos(heading)]])
    for rotor in overlay.RotorGlyph.ROTORS:
        expected = view.pixels(turn @ rotor)
        assert np.min(np.linalg.norm(centres - expected, axis=1)) < 1.5


@pytest.fixture(scope="module")
def cluttered_log():
    sc = scenarios.load("cluttered-exp1").with_options(steps=4)
    return run_episode(sc, controllers.create("scp", 2, 2))


@pytest.mark.parametrize("step", [0, 3])
def test_sight_lines_join_only_the_pairs_in_sight_and_the_panel_counts_the_rest(
        cluttered_log, step):
    """cluttered-exp1 starts with both robots hidden from both targets behind the wall, and
    robot 1 sees target 1 from step 2 on: a teal line runs exactly along each pair in sight,
    and the panel names the targets no robot sees, as the metrics count them."""
    log = cluttered_log
    layer = overlay.SightLines(log)
    view = Framing((2.0, -1.0), 12.0, 600, 600)
    frame = overlay.Frame(0, step, step, 0.0, log.robots[step], log.targets[step])
    canvas = Canvas.plain(600, 600, (255, 255, 255))
    layer.under(canvas, view, frame)
    teal = np.abs(np.array(canvas.image).astype(int) - 255).sum(axis=2) > 30
    for i in range(2):
        for j in range(2):
            middle = (view.pixels(log.robots[step, i]) + view.pixels(log.targets[step, j])) / 2
            drawn = teal[int(middle[1]) - 1: int(middle[1]) + 2,
                         int(middle[0]) - 1: int(middle[0]) + 2].any()
            assert drawn == bool(log.visible[step, i, j]), (i, j)
    unseen = [j for j in range(2) if not log.visible[step, :, j].any()]
    assert len(unseen) == unseen_targets(log)[step] > 0
    names = ", ".join(f"t{j + 1}" for j in unseen)
    assert layer.caption(frame) == [f"targets unseen {len(unseen)}/2 ({names})"]
    if step == 3:
        assert log.visible[step].any()


def test_an_open_world_draws_no_sight_lines():
    log = run_episode(scenarios.load("paper-exp1").with_options(steps=2),
                      controllers.create("scp", 2, 2))
    frame = overlay.Frame(0, 0, 0, 0.0, log.robots[0], log.targets[0])
    assert overlay.SightLines(log).caption(frame) == [] and not overlay.SightLines(log).legend


def test_obstacles_are_coloured_darker_the_taller_and_alike_when_alike():
    shades = overlay.obstacle_shades(np.array([1.5, 3.0, np.inf, 2.0]))
    brightness = shades.sum(axis=1)
    assert brightness[0] > brightness[3] > brightness[1] > brightness[2]
    same = overlay.obstacle_shades(np.array([np.inf, np.inf]))
    assert np.allclose(same, [OBSTACLE_RGBA[:3]] * 2)


def test_the_replay_colours_the_obstacles_by_height(mixed_log):
    replay = EpisodeVideo([mixed_log], size=(320, 240), trail=0).replays[0]
    model = replay.world.model
    rgba = [model.geom_rgba[model.geom(f"obstacle{o}").id, :3].sum() for o in range(4)]
    # the wall 1.5 m, the block unbounded, the pillar 2 m, the box 3 m
    assert rgba[0] > rgba[2] > rgba[3] > rgba[1]


def test_a_perspective_video_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "mixed-team", "--steps", "3", "--out", str(out), "--quiet",
                 "--render", str(tmp_path / "top.mp4"), "--size", "320x240"]) == 0
    assert main(["render", str(out), "--camera", "perspective", "--size", "320x240",
                 "--quiet", "--out", str(tmp_path / "tilted.mp4")]) == 0
    assert (tmp_path / "tilted.mp4").stat().st_size > 0
    assert main(["render", str(out), "--camera", "sideways"]) == 2
    assert "argument --camera: invalid choice: 'sideways'" in capsys.readouterr().err
