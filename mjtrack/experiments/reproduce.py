"""``mjtrack reproduce``: the paper's two experiments and its trade-off study as ensembles,
and beyond the paper the obstacles experiment of MODEL.md §13 on ``cluttered-exp1``; their
figures, the exp1 and obstacles side-by-side videos, ``summary.json`` and ``report.html``."""


import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from mjtrack import limits, outputs, provenance, signals, textio
from mjtrack import scenario as scenarios
from mjtrack.errors import InputError
from mjtrack.experiments import figures, report
from mjtrack.experiments.ensemble import Arm, Ensemble, run_reported

EXPERIMENTS = ("exp1", "exp2", "tradeoff", "obstacles")
SCENARIOS = {"exp1": "paper-exp1", "exp2": "paper-exp2", "tradeoff": "paper-exp1",
             "obstacles": "cluttered-exp1"}
DEFAULT_SEEDS = {"exp1": 10, "exp2": 10, "tradeoff": 3, "obstacles": 10}
TRADEOFF_DELTAS = (0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0)
DEFAULT_RHO3 = 0.002
ARM_FIELDS = ("seeds", "failures", "final_delta", "mean_trace_P", "mean_distance",
              "unobservable_runs", "first_unobservable_step", "runs_losing_a_robot")
VIDEO_SIZE = (1920, 720)


def paper_arms(rho3: float = DEFAULT_RHO3) -> tuple[Arm, ...]:
    """The paper's two arms, risk-aware and its no-risk ablation, and beyond the paper the
    risk-aware program with the per-robot risk bound ρ3 (MODEL.md §12)."""
    return (Arm.of("risk-aware"), Arm.of("no-risk", risk_aware=False),
            Arm.of("robot-risk", robot_risk=rho3))


def obstacle_arms(rho3: float = DEFAULT_RHO3) -> tuple[Arm, ...]:
    """The obstacles experiment's arms (MODEL.md §13): the program blind to the obstacles
    (the world keeps them), soft visibility without the per-robot bound of §12, and the §13
    program, soft visibility with that bound (ρ3, as cluttered-exp1 bundles it by
    default)."""
    return (Arm.of("obstacle-blind", obstacle_blind=True, robot_risk=rho3),
            Arm.of("visibility", robot_risk="off"),
            Arm.of("visibility+robot-risk", robot_risk=rho3))


def tradeoff_arms(deltas, failure_scale: float) -> list[Arm]:
    """One arm per fixed Δ, with failures off (s = 0) and on (the scenario's s)."""
    return [Arm.of(f"delta={delta:g} failures_{mode}", delta=float(delta),
                   failure_scale=0.0 if mode == "off" else failure_scale)
            for mode in ("off", "on") for delta in deltas]


def tradeoff_curves(ensemble: Ensemble, deltas) -> dict:
    """CURVE per failure mode: per Δ, the mean over runs of each run's step-averaged
    Tr(P)⁻¹ and Tr(O_Π), with their standard deviations and the sensors lost."""
    curves = {}
    for mode in ("off", "on"):
        curve = {"delta": [float(d) for d in deltas], "tracking_quality": [], "safety": [],
                 "tracking_quality_std": [], "safety_std": [], "failures": []}
        for delta in deltas:
            summary = ensemble.summary(f"delta={delta:g} failures_{mode}")
            for key in ("tracking_quality", "safety"):
                curve[key].append(summary[key]["mean"])
                curve[f"{key}_std"].append(summary[key]["std"])
            curve["failures"].append(summary["failures"]["mean"])
        curves[f"failures_{mode}"] = curve
    return curves


def arm_summary(ensemble: Ensemble, arm: str) -> dict:
    """ARM of summary.json: the documented fields first, then the extra ones."""
    summary = ensemble.summary(arm)
    ordered = {name: summary[name] for name in ARM_FIELDS}
    return {**ordered, **{k: v for k, v in summary.items() if k not in ordered}}


class Reproduction:
    """Runs the chosen experiments into ``out``; ``steps`` shortens every run and
    ``deltas`` replaces the trade-off's Δ values (both for quick checks); ``rho3`` is the
    per-robot bound of the robot-risk arm and of the obstacles experiment's arms that keep
    it (default 0.002). ``video_size`` must split into one even-width pane per arm;
    ``video`` False skips the videos. ``progress(name, total)``, when given, returns a bar
    (``update(1)``, ``close()``) for each ensemble's runs and for each video's frames."""

    def __init__(self, out, seeds: int | None = None, workers: int | None = None,
                 dask: str | None = None, steps: int | None = None, deltas=None,
                 rho3: float | None = None, video_size=VIDEO_SIZE, video: bool = True,
                 progress: Callable | None = None, say: Callable[[str], None] = print):
        from mjtrack.render.video import check_options

        for name, value in (("seeds", seeds), ("steps", steps)):
            if value is not None and not (isinstance(value, int) and value >= 1):
                raise InputError(name, f"must be a whole number >= 1, got {value!r}")
        self.out = Path(out)
        self.seeds = seeds
        self.workers, self.dask, self.steps = workers, dask, steps
        try:
            deltas = () if deltas is None else tuple(float(d) for d in deltas)
        except (TypeError, ValueError):
            raise InputError("deltas", f"must be a list of numbers, got {deltas!r:.80}") from None
        self.deltas = deltas or TRADEOFF_DELTAS
        if any(not (np.isfinite(d) and d > 0) for d in self.deltas):
            raise InputError("deltas", f"every Δ must be a positive number, got {self.deltas}")
        limits.check_magnitudes(list(self.deltas), "deltas")
        if len(set(self.deltas)) != len(self.deltas):
            raise InputError("deltas", f"a value is given twice in {list(self.deltas)}")
        rho3 = DEFAULT_RHO3 if rho3 is None else rho3
        if not (isinstance(rho3, int | float) and np.isfinite(rho3) and rho3 > 0):
            raise InputError("rho3", f"must be a positive number, got {rho3!r}")
        limits.check_magnitudes(rho3, "rho3")
        self.rho3 = rho3
        self.arms = paper_arms(rho3)
        self.obstacle_arms = obstacle_arms(rho3)
        check_options(30, video_size, 0, 1.0, len(self.arms))
        self.video_size = video_size
        self.video = video
        self.progress = progress
        self.say = say
        self.timings: dict[str, float] = {}
        self.failures: list = []

    def _scenario(self, experiment: str):
        sc = scenarios.load(SCENARIOS[experiment])
        return sc if self.steps is None else sc.with_options(steps=self.steps)

    def _ensemble(self, experiment: str, arms, keep_logs: int = 0) -> Ensemble:
        seeds = DEFAULT_SEEDS[experiment] if self.seeds is None else self.seeds
        started = time.perf_counter()
        ensemble = run_reported(experiment, self._scenario(experiment), arms, seeds,
                                progress=self.progress, say=self.say, workers=self.workers,
                                dask=self.dask, keep_logs=keep_logs)
        self.timings[experiment] = time.perf_counter() - started
        self.failures.extend(ensemble.failures)
        return ensemble

    def exp1(self) -> dict:
        folder = self.out / "exp1"
        folder.mkdir(parents=True, exist_ok=True)
        ensemble = self._ensemble("exp1", self.arms, keep_logs=1)
        logs = self._run_zero(ensemble, self.arms, folder)
        figures.ensemble_bands(ensemble, folder / "ensemble.png")
        if logs:
            figures.trails_side_by_side(logs, folder / "trails.png")
            figures.traces_per_arm(logs, folder / "trace_P.png")
            figures.comparison(logs, folder / "comparison.png")
            figures.distances(logs, folder / "distance.png")
            self._video("exp1", logs, folder)
        else:
            self.say("exp1: run 0 failed in an arm; its trails, video and comparison "
                     "figures are not drawn")
        return {arm.name: arm_summary(ensemble, arm.name) for arm in self.arms}

    def obstacles(self) -> dict:
        """MODEL.md §13 on cluttered-exp1, the three arms of :func:`obstacle_arms` on paired
        seeds: the ensemble bands, run 0's trails over the obstacles and its video."""
        folder = self.out / "obstacles"
        folder.mkdir(parents=True, exist_ok=True)
        ensemble = self._ensemble("obstacles", self.obstacle_arms, keep_logs=1)
        logs = self._run_zero(ensemble, self.obstacle_arms, folder)
        figures.ensemble_bands(ensemble, folder / "ensemble.png")
        if logs:
            figures.trails_side_by_side(logs, folder / "trails.png")
            figures.unseen_per_arm(ensemble, folder / "unseen.png")
            self._video("obstacles", logs, folder)
        else:
            self.say("obstacles: run 0 failed in an arm; its trails and video are not drawn")
        return {arm.name: arm_summary(ensemble, arm.name) for arm in self.obstacle_arms}

    def _run_zero(self, ensemble: Ensemble, arms, folder: Path) -> dict:
        """Run 0's log of every arm, saved into ``folder``; {} where some arm's failed."""
        logs = {arm: runs[0].log for arm, runs in ensemble.runs.items()
                if runs and runs[0].index == 0}
        if len(logs) < len(arms):
            return {}
        with signals.held():
            for arm, log in logs.items():
                log.save(folder / f"{arm}-run0")
        return logs

    def _video(self, name: str, logs: dict, folder: Path) -> None:
        """Run 0 of every arm side by side (``side_by_side.mp4``), unless videos are off."""
        from mjtrack.render import EpisodeVideo

        if not self.video:
            return
        video = EpisodeVideo(list(logs.values()), size=self.video_size, labels=list(logs))
        started = time.perf_counter()
        bar = self.progress(f"{name} video", video.n_frames) if self.progress else None
        try:
            with signals.undisguised():
                video.write(folder / "side_by_side.mp4",
                            progress=(lambda _: bar.update(1)) if bar else None)
        finally:
            if bar is not None:
                bar.close()
        self.timings[f"{name} video"] = time.perf_counter() - started

    def exp2(self) -> dict:
        folder = self.out / "exp2"
        folder.mkdir(parents=True, exist_ok=True)
        ensemble = self._ensemble("exp2", self.arms)
        figures.ensemble_bands(ensemble, folder / "ensemble.png")
        return {arm.name: arm_summary(ensemble, arm.name) for arm in self.arms}

    def tradeoff(self) -> dict:
        folder = self.out / "tradeoff"
        folder.mkdir(parents=True, exist_ok=True)
        scale = scenarios.load(SCENARIOS["tradeoff"]).failure_scale
        ensemble = self._ensemble("tradeoff", tradeoff_arms(self.deltas, scale))
        curves = tradeoff_curves(ensemble, self.deltas)
        figures.tradeoff(curves, folder / "tradeoff.png")
        return curves

    def run(self, which) -> dict:
        """Run ``which`` (names from EXPERIMENTS, or "all"); write and return summary.json."""
        chosen = list(EXPERIMENTS) if "all" in which else list(dict.fromkeys(which))
        unknown = sorted(set(chosen) - set(EXPERIMENTS))
        if unknown:
            raise InputError("experiment", f"unknown {unknown}; choose from "
                                           f"{[*EXPERIMENTS, 'all']}")
        self.out.mkdir(parents=True, exist_ok=True)
        with outputs.locked(self.out):
            outputs.clear_stale(self.out)
            started = time.perf_counter()
            summary = {}
            for name in chosen:
                try:
                    summary[name] = getattr(self, name)()
                except KeyboardInterrupt:
                    if summary:  # Ctrl-C keeps the experiments finished before it
                        with signals.held():
                            self._write(summary, chosen, started, interrupted=name)
                    raise
            with signals.held():
                self._write(summary, chosen, started, interrupted=None)
        return summary

    def _write(self, summary: dict, chosen: list, started: float, interrupted) -> None:
        summary["meta"] = {
            "experiments": chosen, "interrupted": interrupted,
            "seeds": {name: DEFAULT_SEEDS[name] if self.seeds is None else self.seeds
                      for name in chosen},
            "steps": self.steps, "tradeoff_deltas": list(self.deltas), "rho3": self.rho3,
            "workers": self.workers, "dask": self.dask,
            "wall_s": time.perf_counter() - started,
            "timings_s": self.timings,
            **provenance.record([arm.controller for arm in (*self.arms, *self.obstacle_arms)],
                                bool(self.dask)),
        }
        outputs.write_text(self.out / "summary.json", textio.dumps(summary, indent=1) + "\n")
        report.reproduction(self.out, summary)
