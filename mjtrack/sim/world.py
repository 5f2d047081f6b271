"""The physics of one scenario and nothing else: the arena of ``models/scene.xml`` with one
``models/robot`` attached per team member (prefix ``robot<i>/``) and one ``models/target`` per
target (prefix ``target<j>/``), composed at run time with ``mujoco.MjSpec``; positions in,
velocity commands out."""

import copy
from functools import lru_cache
from importlib import resources

import mujoco
import numpy as np


def model_path(name: str) -> str:
    return str(resources.files("mjtrack.mjcf") / name)


def compose(n_robots: int, n_targets: int, timestep: float) -> mujoco.MjSpec:
    """The scene's spec with the team and the targets attached (not yet compiled)."""
    spec = mujoco.MjSpec.from_file(model_path("scene.xml"))
    spec.option.timestep = timestep
    for kind, count in (("robot", n_robots), ("target", n_targets)):
        for index in range(count):
            child = mujoco.MjSpec.from_file(model_path(f"{kind}/{kind}.xml"))
            frame = spec.worldbody.add_frame()
            spec.attach(child, prefix=f"{kind}{index}/", frame=frame)
    return spec


@lru_cache(maxsize=16)
def _compiled(n_robots: int, n_targets: int, timestep: float) -> tuple[mujoco.MjModel, str]:
    """The compiled model of :func:`compose` and its MJCF, built once per process and size:
    composing and compiling take milliseconds, as long as a short episode's steps. Never
    handed out: each :class:`World` runs its own copy."""
    spec = compose(n_robots, n_targets, timestep)
    return spec.compile(), spec.to_xml()


STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
"""What a logged physics state holds (MuJoCo's integration state)."""


class World:
    """Positions and velocity commands of the robots and targets, by index, over MuJoCo.

    A body's planar position is its two slide joints' qpos; a command is the target velocity
    of its two velocity actuators."""

    COMMAND_EVERY = 10

    def __init__(self, n_robots: int, n_targets: int, timestep: float):
        model, self.mjcf = _compiled(int(n_robots), int(n_targets), float(timestep))
        self._init(copy.copy(model), n_robots, n_targets)

    @classmethod
    def from_mjcf(cls, mjcf: str, n_robots: int, n_targets: int) -> "World":
        """The world of a compiled MJCF document (an episode log's), not today's model files."""
        world = cls.__new__(cls)
        world._init(mujoco.MjModel.from_xml_string(mjcf), n_robots, n_targets)
        world.mjcf = mjcf
        return world

    def _init(self, model: mujoco.MjModel, n_robots: int, n_targets: int) -> None:
        self.model = model
        self.data = mujoco.MjData(self.model)
        self.n_robots, self.n_targets = n_robots, n_targets
        self._robot_q = self._addresses("robot", n_robots, "qposadr")
        self._target_q = self._addresses("target", n_targets, "qposadr")
        self._robot_v = self._addresses("robot", n_robots, "dofadr")
        self._target_v = self._addresses("target", n_targets, "dofadr")
        self._robot_u = self._actuators("robot", n_robots)
        self._target_u = self._actuators("target", n_targets)
        # Every body's addresses in one table, robots first: drive() reads and writes all of
        # them with one indexing each.
        self._body_q = np.concatenate([self._robot_q, self._target_q])
        self._body_v = np.concatenate([self._robot_v, self._target_v])
        self._body_u = np.concatenate([self._robot_u, self._target_u])
        self.state_spec = STATE_SPEC
        self.state_size = mujoco.mj_stateSize(self.model, self.state_spec)

    def _addresses(self, kind, count, field):
        table = getattr(self.model, "jnt_" + field)
        out = []
        for index in range(count):
            for axis in ("x", "y"):
                out.append(table[self.model.joint(f"{kind}{index}/{axis}").id])
        return np.array(out).reshape(count, 2)

    def _actuators(self, kind, count):
        return np.array([[self.model.actuator(f"{kind}{index}/v{axis}").id for axis in "xy"]
                         for index in range(count)]).reshape(count, 2)

    def reset(self, robots: np.ndarray, targets: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._robot_q] = robots
        self.data.qpos[self._target_q] = targets
        mujoco.mj_forward(self.model, self.data)

    def robot_positions(self) -> np.ndarray:
        """The robots' planar positions (N×2), a copy (indexing by an array copies)."""
        return self.data.qpos[self._robot_q]

    def target_positions(self) -> np.ndarray:
        """The targets' planar positions (M×2), a copy."""
        return self.data.qpos[self._target_q]

    def command(self, robot_velocity: np.ndarray, target_velocity: np.ndarray) -> None:
        self.data.ctrl[self._robot_u] = robot_velocity
        self.data.ctrl[self._target_u] = target_velocity

    def drive(self, robot_goals: np.ndarray, target_goals: np.ndarray,
              substeps: int) -> tuple[np.ndarray, np.ndarray]:
        """Drive every body to its goal over one control period of ``substeps`` physics steps.

        The command is re-evaluated every ``COMMAND_EVERY`` physics steps as the velocity that
        closes the remaining gap in the remaining time, so bodies arrive rather than overshoot;
        the time left has a floor of 3 steps so the command stays bounded. Re-evaluating in
        chunks rather than every physics step keeps the Python loop out of the physics time.

        Returns the simulation time and the full ``qpos`` after each chunk: the motion within
        the period, which a video replays between the logged states.
        """
        model, data = self.model, self.data
        dt = model.opt.timestep
        goals = np.concatenate([robot_goals, target_goals])
        chunks = range(0, substeps, self.COMMAND_EVERY)
        times, qpos = np.empty(len(chunks)), np.empty((len(chunks), model.nq))
        for k, done in enumerate(chunks):
            remaining = max(substeps - done, 3) * dt
            data.ctrl[self._body_u] = (goals - data.qpos[self._body_q]) / remaining
            mujoco.mj_step(model, data, nstep=min(self.COMMAND_EVERY, substeps - done))
            times[k] = data.time
            qpos[k] = data.qpos
        data.ctrl[self._body_u] = 0.0
        data.qvel[self._body_v] = 0.0
        return times, qpos

    def qpos_positions(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The robots' and targets' planar positions in rows of ``qpos`` (…×nq)."""
        return qpos[..., self._robot_q], qpos[..., self._target_q]

    def get_state(self) -> np.ndarray:
        state = np.empty(self.state_size)
        mujoco.mj_getState(self.model, self.data, state, self.state_spec)
        return state

    def set_state(self, state: np.ndarray) -> None:
        mujoco.mj_setState(self.model, self.data, state, self.state_spec)
        mujoco.mj_forward(self.model, self.data)
