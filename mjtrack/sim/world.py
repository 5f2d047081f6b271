"""The physics of one scenario and nothing else: the arena of ``models/scene.xml`` with each
robot's platform body attached (prefix ``robot<i>/``; MODEL.md §14), one ``models/target``
per target (prefix ``target<j>/``) and the obstacles of MODEL.md §13 as static geoms
(``obstacle<o>``), composed at run time with ``mujoco.MjSpec``; plans in, actuator commands
from each platform's low-level controller (:mod:`mjtrack.sim.platforms`), and what MuJoCo
says happened: where the robots arrived, which sight lines obstacles block (``mj_ray``) and
which bodies touched an obstacle or each other (contacts).

A team of points without obstacles runs as the paper's model: contacts stay off, as in
``scene.xml``, and a step is the actuated slide dynamics alone. Among obstacles, contacts are
on between the robots' and targets' collision geoms and the obstacles, and only those
(contype/conaffinity), frictionless (a body slides along a wall) and as stiff as the
timestep allows. A team with a platform of its own (a unicycle, a quadrotor) also has the
floor under it, where wheels roll by friction, and its robots collide with each other;
there every contact the counts need is a MuJoCo contact sensor, read each physics step."""

import copy
from functools import lru_cache
from importlib import resources
from typing import NamedTuple

import mujoco
import numpy as np

from mjtrack.model.obstacles import Footprints
from mjtrack.sim.platforms import Platform, Point, platform_drives
from mjtrack.sim.platforms.point import PointDrive, command_every, floor_steps

OBSTACLE_GROUP = 1
"""The geom group of the obstacles: drawn in renders, and the only group a sight ray tests."""
UNBOUNDED_HEIGHT = 3.0
"""The height (m) in MuJoCo of an obstacle without one (MODEL.md §13: taller than any robot or
sight line; the ground robots' sensors and the targets stand 0.12 m high)."""
OBSTACLE_RGBA = (0.45, 0.47, 0.5, 1.0)
BODY_BIT, OBSTACLE_BIT = 2, 1
"""contype/conaffinity bits: a body geom (contype BODY, conaffinity OBSTACLE) meets an obstacle
(contype OBSTACLE, conaffinity BODY) but no other body, and obstacles never meet each other."""
FLOOR_BIT, ROBOT_BIT = 4, 8
"""With platforms (MODEL.md §14): the floor (contype FLOOR) meets what has FLOOR in its
conaffinity (wheels, a platform's hull), and a robot's geoms (contype ROBOT, conaffinity
ROBOT as well) meet every other robot's. Targets meet obstacles only, as before."""
FOOTPRINT_FIELDS = ("center", "half", "radius", "yaw", "height")
OBSTACLE_BODY = "obstacles"
"""The static body that holds the obstacles in a world with platforms, so that one contact
sensor per body tells its contacts with any obstacle from those with the floor."""


def model_path(name: str) -> str:
    """The path of the bundled MJCF file ``name`` (package data of ``mjtrack.mjcf``)."""
    return str(resources.files("mjtrack.mjcf") / name)


def has_dynamics(platforms: tuple[Platform, ...] | None) -> bool:
    """Whether a team has a platform of its own (MODEL.md §14), not only points."""
    return platforms is not None and any(p.moving for p in platforms)


def compose(n_robots: int, n_targets: int, timestep: float,
            obstacles: Footprints | None = None,
            platforms: tuple[Platform, ...] | None = None) -> mujoco.MjSpec:
    """The scene's spec with the team (each robot its platform's body; points when
    ``platforms`` is None), the targets and the obstacles (not yet compiled)."""
    spec = mujoco.MjSpec.from_file(model_path("scene.xml"))
    spec.option.timestep = timestep
    for index in range(n_robots):
        platform = Point() if platforms is None else platforms[index]
        spec.attach(platform.body(), prefix=f"robot{index}/", frame=spec.worldbody.add_frame())
    for index in range(n_targets):
        child = mujoco.MjSpec.from_file(model_path("target/target.xml"))
        spec.attach(child, prefix=f"target{index}/", frame=spec.worldbody.add_frame())
    dynamic = has_dynamics(platforms)
    if dynamic:
        add_floor_and_collisions(spec)
    if obstacles is not None:
        add_obstacles(spec, obstacles, dynamic)
    if dynamic:
        add_contact_sensors(spec, n_robots, n_targets, obstacles is not None)
    return spec


def _enable_contacts(spec: mujoco.MjSpec) -> None:
    spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT
                                     | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)


def add_floor_and_collisions(spec: mujoco.MjSpec) -> None:
    """Contacts on, the floor under the platforms (wheels roll on it by friction; elliptic
    friction cones, the exact Coulomb cone) and the points' hulls among the robots' (a point
    meets obstacles and every other robot)."""
    _enable_contacts(spec)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.geom("floor").contype = FLOOR_BIT
    for geom in spec.geoms:
        if geom.name.startswith("robot") and geom.name.endswith("/body_collision") and (
                geom.contype == 0):
            geom.contype, geom.conaffinity = BODY_BIT | ROBOT_BIT, OBSTACLE_BIT | ROBOT_BIT


def add_contact_sensors(spec: mujoco.MjSpec, n_robots: int, n_targets: int,
                        obstacles: bool) -> None:
    """One contact sensor ("found": how many contacts) per robot and per target with the
    obstacles' body (where there are obstacles), then one per pair of robots i < k, in that
    order in ``sensordata``."""
    bodies = [f"robot{i}/base" for i in range(n_robots)] + [
        f"target{j}/base" for j in range(n_targets)]
    found = [1, 0, 1]  # data "found", no reduction, one contact's worth
    if obstacles:
        for body in bodies:
            spec.add_sensor(name=f"{body.split('/')[0]}/obstacles",
                            type=mujoco.mjtSensor.mjSENS_CONTACT,
                            objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=body,
                            reftype=mujoco.mjtObj.mjOBJ_BODY, refname=OBSTACLE_BODY,
                            intprm=found)
    for i in range(n_robots):
        for k in range(i + 1, n_robots):
            spec.add_sensor(name=f"robot{i}/robot{k}", type=mujoco.mjtSensor.mjSENS_CONTACT,
                            objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=bodies[i],
                            reftype=mujoco.mjtObj.mjOBJ_XBODY, refname=bodies[k],
                            intprm=found)


def add_obstacles(spec: mujoco.MjSpec, obstacles: Footprints, dynamic: bool = False) -> None:
    """Each footprint as a static geom standing on the floor (a cylinder for a disc, a box
    for a rectangle, H_o high, UNBOUNDED_HEIGHT where H_o is +∞): of the world body, or with
    platforms (``dynamic``) of a static body of its own; contacts switched on between them
    and every attached body's collision geom."""
    _enable_contacts(spec)
    for geom in spec.geoms:
        if geom.name.endswith("/body_collision") and geom.contype == 0:
            geom.contype, geom.conaffinity = BODY_BIT, OBSTACLE_BIT
    holder = spec.worldbody.add_body(name=OBSTACLE_BODY) if dynamic else spec.worldbody
    heights = np.where(np.isfinite(obstacles.height), obstacles.height, UNBOUNDED_HEIGHT)
    # the stiffest contact the timestep allows (MuJoCo's time constant floor, 2 timesteps)
    solref = [2.0 * spec.option.timestep, 1.0]
    for o in range(obstacles.count):
        half_height = 0.5 * float(heights[o])
        if obstacles.is_disc[o]:
            kind = mujoco.mjtGeom.mjGEOM_CYLINDER
            size = [float(obstacles.radius[o]), half_height, 0.0]
        else:
            kind = mujoco.mjtGeom.mjGEOM_BOX
            size = [*obstacles.half[o].tolist(), half_height]
        yaw = float(obstacles.yaw[o])
        holder.add_geom(
            name=f"obstacle{o}", type=kind, size=size,
            pos=[*obstacles.center[o].tolist(), half_height],
            quat=[np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)],
            contype=OBSTACLE_BIT, conaffinity=BODY_BIT, condim=1, priority=1, solref=solref,
            group=OBSTACLE_GROUP, rgba=list(OBSTACLE_RGBA))


def _obstacle_key(obstacles: Footprints | None):
    """A hashable stand-in for the footprints, for the compiled-model cache."""
    if obstacles is None:
        return None
    return (obstacles.count, *(getattr(obstacles, name).tobytes() for name in FOOTPRINT_FIELDS))


def _footprints(key) -> Footprints | None:
    if key is None:
        return None
    count, *arrays = key
    shapes = {"center": (count, 2), "half": (count, 2)}
    return Footprints(**{name: np.frombuffer(data).reshape(shapes.get(name, (count,)))
                         for name, data in zip(FOOTPRINT_FIELDS, arrays, strict=True)})


@lru_cache(maxsize=16)
def _compiled(n_robots: int, n_targets: int, timestep: float,
              obstacles=None, platforms=None) -> tuple[mujoco.MjModel, str]:
    """The compiled model of :func:`compose` and its MJCF, built once per process, size,
    obstacle layout (``obstacles``: :func:`_obstacle_key`) and team of platforms: composing
    and compiling take milliseconds, as long as a short episode's steps. Never handed out:
    each :class:`World` runs its own copy."""
    spec = compose(n_robots, n_targets, timestep, _footprints(obstacles), platforms)
    return spec.compile(), spec.to_xml()


STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
"""What a logged physics state holds (MuJoCo's integration state)."""


class Motion(NamedTuple):
    """What one control period did (:meth:`World.drive`): the simulation time and the full
    ``qpos`` after every ``command_every`` physics steps (the motion within the period, which
    a video replays between the logged states), which bodies touched an obstacle (N+M:
    robots, then targets) and which robots touched another robot (N)."""

    times: np.ndarray
    qpos: np.ndarray
    contacts: np.ndarray
    robot_contacts: np.ndarray


class World:
    """The robots' and targets' planar positions, by index, over MuJoCo, and each control
    period's drive to the robots' plans.

    A body's planar position is the first two entries of its root joint's qpos: a point's
    two slide joints, a platform's free joint. Points and targets are commanded the
    velocity that closes their gap; the other platforms by their own drives
    (:mod:`mjtrack.sim.platforms`)."""

    def __init__(self, n_robots: int, n_targets: int, timestep: float,
                 obstacles: Footprints | None = None,
                 platforms: tuple[Platform, ...] | None = None):
        platforms = None if platforms is None else tuple(platforms)
        if platforms is not None and len(platforms) != n_robots:
            raise ValueError(f"{len(platforms)} platforms for {n_robots} robots")
        key = platforms if platforms is not None and any(p != Point() for p in platforms) else None
        model, self.mjcf = _compiled(int(n_robots), int(n_targets), float(timestep),
                                     _obstacle_key(obstacles), key)
        self._init(copy.copy(model), n_robots, n_targets)
        self._bind_drives(platforms)

    @classmethod
    def from_mjcf(cls, mjcf: str, n_robots: int, n_targets: int) -> "World":
        """The world of a compiled MJCF document (an episode log's), not today's model files:
        for replaying logged states (it drives nothing)."""
        world = cls.__new__(cls)
        world._init(mujoco.MjModel.from_xml_string(mjcf), n_robots, n_targets)
        world.mjcf = mjcf
        world.drives = []
        return world

    def _init(self, model: mujoco.MjModel, n_robots: int, n_targets: int) -> None:
        self.model = model
        self.data = mujoco.MjData(self.model)
        self.n_robots, self.n_targets = n_robots, n_targets
        self.command_every = command_every(model.opt.timestep)
        self._floor_steps = floor_steps(model.opt.timestep)
        """Physics steps between two velocity commands of a point or target, and between
        two samples of the motion (:func:`mjtrack.sim.platforms.point.command_every`)."""
        self.free = np.array([self._has_joint(f"robot{i}/root") for i in range(n_robots)],
                             dtype=bool)
        self._robot_q = self._addresses("robot", n_robots, "qposadr")
        self._target_q = self._addresses("target", n_targets, "qposadr")
        self._robot_v = self._addresses("robot", n_robots, "dofadr")
        self._target_v = self._addresses("target", n_targets, "dofadr")
        self.state_spec = STATE_SPEC
        self.state_size = mujoco.mj_stateSize(self.model, self.state_spec)
        self._obstacle_geoms = np.array([g for g in range(self.model.ngeom)
                                         if self.model.geom(g).name.startswith("obstacle")],
                                        dtype=int)
        bases = [self.model.body(f"{kind}{index}/base").id
                 for kind, count in (("robot", n_robots), ("target", n_targets))
                 for index in range(count)]
        # per body and geom: the index of the robot (0..N−1) or target (N..N+M−1) whose
        # subtree it is in (a wheel is its robot's), or −1
        owner_of_body = np.full(self.model.nbody, -1)
        owner_of_body[bases] = np.arange(len(bases))
        owner_of_body = np.where(owner_of_body >= 0, owner_of_body,
                                 owner_of_body[self.model.body_rootid])
        self._geom_owner = owner_of_body[self.model.geom_bodyid]
        self._is_obstacle = np.zeros(self.model.ngeom, dtype=bool)
        self._is_obstacle[self._obstacle_geoms] = True
        # the sensors' and markers' heights where the bodies slide in the plane only
        posed = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, posed)
        self._sites = [self.model.site(f"robot{i}/sensor").id for i in range(n_robots)] + [
            self.model.site(f"target{j}/marker").id for j in range(n_targets)]
        self._sight_height = posed.site_xpos[self._sites, 2].copy()
        self._ray_group = np.zeros(6, dtype=np.uint8)
        self._ray_group[OBSTACLE_GROUP] = 1
        hull = np.array([self._hull_radius(i) for i in range(n_robots)])
        # every pair of robots once, and the distance within which their hulls overlap
        self._pairs = np.triu_indices(n_robots, 1)
        self._touch_distance = (hull[self._pairs[0]] + hull[self._pairs[1]]) ** 2
        self._sensors = self._contact_sensors()
        self.dynamic = bool(self.free.any())

    def _has_joint(self, name: str) -> bool:
        return mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name) >= 0

    def _bind_drives(self, platforms) -> None:
        """The low-level controllers: with only points, the one velocity rule of robots and
        targets (:meth:`_drive_points`); else one drive per platform and one for the
        targets."""
        self._robot_u = self._actuators("robot", self.n_robots) if not self.dynamic else None
        self._target_u = self._actuators("target", self.n_targets)
        if not self.dynamic:
            # Every body's addresses in one table, robots first: the drive reads and writes
            # all of them with one indexing each.
            self._body_q = np.concatenate([self._robot_q, self._target_q])
            self._body_v = np.concatenate([self._robot_v, self._target_v])
            self._body_u = np.concatenate([self._robot_u, self._target_u])
            self.drives = []
            return
        timestep = self.model.opt.timestep
        self.drives = platform_drives(self.model, platforms, timestep)
        self._target_drive = PointDrive(self.model, range(self.n_targets), "target")

    @property
    def has_obstacles(self) -> bool:
        """Whether the scene holds obstacle geoms (MODEL.md §13)."""
        return bool(self._obstacle_geoms.size)

    def _addresses(self, kind, count, field):
        """The qpos (or dof) addresses of each body's planar x and y (count×2)."""
        table = getattr(self.model, "jnt_" + field)
        out = []
        for index in range(count):
            if kind == "robot" and self.free[index]:
                first = table[self.model.joint(f"robot{index}/root").id]
                out.extend((first, first + 1))
                continue
            for axis in ("x", "y"):
                out.append(table[self.model.joint(f"{kind}{index}/{axis}").id])
        return np.array(out, dtype=int).reshape(count, 2)

    def _actuators(self, kind, count):
        return np.array([[self.model.actuator(f"{kind}{index}/v{axis}").id for axis in "xy"]
                         for index in range(count)]).reshape(count, 2)

    def _hull_radius(self, robot: int) -> float:
        """How far robot's hull reaches from its centre in the plane (its collision geom)."""
        geom = self.model.geom(f"robot{robot}/body_collision")
        if geom.type == mujoco.mjtGeom.mjGEOM_BOX:
            return float(np.hypot(*geom.size[:2]))
        return float(geom.size[0])

    def _contact_sensors(self):
        """The contact sensors of :func:`add_contact_sensors` as (a view of ``sensordata``,
        the index of each sensor's first body, that of its second or −1 for the
        obstacles); empty in a world without them."""
        names = [self.model.sensor(k).name for k in range(self.model.nsensor)
                 if self.model.sensor_type[k] == mujoco.mjtSensor.mjSENS_CONTACT]
        if not names:
            return np.zeros(0), np.zeros(0, dtype=int), np.zeros(0, dtype=int)
        index = {f"robot{i}": i for i in range(self.n_robots)}
        index.update({f"target{j}": self.n_robots + j for j in range(self.n_targets)})
        first = np.array([index[name.split("/")[0]] for name in names])
        second = np.array([-1 if name.endswith("/obstacles") else index[name.split("/")[1]]
                           for name in names])
        start = int(self.model.sensor_adr[self.model.sensor(names[0]).id])
        return self.data.sensordata[start: start + len(names)], first, second

    def reset(self, robots: np.ndarray, targets: np.ndarray) -> None:
        """Time zero with the robots at ``robots`` (N×2) and the targets at ``targets`` (M×2), at
        rest, every drive reset."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._robot_q] = robots
        self.data.qpos[self._target_q] = targets
        for drive in self.drives:
            drive.reset(self.data)
        mujoco.mj_forward(self.model, self.data)

    def robot_positions(self) -> np.ndarray:
        """The robots' planar positions (N×2), a copy (indexing by an array copies)."""
        return self.data.qpos[self._robot_q]

    def target_positions(self) -> np.ndarray:
        """The targets' planar positions (M×2), a copy."""
        return self.data.qpos[self._target_q]

    def drive(self, robot_goals: np.ndarray, target_goals: np.ndarray,
              substeps: int) -> Motion:
        """Drive every body to its goal over one control period of ``substeps`` physics
        steps, and say what happened (:class:`Motion`).

        A team of points (:meth:`_drive_points`) is commanded every ``command_every``
        physics steps (20 ms); a team with platforms of their own (:meth:`_drive_platforms`)
        by each platform's drive at its own rate. Either way the motion is sampled every
        ``command_every`` physics steps."""
        if self.dynamic:
            return self._drive_platforms(robot_goals, target_goals, substeps)
        return self._drive_points(robot_goals, target_goals, substeps)

    def _drive_points(self, robot_goals, target_goals, substeps) -> Motion:
        """The command is re-evaluated every ``command_every`` physics steps as the velocity
        that closes the remaining gap in the remaining time, so bodies arrive rather than
        overshoot; the time left has a floor (3 steps at 2 ms) so the command stays bounded.
        Re-evaluating in chunks rather than every physics step keeps the Python loop out of
        the physics time. Among obstacles the physics steps one at a time, so that every
        contact is seen. The pucks pass through each other: two robots touch where their
        hulls overlap at a sample."""
        model, data = self.model, self.data
        dt = model.opt.timestep
        goals = np.concatenate([robot_goals, target_goals])
        chunks = range(0, substeps, self.command_every)
        times, qpos = np.empty(len(chunks)), np.empty((len(chunks), model.nq))
        touched = np.zeros(self.n_robots + self.n_targets, dtype=bool)
        for k, done in enumerate(chunks):
            remaining = max(substeps - done, self._floor_steps) * dt
            data.ctrl[self._body_u] = (goals - data.qpos[self._body_q]) / remaining
            count = min(self.command_every, substeps - done)
            if self.has_obstacles:
                for _ in range(count):
                    mujoco.mj_step(model, data)
                    self._touching(touched)
            else:
                mujoco.mj_step(model, data, nstep=count)
            times[k] = data.time
            qpos[k] = data.qpos
        data.ctrl[self._body_u] = 0.0
        data.qvel[self._body_v] = 0.0
        return Motion(times, qpos, touched, self._overlapping(qpos[:, self._robot_q]))

    def _drive_platforms(self, robot_goals, target_goals, substeps) -> Motion:
        """Each drive commands its robots every ``every`` physics steps (its platform's
        control rate), the targets are commanded as points are; the physics steps one at a
        time, and after each step the contact sensors say which bodies touched an obstacle
        and which robots touched each other."""
        model, data = self.model, self.data
        dt = model.opt.timestep
        period = substeps * dt
        chunks = range(0, substeps, self.command_every)
        times, qpos = np.empty(len(chunks)), np.empty((len(chunks), model.nq))
        touched = np.zeros(self.n_robots + self.n_targets, dtype=bool)
        robot_touched = np.zeros(self.n_robots, dtype=bool)
        schedule = [(drive, robot_goals[drive.rows]) for drive in self.drives]
        schedule.append((self._target_drive, target_goals))
        for drive, goals in schedule:
            drive.begin(data, goals, period)
        readings, first, second = self._sensors
        sample = 0
        for step in range(substeps):
            time_left = (substeps - step) * dt
            for drive, goals in schedule:
                if step % drive.every == 0:
                    drive.command(data, goals, time_left)
            mujoco.mj_step(model, data)
            if np.count_nonzero(readings):
                hit = readings > 0
                touched[first[hit & (second < 0)]] = True
                pairs = hit & (second >= 0)
                robot_touched[first[pairs]] = True
                robot_touched[second[pairs]] = True
            if (step + 1) % self.command_every == 0 or step + 1 == substeps:
                times[sample], qpos[sample] = data.time, data.qpos
                sample += 1
        for drive, _ in schedule:
            drive.end_period(data)
        return Motion(times, qpos, touched, robot_touched)

    def _touching(self, touched: np.ndarray) -> None:
        """Mark the bodies in contact with an obstacle in the last physics step."""
        if not self.data.ncon:
            return
        geoms = self.data.contact.geom
        owners = self._geom_owner[geoms]
        obstacle = self._is_obstacle[geoms]
        touched[owners[:, 0][obstacle[:, 1] & (owners[:, 0] >= 0)]] = True
        touched[owners[:, 1][obstacle[:, 0] & (owners[:, 1] >= 0)]] = True

    def _overlapping(self, robots: np.ndarray) -> np.ndarray:
        """Which robots' hulls overlap another's at any of the sampled positions (K×N×2)."""
        touched = np.zeros(self.n_robots, dtype=bool)
        i, k = self._pairs
        gap = robots[:, i] - robots[:, k]
        close = (np.einsum("spa,spa->sp", gap, gap) < self._touch_distance).any(axis=0)
        touched[i[close]] = True
        touched[k[close]] = True
        return touched

    def sight_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Where the robots' sensors (N×3) and the targets' markers (M×3) are now: a
        platform's sensor where its body is (it rolls, flies and tilts), a point's at its
        fixed height."""
        if self.dynamic:
            # kinematics alone, from qpos: the next step computes it again, so the run is
            # the same with or without this
            mujoco.mj_kinematics(self.model, self.data)
            points = self.data.site_xpos[self._sites]
            return points[:self.n_robots], points[self.n_robots:]
        height = self._sight_height
        return (np.column_stack([self.robot_positions(), height[:self.n_robots]]),
                np.column_stack([self.target_positions(), height[self.n_robots:]]))

    def clear_from(self, start: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Whether each 3-D segment from ``start`` (3) to a row of ``ends`` (K×3) misses every
        obstacle: ``mj_multiRay`` on the obstacles' geom group alone (robots, targets and the
        floor hide nothing)."""
        count = len(ends)
        geom, distance = np.empty(count, dtype=np.int32), np.empty(count)
        rays = (np.asarray(ends, dtype=float) - start).ravel()
        mujoco.mj_multiRay(self.model, self.data, np.asarray(start, dtype=float), rays,
                           self._ray_group, True, -1, geom, distance, None, count, np.inf)
        # distances are in units of each ray's length: a hit before 1 lies on the segment
        return ~((distance >= 0.0) & (distance < 1.0))

    def line_of_sight(self) -> np.ndarray:
        """Which robots see which TRUE targets now (N×M, MODEL.md §13): the segment from each
        sensor to each marker, in 3-D, misses every obstacle (:meth:`clear_from`). All True
        without obstacles."""
        if not self.has_obstacles:
            return np.ones((self.n_robots, self.n_targets), dtype=bool)
        sensors, markers = self.sight_points()
        return np.array([self.clear_from(sensor, markers) for sensor in sensors])

    def qpos_positions(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The robots' and targets' planar positions in rows of ``qpos`` (…×nq)."""
        return qpos[..., self._robot_q], qpos[..., self._target_q]

    def robot_poses(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each robot's heading (rad; 0 for a point, which has none) and the height of its
        base above the floor (m), in rows of ``qpos`` (…×nq → …×N each)."""
        qpos = np.asarray(qpos, dtype=float)
        shape = (*qpos.shape[:-1], self.n_robots)
        headings, heights = np.zeros(shape), np.zeros(shape)
        for i in range(self.n_robots):
            first = self._robot_q[i, 0]
            if self.free[i]:
                w, x, y, z = (qpos[..., first + k] for k in range(3, 7))
                headings[..., i] = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
                heights[..., i] = qpos[..., first + 2]
            else:
                heights[..., i] = self.model.body_pos[self.model.body(f"robot{i}/base").id, 2]
        return headings, heights

    def get_state(self) -> np.ndarray:
        """MuJoCo's integration state (``mj_getState`` of :data:`STATE_SPEC`), a row of the
        log's ``states``."""
        state = np.empty(self.state_size)
        mujoco.mj_getState(self.model, self.data, state, self.state_spec)
        return state

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state :meth:`get_state` returned, derived quantities recomputed."""
        mujoco.mj_setState(self.model, self.data, state, self.state_spec)
        mujoco.mj_forward(self.model, self.data)
