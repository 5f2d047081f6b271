"""The physics of one scenario and nothing else: the arena of ``models/scene.xml`` with one
``models/robot`` attached per team member (prefix ``robot<i>/``) and one ``models/target`` per
target (prefix ``target<j>/``), composed at run time with ``mujoco.MjSpec``; positions in,
velocity commands out."""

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


class World:
    """Positions and velocity commands of the robots and targets, by index, over MuJoCo.

    A body's planar position is its two slide joints' qpos; a command is the target velocity
    of its two velocity actuators."""

    COMMAND_EVERY = 10

    def __init__(self, n_robots: int, n_targets: int, timestep: float):
        spec = compose(n_robots, n_targets, timestep)
        self._init(spec.compile(), n_robots, n_targets)
        self.mjcf = spec.to_xml()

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
        self.state_spec = mujoco.mjtState.mjSTATE_INTEGRATION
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
        return self.data.qpos[self._robot_q].copy()

    def target_positions(self) -> np.ndarray:
        return self.data.qpos[self._target_q].copy()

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
        dt = self.model.opt.timestep
        done = 0
        times, qpos = [], []
        while done < substeps:
            chunk = min(self.COMMAND_EVERY, substeps - done)
            remaining = max(substeps - done, 3) * dt
            self.command((robot_goals - self.robot_positions()) / remaining,
                         (target_goals - self.target_positions()) / remaining)
            mujoco.mj_step(self.model, self.data, nstep=chunk)
            done += chunk
            times.append(self.data.time)
            qpos.append(self.data.qpos.copy())
        self.command(np.zeros((self.n_robots, 2)), np.zeros((self.n_targets, 2)))
        self.data.qvel[self._robot_v] = 0.0
        self.data.qvel[self._target_v] = 0.0
        return np.array(times), np.array(qpos)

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
