"""The paper's experiments as ensembles: many seeds and arms, in parallel, aggregated."""

from mjtrack.experiments.ensemble import Arm, Ensemble, Run, RunFailure, run_ensemble, run_seed

__all__ = ["Arm", "Ensemble", "Run", "RunFailure", "run_ensemble", "run_seed"]
