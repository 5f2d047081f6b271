"""Obstacles in the simulation (MODEL.md §13): MuJoCo geoms composed with MjSpec, contacts
only between bodies and obstacles, hard line of sight (mj_ray against a closed form), blocked
pairs that neither measure nor detect while the draws stay paired, scenario validation, the
log's new arrays and the metrics."""

import copy
import json

import mujoco
import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from test_properties import SETTINGS, examples, mutated

from mjtrack import controllers
from mjtrack import scenario as scenarios
from mjtrack.cli import add_run_options, main
from mjtrack.errors import InputError
from mjtrack.experiments.compare import parse_arm
from mjtrack.model.obstacles import Footprints
from mjtrack.sim.environment import Environment
from mjtrack.sim.episode import run_episode
from mjtrack.sim.log import EpisodeLog
from mjtrack.sim.metrics import longest_run, run_figures, run_series, unseen_targets
from mjtrack.sim.world import UNBOUNDED_HEIGHT, World, compose

WALL = Footprints.of(discs=[((-2.0, 0.0), 0.5, 0.8)],
                     rects=[((0.5, 0.0), (0.05, 2.0), 0.0), ((3.0, 3.0), (1.0, 0.4), 0.6, 1.5)])


def test_obstacles_are_static_geoms_and_switch_contacts_on():
    plain = compose(2, 1, 0.002).compile()
    assert plain.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    model = compose(2, 1, 0.002, WALL).compile()
    assert not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    disc, wall, box = (model.geom(f"obstacle{o}") for o in range(3))
    assert disc.type == mujoco.mjtGeom.mjGEOM_CYLINDER and np.allclose(disc.size, [0.5, 0.4, 0])
    assert np.allclose(disc.pos, [-2.0, 0.0, 0.4])
    assert box.type == mujoco.mjtGeom.mjGEOM_BOX and np.allclose(box.size, [1.0, 0.4, 0.75])
    assert np.allclose(wall.size, [0.05, 2.0, UNBOUNDED_HEIGHT / 2])
    # the box's yaw: its x axis turned by 0.6 rad
    assert np.allclose(box.quat, [np.cos(0.3), 0, 0, np.sin(0.3)])
    assert all(model.geom_bodyid[g.id] == 0 for g in (disc, wall, box))
    data = mujoco.MjData(model)
    for _ in range(100):
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)


def drive(world, robot_goal, target_goal, periods=12):
    touched = np.zeros(world.n_robots + world.n_targets, dtype=bool)
    for _ in range(periods):
        robots, targets = world.robot_positions(), world.target_positions()
        step = lambda here, goal: here + np.clip(goal - here, -0.33, 0.33)  # noqa: E731
        contacts = world.drive(step(robots, robot_goal), step(targets, target_goal), 50).contacts
        touched |= contacts
    return touched


def test_a_command_through_a_wall_is_stopped_by_physics_and_counted():
    world = World(2, 1, 0.002, WALL)
    world.reset(np.array([[-0.5, 0.0], [-0.5, 1.0]]), np.array([[5.0, -5.0]]))
    # robot 0 is sent through the wall (x = 0.45..0.55) to x = 2; robot 1 through robot 0
    touched = drive(world, np.array([[2.0, 0.0], [-0.5, -1.0]]), np.array([[5.0, -5.0]]))
    robots = world.robot_positions()
    assert robots[0, 0] < 0.45 - 0.18 + 0.01, "robot 0 went into the wall"
    assert robots[1, 1] == pytest.approx(-1.0, abs=5e-3), "robots do not collide"
    assert touched.tolist() == [True, False, False]
    assert all(w.number == 0 for w in world.data.warning)


def test_a_target_pushed_into_a_disc_slides_along_it():
    world = World(1, 1, 0.002, WALL)
    world.reset(np.array([[-6.0, -6.0]]), np.array([[-2.0, 0.9]]))
    # straight down through the disc's centre, with a little sideways drift
    touched = drive(world, np.array([[-6.0, -6.0]]), np.array([[-1.6, -0.9]]), periods=20)
    target = world.target_positions()[0]
    assert np.linalg.norm(target - [-2.0, 0.0]) >= 0.5 + 0.15 - 0.01
    assert target[0] > -1.7, "it slid round the disc instead of stopping on it"
    assert touched.tolist() == [False, True]


def prism_blocks(starts, ends, footprints, o):
    """Closed form, for segments starts → ends (K×3) and obstacle o: the planar τ-interval of
    each segment inside the footprint (a quadratic for a disc, slabs for a rectangle), and
    whether the segment's height there dips to H_o or below."""
    a, delta = starts[:, :2], ends[:, :2] - starts[:, :2]
    count = len(starts)
    if footprints.is_disc[o]:
        offset = a - footprints.center[o]
        qa = np.einsum("ka,ka->k", delta, delta)
        qb = 2 * np.einsum("ka,ka->k", offset, delta)
        qc = np.einsum("ka,ka->k", offset, offset) - footprints.radius[o] ** 2
        root = np.sqrt(np.maximum(qb * qb - 4 * qa * qc, 0.0))
        meets = (qb * qb - 4 * qa * qc >= 0) & (qa > 0)
        safe = np.where(qa > 0, qa, 1.0)
        low, high = (-qb - root) / (2 * safe), (-qb + root) / (2 * safe)
    else:
        axes = footprints.axes[o]
        local_a, local_d = (a - footprints.center[o]) @ axes, delta @ axes
        low, high, meets = np.full(count, -np.inf), np.full(count, np.inf), np.ones(count, bool)
        for k in range(2):
            half = footprints.half[o][k]
            moving = local_d[:, k] != 0
            step = np.where(moving, local_d[:, k], 1.0)
            t1, t2 = (-half - local_a[:, k]) / step, (half - local_a[:, k]) / step
            low = np.where(moving, np.maximum(low, np.minimum(t1, t2)), low)
            high = np.where(moving, np.minimum(high, np.maximum(t1, t2)), high)
            meets &= moving | (np.abs(local_a[:, k]) <= half)
    low, high = np.maximum(low, 0.0), np.minimum(high, 1.0)
    rise = ends[:, 2] - starts[:, 2]
    lowest = np.minimum(starts[:, 2] + low * rise, starts[:, 2] + high * rise)
    return meets & (low <= high) & (lowest <= footprints.height[o])


def blocked_by_any(starts, ends, footprints):
    return np.any([prism_blocks(starts, ends, footprints, o) for o in range(footprints.count)],
                  axis=0)


def test_mj_ray_sight_agrees_with_the_closed_form_on_ten_thousand_segments():
    rng = np.random.default_rng(13)
    discs = [(rng.uniform(-4, 4, 2), rng.uniform(0.2, 1.0), rng.uniform(0.3, 2.5))
             for _ in range(5)]
    rects = [(rng.uniform(-4, 4, 2), rng.uniform(0.1, 1.0, 2), rng.uniform(-3, 3),
              rng.uniform(0.3, 2.5)) for _ in range(5)]
    footprints = Footprints.of(discs, rects)
    world = World(1, 1, 0.002, footprints)
    world.reset(np.array([[9.0, 9.0]]), np.array([[-9.0, 9.0]]))

    def points(count):
        """Points outside every prism (a sensor or a true target is never inside one)."""
        candidates = np.column_stack([rng.uniform(-6, 6, (4 * count, 2)),
                                      rng.uniform(0.0, 3.0, 4 * count)])
        inside = blocked_by_any(candidates, candidates, footprints)
        return candidates[~inside][:count]

    starts, ends = points(100), points(10_000).reshape(100, 100, 3)
    blocked = 0
    for start, targets in zip(starts, ends, strict=True):
        clear = world.clear_from(start, targets)
        hidden = blocked_by_any(np.repeat(start[None], len(targets), axis=0), targets,
                                footprints)
        assert np.array_equal(clear, ~hidden), start
        blocked += int(hidden.sum())
    assert 1000 < blocked < 9000


# --- scenarios --------------------------------------------------------------------------

def exp1_with(obstacles, **top):
    data = yaml.safe_load(scenarios.resolve("paper-exp1").read_text())
    return {**data, "obstacles": obstacles, **top}


BAD_SCENARIOS = [
    ("outside the arena", [{"kind": "disc", "center": [13.5, 0.0], "radius": 1.0}],
     "obstacles[0]", "outside the arena"),
    ("a rotated box poking out", [{"kind": "rect", "center": [12.0, 8.6], "half": [2.0, 0.2],
                                   "yaw": 0.8}], "obstacles[0]", "outside the arena"),
    ("robot within r_c", [{"kind": "rect", "center": [3.0, -3.0], "half": [1.0, 0.65]}],
     "robots[1].start", "within the clearance r_c = 0.4"),
    ("line path through a box", [{"kind": "rect", "center": [4.0, 0.1], "half": [0.2, 0.2],
                                  "yaw": 0.3}], "targets[0].path", "crosses obstacles[0]"),
    ("circle path through a disc", [{"kind": "disc", "center": [5.5, 2.0], "radius": 0.3}],
     "targets[1].path", "crosses obstacles[0]"),
    ("target start inside", [{"kind": "disc", "center": [4.0, 0.6], "radius": 0.3}],
     "targets[1].start", "lies inside obstacles[0]"),
    ("zero radius", [{"kind": "disc", "center": [0.0, 5.0], "radius": 0}],
     "obstacles[0].radius", "positive"),
    ("unknown key", [{"kind": "disc", "center": [0.0, 5.0], "radius": 1, "color": "red"}],
     "obstacles[0].color", "unknown key"),
    ("not a list", {"kind": "disc"}, "obstacles", "list of obstacles"),
    ("too many", [{"kind": "disc", "center": [0.0, 9.0], "radius": 0.1}] * 1001,
     "obstacles", "exceeds the limit of 1000"),
]


@pytest.mark.parametrize(("case", "obstacles", "field", "needle"), BAD_SCENARIOS,
                         ids=[b[0] for b in BAD_SCENARIOS])
def test_bad_obstacles_in_a_scenario_name_the_field(case, obstacles, field, needle):
    with pytest.raises(InputError) as caught:
        scenarios.from_dict(exp1_with(copy.deepcopy(obstacles)))
    assert caught.value.field == field and needle in caught.value.problem, str(caught.value)


def test_a_random_walk_may_start_beside_an_obstacle_but_not_within_a_targets_reach():
    data = exp1_with([{"kind": "disc", "center": [0.0, 1.0], "radius": 0.5}])
    data["targets"][0]["path"] = {"kind": "random_walk", "step_std": 0.05}
    assert scenarios.from_dict(copy.deepcopy(data)).obstacles.count == 1
    data["obstacles"][0]["center"] = [0.0, 0.65]
    with pytest.raises(InputError, match=r"targets\[0\]\.start: is 0.15 from obstacles\[0\]"):
        scenarios.from_dict(data)


def test_a_path_checked_in_chunks_is_refused_at_its_first_crossing():
    data = exp1_with([{"kind": "disc", "center": [0.0, 3.0], "radius": 0.3},
                      {"kind": "disc", "center": [-6.0, 3.0], "radius": 0.3}],
                     steps=5000)
    data["targets"][0]["path"] = {"kind": "waypoints", "points": [[0.0, 7.0], [-6.0, 7.0],
                                                                  [-6.0, 0.0]], "speed": 0.002}
    with pytest.raises(InputError, match=r"crosses obstacles\[0\] .* steps 1240 and 1241"):
        scenarios.from_dict(data)


def test_program_clearance_and_visibility_are_read_and_the_blind_option_keeps_the_world():
    data = exp1_with([{"kind": "disc", "center": [0.0, -2.0], "radius": 0.5}])
    data["program"].update(clearance=0.5, visibility={"kappa": 20.0, "margin": 0.2})
    sc = scenarios.from_dict(data)
    team = sc.team_model()
    assert team.params.clearance == 0.5 and team.params.visibility_kappa == 20.0
    assert team.params.visibility_margin == 0.2 and team.obstacles.count == 1
    blind = sc.with_options(obstacle_blind=True)
    assert blind.team_model().obstacles is None and blind.obstacles.count == 1
    env = Environment(blind)
    env.reset()
    assert env.world.has_obstacles
    with pytest.raises(InputError, match="obstacle_blind"):
        sc.with_options(obstacle_blind="yes")
    record = json.loads(json.dumps(sc.as_record(), allow_nan=False))
    assert record["obstacles"] == [{"kind": "disc", "center": [0.0, -2.0], "radius": 0.5}]


def test_obstacle_blind_is_a_run_option_of_run_and_of_every_compare_arm(tmp_path, capsys):
    arm = parse_arm("blind=--obstacle-blind --controller snopt", add_run_options)
    assert dict(arm.options) == {"obstacle_blind": True} and arm.controller == "snopt"
    assert dict(parse_arm("plain=--no-risk", add_run_options).options) == {"risk_aware": False}
    out = tmp_path / "run"
    assert main(["run", "cluttered-exp1", "--steps", "3", "--obstacle-blind", "--quiet",
                 "--out", str(out)]) == 0
    log = EpisodeLog.load(out)
    assert log.team.obstacles is None and log.header.obstacles.count == 4
    assert "obstacles" not in json.loads((out / "meta.json").read_text())["team"]


# --- the closed loop --------------------------------------------------------------------

def test_both_robots_start_hidden_from_target_one_in_cluttered_exp1():
    env = Environment(scenarios.load("cluttered-exp1"))
    env.reset()
    visible = env.world.line_of_sight()
    assert not visible[:, 0].any()
    assert env.observation.visible.tolist() == visible.tolist()
    # a target no robot sees is not measured: its posterior is its prediction, P(0) + Q = 3 I
    for j in range(2):
        unmeasured = np.array_equal(env.observation.covariance[j], 3.0 * np.eye(2))
        assert unmeasured == (not visible[:, j].any())
    problem = env.observation.problem
    assert problem.obstacles.count == 4 and (problem.visibility(problem.robots)[:, 0] < 0.5).all()


def hidden_neighbour(**options):
    """One robot 1.5 m from a target, a wall between them, detection certain when seen."""
    data = exp1_with([{"kind": "rect", "center": [0.0, -0.9], "half": [2.0, 0.1]}],
                     failure_scale=1e6, steps=6, **options)
    data["robots"] = [{"start": [0.0, -1.5], "sensors": ["h1", "h2", "h3"]},
                      {"start": [9.0, -8.0], "sensors": ["h1", "h2", "h3"]}]
    data["targets"][0]["path"] = {"kind": "still"}
    return scenarios.from_dict(data)


def test_a_hidden_robot_is_not_detected_and_the_draw_is_made_anyway():
    sc = hidden_neighbour()
    log = run_episode(sc, controllers.create("hold", 2, 2))
    assert not log.visible[:, 0, 0].any()
    assert log.blocked[:, 0, 0].all() and not log.detected[:, 0, 0].any()
    assert log.gamma[-1, 0].sum() == 3 and not len(log.failures[log.failures[:, 1] == 0])
    figures = run_figures(run_series(log))
    assert figures["blocked_detection_share"] == pytest.approx(
        log.blocked.sum() / (log.blocked.sum() + log.detected.sum()))
    # without the wall the same draws detect it at once
    data = exp1_with([], failure_scale=1e6, steps=6)
    data["robots"] = [{"start": [0.0, -1.5], "sensors": ["h1", "h2", "h3"]},
                      {"start": [9.0, -8.0], "sensors": ["h1", "h2", "h3"]}]
    data["targets"][0]["path"] = {"kind": "still"}
    open_log = run_episode(scenarios.from_dict(data), controllers.create("hold", 2, 2))
    assert open_log.detected[0, 0, 0] and open_log.gamma[1, 0].sum() < 3


def test_paired_arms_among_obstacles_see_the_same_targets_and_the_same_noise(monkeypatch):
    import mjtrack.sim.task as task

    drawn = []
    original = task.measurements

    def recording(gamma, sensors, robots, targets, noise, height=None):
        drawn[-1].append(noise.copy())
        return original(gamma, sensors, robots, targets, noise, height)

    monkeypatch.setattr(task, "measurements", recording)
    sc = scenarios.load("cluttered-exp1").with_options(steps=25, seed=4)
    logs = []
    for arm in (sc, sc.with_options(obstacle_blind=True)):
        drawn.append([])
        logs.append(run_episode(arm, controllers.create("scp", 2, 2)))
    seeing, blind = logs
    assert not np.array_equal(seeing.robots, blind.robots)
    assert not np.array_equal(seeing.visible, blind.visible)
    assert np.array_equal(seeing.targets, blind.targets)
    for a, b in zip(*drawn, strict=True):
        assert np.array_equal(a, b)


def test_the_log_keeps_sight_contacts_and_detections_and_refuses_them_tampered(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "cluttered-exp1", "--steps", "4", "--quiet", "--out", str(out)]) == 0
    log = EpisodeLog.load(out)
    assert log.visible.shape == (4, 2, 2) and log.contacts.shape == (4, 4)
    assert log.detected.dtype == bool and log.blocked.shape == (4, 2, 2)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["unseen_steps"] == int((unseen_targets(log) > 0).sum()) >= 4
    for name, change in (("visible", lambda a: a.astype(float)),
                         ("contacts", lambda a: a[:, :2]),
                         ("blocked", lambda a: np.ones_like(a)),
                         ("detected", lambda a: a.astype(int))):
        folder = tmp_path / f"tampered-{name}"
        folder.mkdir()
        for item in out.iterdir():
            (folder / item.name).write_bytes(item.read_bytes())
        with np.load(out / "episode.npz") as stored:
            arrays = dict(stored)
        arrays[name] = change(arrays[name])
        if name == "blocked":
            arrays["detected"] = np.ones_like(arrays["detected"])
        np.savez_compressed(folder / "episode.npz", **arrays)
        with pytest.raises(InputError) as caught:
            EpisodeLog.load(folder)
        assert "episode.npz" in str(caught.value) and "\n" not in str(caught.value)


def test_unseen_steps_and_the_longest_stretch_by_hand():
    assert longest_run(np.array([0, 1, 1, 0, 1, 1, 1, 0], dtype=bool)) == 3
    assert longest_run(np.zeros(5, dtype=bool)) == 0
    log = run_episode(scenarios.load("cluttered-exp1").with_options(steps=8),
                      controllers.create("hold", 2, 2))
    working = log.gamma[:-1].any(axis=2)
    by_hand = [sum(not any(log.visible[t, i, j] and working[t, i] for i in range(2))
                   for j in range(2)) for t in range(8)]
    assert unseen_targets(log).tolist() == by_hand
    figures = run_figures(run_series(log))
    assert figures["unseen_steps"] == 8 == figures["longest_unseen"]
    assert figures["obstacle_contacts"] == 0


@pytest.mark.parametrize("controller", ["scp", "snopt"])
def test_cluttered_exp1_runs_to_the_end_headless(controller, tmp_path):
    pytest.importorskip("pydrake") if controller == "snopt" else None
    out = tmp_path / controller
    assert main(["run", "cluttered-exp1", "--controller", controller, "--steps", "30",
                 "--quiet", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == 30 and "controller_error" not in summary["statuses"]
    log = EpisodeLog.load(out)
    if controller == "snopt":
        problem_clearance = [log.step_problem(t).clearance(log.planned[t]).min()
                             for t in range(log.steps)]
        assert min(problem_clearance) >= -1e-7
        assert summary["obstacle_contacts"] == 0


CLUTTERED = yaml.safe_load(scenarios.resolve("cluttered-exp1").read_text())


@settings(max_examples=examples(300), **SETTINGS)
@given(mutated(CLUTTERED))
def test_scenario_dicts_with_obstacles_load_or_name_a_field(data):
    try:
        sc = scenarios.from_dict(data)
    except InputError as error:
        assert str(error)
        return
    problem = sc.team_model().problem(sc.robot_starts(), sc.gamma_deploy(), sc.target_starts(),
                                      np.tile(sc.initial_cov * np.eye(2), (sc.n_targets, 1, 1)))
    evaluation = problem.evaluate(problem.robots)
    assert np.isfinite(evaluation.objective) and np.all(np.isfinite(evaluation.trace_P))
    assert json.dumps(evaluation.to_json(), allow_nan=False)


def test_check_describes_the_obstacles(capsys):
    assert main(["check", "cluttered-exp1"]) == 0
    assert "4 obstacles (r_c = 0.4, κ = 10, m = 0.3)" in capsys.readouterr().out


def test_a_random_walk_target_slides_along_a_wall_and_never_enters_it():
    from mjtrack.model.obstacles import signed_distance

    # a corridor 0.7 m wide along x: the walk keeps hitting its walls
    data = exp1_with([{"kind": "rect", "center": [0.0, 0.45], "half": [3.0, 0.1]},
                      {"kind": "rect", "center": [0.0, -0.45], "half": [3.0, 0.1]}], steps=80)
    data["targets"][0]["path"] = {"kind": "random_walk", "step_std": 0.15}
    sc = scenarios.from_dict(data)
    log = run_episode(sc, controllers.create("hold", 2, 2))
    gap = signed_distance(log.targets[:, 0], sc.obstacles).min(axis=1)
    # the target's collision box has half-sides 0.15: its centre stays that far out (1 cm)
    assert gap.min() >= 0.15 - 0.01
    assert log.contacts[:, 2].sum() >= 10
    # in contact, it still moves along the wall
    touching = np.flatnonzero(log.contacts[:, 2])
    along = np.abs(np.diff(log.targets[touching + 1, 0, 0]))
    assert along.max() > 0.05
