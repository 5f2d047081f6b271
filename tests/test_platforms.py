"""Platforms (MODEL.md §14) in the simulation: the models and their dynamics, each low-level
controller against what it promises, the parameters a scenario gives them, contacts, and
plans against arrivals in the closed loop."""

import copy
import math

import mujoco
import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from mjtrack import controllers
from mjtrack import scenario as scenarios
from mjtrack.errors import InputError
from mjtrack.model.obstacles import Footprints
from mjtrack.sim.episode import run_episode
from mjtrack.sim.platforms import PLATFORMS, Point, Quadrotor, Unicycle, as_point, read_platform
from mjtrack.sim.platforms.quadrotor import MARKER_HEIGHT, SENSOR_BELOW_BASE, VELOCITY_GAIN
from mjtrack.sim.platforms.unicycle import RATE_GAIN
from mjtrack.sim.world import OBSTACLE_BODY, World, compose, model_path

TIMESTEP = 0.01
PERIOD = 0.1
SUBSTEPS = round(PERIOD / TIMESTEP)
FAR_TARGETS = np.array([[30.0, 30.0]])


def yaw(quat) -> float:
    w, x, y, z = quat
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def tilt(quat) -> float:
    """The angle between the body's z axis and the vertical."""
    _, x, y, _ = quat
    return math.acos(max(-1.0, min(1.0, 1 - 2 * (x * x + y * y))))


def one_robot(platform, start=(0.0, 0.0)) -> World:
    world = World(1, 1, TIMESTEP, platforms=(platform,))
    world.reset(np.array([start]), FAR_TARGETS)
    return world


@pytest.mark.parametrize("name", ["robot/unicycle.xml", "robot/quadrotor.xml"])
def test_each_platform_model_compiles_and_steps_without_warnings(name):
    model = mujoco.MjModel.from_xml_path(model_path(name))
    data = mujoco.MjData(model)
    data.ctrl[:] = 0.5 * model.actuator_ctrlrange[:, 1]
    for _ in range(300):
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert np.all(np.isfinite(data.qpos))


def test_the_platforms_move_by_their_actuators_and_contacts_only():
    """Nothing kinematic: a unicycle's joints are its free root and two wheel hinges, each
    hinge driven by a torque motor; a quadrotor's only joint is its free root, and its four
    actuators are thrust motors on sites (thrust along the body's z axis, ±0.0201 N·m of drag
    torque per N, diagonal rotors alike); the masses are those of the real platforms."""
    model = compose(2, 1, TIMESTEP, platforms=(Unicycle(), Quadrotor())).compile()
    joints = {model.joint(j).name: model.jnt_type[j] for j in range(model.njnt)
              if model.joint(j).name.startswith("robot")}
    free, hinge = mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_HINGE
    assert joints == {"robot0/root": free, "robot0/left": hinge, "robot0/right": hinge,
                      "robot1/root": free}
    for a in range(model.nu):
        name = model.actuator(a).name
        if not name.startswith("robot"):
            continue
        assert model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
        assert model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE  # a motor: force = ctrl
    assert model.actuator("robot0/left").trntype == mujoco.mjtTrn.mjTRN_JOINT
    gears = [model.actuator(f"robot1/thrust{k}").gear for k in range(1, 5)]
    assert all(model.actuator(f"robot1/thrust{k}").trntype == mujoco.mjtTrn.mjTRN_SITE
               for k in range(1, 5))
    assert [g[2] for g in gears] == [1.0] * 4 and [g[5] for g in gears] == [
        -0.0201, 0.0201, -0.0201, 0.0201]
    assert model.body_subtreemass[model.body("robot0/base").id] == pytest.approx(9.0)
    assert model.body_subtreemass[model.body("robot1/base").id] == pytest.approx(1.325)
    assert np.allclose(model.actuator("robot1/thrust1").ctrlrange, [0.0, 13.0])
    assert np.allclose(model.actuator("robot0/left").ctrlrange, [-0.75, 0.75])


def test_a_unicycle_reaches_a_goal_behind_it_by_turning():
    """A goal 1.5 m straight behind: the robot turns about π on the spot and then drives
    forwards to it; it never drives backwards."""
    world = one_robot(Unicycle())
    goal = np.array([[-1.5, 0.0]])
    forward_speeds = []
    for _ in range(40):
        world.drive(goal, FAR_TARGETS, SUBSTEPS)
        qpos, qvel = world.data.qpos, world.data.qvel
        heading = yaw(qpos[3:7])
        forward_speeds.append(qvel[0] * math.cos(heading) + qvel[1] * math.sin(heading))
    assert np.linalg.norm(world.robot_positions() - goal) < 0.03
    assert abs(abs(yaw(world.data.qpos[3:7])) - math.pi) < 0.15
    assert min(forward_speeds) > -0.15  # turning on the spot rocks it, it never reverses
    assert max(forward_speeds) > 0.5  # it drove to the goal


def test_a_unicycle_keeps_its_top_speed_and_turn_rate():
    platform = Unicycle(max_speed=0.8, max_turn_rate=2.0)
    world = one_robot(platform)
    speeds, turns = [], []
    rng = np.random.default_rng(1)
    goal = world.robot_positions()
    for step in range(60):
        if step % 10 == 0:
            goal = world.robot_positions() + rng.uniform(-2.0, 2.0, (1, 2))
        world.drive(goal, FAR_TARGETS, SUBSTEPS)
        speeds.append(np.hypot(*world.data.qvel[:2]))
        turns.append(abs(world.data.qvel[5]))
    assert max(speeds) <= 0.8 * 1.05
    assert max(turns) <= 2.0 * 1.05
    assert max(speeds) > 0.5 and max(turns) > 1.0


@pytest.mark.parametrize("timestep", [0.01, 0.002])
def test_a_quadrotor_holds_its_altitude_at_hover_and_under_a_step(timestep):
    """Within 5 cm of its altitude hovering for 3 s, then under a step command (a goal 3 m
    away, held) and while it settles there; its tilt stays within max_tilt (1.5° of
    overshoot allowed) and it arrives."""
    platform = Quadrotor()
    world = World(1, 1, timestep, platforms=(platform,))
    world.reset(np.zeros((1, 2)), FAR_TARGETS)
    substeps = round(PERIOD / timestep)
    altitude = MARKER_HEIGHT + platform.altitude + SENSOR_BELOW_BASE
    heights, tilts = [], []
    for step in range(100):
        goal = np.array([[3.0, 0.0]]) if step >= 30 else np.zeros((1, 2))
        motion = world.drive(goal, FAR_TARGETS, substeps)
        heights.extend(motion.qpos[:, 2])
        tilts.extend(tilt(q) for q in motion.qpos[:, 3:7])
    heights = np.array(heights) - altitude
    hover = heights[:30 * len(motion.qpos)]
    assert np.abs(hover).max() < 0.05 and np.abs(heights).max() < 0.05
    assert max(tilts) <= platform.max_tilt + math.radians(1.5)
    assert max(tilts) > 0.8 * platform.max_tilt  # the step asked for all of it
    assert np.linalg.norm(world.robot_positions() - [3.0, 0.0]) < 0.02
    sensor = world.sight_points()[0][0]
    assert sensor[2] - MARKER_HEIGHT == pytest.approx(platform.altitude, abs=0.05)


def drive_straight_plans(platform, steps):
    """Plan after plan 80 % of v_max·T straight ahead (+x) of where the robot arrived, as
    the program plans from arrivals: each step's arrival error."""
    world = one_robot(platform)
    step = 0.8 * platform.max_speed * PERIOD
    errors = []
    for _ in range(steps):
        goal = world.robot_positions() + [[step, 0.0]]
        world.drive(goal, FAR_TARGETS, SUBSTEPS)
        errors.append(np.linalg.norm(world.robot_positions() - goal))
    return np.array(errors), step / PERIOD


@pytest.mark.parametrize("platform", [Unicycle(), Quadrotor()], ids=["unicycle", "quadrotor"])
def test_a_straight_run_of_plans_is_followed_as_fast_as_the_platform_accelerates(platform):
    """From rest, plans at 80 % of the reach v_max·T straight ahead. Each plan asks for the
    speed v of the plans; the robot's speed loop of gain k (the unicycle's wheel-speed loop,
    20 /s; the quadrotor's velocity loop, P_vel = 2 /s) accelerates at its limit a_max (the
    unicycle's wheel torque on its mass and wheels, 1.64 m/s²; the quadrotor's g·tan(tilt_max),
    5.7 m/s²) until it is a_max/k short of v, then closes that exponentially. It so falls
    v²/(2·a_max) + a_max/(2k²) behind a robot that had cruised at v from the start, the sum
    of its arrival errors; the drives may lose a fifth more to their other loops (heading,
    attitude), then follow within a millimetre. A drive that stopped on every plan, or did
    not carry its speed over, would miss most of every plan."""
    errors, speed = drive_straight_plans(platform, 60)
    if platform.kind == "unicycle":
        world = one_robot(platform)
        max_accel = platform.max_torque / world.drives[0].robots[0].drive_torque
        gain = RATE_GAIN
    else:
        max_accel, gain = 9.81 * math.tan(platform.max_tilt), VELOCITY_GAIN
    shortfall = speed ** 2 / (2.0 * max_accel) + max_accel / (2.0 * gain ** 2)
    assert shortfall * 0.98 < errors.sum() < 1.2 * shortfall
    assert errors[-20:].max() < 1e-3


def test_the_quadrotor_mixer_makes_the_thrust_and_torques_asked_for():
    """The four rotor thrusts the drive computes for a collective thrust and body torques,
    applied through MuJoCo's actuators, give that wrench on the free body (read back from
    qfrc_actuator, level and heading +x: body axes are the world's)."""
    world = one_robot(Quadrotor())
    craft = world.drives[0].craft[0]
    wrench = np.array([15.0, 0.3, -0.2, 0.05])
    world.data.ctrl[craft.actuators] = np.array(craft.unmix) @ wrench
    mujoco.mj_forward(world.model, world.data)
    dof = craft.dof
    force = world.data.qfrc_actuator[dof: dof + 6]
    assert force[:3] == pytest.approx([0.0, 0.0, wrench[0]], abs=1e-9)
    assert force[3:] == pytest.approx(wrench[1:], abs=1e-9)


def test_a_platform_starts_at_rest_in_its_pose():
    world = World(2, 1, TIMESTEP, platforms=(Unicycle(heading=1.0), Quadrotor(heading=-0.5)))
    world.reset(np.array([[1.0, 2.0], [5.0, 5.0]]), FAR_TARGETS)
    for _ in range(20):
        world.drive(np.array([[1.0, 2.0], [5.0, 5.0]]), FAR_TARGETS, SUBSTEPS)
    assert np.allclose(world.robot_positions(), [[1.0, 2.0], [5.0, 5.0]], atol=0.01)
    root = [world.model.jnt_qposadr[world.model.joint(f"robot{i}/root").id] for i in (0, 1)]
    assert yaw(world.data.qpos[root[0] + 3: root[0] + 7]) == pytest.approx(1.0, abs=0.02)
    assert yaw(world.data.qpos[root[1] + 3: root[1] + 7]) == pytest.approx(-0.5, abs=0.02)


def test_contacts_with_obstacles_and_between_robots_are_counted():
    """Two unicycles driven into each other touch; one driven into a wall touches it; a
    quadrotor flying over a wall lower than it touches nothing; the obstacles are a static
    body of their own."""
    wall = Footprints.of(rects=[((3.0, 6.0), (0.1, 2.0), 0.0, 1.0)])
    world = World(4, 1, TIMESTEP, wall, platforms=(Unicycle(), Unicycle(heading=math.pi),
                                                   Unicycle(), Quadrotor()))
    assert world.model.body(OBSTACLE_BODY).id == world.model.geom_bodyid[
        world.model.geom("obstacle0").id]
    world.reset(np.array([[0.0, 0.0], [1.2, 0.0], [1.5, 6.0], [1.5, 8.0]]), FAR_TARGETS)
    obstacle, robots = np.zeros(5, dtype=bool), np.zeros(4, dtype=bool)
    for _ in range(40):
        here = world.robot_positions()
        goals = here + np.clip(np.array([[1.2, 0.0], [0.0, 0.0], [5.0, 6.0], [5.0, 8.0]])
                               - here, -0.12, 0.12)
        motion = world.drive(goals, FAR_TARGETS, SUBSTEPS)
        obstacle |= motion.contacts
        robots |= motion.robot_contacts
    assert robots.tolist() == [True, True, False, False]
    assert obstacle.tolist() == [False, False, True, False, False]
    assert world.robot_positions()[3, 0] > 4.0  # the quadrotor flew over the wall
    assert world.robot_positions()[2, 0] < 3.0  # the ground robot is stopped by it


def test_points_pass_through_each_other_and_count_as_touching_where_their_hulls_overlap():
    world = World(2, 1, 0.002)
    world.reset(np.array([[0.0, 0.0], [1.0, 0.0]]), FAR_TARGETS)
    motion = world.drive(np.array([[0.3, 0.0], [0.7, 0.0]]), FAR_TARGETS, 50)
    assert motion.robot_contacts.tolist() == [False, False]  # 0.4 apart: hulls of 0.18
    motion = world.drive(np.array([[0.5, 0.0], [0.5, 0.0]]), FAR_TARGETS, 50)
    assert motion.robot_contacts.tolist() == [True, True]
    assert np.allclose(world.robot_positions(), [[0.5, 0.0], [0.5, 0.0]], atol=1e-6)


def test_a_world_of_points_is_composed_as_before():
    """The paper's team composes to the same model whether its platforms are given or not."""
    assert compose(3, 2, 0.002).to_xml() == compose(3, 2, 0.002, platforms=(Point(),) * 3).to_xml()


# --- scenarios -----------------------------------------------------------------------

def mixed():
    return scenarios.load("mixed-team")


def test_a_scenario_gives_each_robot_its_platform_reach_and_height():
    scenario = mixed()
    kinds = [p.kind for p in scenario.platforms]
    assert kinds == ["unicycle", "unicycle", "unicycle", "quadrotor"]
    team = scenario.team_model()
    # d_m,i = min(d_m, v_max,i·T): 1.2 m/s·0.1 s for the ground robots, d_m for the drone
    assert team.params.d_m == pytest.approx((0.12, 0.12, 0.12, 0.33))
    assert team.robot_height.tolist() == [0.0, 0.0, 0.0, 2.5]
    # the low wall counts for the ground robots only: no clearance row, no shadow for the drone
    assert team.obstacle_counts[:, 0].tolist() == [True, True, True, False]
    assert team.obstacle_counts[3].tolist() == [False, True, False, True]


def test_a_quadrotor_sees_over_the_low_wall_where_a_ground_robot_at_its_spot_does_not():
    """mixed-team's 1.5 m wall between a robot north of it and both targets south of it: from
    the quadrotor's sensor (2.5 m above the markers) the segments clear the wall's top; from
    a unicycle's at the same planar spot they hit it."""
    sc = mixed()
    world = World(4, 2, sc.timestep, sc.obstacles, sc.platforms)
    world.reset(np.array([[-1.0, 6.5], [4.0, -7.0], [11.0, 1.0], [-1.0, 6.5]]),
                np.array([[-1.0, 2.0], [4.0, 0.5]]))
    sensors, markers = world.sight_points()
    assert sensors[3, 2] - markers[0, 2] == pytest.approx(2.5)
    visible = world.line_of_sight()
    assert visible[3].tolist() == [True, True]
    assert visible[0].tolist() == [False, False]


def test_the_paper_scenarios_are_teams_of_points_with_one_move_limit():
    for name in ("paper-exp1", "paper-exp2", "cluttered-exp1"):
        scenario = scenarios.load(name)
        assert set(scenario.platforms) == {Point()}
        team = scenario.team_model()
        assert team.params.d_m == 0.33 and team.robot_height is None
        assert all("platform" not in robot for robot in scenario.as_record()["robots"])


def test_paper_exp2_unicycles_is_paper_exp2_with_unicycles_at_10_ms_physics():
    """The bundled exp2-with-unicycles variant differs from the paper's exp2 in the robots'
    platforms and the physics step only, and as points it plans with the unicycles' reach."""
    paper, variant = (scenarios.load(name).as_record()
                      for name in ("paper-exp2", "paper-exp2-unicycles"))
    for record in (paper, variant):
        for key in ("name", "description", "timestep"):
            record.pop(key)
    platforms = [robot.pop("platform") for robot in variant["robots"]]
    assert variant == paper
    assert all(p["kind"] == "unicycle" for p in platforms)
    team = scenarios.load("paper-exp2-unicycles").with_options(platform="point").team_model()
    assert team.params.d_m == pytest.approx((0.12,) * 4)


def test_platform_point_keeps_each_robots_reach_and_height():
    scenario = mixed().with_options(platform="point")
    assert all(isinstance(p, Point) for p in scenario.platforms)
    team = scenario.team_model()
    assert team.params.d_m == pytest.approx((0.12, 0.12, 0.12, 0.33))
    assert team.robot_height.tolist() == [0.0, 0.0, 0.0, 2.5]
    assert as_point(Unicycle()) == Point(max_speed=1.2)
    with pytest.raises(InputError, match="platform: must be 'point'"):
        mixed().with_options(platform="unicycle")


def test_the_platforms_as_records_load_back():
    """A log's configuration records each platform as a scenario file would give it."""
    scenario = mixed()
    recorded = [read_platform(copy.deepcopy(robot["platform"]), f"robots[{i}].platform")
                for i, robot in enumerate(scenario.as_record()["robots"])]
    assert tuple(recorded) == scenario.platforms
    assert read_platform("unicycle", "p") == Unicycle()
    assert read_platform(None, "p") == Point()


def base_entry():
    data = yaml.safe_load(open(scenarios.resolve("paper-exp1")))
    return data


BAD_PLATFORMS = [
    ({"kind": "tank"}, "robots[0].platform.kind"),
    ({"kind": "unicycle", "wings": 2}, "robots[0].platform.wings"),
    ({"kind": "unicycle", "max_speed": 0}, "robots[0].platform.max_speed"),
    ({"kind": "unicycle", "max_speed": True}, "robots[0].platform.max_speed"),
    ({"kind": "unicycle", "mass": 0.1}, "robots[0].platform.mass"),
    ({"kind": "unicycle", "max_turn_rate": 20.0}, "robots[0].platform.max_turn_rate"),
    ({"kind": "unicycle", "control_rate": 333.0}, "robots[0].platform.control_rate"),
    ({"kind": "quadrotor", "max_thrust": 2.0}, "robots[0].platform.max_thrust"),
    ({"kind": "quadrotor", "altitude": 0.1}, "robots[0].platform.altitude"),
    ({"kind": "quadrotor", "max_tilt": 1.5}, "robots[0].platform.max_tilt"),
    ({"kind": "point", "altitude": -1.0}, "robots[0].platform.altitude"),
    ("helicopter", "robots[0].platform.kind"),
    (3, "robots[0].platform"),
]


@pytest.mark.parametrize(("entry", "field"), BAD_PLATFORMS, ids=[b[1] + str(i) for i, b in
                                                                  enumerate(BAD_PLATFORMS)])
def test_bad_platforms_are_refused_naming_the_field(entry, field):
    data = base_entry()
    data["robots"][0]["platform"] = entry
    with pytest.raises(InputError) as caught:
        scenarios.from_dict(data)
    assert caught.value.field == field, str(caught.value)


PARAMETERS = sorted({name for kind in PLATFORMS.values() for name in kind.NUMBERS} | {"kind"})


@settings(deadline=None, max_examples=80)
@given(st.dictionaries(st.sampled_from(PARAMETERS),
                       st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                                 st.integers(-5, 500), st.booleans(), st.text(max_size=3),
                                 st.sampled_from(list(PLATFORMS)), st.none()),
                       max_size=5))
def test_any_platform_entry_is_a_valid_platform_or_one_line_naming_it(entry):
    data = base_entry()
    data["timestep"] = 0.01
    data["robots"][0]["platform"] = entry
    try:
        scenario = scenarios.from_dict(data)
    except InputError as error:
        assert error.field.startswith("robots[0].platform"), str(error)
        assert "\n" not in str(error)
        return
    platform = scenario.platforms[0]
    assert platform.kind == entry.get("kind")
    for name, value in entry.items():
        if name != "kind" and value is not None:
            assert getattr(platform, name) == float(value)


# --- the closed loop ----------------------------------------------------------------

@pytest.fixture(scope="module")
def mixed_log():
    scenario = mixed().with_options(steps=30)
    return run_episode(scenario, controllers.create("scp", 4, 2))


def test_plans_are_made_from_where_the_robots_arrived(mixed_log):
    """Each step's x0 is where the robots really are after the last (not the last plan):
    the program of step t + 1 starts from the logged arrival, and arrivals miss plans."""
    log = mixed_log
    for t in range(log.steps - 1):
        assert np.array_equal(log.step_problem(t + 1).robots, log.robots[t + 1])
    error = log.arrival_error()
    assert np.array_equal(error, np.linalg.norm(log.robots[1:] - log.planned, axis=2))
    assert error.max() > 0.01  # platforms do not land on their plans as points do
    summary = log.summary()
    assert summary["arrival_error_max"] == pytest.approx(error.max())
    assert summary["arrival_error_p95"] == pytest.approx(np.percentile(error, 95))
    assert summary["robot_contacts"] == 0 and summary["obstacle_contacts"] == 0


def test_the_physics_state_holds_each_platforms_heading_and_attitude(mixed_log):
    log = mixed_log
    world = World.from_mjcf(log.header.mjcf, 4, 2)
    world.set_state(log.states[-1])
    assert np.allclose(world.robot_positions(), log.robots[-1])
    root = world.model.jnt_qposadr[world.model.joint("robot3/root").id]
    quat = world.data.qpos[root + 3: root + 7]
    assert np.linalg.norm(quat) == pytest.approx(1.0)
    assert world.data.qpos[root + 2] > 2.0  # the drone flies


def test_a_platform_run_is_the_same_run_for_the_same_seed(mixed_log):
    again = run_episode(mixed().with_options(steps=30), controllers.create("scp", 4, 2))
    for name in ("robots", "planned", "states", "motion", "estimate", "contacts",
                 "robot_contacts"):
        assert np.array_equal(getattr(again, name), getattr(mixed_log, name)), name


@pytest.mark.parametrize(("timestep", "every"), [(0.002, 10), (0.005, 4), (0.01, 2), (0.02, 1)])
def test_a_point_lands_on_its_plan_whatever_the_physics_step(timestep, every):
    """Commanded every 20 ms (every physics step from 12 ms up), a point ends each control
    period within 1e-5 m of its plan, at rest."""
    world = World(3, 1, timestep)
    assert world.command_every == every
    world.reset(np.zeros((3, 2)), np.zeros((1, 2)))
    rng = np.random.default_rng(0)
    for _ in range(10):
        goals = world.robot_positions() + rng.uniform(-0.33, 0.33, (3, 2))
        world.drive(goals, world.target_positions(), round(0.1 / timestep))
        assert np.abs(world.robot_positions() - goals).max() < 1e-5
        assert not world.data.qvel.any()
