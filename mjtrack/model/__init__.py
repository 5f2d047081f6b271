"""The paper's model as pure numpy functions: no simulator and no solver in here.

One module per concept (MODEL.md §1–8): :mod:`sensors`, :mod:`risk`, :mod:`tracking`,
:mod:`gramian`, :mod:`margin`, and :mod:`problem`, which holds one instance of the per-step
program and evaluates it.
"""

from mjtrack.model.problem import Evaluation, Linearisation, ProgramParameters, StepProblem
from mjtrack.model.sensors import SensorCatalogue

__all__ = ["Evaluation", "Linearisation", "ProgramParameters", "SensorCatalogue", "StepProblem"]
