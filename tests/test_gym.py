"""The Gymnasium environment: Gymnasium's own conformance check, determinism, and the
documented action, reward and termination against the closed loop written out."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import mjtrack.gym  # noqa: E402,F401 - registers the environment
from mjtrack import controllers  # noqa: E402
from mjtrack import scenario as scenarios  # noqa: E402
from mjtrack.sim.episode import run_episode  # noqa: E402


def short(steps=8, **options):
    return scenarios.load("paper-exp1").with_options(steps=steps, **options)


def test_passes_gymnasium_check_env():
    env = gymnasium.make("mjtrack/Tracking-v0", scenario=short()).unwrapped
    check_env(env, skip_render_check=True)


def test_same_seed_same_episode():
    def rollout(seed):
        env = gymnasium.make("mjtrack/Tracking-v0", scenario=short())
        observation, _ = env.reset(seed=seed)
        actions = np.random.default_rng(0).uniform(-1, 1, (8, 2, 2))
        out = [observation["robots"]]
        for action in actions:
            observation, reward, *_ = env.step(action)
            out += [observation["robots"], observation["estimate"], np.array([reward])]
        return np.concatenate([a.ravel() for a in out])

    assert np.array_equal(rollout(4), rollout(4))
    assert not np.array_equal(rollout(4), rollout(5))


def test_holding_position_is_the_hold_controller_and_reward_is_as_documented():
    sc = short(steps=6, failure_scale=300.0)
    env = mjtrack.gym.TrackingEnv(sc, failure_penalty=7.0)
    observation, _ = env.reset(seed=sc.seed)
    log = run_episode(sc, controllers.create("hold", 2, 2))
    lost_before = 0
    for t in range(sc.steps):
        problem = env.problem
        assert np.array_equal(observation["robots"], log.robots[t])
        assert np.array_equal(observation["covariance"], log.covariance[t])
        observation, reward, terminated, truncated, _ = env.step(np.zeros((2, 2)))
        lost = int(np.sum(log.failures[:, 0] == t))
        expected = -problem.evaluate(problem.robots).trace_P.sum() - 7.0 * lost
        assert reward == pytest.approx(expected, rel=1e-12)
        lost_before += lost
        assert terminated == (not log.gamma[t + 1].any())
        if terminated:
            break
        assert truncated == (t == sc.steps - 1)
    assert lost_before > 0


def test_actions_stay_within_the_move_limit():
    env = mjtrack.gym.TrackingEnv(short(steps=3))
    observation, _ = env.reset(seed=1)
    before = observation["robots"]
    observation, *_ = env.step(np.array([[1.0, 1.0], [-1.0, 0.0]]))
    moved = np.linalg.norm(observation["robots"] - before, axis=1)
    assert np.all(moved <= 0.33 + 5e-3) and moved[0] == pytest.approx(0.33, abs=5e-3)


def test_the_documented_policy_example_runs(capsys):
    from docpages import blocks, page

    code = blocks(page("gym"), "python")[0].code
    exec(compile(code.replace('scenario="paper-exp1"', "scenario=short(steps=5)"),
                 "docs/gym.md", "exec"), {"short": short})
    assert capsys.readouterr().out.startswith("return -")


def test_a_diverging_filter_raises_rather_than_returning_a_stale_observation():
    from dataclasses import replace

    from mjtrack.errors import DivergenceError

    sc = short(steps=150)
    exploding = replace(sc, targets=tuple(replace(t, transition=1e3 * np.eye(2))
                                          for t in sc.targets))
    env = mjtrack.gym.TrackingEnv(exploding)
    env.reset(seed=0)
    with pytest.raises(DivergenceError):
        for _ in range(150):
            env.step(np.zeros((2, 2)))
    assert env.problem is None


@pytest.mark.parametrize("action, needle", [
    (np.full((2, 2), np.nan), "NaN"),
    (np.zeros(3), "shape"),
    (np.zeros((2, 3)), "shape"),
    ("left", "numbers"),
    (None, "numbers"),
    ([[10**400, 0], [0, 0]], "real numbers"),
    (np.full((2, 2), 0.1 + 0.5j), "real numbers"),
])
def test_an_action_outside_the_space_is_refused_naming_it(action, needle):
    """A NaN action used to reach MuJoCo as a NaN command: MuJoCo reset the whole world
    (targets included) and the step answered a NaN reward, silently."""
    from mjtrack.errors import InputError

    env = gymnasium.make("mjtrack/Tracking-v0", scenario=short()).unwrapped
    env.reset(seed=2)
    before = env.loop.world.target_positions().copy()
    with pytest.raises(InputError, match=needle) as refused:
        env.step(action)
    assert refused.value.field == "action"
    assert np.array_equal(env.loop.world.target_positions(), before)
    _, reward, *_ = env.step(np.zeros((2, 2)))
    assert np.isfinite(reward)


@pytest.mark.parametrize("penalty", [float("nan"), float("inf"), -1.0, "x"])
def test_a_failure_penalty_that_is_not_a_number_ge_0_is_refused(penalty):
    from mjtrack.errors import InputError

    with pytest.raises(InputError, match="failure_penalty"):
        gymnasium.make("mjtrack/Tracking-v0", scenario=short(), failure_penalty=penalty)


@pytest.mark.parametrize("platform", [None, "point"])
def test_every_platform_runs_in_the_env_the_action_still_the_next_positions(platform):
    """mixed-team (three unicycles and a quadrotor; or every robot a point, --platform
    point): Gymnasium's check passes, an action is scaled by each robot's own reach, and the
    next observation is where the robots arrived (a platform misses its plan, a point
    lands on it), the same as the closed loop's state."""
    sc = scenarios.load("mixed-team").with_options(steps=6, platform=platform)
    env = mjtrack.gym.TrackingEnv(sc)
    check_env(env, skip_render_check=True)
    observation, _ = env.reset(seed=3)
    reach = env.problem.move_limit
    assert reach.tolist() == pytest.approx([0.12, 0.12, 0.12, 0.33])
    action = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.6, 0.8]])
    plan = observation["robots"] + reach[:, None] * action
    observation, reward, *_ = env.step(action)
    assert np.isfinite(reward)
    assert np.array_equal(observation["robots"], env.loop.world.robot_positions())
    missed = np.linalg.norm(observation["robots"] - plan, axis=1)
    if platform == "point":
        assert missed.max() < 5e-3
    else:
        assert missed.max() > 0.02
