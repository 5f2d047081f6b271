"""Ensembles: one scenario run over many seeds and arms, in parallel on a local process pool
or on a Dask cluster, aggregated per step.

Run k of every arm uses the same seed, derived from the ensemble seed and k alone, so arms
are compared on the same draws and an ensemble is the same whatever the number of workers or
the order in which runs finish."""

import os
import tempfile
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from mjtrack import controllers, signals
from mjtrack.errors import InputError
from mjtrack.extras import install_hint
from mjtrack.scenario import Scenario
from mjtrack.sim.episode import run_episode
from mjtrack.sim.log import EpisodeLog
from mjtrack.sim.metrics import SERIES, run_figures, run_series

ARM_OPTIONS = ("risk_aware", "delta", "failure_scale", "steps", "robot_risk", "obstacle_blind",
               "platform")
DASK_CONNECT_TIMEOUT = "10s"


@dataclass(frozen=True)
class Arm:
    """One treatment: a name, the controller (a registered name or ``package.module:Class``)
    and scenario options (:meth:`Scenario.with_options`: ``risk_aware``, ``delta``,
    ``failure_scale``, ``steps``, ``robot_risk`` ρ3 of MODEL.md §12, ``obstacle_blind`` of
    MODEL.md §13, ``platform`` ``"point"`` of MODEL.md §14)."""

    name: str
    controller: str = "scp"
    options: tuple = ()

    @classmethod
    def of(cls, name: str, controller: str = "scp", **options) -> "Arm":
        """The arm ``name`` running ``controller`` with the run options ``options`` (the keys of
        :data:`ARM_OPTIONS`); an unknown option is refused naming the arm."""
        unknown = sorted(set(options) - set(ARM_OPTIONS))
        if unknown:
            raise InputError(f"arms.{name}", f"unknown option(s) {unknown}; allowed: "
                                             f"{list(ARM_OPTIONS)}")
        return cls(name, controller, tuple(sorted(options.items())))

    def scenario(self, base: Scenario) -> Scenario:
        """``base`` with this arm's options, validated."""
        return base.with_options(**dict(self.options))

    def resolve(self, base: Scenario) -> tuple[Scenario, type[controllers.Controller]]:
        """The arm's scenario and controller class, the controller built once for its team:
        what a run builds, so that a bad arm (an unknown controller, or one whose
        construction fails: ControllerError) is refused before anything runs."""
        sc, cls = self.scenario(base), controllers.get(self.controller)
        controllers.build(cls, sc.n_robots, sc.n_targets, self.controller)
        return sc, cls


@dataclass(frozen=True)
class Task:
    """Run ``index`` of ``arm``: what a worker needs, and nothing it must not share."""

    scenario: Scenario
    arm: Arm
    index: int
    seed: int
    keep_log: bool


@dataclass
class Run:
    """One finished run: its per-step series, per-run figures, the controller's solve time
    of each step (s; NaN where it failed) and, when asked, its log."""

    arm: str
    index: int
    seed: int
    series: dict
    figures: dict
    solve_time: np.ndarray
    log: EpisodeLog | None = None


@dataclass(frozen=True)
class RunFailure:
    """A run of an ensemble that raised: its arm, its index in the arm, its seed and the error."""
    arm: str
    index: int
    seed: int
    error: str


def run_seed(ensemble_seed: int, index: int) -> int:
    """The seed of run ``index``: numpy's SeedSequence of (ensemble seed, index)."""
    return int(np.random.SeedSequence([ensemble_seed, index]).generate_state(1)[0])


def run_task(task: Task) -> Run:
    """Run one episode (in a worker); the log travels back only when the task keeps it."""
    sc = task.arm.scenario(task.scenario).with_options(seed=task.seed)
    controller = controllers.create(task.arm.controller, sc.n_robots, sc.n_targets)
    log = run_episode(sc, controller, task.arm.controller)
    if log.interrupted:
        # a run cut short by Ctrl-C is no run of the ensemble: the Ctrl-C stops the ensemble
        raise KeyboardInterrupt
    series = run_series(log)
    return Run(task.arm.name, task.index, task.seed, series, run_figures(series),
               log.solve_time.copy(), log if task.keep_log else None)


def stat(values) -> dict:
    """Mean and (population) standard deviation; both None when there are no values."""
    values = np.asarray([v for v in values if v is not None], dtype=float)
    if values.size == 0:
        return {"mean": None, "std": None}
    return {"mean": float(values.mean()), "std": float(values.std())}


def format_stat(stat: dict) -> str:
    """A STAT as ``mean ± std`` ('n/a' where no run qualifies); a std below rounding (the
    same figure in every run, summed in a different order) prints as 0."""
    if stat["mean"] is None:
        return "n/a"
    std = stat["std"] if stat["std"] > 1e-12 * max(1.0, abs(stat["mean"])) else 0.0
    return f"{stat['mean']:.3g} ± {std:.2g}"


@dataclass
class Ensemble:
    """The runs of every arm, by run index, and the runs that failed."""

    scenario: str
    ensemble_seed: int
    arms: list[str]
    runs: dict[str, list[Run]] = field(default_factory=dict)
    failures: list[RunFailure] = field(default_factory=list)

    def bands(self, arm: str) -> dict[str, dict[str, np.ndarray]]:
        """Per step, over the arm's runs, of every series of :func:`run_series`: the mean,
        the (population) standard deviation, and the lowest and highest run
        ({"mean", "std", "min", "max"} each)."""
        runs = self.runs[arm]
        if not runs:
            raise InputError(f"arms.{arm}", "no run of this arm finished")
        out = {}
        for name in SERIES:
            stacked = np.stack([run.series[name] for run in runs])
            out[name] = {"mean": stacked.mean(axis=0), "std": stacked.std(axis=0),
                         "min": stacked.min(axis=0), "max": stacked.max(axis=0)}
        return out

    def summary(self, arm: str) -> dict:
        """The arm's figures across runs: STAT = {"mean", "std"} of each per-run figure of
        :func:`run_figures`; ``first_unobservable_step`` over the runs that became
        unobservable, counted in ``unobservable_runs``, ``first_failure_step`` over the
        runs that lost a sensor, ``runs_losing_a_robot`` the runs in which some robot
        lost all its deployed sensors, and the obstacles' figures of MODEL.md §13
        (``unseen_steps``, ``longest_unseen``, ``obstacle_contacts``, ``target_contacts``,
        ``blocked_detection_share``) and the platforms' of MODEL.md §14
        (``arrival_error_mean``, ``_p95``, ``_max``, ``robot_contacts``: each as
        :func:`~mjtrack.sim.metrics.run_figures` has it)."""
        figures = [run.figures for run in self.runs[arm]]
        first = [f["first_unobservable_step"] for f in figures]
        out = {"seeds": len(figures),
               "failed_runs": sum(f.arm == arm for f in self.failures)}
        for name in ("failures", "final_delta", "mean_trace_P", "mean_distance",
                     "closest_robot_distance", "farthest_robot_distance", "tracking_quality",
                     "safety"):
            out[name] = stat(f[name] for f in figures)
        out["unobservable_runs"] = sum(step is not None for step in first)
        out["first_unobservable_step"] = stat(first)
        out["first_failure_step"] = stat(f["first_failure_step"] for f in figures)
        out["runs_losing_a_robot"] = sum(f["robots_lost"] > 0 for f in figures)
        for name in ("unseen_steps", "longest_unseen", "obstacle_contacts", "target_contacts",
                     "blocked_detection_share", "arrival_error_mean", "arrival_error_p95",
                     "arrival_error_max", "robot_contacts"):
            out[name] = stat(f[name] for f in figures)
        return out

    def median_solve_ms(self, arm: str) -> float | None:
        """The median, over every step of every run of the arm, of the controller's solve
        time in ms (steps where it failed left out; None when none is left)."""
        times = np.concatenate([run.solve_time for run in self.runs[arm]] or [np.empty(0)])
        times = times[np.isfinite(times)]
        return float(1e3 * np.median(times)) if times.size else None


def run_marked(task: Task, marker: str) -> Run:
    """:func:`run_task` in a pool's worker, with ``marker`` (a file) present while it runs:
    if the worker dies (a plug-in's ``os._exit``, a crash in native code), the marker stays
    and names the runs that were in progress."""
    path = Path(marker)
    path.touch()
    try:
        return run_task(task)
    finally:
        path.unlink(missing_ok=True)


class _LocalPool:
    """A process pool (spawned workers: nothing inherited from the parent's threads)."""

    def __init__(self, workers: int, markers: Path):
        self.markers = markers
        with signals.held():
            # a Ctrl-C between the pool's thread being made and started could not be cleaned
            # up ("cannot join thread before it is started"); the signal waits for the start
            self.pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn"),
                                            initializer=signals.released)

    def submit(self, task, key: int):
        with signals.held():
            return self.pool.submit(run_marked, task, str(self.markers / str(key)))

    def close(self, finished: bool = True):
        """Shut the pool down; unless the ensemble ``finished``, stop the workers first, since
        shutting down waits for the runs in progress (whole episodes) and for the runs the
        workers have already taken from the queue."""
        with signals.held():
            if not finished:
                # ProcessPoolExecutor offers no way to stop its workers before Python 3.14
                stop = getattr(self.pool, "terminate_workers", None)
                if stop is not None:
                    stop()
                else:
                    for process in list((self.pool._processes or {}).values()):
                        process.terminate()
            self.pool.shutdown(cancel_futures=True)


class _IsolatingPools:
    """Runs on local worker processes, a dying worker failing its own run only.

    When a worker dies, the pool is broken and every run it held fails with it. The runs that
    were in progress then (their markers stayed) are run again each in a pool of its own, so
    that the one whose worker dies again fails alone, with a line that says so; the runs not
    yet started go to a new pool."""

    def __init__(self, workers: int):
        self.workers = workers
        self.folder = tempfile.TemporaryDirectory(prefix="mjtrack-runs-")
        self.markers = Path(self.folder.name)
        self.main = _LocalPool(workers, self.markers)
        self.pools = [self.main]
        self.futures: dict = {}

    def submit(self, task, key: int, pool=None):
        pool = pool or self.main
        self.futures[pool.submit(task, key)] = (task, key, pool)

    def results(self):
        """(task, outcome) as the runs end: a Run, or the exception it failed with."""
        while self.futures:
            done, _ = wait(list(self.futures), return_when=FIRST_COMPLETED)
            for future in done:
                if future not in self.futures:
                    continue
                task, key, pool = self.futures.pop(future)
                try:
                    outcome = future.result()
                except BrokenProcessPool:
                    if pool is self.main:
                        self._rebuild(task, key)
                        continue
                    outcome = RuntimeError("its worker process died while running it (the "
                                           "controller or a library it calls ended the "
                                           "process)")
                except Exception as error:  # noqa: BLE001 - reported, the others go on
                    outcome = error
                if pool is not self.main:
                    self._retire(pool)
                yield task, outcome

    def _rebuild(self, task, key) -> None:
        broken = self.main
        held = [(task, key)]
        for future, (other, other_key, pool) in list(self.futures.items()):
            # every run the broken pool held fails with it, but those it finished stand
            if pool is broken and not (future.done() and future.exception() is None):
                del self.futures[future]
                held.append((other, other_key))
        self._retire(broken, finished=False)
        self.main = _LocalPool(self.workers, self.markers)
        self.pools.append(self.main)
        for task, key in held:
            marker = self.markers / str(key)
            if marker.exists():
                marker.unlink()
                alone = _LocalPool(1, self.markers)
                self.pools.append(alone)
                self.submit(task, key, alone)
            else:
                self.submit(task, key)

    def _retire(self, pool, finished: bool = True) -> None:
        pool.close(finished)
        if pool in self.pools:
            self.pools.remove(pool)

    def close(self, finished: bool = True) -> None:
        for pool in list(self.pools):
            self._retire(pool, finished)
        self.folder.cleanup()


class _DaskCluster:
    """Runs shipped as tasks to the Dask scheduler at ``address`` (the ``dask`` extra);
    workers need mjtrack installed."""

    def __init__(self, address: str):
        try:
            import distributed
        except ImportError:
            raise InputError("--dask", install_hint("dask")) from None
        self.distributed = distributed
        try:
            self.client = distributed.Client(address, timeout=DASK_CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as error:
            raise InputError("--dask", f"cannot reach a Dask scheduler at {address!r} "
                                       f"({error})") from None

    def submit(self, task):
        return self.client.submit(run_task, task, pure=False)

    def as_completed(self, futures):
        return self.distributed.as_completed(futures)

    def close(self, finished: bool = True):
        self.client.close()


def prepare(arms: Sequence[Arm]) -> None:
    """Call each arm's controller class's ``prepare()``, where it has one, once in this
    process before any worker starts: what it compiles (``scp``'s kernels) is then in the
    cache that every worker loads, instead of each worker compiling it. An arm whose
    controller cannot be loaded is left to fail in its runs, as it would without this."""
    for arm in arms:
        try:
            cls = controllers.get(arm.controller)
        except InputError:
            continue
        ready = getattr(cls, "prepare", None)
        if callable(ready):
            ready()


def run_ensemble(scenario: Scenario, arms: Sequence[Arm], seeds: int, *,
                 ensemble_seed: int | None = None, workers: int | None = None,
                 dask: str | None = None, keep_logs: int = 0,
                 progress: Callable[[Run | RunFailure], None] | None = None) -> Ensemble:
    """Run ``seeds`` runs of every arm. ``workers`` local processes (default: all cores; 1
    runs in this process), or the Dask scheduler at ``dask``. The first ``keep_logs`` runs
    of each arm bring their episode logs back. A run that raises is recorded in
    ``failures`` with its error and the others go on. ``progress`` sees each finished run."""
    if not (isinstance(seeds, int) and seeds >= 1):
        raise InputError("seeds", f"must be a whole number >= 1, got {seeds!r}")
    names = [arm.name for arm in arms]
    if not names or len(set(names)) != len(names):
        raise InputError("arms", f"give one or more arms with distinct names, got {names}")
    workers = (os.cpu_count() or 1) if workers is None else workers
    if not (isinstance(workers, int) and workers >= 1):
        raise InputError("workers", f"must be a whole number >= 1, got {workers!r}")
    ensemble_seed = scenario.seed if ensemble_seed is None else ensemble_seed
    tasks = [Task(scenario, arm, k, run_seed(ensemble_seed, k), k < keep_logs)
             for k in range(seeds) for arm in arms]
    result = Ensemble(scenario.name, ensemble_seed, names, {name: [] for name in names})

    def record(task, outcome):
        if isinstance(outcome, Run):
            result.runs[task.arm.name].append(outcome)
        else:
            outcome = RunFailure(task.arm.name, task.index, task.seed,
                                 f"{type(outcome).__name__}: {outcome}")
            result.failures.append(outcome)
        if progress is not None:
            progress(outcome)

    if dask is not None or workers > 1:
        prepare(arms)
    if dask is None and workers == 1:
        for task in tasks:
            try:
                outcome = run_task(task)
            except Exception as error:  # noqa: BLE001 - one failed run must not lose the rest
                outcome = error
            record(task, outcome)
    elif dask is not None:
        executor = _DaskCluster(dask)
        finished = False
        try:
            pending = {executor.submit(task): task for task in tasks}
            for future in executor.as_completed(list(pending)):
                try:
                    outcome = future.result()
                except Exception as error:  # noqa: BLE001 - reported, the others go on
                    outcome = error
                record(pending[future], outcome)
            finished = True
        finally:
            executor.close(finished)
    else:
        pools = None
        finished = False
        try:
            pools = _IsolatingPools(workers)
            for key, task in enumerate(tasks):
                pools.submit(task, key)
            for task, outcome in pools.results():
                record(task, outcome)
            finished = True
        finally:
            if pools is not None:
                pools.close(finished)
    for runs in result.runs.values():
        runs.sort(key=lambda run: run.index)
    result.failures.sort(key=lambda failure: (failure.arm, failure.index))
    return result


def run_reported(label: str, scenario: Scenario, arms: Sequence[Arm], seeds: int, *,
                 progress: Callable | None, say: Callable[[str], None], **options) -> Ensemble:
    """:func:`run_ensemble` as the commands run it: ``progress(label, total)``, when given,
    returns a bar (``update(1)``, ``close()``) that counts finished runs, and every failed
    run is one line through ``say``. ``options`` go to :func:`run_ensemble`."""
    bar = progress(label, seeds * len(arms)) if progress else None
    try:
        ensemble = run_ensemble(scenario, arms, seeds,
                                progress=(lambda _: bar.update(1)) if bar else None, **options)
    finally:
        if bar is not None:
            bar.close()
    for failure in ensemble.failures:
        say(f"{label}: run {failure.index} of {failure.arm} (seed {failure.seed}) failed: "
            f"{failure.error}")
    return ensemble
