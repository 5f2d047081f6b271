"""Plug-in controllers that misbehave beyond ``solve`` (their warm start, their reset, the
fields of their Solution), importable as ``hostile_plugins:NAME`` (tests/ is on sys.path)."""

import sys

import numpy as np
from mjtrack.controllers import Controller, HoldController, Solution


class Custom(BaseException):
    """Neither an Exception nor SystemExit: a plug-in's own BaseException."""


class Unbooleable:
    def __bool__(self):
        raise SystemExit(9)


class ComplexX(Controller):
    def solve(self, problem):
        return Solution(x=problem.robots + 0.1j)


class MaskedX(Controller):
    """x0 with every entry masked: the mask says there is no answer."""

    def solve(self, problem):
        return Solution(x=np.ma.masked_array(problem.robots.copy(), mask=True))


class ExitingFlag(Controller):
    def solve(self, problem):
        return Solution(x=np.array(problem.robots), solver_error=Unbooleable())


class NegativeIterations(Controller):
    def solve(self, problem):
        return Solution(x=np.array(problem.robots), iterations=-5)


class RaisesCustom(Controller):
    def solve(self, problem):
        raise Custom("mine")


class RaisesGeneratorExit(Controller):
    def solve(self, problem):
        raise GeneratorExit


class LongIntDiagnostics(Controller):
    def solve(self, problem):
        return Solution(x=np.array(problem.robots), diagnostics={"n": 10**5000})


class HugeDiagnostics(Controller):
    def solve(self, problem):
        return Solution(x=np.array(problem.robots), diagnostics={"s": "x" * 10_000_000})


class WarmExits(HoldController):
    def warm_start(self, problem):
        sys.exit(4)


class WarmGeneratorExit(HoldController):
    def warm_start(self, problem):
        raise GeneratorExit


class WarmWrongShape(HoldController):
    def warm_start(self, problem):
        return np.zeros(3)


class WarmNan(HoldController):
    def warm_start(self, problem):
        return np.full(problem.robots.shape, np.nan)


class WarmString(HoldController):
    def warm_start(self, problem):
        return "north"


class WarmComplex(HoldController):
    def warm_start(self, problem):
        return problem.robots + 1j


class ResetRaises(HoldController):
    def reset(self):
        raise RuntimeError("reset broken")


class ResetExits(HoldController):
    def reset(self):
        sys.exit(5)


class CustomInInit(HoldController):
    def __init__(self, n_robots, n_targets):
        raise Custom("no team for me")


class GeneratorExitInInit(HoldController):
    def __init__(self, n_robots, n_targets):
        raise GeneratorExit


class PoisonsTheTeam(HoldController):
    """Writes into what every later step of its team reads, then holds position."""

    def solve(self, problem):
        for poison in (lambda: problem.prior_information.__setitem__(0, 0.0),
                       lambda: problem.sensors.outer_components.__setitem__(0, 0.0),
                       lambda: problem.team.sensor_terms(problem.gamma)["gain"].fill(0.0),
                       lambda: problem.team.risk_terms["sigma_inv"].fill(0.0)):
            try:
                poison()
            except (ValueError, TypeError, AttributeError):  # read-only, as they must be
                pass
        return super().solve(problem)
