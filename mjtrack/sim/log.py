"""The episode log: everything a run produced, saved as one ``episode.npz`` plus a small
``summary.json``, and loadable back into the same object."""

import json
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from mjtrack.errors import InputError
from mjtrack.model.problem import StepProblem

ARRAYS = ("robots", "targets", "planned", "estimate", "covariance", "predicted_mean",
          "predicted_cov", "gamma", "delta", "objective", "trace_P", "trace_Oinv",
          "solve_time", "physics_time", "filter_time", "controller_time", "states", "failures",
          "status", "error", "motion", "motion_time")


@dataclass
class EpisodeLog:
    """Per step t = 0..K−1 (K steps run; positions and Γ, Δ and physics states have K+1 rows,
    the last being the state after the final step).

    ``failures`` rows are (step, robot, sensor type, target); ``status`` is the controller's
    status per step (or ``controller_error``) and ``error`` its message ('' when none);
    ``objective``, ``trace_P`` (f_j) and ``trace_Oinv`` (g) are the controller's answer
    evaluated at the x it returned; ``problem_template`` is the step file of step 0, from which
    :meth:`step_problem` rebuilds any step; ``motion`` holds the full ``qpos`` at every
    velocity-command update within the control periods (at simulation times
    ``motion_time``, starting with the initial state), the motion a video replays between the
    logged states."""

    scenario: str
    controller: str
    seed: int
    risk_aware: bool
    robots: np.ndarray
    targets: np.ndarray
    planned: np.ndarray
    estimate: np.ndarray
    covariance: np.ndarray
    predicted_mean: np.ndarray
    predicted_cov: np.ndarray
    gamma: np.ndarray
    delta: np.ndarray
    objective: np.ndarray
    trace_P: np.ndarray
    trace_Oinv: np.ndarray
    solve_time: np.ndarray
    physics_time: np.ndarray
    filter_time: np.ndarray
    controller_time: np.ndarray
    states: np.ndarray
    failures: np.ndarray
    status: np.ndarray
    error: np.ndarray
    motion: np.ndarray
    motion_time: np.ndarray
    problem_template: dict
    control_period: float
    timestep: float
    interrupted: bool = False

    @property
    def steps(self) -> int:
        return len(self.planned)

    def filter_trace(self) -> np.ndarray:
        """Tr(P_j) of the filter's posterior per step and target (K×M)."""
        return np.trace(self.covariance, axis1=2, axis2=3)

    def step_problem(self, t: int) -> StepProblem:
        """The program the controller solved at step t, as a StepProblem."""
        data = dict(self.problem_template)
        data["robots"] = self.robots[t].tolist()
        data["gamma"] = self.gamma[t].astype(int).tolist()
        data["targets"] = {**data["targets"], "mean": self.predicted_mean[t].tolist(),
                           "cov": self.predicted_cov[t].tolist()}
        return StepProblem.from_dict(data)

    def summary(self) -> dict:
        first_unobservable = np.flatnonzero(self.delta <= 0)
        return {
            "scenario": self.scenario, "controller": self.controller, "seed": self.seed,
            "risk_aware": self.risk_aware, "steps": self.steps,
            "interrupted": self.interrupted,
            "failures": int(len(self.failures)),
            "final_delta": float(self.delta[-1]),
            "first_unobservable_step": (int(first_unobservable[0])
                                        if first_unobservable.size else None),
            "mean_trace_P": float(self.filter_trace().sum(axis=1).mean()) if self.steps else None,
            "statuses": {s: int(c) for s, c in zip(*np.unique(self.status, return_counts=True),
                                                   strict=True)},
            "solve_time_median_s": float(np.median(self.solve_time)) if self.steps else None,
            "step_time_s": {
                "physics": float(self.physics_time.mean()) if self.steps else None,
                "filter": float(self.filter_time.mean()) if self.steps else None,
                "controller": float(self.controller_time.mean()) if self.steps else None,
            },
        }

    def save(self, folder) -> Path:
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(folder / "episode.npz",
                            **{name: np.asarray(getattr(self, name)) for name in ARRAYS})
        meta = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ARRAYS}
        (folder / "meta.json").write_text(json.dumps(meta, indent=1) + "\n")
        (folder / "summary.json").write_text(json.dumps(self.summary(), indent=1) + "\n")
        return folder

    @classmethod
    def load(cls, folder) -> "EpisodeLog":
        folder = Path(folder)
        meta = json.loads((folder / "meta.json").read_text())
        with np.load(folder / "episode.npz", allow_pickle=False) as arrays:
            missing = [name for name in ARRAYS if name not in arrays.files]
            if missing:
                raise InputError(str(folder), f"episode.npz lacks {missing}: it was written by "
                                              "an older mjtrack; run the episode again")
            return cls(**meta, **{name: arrays[name] for name in ARRAYS})
