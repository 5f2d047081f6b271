"""Plug-in controllers that misbehave in every way the hostile-input tests try, importable
as ``faulty_controllers:NAME`` (tests/ is on sys.path under pytest)."""

import ctypes
import os
import sys

import numpy as np
from mjtrack.controllers import Controller, Solution


class Raises(Controller):
    def solve(self, problem):
        raise RuntimeError("boom")


class ReturnsNone(Controller):
    def solve(self, problem):
        return None


class NoneX(Controller):
    def solve(self, problem):
        return Solution(x=None)


class StringX(Controller):
    def solve(self, problem):
        return Solution(x="north")


class WrongShape(Controller):
    def solve(self, problem):
        return Solution(x=np.zeros(3))


class NanX(Controller):
    def solve(self, problem):
        return Solution(x=np.full(problem.robots.shape, np.nan))


class InfX(Controller):
    def solve(self, problem):
        return Solution(x=problem.robots + np.inf)


class TooFar(Controller):
    def solve(self, problem):
        return Solution(x=problem.robots + 2 * problem.move_limit[:, None])


class Mutates(Controller):
    """Moves the problem's own robots, then answers with them."""

    def solve(self, problem):
        object.__setattr__(problem, "robots", problem.robots + 100.0)
        return Solution(x=np.array(problem.robots))


class MutatesInPlace(Controller):
    def solve(self, problem):
        problem.target_mean.setflags(write=True)
        problem.target_mean[0] += 1.0
        return Solution(x=np.array(problem.robots))


class Exits(Controller):
    def solve(self, problem):
        sys.exit(3)


class RaisesBaseException(Controller):
    def solve(self, problem):
        raise BaseException("neither an Exception nor SystemExit")


class UnprintableError(Controller):
    def solve(self, problem):
        class Unprintable:
            def __str__(self):
                raise RuntimeError("no message")

        raise ValueError(Unprintable())


class ArrayDiagnostics(Controller):
    def solve(self, problem):
        return Solution(x=np.array(problem.robots),
                        diagnostics={"step": np.eye(2), "nan": float("nan")})


class ObjectDiagnostics(Controller):
    def solve(self, problem):
        return Solution(x=np.array(problem.robots), diagnostics={"solver": object()})


class BadIterations(Controller):
    def solve(self, problem):
        return Solution(x=np.array(problem.robots), iterations="many")


class FailingInit(Controller):
    def __init__(self, n_robots, n_targets):
        raise ValueError("cannot set up")

    def solve(self, problem):
        return Solution(x=np.array(problem.robots))


class ExitingInit(Controller):
    def __init__(self, n_robots, n_targets):
        sys.exit(0)

    def solve(self, problem):
        return Solution(x=np.array(problem.robots))


class Noisy(Controller):
    """Prints on standard output from Python and from C, as a solver library might."""

    def solve(self, problem):
        print("python noise")
        os.write(1, b"fd noise\n")
        ctypes.CDLL(None).printf(b"C noise\n")
        return Solution(x=np.array(problem.robots))


class Remembers(Controller):
    """Answers x0 shifted by how many problems it has seen: state carried across files."""

    def __init__(self, n_robots, n_targets):
        super().__init__(n_robots, n_targets)
        self.seen = 0

    def solve(self, problem):
        self.seen += 1
        return Solution(x=problem.robots + 0.01 * self.seen)


FAULTY_SOLVES = ("Raises", "ReturnsNone", "NoneX", "StringX", "WrongShape", "NanX", "InfX",
                 "TooFar", "Mutates", "MutatesInPlace", "Exits", "BadIterations")
