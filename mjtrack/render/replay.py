"""One episode's video frames, replayed from its log: each frame restores the logged physics
state of its step, then puts the bodies where the logged motion had them at the frame's time
(linear between the velocity-command updates, every 20 ms with the bundled scenarios); the
canvas draws the floor and the layers under the bodies, MuJoCo the bodies, the canvas the
layers over them."""

import mujoco
import numpy as np

from mjtrack.render import overlay
from mjtrack.render.bodies import Bodies
from mjtrack.render.camera import Framing
from mjtrack.render.canvas import Canvas
from mjtrack.sim.log import EpisodeLog
from mjtrack.sim.world import World

SUBSCRIPTS = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
MARGIN = 1.0
LISTED = 4
"""Up to this many robots or targets, the panel gives each one's figures; beyond, totals."""


def frame_times(duration: float, fps: float, speed: float) -> np.ndarray:
    """Simulation times of the frames: ``speed`` simulated seconds per video second, from 0
    to ``duration`` inclusive."""
    count = int(np.ceil(duration * fps / speed - 1e-9)) + 1
    return np.minimum(np.arange(count) * speed / fps, duration)


def default_label(log: EpisodeLog) -> str:
    arm = "risk-aware" if log.risk_aware else "no-risk"
    return f"{log.scenario} · {log.controller} · {arm} · seed {log.seed}"


def obstacle_corners(obstacles) -> np.ndarray:
    """Corners (K×2) of the boxes around the obstacles' footprints (MODEL.md §13): a disc's
    centre ± its radius, a rectangle's four corners."""
    if obstacles is None or not obstacles.count:
        return np.zeros((0, 2))
    corners = []
    for o in range(obstacles.count):
        if obstacles.is_disc[o]:
            corners.append(obstacles.center[o] + obstacles.radius[o] * np.array(
                [(1, 1), (-1, -1)]))
        else:
            signs = np.array([(1, 1), (1, -1), (-1, 1), (-1, -1)])
            corners.append(obstacles.center[o] + (signs * obstacles.half[o]) @ np.asarray(
                obstacles.axes[o]).T)
    return np.concatenate(corners)


def subscript(number: int) -> str:
    return str(number).translate(SUBSCRIPTS)


class Replay:
    """The frames of ``log`` (at least one step) at ``fps`` and ``speed``, with ``trail``
    steps of trail. The estimate and Tr(P_j) shown at the final state are the last step's."""

    def __init__(self, log: EpisodeLog, fps: float, speed: float, trail: int, label: str = ""):
        self.log = log
        self.label = label or default_label(log)
        self.world = World.from_mjcf(log.header.mjcf, log.team.n_robots, log.team.n_targets)
        period = log.control_period
        self.times = frame_times(log.steps * period, fps, speed)
        self.qpos = np.column_stack([np.interp(self.times, log.motion_time, column)
                                     for column in log.motion.T])
        self.step = np.minimum(np.floor(self.times / period + 1e-9).astype(int), log.steps)
        self.robots, self.targets = self.world.qpos_positions(self.qpos)
        self.headings, self.heights = self.world.robot_poses(self.qpos)
        if log.header.obstacles is not None:
            geoms = [self.world.model.geom(f"obstacle{o}").id
                     for o in range(log.header.obstacles.count)]
            self.world.model.geom_rgba[geoms, :3] = overlay.obstacle_shades(
                log.header.obstacles.height)
        self.sigma = np.asarray(log.team.risk_sigma)
        self.trace = log.filter_trace()
        self.failure_times = (log.failures[:, 0] + 1) * period
        self.layers = overlay.default_layers(log, trail)

    @property
    def n_frames(self) -> int:
        return len(self.times)

    def frame(self, k: int) -> overlay.Frame:
        t = int(self.step[k])
        return overlay.Frame(k, t, min(t, self.log.steps - 1), float(self.times[k]),
                             self.robots[k], self.targets[k], self.headings[k], self.heights[k])

    def region(self) -> np.ndarray:
        """Every point the video must show: the bodies' whole motion, the estimates, around
        each target as far as its risk field shows (:func:`overlay.risk_reach`), and the
        obstacles."""
        robots, targets = self.world.qpos_positions(self.log.motion)
        reach = overlay.risk_reach(self.sigma)[None, :, None]
        fields = [targets + reach * np.array(offset) for offset in
                  ((1, 0), (-1, 0), (0, 1), (0, -1))]
        return np.concatenate([robots.reshape(-1, 2), self.log.estimate.reshape(-1, 2),
                               *(f.reshape(-1, 2) for f in fields),
                               obstacle_corners(self.log.header.obstacles)])

    def top(self) -> float:
        """How high (m) what the video shows reaches: the tallest obstacle of finite
        height, the highest robot's body."""
        obstacles = self.log.header.obstacles
        tallest = 0.0
        if obstacles is not None and np.isfinite(obstacles.height).any():
            tallest = float(obstacles.height[np.isfinite(obstacles.height)].max())
        return max(tallest, float(self.heights.max(initial=0.0)) + 0.2)

    def margin(self) -> float:
        """Metres around the region: room for a body and its label."""
        return MARGIN

    def max_geom(self) -> int:
        return self.world.model.ngeom + 16

    def caption(self, k: int) -> list[str]:
        """The info panel's lines: the label, the step and time with Δ, the filter's
        Tr(P_j), the sensors lost and working, then the layers' lines."""
        log, frame = self.log, self.frame(k)
        t = frame.step
        delta = float(log.delta[t])
        lines = [self.label,
                 f"step {t}/{log.steps} · t = {frame.time:.1f} s · Δ = "
                 + f"{delta:.3f}".replace("-", "−")
                 + ("  (unobservable)" if delta <= 0 else "")]
        trace = self.trace[frame.shown]
        if len(trace) <= LISTED:
            lines.append(" · ".join(f"Tr(P{subscript(j + 1)}) = {value:.3g}"
                                    for j, value in enumerate(trace)))
        else:
            worst = int(np.argmax(trace))
            lines.append(f"Tr(P) of {len(trace)} targets: mean {np.mean(trace):.3g}, largest "
                         f"{trace[worst]:.3g} (t{worst + 1})")
        working = log.gamma[t].sum(axis=1)
        deployed = log.gamma[0].sum(axis=1)
        lost = int(np.sum(self.failure_times <= frame.time + 1e-9))
        if len(working) <= LISTED:
            lines.append(f"sensors lost {lost} · working " + "  ".join(
                f"r{i + 1} {w}/{d}" for i, (w, d) in enumerate(zip(working, deployed,
                                                                     strict=True))))
        else:
            lines.append(f"sensors lost {lost} · working {working.sum()}/{deployed.sum()} "
                         f"on {len(working)} robots")
        for layer in self.layers:
            lines.extend(layer.caption(frame))
        return lines

    def pose(self, k: int) -> mujoco.MjData:
        """The physics data of frame k: its step's logged state, bodies moved to the frame."""
        self.world.set_state(self.log.states[self.step[k]])
        data = self.world.data
        data.qpos[:] = self.qpos[k]
        mujoco.mj_kinematics(self.world.model, data)
        return data

    def scene(self, canvas: Canvas, bodies: Bodies, view: Framing, k: int) -> Canvas:
        """Frame k on ``canvas`` (the floor): every layer's ``under``, MuJoCo's bodies
        (``bodies``, opened on this replay's model), every layer's ``over``."""
        frame = self.frame(k)
        for layer in self.layers:
            layer.under(canvas, view, frame)
        bodies.draw(canvas, self.pose(k), view)
        for layer in self.layers:
            layer.over(canvas, view, frame)
        return canvas
