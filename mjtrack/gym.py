"""A Gymnasium environment over mjtrack's closed loop (the ``gym`` extra), so that
a learned or scripted policy is one more way to drive the team.

Registered on import as ``mjtrack/Tracking-v0``::

    import gymnasium
    import mjtrack.gym  # noqa: F401 - registers the environment
    env = gymnasium.make("mjtrack/Tracking-v0", scenario="paper-exp2")

- Observation (a ``Dict``): ``estimate`` ê_j (M×2) and ``covariance`` P_j (M×2×2) of the
  filter after this step's measurements, ``gamma`` the working sensors Γ (N×U, 0/1),
  ``delta`` the sensing margin Δ (1), ``robots`` the robots' positions x (N×2).
- Action: each robot's displacement as a fraction of the move limit, in [−1, 1]^(N×2); a
  displacement longer than 1 is shortened onto the unit disc, so x_i = x_i0 + d_m,i·a_i always
  keeps ‖x_i − x_i0‖ ≤ d_m,i, robot i's own reach (MODEL.md §8, §14). An action of another
  shape, or holding NaN, is refused (:class:`mjtrack.errors.InputError` naming ``action``).
  The action stays the next positions whatever the platform: a unicycle or quadrotor then
  steers there with its own controller during the step, and the next observation holds
  where it arrived.
- Reward: −Σ_j Tr P_j(x), the tracking error the team gets by measuring from the x it moved
  to (MODEL.md §4, f_j), minus ``failure_penalty`` for every sensor lost in the step.
- Termination: every sensor of the team is lost (nothing left to track with). Truncation: the
  scenario's ``steps`` are done; the last observation pairs the robots, Γ and Δ after the
  final step with the filter's last estimate (no measurement follows the final step). A
  filter that diverges raises :class:`mjtrack.errors.DivergenceError`.
- ``render_mode`` ``"rgb_array"``: :meth:`TrackingEnv.render` returns the current frame,
  a height×width×3 uint8 array drawn top-down by the offscreen MuJoCo renderer the videos
  use (``mjtrack.render``), framed on the robots, targets and estimates; ``None`` (the
  default): no frames.
- ``info`` holds ``failures``, the (robot, sensor, target) lost in the last step. The
  per-step program of the paper's controller for the current observation is
  ``env.unwrapped.problem`` (a :class:`StepProblem`), so a policy can call any mjtrack
  controller, or ask the model for f_j, g and their gradients.
"""

try:
    import gymnasium
except ModuleNotFoundError as error:
    from mjtrack.extras import install_hint

    raise ModuleNotFoundError(install_hint("gym"), name=error.name) from None
import numpy as np
from gymnasium import spaces

from mjtrack import limits
from mjtrack import scenario as scenarios
from mjtrack import validation as v
from mjtrack.errors import InputError
from mjtrack.scenario import Scenario
from mjtrack.sim.environment import Environment

ENV_ID = "mjtrack/Tracking-v0"


class TrackingEnv(gymnasium.Env):
    """The closed loop of ``scenario`` (a bundled name, a file, or a :class:`Scenario`)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}
    frame_size = (640, 480)
    """(width, height) of a rendered frame."""

    def __init__(self, scenario: str | Scenario = "paper-exp1", failure_penalty: float = 10.0,
                 render_mode: str | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError("render_mode", f"must be None or one of "
                                            f"{self.metadata['render_modes']}, got "
                                            f"{render_mode!r:.80}")
        self.render_mode = render_mode
        self.failure_penalty = v.number(failure_penalty, "failure_penalty", nonnegative=True)
        limits.check_magnitudes(self.failure_penalty, "failure_penalty")
        self.scenario = scenario if isinstance(scenario, Scenario) else scenarios.load(scenario)
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.scenario.control_period}
        self.loop = Environment(self.scenario)
        n, m = self.scenario.n_robots, self.scenario.n_targets
        u = len(self.scenario.sensors)
        unbounded = {"low": -np.inf, "high": np.inf, "dtype": np.float64}
        self.observation_space = spaces.Dict({
            "estimate": spaces.Box(shape=(m, 2), **unbounded),
            "covariance": spaces.Box(shape=(m, 2, 2), **unbounded),
            "gamma": spaces.MultiBinary((n, u)),
            "delta": spaces.Box(shape=(1,), **unbounded),
            "robots": spaces.Box(shape=(n, 2), **unbounded),
        })
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n, 2), dtype=np.float64)
        self._observation = None
        self._renderer = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Gymnasium's reset: a new episode (its seed drawn from the env's generator when None)
        and its first observation, with info ``{"failures": ()}``."""
        super().reset(seed=seed)
        episode_seed = int(self.np_random.integers(2**31)) if seed is None else seed
        problem = self.loop.reset(episode_seed)
        self._observation = self.loop.observation
        return self._observe(problem.robots, problem.gamma, problem.sensing_margin), {
            "failures": ()}

    @property
    def problem(self):
        """The program of MODEL.md §8 for the current observation (None after the end)."""
        return None if self._observation is None else self._observation.problem

    def step(self, action):
        """Gymnasium's step: move each robot by its action row (clipped to the unit disc, scaled
        by its reach d_m,i) and return observation, reward, terminated, truncated and info."""
        if self._observation is None:
            raise RuntimeError("call reset() before step(), and again after the episode ends")
        problem = self._observation.problem
        displacement = np.clip(_action(action, problem.robots.shape), -1.0, 1.0)
        length = np.linalg.norm(displacement, axis=1, keepdims=True)
        displacement = displacement / np.maximum(length, 1.0)
        x = problem.robots + problem.move_limit[:, None] * displacement
        tracking = float(problem.evaluate(x).trace_P.sum())
        transition = self.loop.step(x)
        if transition.divergence is not None:
            self._observation = None
            raise transition.divergence
        after = transition.after
        reward = -tracking - self.failure_penalty * len(transition.failures)
        if transition.next is not None:
            self._observation = transition.next
        terminated = not after.gamma.any()
        truncated = self.loop.done and not terminated
        observation = self._observe(after.robots, after.gamma, after.delta)
        info = {"failures": transition.failures}
        if terminated or truncated:
            self._observation = None
        return observation, reward, terminated, truncated, info

    def render(self):
        """The current frame (height×width×3 uint8) when ``render_mode`` is ``"rgb_array"``,
        else None; call reset() first."""
        if self.render_mode is None:
            return None
        if self.loop.initial is None:
            raise RuntimeError("call reset() before render()")
        from mjtrack.render import frame_region
        from mjtrack.render.bodies import Bodies
        from mjtrack.render.canvas import Canvas
        from mjtrack.render.overlay import FLOOR

        world = self.loop.world
        width, height = self.frame_size
        if self._renderer is None:
            self._renderer = Bodies(world.model, width, height, world.model.ngeom + 16)
        shown = [world.robot_positions(), world.target_positions()]
        if self._observation is not None:
            shown.append(self._observation.estimate)
        framing = frame_region(np.concatenate(shown), 1.0, width, height)
        canvas = Canvas.plain(width, height, FLOOR)
        self._renderer.draw(canvas, world.data, framing)
        return np.array(canvas.image)

    def close(self):
        """Release the renderer, if one was made."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()

    def _observe(self, robots, gamma, delta) -> dict:
        seen = self._observation
        return {"estimate": np.array(seen.estimate, dtype=np.float64),
                "covariance": np.array(seen.covariance, dtype=np.float64),
                "gamma": np.array(gamma, dtype=np.int8),
                "delta": np.array([delta], dtype=np.float64),
                "robots": np.array(robots, dtype=np.float64)}


def _action(action, shape) -> np.ndarray:
    """The action as an N×2 array of numbers (±∞ allowed: it is clipped); NaN has no place
    on the unit disc, and would reach MuJoCo as a NaN command, which resets its world."""
    array, reason = v.real_array(action)
    if array is None:
        raise InputError("action", f"must be an array of real numbers of shape {shape}; the "
                                   f"{type(action).__name__} given {reason}")
    if array.shape != shape:
        raise InputError("action", f"must have shape {shape} (robots × 2), got {array.shape}")
    if np.isnan(array).any():
        raise InputError("action", "holds NaN")
    return array


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="mjtrack.gym:TrackingEnv")
