"""Controllers: solvers of the per-step program behind one interface (see :mod:`.base`)."""

from .base import Controller, HoldController, Solution, StepResult
from .registry import build, create, get, names

__all__ = ["Controller", "HoldController", "Solution", "StepResult", "build", "create", "get",
           "names"]
