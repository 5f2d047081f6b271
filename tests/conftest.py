import json
from pathlib import Path

import numpy as np
import pytest

import mjtrack  # noqa: F401 - before any test module imports mujoco: it picks MUJOCO_GL
from mjtrack import scenario as scenarios

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture
def exp1_step_dict():
    return json.loads((DATA / "paper-exp1-step0.json").read_text())


@pytest.fixture
def exp1():
    return scenarios.load("paper-exp1")


def set_path(path, value):
    """A mutation for bad-input tables: set ``data[path[0]][path[1]]... = value``."""
    def change(data):
        node = data
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
        return data
    return change


def snopt_reference(paths) -> dict:
    """SNOPT's objective and max_violation on each step file of ``paths``, by file name (what
    the modules that hold scp to SNOPT record, run as scripts, so that their tests need no
    drake)."""
    from mjtrack import controllers
    from mjtrack.model.problem import StepProblem

    out = {}
    for path in paths:
        problem = StepProblem.load(path)
        result = controllers.create("snopt", problem.n_robots, problem.n_targets).plan(problem)
        out[path.name] = {"objective": result.evaluation.objective,
                          "max_violation": result.evaluation.max_violation}
    return out
