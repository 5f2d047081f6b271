"""The simulation: models, the closed loop of MODEL.md §10, logs, determinism, faults."""

import json

import mujoco
import numpy as np
import pytest
from mjtrack.controllers import Controller, Solution

from mjtrack import controllers
from mjtrack import scenario as scenarios
from mjtrack.cli import main
from mjtrack.sim.episode import run_episode
from mjtrack.sim.log import EpisodeLog
from mjtrack.sim.world import World, compose, model_path

ARRIVAL_TOLERANCE = 5e-3  # metres, after one control period (1.5% of d_m)


@pytest.mark.parametrize("name", ["scene.xml", "robot/robot.xml", "target/target.xml"])
def test_every_model_compiles_and_steps_without_warnings(name):
    model = mujoco.MjModel.from_xml_path(model_path(name))
    data = mujoco.MjData(model)
    data.ctrl[:] = 0.5 if model.nu else 0.0
    for _ in range(200):
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert np.all(np.isfinite(data.qpos))


def test_world_reaches_planned_points():
    world = World(3, 2, 0.002)
    world.reset(np.array([[0, 0], [3, 0], [6, 0.0]]), np.array([[0, 5], [4, 5.0]]))
    rng = np.random.default_rng(0)
    for _ in range(30):
        angle = rng.uniform(0, 2 * np.pi, 3)
        goal = world.robot_positions() + 0.33 * np.stack([np.cos(angle), np.sin(angle)], 1)
        targets = world.target_positions() + rng.normal(scale=0.05, size=(2, 2))
        world.drive(goal, targets, 50)
        assert np.abs(world.robot_positions() - goal).max() < ARRIVAL_TOLERANCE
        assert np.abs(world.target_positions() - targets).max() < ARRIVAL_TOLERANCE
    assert all(w.number == 0 for w in world.data.warning)


def test_worlds_of_one_size_share_no_model():
    """The compiled model is built once per size, but every world runs its own copy."""
    a, b = World(2, 1, 0.002), World(2, 1, 0.002)
    assert a.model is not b.model and a.mjcf == compose(2, 1, 0.002).to_xml()
    a.model.opt.timestep = 0.01
    a.model.actuator_gainprm[0, 0] = 1.0
    fresh = World(2, 1, 0.002)
    for world in (b, fresh):
        assert world.model.opt.timestep == 0.002
        assert world.model.actuator_gainprm[0, 0] == b.model.actuator_gainprm[1, 0] != 1.0


def short(name="paper-exp1", **options):
    return scenarios.load(name).with_options(**{"steps": 12, **options})


def test_same_seed_same_log_different_seed_different():
    a = run_episode(short(), controllers.create("scp", 2, 2))
    b = run_episode(short(), controllers.create("scp", 2, 2))
    c = run_episode(short(seed=1), controllers.create("scp", 2, 2))
    for name in ("robots", "targets", "estimate", "covariance", "gamma", "delta", "states"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(a.estimate, c.estimate)


class Scripted(Controller):
    """Moves robot 0 straight at target 0's estimate, robot 1 stays; records what it saw."""

    name = "scripted"

    def __init__(self, n, m):
        super().__init__(n, m)
        self.seen = []

    def solve(self, problem):
        self.seen.append(problem)
        x = problem.robots.copy()
        gap = problem.target_mean[0] - x[0]
        x[0] += gap / max(np.linalg.norm(gap), 1e-9) * min(problem.params.d_m,
                                                           np.linalg.norm(gap))
        return Solution(x=x)


def test_loop_order_and_forced_failure():
    sc = short(steps=20, failure_scale=1e6)
    controller = Scripted(2, 2)
    log = run_episode(sc, controller)
    # step 1 of §10: the controller plans from the positions MuJoCo reports, with P⁻ for t+1
    for t, problem in enumerate(controller.seen):
        assert np.array_equal(problem.robots, log.robots[t])
        assert np.allclose(problem.target_cov, log.covariance[t] + 2.0 * np.eye(2))
        assert np.array_equal(problem.gamma, log.gamma[t])
    # step 3: robots reach the plan; step 4: failures at (x_{t+1}, e_{t+1}) shrink Γ
    assert np.abs(log.robots[1:] - log.planned).max() < ARRIVAL_TOLERANCE
    assert len(log.failures) > 0
    step, robot, sensor, _ = log.failures[0]
    assert log.gamma[step, robot, sensor] == 1 and log.gamma[step + 1, robot, sensor] == 0
    assert log.gamma[-1].sum() < log.gamma[0].sum()
    # step 5: Δ recomputed; all sensors lost: the run goes on prediction-only, unobservable
    assert log.delta[-1] <= 0
    assert log.steps == 20 and np.all(np.isfinite(log.covariance))


class Faulty(Controller):
    name = "faulty"

    def solve(self, problem):
        step = len(getattr(self, "calls", []))
        self.calls = [*getattr(self, "calls", []), step]
        if step == 1:
            raise RuntimeError("boom")
        if step == 2:
            return Solution(x=problem.robots + 5.0)
        return Solution(x=problem.robots)


def test_faulty_controller_does_not_stop_the_run():
    log = run_episode(short(steps=5), Faulty(2, 2))
    assert log.steps == 5
    assert list(log.status[:3]) == ["optimal", "controller_error", "controller_error"]
    assert "boom" in log.error[1] and "move limit" in log.error[2]
    assert np.allclose(log.planned[1], log.robots[1]) and np.allclose(log.planned[2],
                                                                      log.robots[2])


def test_log_round_trip_and_dumped_step_solves_the_same(tmp_path):
    log = run_episode(short(), controllers.create("scp", 2, 2))
    log.save(tmp_path)
    again = EpisodeLog.load(tmp_path)
    for name in ("robots", "planned", "states", "failures", "status", "delta"):
        assert np.array_equal(getattr(log, name), getattr(again, name))
    assert again.header.team_document == log.header.team_document
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["steps"] == 12
    t = 7
    problem = again.step_problem(t)
    assert problem.evaluate(log.planned[t]).objective == pytest.approx(log.objective[t],
                                                                       rel=1e-12)
    fresh = controllers.create("hold", 2, 2).plan(problem)
    assert np.array_equal(fresh.x, log.robots[t])
    world = World(2, 2, log.timestep)
    world.set_state(again.states[t])
    assert np.allclose(world.robot_positions(), log.robots[t])
    assert np.array_equal(again.motion, log.motion)


def test_motion_runs_through_every_logged_state():
    log = run_episode(short(), controllers.create("scp", 2, 2))
    world = World(2, 2, log.timestep)
    per_step = -(-round(log.control_period / log.timestep) // world.command_every)
    assert log.motion.shape == (1 + log.steps * per_step, world.model.nq)
    assert np.all(np.diff(log.motion_time) > 0)
    for t in range(log.steps + 1):
        row = t * per_step
        assert log.motion_time[row] == pytest.approx(t * log.control_period)
        robots, targets = world.qpos_positions(log.motion[row])
        assert np.array_equal(robots, log.robots[t]) and np.array_equal(targets, log.targets[t])


@pytest.mark.parametrize("scenario", scenarios.bundled_names())
@pytest.mark.parametrize("controller", controllers.names())
def test_short_run_of_every_bundled_scenario_with_every_controller(scenario, controller):
    try:
        cls = controllers.get(controller)
        sc = short(scenario, steps=4)
        instance = cls(sc.n_robots, sc.n_targets)
    except ImportError:
        pytest.skip(f"{controller} not installed")
    log = run_episode(sc, instance, controller)
    assert log.steps == 4 and "controller_error" not in log.status
    assert np.all(np.linalg.norm(log.planned - log.robots[:-1], axis=2) <= 0.33 + 1e-9)


def test_run_cli_writes_log_and_plots(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "paper-exp1", "--steps", "5", "--out", str(out), "--quiet",
                 "--dump-step", "2", "--no-risk"]) == 0
    for name in ("episode.npz", "summary.json", "trails.png", "trace_P.png", "delta.png",
                 "solve_time.png", "step-0002.json"):
        assert (out / name).stat().st_size > 0, name
    assert not json.loads((out / "summary.json").read_text())["risk_aware"]
    assert str(out) in capsys.readouterr().out


def test_run_cli_refuses_an_unknown_controller_before_running(tmp_path, capsys):
    assert main(["run", "paper-exp1", "--controller", "nope", "--out", str(tmp_path)]) == 2
    assert "valid names" in capsys.readouterr().err and not any(tmp_path.iterdir())


def test_ctrl_c_stops_cleanly_and_keeps_the_steps_done():
    def interrupt(step):
        if step == 3:
            raise KeyboardInterrupt

    log = run_episode(short(steps=10), controllers.create("scp", 2, 2), progress=interrupt)
    assert log.interrupted and log.steps == 3
    assert len(log.robots) == 4 and len(log.delta) == 4 and len(log.states) == 4


def test_paired_arms_see_the_same_targets_and_the_same_noise(monkeypatch):
    """MODEL.md §9: two arms on one seed (risk-aware and no-risk, whose Γ soon differ) have
    bit-identical true target trajectories and identical measurement-noise draws, and no
    stream's draw count depends on what the robots do."""
    import mjtrack.sim.task as task

    drawn = []

    def recording(gamma, sensors, robots, targets, noise, height=None):
        drawn[-1].append(noise.copy())
        return task_measurements(gamma, sensors, robots, targets, noise, height)

    task_measurements = task.measurements
    monkeypatch.setattr(task, "measurements", recording)
    logs = []
    for options in ({}, {"risk_aware": False}):
        drawn.append([])
        sc = short(steps=60, seed=3, **options)
        logs.append(run_episode(sc, controllers.create("scp", 2, 2)))
    aware, plain = logs
    assert not np.array_equal(aware.robots, plain.robots)
    assert not np.array_equal(aware.gamma[-1], plain.gamma[-1])
    assert np.array_equal(aware.targets, plain.targets)
    assert len(drawn[0]) == len(drawn[1]) == 60
    for a, b in zip(*drawn, strict=True):
        assert np.array_equal(a, b)


def test_the_streams_are_independent_children_of_the_seed():
    from mjtrack.sim.streams import RandomStreams

    a, b = RandomStreams.from_seed(7), RandomStreams.from_seed(7)
    assert a.failures.random() == b.failures.random()
    children = np.random.SeedSequence(7).spawn(4)
    for generator, child in zip((a.initial_estimates, a.target_motion, a.measurement_noise,
                                 a.failures), children, strict=True):
        expected = np.random.default_rng(child).random(3)
        if generator is a.failures:
            expected = np.random.default_rng(child).random(4)[1:]
        assert np.array_equal(generator.random(3), expected)


def test_a_run_that_diverges_stops_at_the_first_non_finite_state_and_keeps_the_steps_before():
    from dataclasses import replace

    from mjtrack.errors import DivergenceError

    sc = short(steps=150)
    # A_j = 1000·I (beyond the scenario's growth limit, so built by hand): P_j grows by 10⁶
    # a step until it overflows
    exploding = replace(sc, targets=tuple(replace(t, transition=1e3 * np.eye(2))
                                          for t in sc.targets))
    with pytest.raises(DivergenceError) as caught:
        run_episode(exploding, controllers.create("hold", 2, 2))
    error = caught.value
    assert 0 < error.step < 150 and "not finite" in str(error)
    assert error.log is not None and error.log.steps == error.step
    assert np.all(np.isfinite(error.log.covariance)) and np.all(np.isfinite(error.log.estimate))


@pytest.mark.parametrize("change, needle", [
    (lambda x: np.full_like(x, np.nan), "NaN"),
    (lambda x: x + 1e300, "move limit"),
    (lambda x: x + [1.0, 0.0], "move limit"),
    (lambda x: x[:1], "shape"),
])
def test_the_environment_refuses_an_x_a_step_cannot_take(change, needle):
    """A script's NaN or far-off x used to reach MuJoCo as a NaN or huge command: MuJoCo
    reset its whole state (targets back at their start) and the episode went on from there."""
    from mjtrack.errors import InputError
    from mjtrack.sim.environment import Environment

    env = Environment(short(steps=4))
    problem = env.reset()
    targets = env.world.target_positions().copy()
    with pytest.raises(InputError, match=needle) as refused:
        env.step(change(problem.robots.copy()))
    assert refused.value.field == "x"
    assert np.array_equal(env.world.target_positions(), targets) and env.task.t == 0
    assert env.step(problem.robots).next is not None
