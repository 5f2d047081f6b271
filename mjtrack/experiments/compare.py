"""``mjtrack compare``: arms, each what one would pass to ``mjtrack run``, held against each
other on the same seeds (paired, MODEL.md §9) in one or more scenarios: ``compare.json``,
one table and one figure of ensemble bands per scenario, optionally the side-by-side video
of run 0 of the first two arms, and ``report.html`` showing them all."""

import argparse
import re
import shlex
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from mjtrack import outputs, provenance, signals, textio
from mjtrack import scenario as scenarios
from mjtrack.arguments import NumbersAsValues
from mjtrack.errors import ControllerError, InputError
from mjtrack.experiments import figures, report
from mjtrack.experiments.ensemble import Arm, Ensemble, format_stat, run_reported, run_seed
from mjtrack.experiments.reproduce import arm_summary

LABEL = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]*")
VIDEO_SIZE = (1280, 720)
COLUMNS = ("sensors lost", "final Δ", "team Tr(P)", "unobservable", "losing a robot",
           "closest robot", "solve ms")
PHYSICAL_COLUMNS = ("arrival m mean/p95/max", "contacts r–r/r–o")
ARRIVAL_SHOWN = 1e-3
"""Metres: an arm whose robots all arrive this close to their plans (points land within
1e-7 m) adds no arrival column."""


class _ArmParser(NumbersAsValues):
    """The run options' parser for one arm: argparse's complaints become an InputError
    naming the arm instead of exiting."""

    def __init__(self, field: str):
        super().__init__(prog="RUN OPTIONS", add_help=False)
        self.field = field

    def error(self, message):
        raise InputError(self.field, message)


def parse_arm(text: str, add_run_options: Callable[[argparse.ArgumentParser], None]) -> Arm:
    """One ``LABEL='RUN OPTIONS'``: the options split as a shell would (shlex) and parsed by
    the argument definitions of ``mjtrack run`` (``add_run_options`` adds them)."""
    label, sep, options = text.partition("=")
    if not sep or not LABEL.fullmatch(label):
        raise InputError(f"--arm {label or text}",
                         "expected LABEL='RUN OPTIONS', the label of letters, digits and "
                         "'.', '_', '+', '-' (e.g. --arm no-risk='--no-risk')")
    field = f"--arm {label}"
    try:
        words = shlex.split(options)
    except ValueError as error:
        raise InputError(field, f"cannot split {options!r} into options ({error})") from None
    parser = _ArmParser(field)
    add_run_options(parser)
    parsed, extra = parser.parse_known_args(words)
    if extra:
        usage = " ".join(parser.format_usage().split()).removeprefix(
            f"usage: {parser.prog} ")
        raise InputError(field, f"{' '.join(extra)!r}: not a run option; an arm takes "
                                f"{usage} (arms share compare's seeds and --out)")
    options = {"risk_aware": False if parsed.no_risk else None,
               "robot_risk": parsed.robot_risk, "steps": parsed.steps,
               "obstacle_blind": True if parsed.obstacle_blind else None,
               "platform": parsed.platform}
    return Arm.of(label, controller=parsed.controller,
                  **{name: value for name, value in options.items() if value is not None})


def parse_arms(texts: Sequence[str], add_run_options) -> list[Arm]:
    """Every ``--arm``, in order; a label given twice is refused."""
    arms: list[Arm] = []
    for text in texts:
        arm = parse_arm(text, add_run_options)
        if any(arm.name == other.name for other in arms):
            raise InputError(f"--arm {arm.name}", "label given twice; give each arm its own")
        arms.append(arm)
    return arms


def _as_typed(error: InputError, arm: Arm) -> str:
    """The message of an arm's refused option, naming it as the ``--arm`` text spelt it
    (``--robot-risk``, not the parameter ``robot_risk``)."""
    if error.field in dict(arm.options):
        return f"--{error.field.replace('_', '-')}: {error.problem}"
    return str(error)


def _mean(arm: dict, name: str) -> float:
    """The mean over runs of a figure of an ARM (0 where no run has it)."""
    value = arm.get(name, {"mean": None})["mean"]
    return 0.0 if value is None else float(value)


def compare_arm(ensemble: Ensemble, arm: str) -> dict:
    """ARM of compare.json: summary.json's ARM and the median solve time (ms)."""
    return {**arm_summary(ensemble, arm), "median_solve_ms": ensemble.median_solve_ms(arm)}


class Comparison:
    """Runs every arm on ``seeds`` paired seeds in each scenario into ``out``. Everything
    that can be refused is refused here, before anything runs: each arm's scenario is built
    and its controller class resolved. ``steps`` shortens every run (an arm's own
    ``--steps`` wins); the first ``keep_logs`` runs of each arm keep their logs (the
    video needs run 0). ``progress(name, total)`` as for :class:`Reproduction`."""

    def __init__(self, names: Sequence[str], arms: Sequence[Arm], out, seeds: int = 10,
                 steps: int | None = None, workers: int | None = None,
                 dask: str | None = None, video: bool = False, keep_logs: int = 0,
                 progress: Callable | None = None, say: Callable[[str], None] = print):
        if not (isinstance(seeds, int) and seeds >= 1):
            raise InputError("--seeds", f"must be a whole number >= 1, got {seeds!r}")
        if not arms:
            raise InputError("--arm", "give at least one arm")
        self.scenarios = {}
        self.stems: dict[str, str] = {}
        for name in names:
            sc = scenarios.load(name)
            sc = sc if steps is None else sc.with_options(steps=steps)
            if sc.name in self.scenarios or sc.name == "meta":
                raise InputError("scenario", f"{sc.name!r} named twice, or named 'meta'; "
                                             "compare.json keys scenarios by name")
            for arm in arms:
                try:
                    arm.resolve(sc)
                except InputError as error:
                    raise InputError(f"--arm {arm.name}", _as_typed(error, arm)) from None
                except ControllerError as error:
                    raise ControllerError(f"--arm {arm.name}: {error}") from None
            # a scenario's name becomes its files' names: made safe here, before any run, so
            # that none leaves --out or fails to save after the runs
            stem = outputs.safe_name(sc.name)
            clash = next((other for other, taken in self.stems.items() if taken == stem), None)
            if clash is not None:
                raise InputError("scenario", f"{clash!r} and {sc.name!r} would share the file "
                                             f"names {stem}-*; give them distinct names")
            self.scenarios[sc.name] = sc
            self.stems[sc.name] = stem
        self.arms = list(arms)
        self.out = Path(out)
        self.seeds, self.steps, self.workers, self.dask = seeds, steps, workers, dask
        self.video = video
        self.keep_logs = max(keep_logs, 1 if video else 0)
        self.progress, self.say = progress, say
        self.ensembles: dict[str, Ensemble] = {}
        self.timings: dict[str, float] = {}
        self.failures: list = []

    def _bar(self, name: str, total: int):
        return self.progress(name, total) if self.progress else None

    def _ensemble(self, name: str) -> Ensemble:
        started = time.perf_counter()
        ensemble = run_reported(name, self.scenarios[name], self.arms, self.seeds,
                                progress=self.progress, say=self.say, workers=self.workers,
                                dask=self.dask, keep_logs=self.keep_logs)
        self.timings[name] = time.perf_counter() - started
        self.failures.extend(ensemble.failures)
        return ensemble

    def _video(self, name: str, ensemble: Ensemble) -> None:
        from mjtrack.render import EpisodeVideo

        logs = {arm.name: ensemble.runs[arm.name][0].log for arm in self.arms[:2]
                if ensemble.runs[arm.name] and ensemble.runs[arm.name][0].index == 0}
        if len(logs) < min(2, len(self.arms)):
            self.say(f"{name}: run 0 failed in one of the first two arms; no video")
            return
        video = EpisodeVideo(list(logs.values()), size=VIDEO_SIZE, labels=list(logs))
        started = time.perf_counter()
        bar = self._bar(f"{name} video", video.n_frames)
        try:
            with signals.undisguised():
                video.write(self.out / f"{self.stems[name]}-side_by_side.mp4",
                            progress=(lambda _: bar.update(1)) if bar else None)
        finally:
            if bar is not None:
                bar.close()
        self.timings[f"{name} video"] = time.perf_counter() - started

    def run(self) -> dict:
        """Run, draw and write ``compare.json``; return what it holds."""
        self.out.mkdir(parents=True, exist_ok=True)
        with outputs.locked(self.out):
            outputs.clear_stale(self.out)
            started = time.perf_counter()
            result = {}
            for name in self.scenarios:
                try:
                    self._scenario(name, result)
                except KeyboardInterrupt:
                    if result:  # Ctrl-C keeps the scenarios finished before it
                        with signals.held():
                            self._write(result, started, interrupted=name)
                    raise
            with signals.held():
                self._write(result, started, interrupted=None)
        return result

    def _scenario(self, name: str, result: dict) -> None:
        ensemble = self.ensembles[name] = self._ensemble(name)
        arms = {arm.name: compare_arm(ensemble, arm.name) for arm in self.arms}
        figures.ensemble_bands(ensemble, self.out / f"{self.stems[name]}-bands.png")
        if self.video:
            self._video(name, ensemble)
        # last, so that a Ctrl-C during the figures or the video leaves this scenario out
        result[name] = arms

    def _write(self, result: dict, started: float, interrupted: str | None) -> None:
        result["meta"] = {
            "interrupted": interrupted,
            "scenarios": {name: {"steps": sc.steps, "ensemble_seed": sc.seed,
                                 "run_seeds": [run_seed(sc.seed, k) for k in range(self.seeds)]}
                          for name, sc in self.scenarios.items()},
            "arms": {arm.name: {"controller": arm.controller, "options": dict(arm.options)}
                     for arm in self.arms},
            "seeds": self.seeds, "steps": self.steps,
            "workers": self.workers, "dask": self.dask,
            "wall_s": time.perf_counter() - started, "timings_s": self.timings,
            **provenance.record([arm.controller for arm in self.arms], bool(self.dask)),
        }
        outputs.write_text(self.out / "compare.json", textio.dumps(result, indent=1) + "\n")
        files = {name: (self.out / f"{stem}-bands.png",
                        self.out / f"{stem}-side_by_side.mp4" if self.video else None)
                 for name, stem in self.stems.items()}
        report.comparison(self.out, result, files)


def table(name: str, arms: dict[str, dict]) -> str:
    """The printed comparison of one scenario: a row per arm, mean ± std over its runs
    where a figure is per run, counts of runs out of the runs that finished. Where robots
    miss their plans (platforms of their own, MODEL.md §14: an arrival error over
    ARRIVAL_SHOWN in some arm) or touch anything, two more columns: the arrival error's
    mean, 95th percentile and largest value (m, each averaged over runs) and the contacts
    robot–robot and robot–obstacle ((robot, step) pairs per run)."""
    rows = []
    physical = any(_mean(arm, "arrival_error_max") > ARRIVAL_SHOWN
                   or _mean(arm, "robot_contacts") > 0 or _mean(arm, "obstacle_contacts") > 0
                   for arm in arms.values())
    for label, arm in arms.items():
        runs = arm["seeds"]
        solve = arm["median_solve_ms"]
        row = (label, format_stat(arm["failures"]), format_stat(arm["final_delta"]),
               format_stat(arm["mean_trace_P"]), f"{arm['unobservable_runs']}/{runs}",
               f"{arm['runs_losing_a_robot']}/{runs}",
               format_stat(arm["closest_robot_distance"]),
               "n/a" if solve is None else f"{solve:.3g}")
        if physical:
            row += ("/".join(f"{_mean(arm, f'arrival_error_{k}'):.2g}"
                             for k in ("mean", "p95", "max")),
                    f"{_mean(arm, 'robot_contacts'):.3g}/{_mean(arm, 'obstacle_contacts'):.3g}")
        rows.append(row)
    header = ("arm", *COLUMNS, *(PHYSICAL_COLUMNS if physical else ()))
    widths = [max(len(row[k]) for row in (header, *rows)) for k in range(len(header))]
    seeds = {arm["seeds"] + arm["failed_runs"] for arm in arms.values()}
    lines = [f"{name}: {'/'.join(map(str, sorted(seeds)))} paired seeds per arm "
             "(mean ± std over runs)",
             "  ".join(cell.ljust(width) for cell, width in zip(header, widths, strict=True))]
    lines += ["  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True))
              for row in rows]
    return "\n".join(line.rstrip() for line in lines)
