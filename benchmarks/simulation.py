"""Closed-loop controller time per step and steps per second of headless episodes, each
scenario run with every controller named (default scp, scp-exact and snopt) in the same
process, so that the ratios are measured on one machine state.

    python benchmarks/simulation.py [SCENARIO ...] [--controllers scp scp-exact snopt]
                                    [--steps K]
    python benchmarks/simulation.py --platforms [--steps K]

Per scenario and controller: the median and 95th percentile of the controller's time per
step (``decide``: warm start, plan() with its checks and exact evaluation), its mean, physics
and filter time per step, the whole step's rate (set-up excluded: a first, untimed episode
builds the controller's per-team-size structures and loads the compiled kernels), QP solves
per step where the controller reports them, and the median's ratio to the last controller
named (SNOPT by default).

With ``--platforms``: the physics of a control step by platform (MODEL.md §14), the world's
drive to the plans (MuJoCo's steps and the platforms' low-level controllers, the contacts
counted), for mixed-team's four robots as points (``--platform point``, the baseline), as it
is bundled (three unicycles and a quadrotor), as four unicycles and as four quadrotors; the
median over every control step, its 95th percentile, the physics steps per control step, the
cost per physics step, the episode log's median ``physics_time`` (the drive and the failures
drawn, the line of sight and the state read back, timed in the closed loop) and each team's
ratio to the points. paper-exp2 (points at the paper's 2 ms) is timed alongside: what a
point-only scenario costs.
"""

import argparse
import time
from dataclasses import replace

import numpy as np

from mjtrack import controllers
from mjtrack import scenario as scenarios
from mjtrack.sim.episode import run_episode
from mjtrack.sim.platforms import Quadrotor, Unicycle
from mjtrack.sim.world import World

DEFAULT = ("paper-exp1", "paper-exp2", "team-30x10")
CONTROLLERS = ("scp", "scp-exact", "snopt")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenarios", nargs="*", default=list(DEFAULT))
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--platforms", action="store_true",
                        help="the physics per control step by platform instead")
    args = parser.parse_args()
    if args.platforms:
        platforms(args.steps)
        return
    last = args.controllers[-1]
    print(f"{'scenario':12s} {'controller':10s} {'med ms':>7s} {'p95 ms':>7s} {'mean ms':>8s} "
          f"{'phys ms':>8s} {'filt ms':>8s} {'steps/s':>8s} {'QPs/step':>8s}  med / {last}")
    for name in args.scenarios:
        sc = scenarios.load(name).with_options(steps=args.steps)
        rows = []
        for controller_name in args.controllers:
            controller = QPCounting(controllers.create(controller_name, sc.n_robots,
                                                       sc.n_targets))
            run_episode(sc.with_options(steps=min(5, sc.steps)), controller, controller_name)
            controller.qp_solves.clear()
            start = time.perf_counter()
            log = run_episode(sc, controller, controller_name)
            wall = time.perf_counter() - start
            rows.append((controller_name, log, wall, controller.qp_solves))
        base = float(np.median(rows[-1][1].controller_time))
        for controller_name, log, wall, qp_solves in rows:
            times = log.controller_time
            qps = f"{np.mean(qp_solves):8.2f}" if qp_solves else f"{'-':>8s}"
            print(f"{name:12s} {controller_name:10s} {1e3 * np.median(times):7.3f} "
                  f"{1e3 * np.percentile(times, 95):7.3f} {1e3 * times.mean():8.3f} "
                  f"{1e3 * log.physics_time.mean():8.3f} {1e3 * log.filter_time.mean():8.3f} "
                  f"{log.steps / wall:8.0f} {qps}  {np.median(times) / base:.3f}")


def platform_teams(steps: int | None) -> list[tuple[str, scenarios.Scenario]]:
    """mixed-team's robots as points (their reach and height kept), as bundled, as unicycles
    and as quadrotors (each with its start and heading kept), and paper-exp2."""
    mixed = scenarios.load("mixed-team").with_options(steps=steps)

    def every(kind):
        return replace(mixed, robots=tuple(
            replace(r, platform=kind(heading=r.platform.heading)) for r in mixed.robots))

    return [("4 points", mixed.with_options(platform="point")),
            ("3 unicycles + quadrotor", mixed),
            ("4 unicycles", every(Unicycle)),
            ("4 quadrotors", every(Quadrotor)),
            ("paper-exp2 (points, 2 ms)",
             scenarios.load("paper-exp2").with_options(steps=steps))]


def platforms(steps: int | None, rounds: int = 5) -> None:
    """Each team's closed-loop episode (scp) is recorded once; its plans and the targets'
    arrivals are then replayed through ``World.drive`` in ``rounds`` rounds that take the
    teams in turn, so that each team's figure is its median over the same spells of machine
    load. The replay is the episode's physics (MuJoCo is deterministic), without the
    controller, the filter and the failures."""
    teams = []
    for label, sc in platform_teams(steps):
        log = run_episode(sc, controllers.create("scp", sc.n_robots, sc.n_targets), "scp")
        world = World(sc.n_robots, sc.n_targets, sc.timestep, sc.obstacles, sc.platforms)
        teams.append((label, sc, log, world, []))
    for _ in range(rounds):
        for _, sc, log, world, times in teams:
            world.reset(log.robots[0], log.targets[0])
            for t in range(log.steps):
                started = time.perf_counter()
                world.drive(log.planned[t], log.targets[t + 1], sc.substeps)
                times.append(time.perf_counter() - started)
    print(f"{'team':26s} {'drive ms/step':>13s} {'p95':>7s} {'substeps':>8s} "
          f"{'us/substep':>10s} {'episode phys ms':>15s}  median / points")
    base = np.median(teams[0][4])
    for label, sc, log, _, times in teams:
        median = np.median(times)
        print(f"{label:26s} {1e3 * median:13.3f} {1e3 * np.percentile(times, 95):7.3f} "
              f"{sc.substeps:8d} {1e6 * median / sc.substeps:10.1f} "
              f"{1e3 * np.median(log.physics_time):15.3f}  {median / base:.2f}")


class QPCounting:
    """A controller passed through, keeping each step's ``qp_solves`` diagnostic (the episode
    log does not keep diagnostics)."""

    def __init__(self, controller):
        self._controller = controller
        self.qp_solves: list[int] = []

    def __getattr__(self, name):
        return getattr(self._controller, name)

    def plan(self, problem):
        result = self._controller.plan(problem)
        if "qp_solves" in result.diagnostics:
            self.qp_solves.append(result.diagnostics["qp_solves"])
        return result


if __name__ == "__main__":
    main()
