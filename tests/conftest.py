import json
from pathlib import Path

import numpy as np
import pytest

import mjtrack  # noqa: F401 - before any test module imports mujoco: it picks MUJOCO_GL
from mjtrack import scenario as scenarios
from mjtrack import style

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"


def pytest_configure(config):
    config.addinivalue_line("markers", "long: a test of 15 s or more, started first")
    config.addinivalue_line("markers", "vector_figures: figures written as SVG and PDF too")


def pytest_collection_modifyitems(items):
    """The long tests first: on two workers, one that started last would leave the other idle
    for most of its length (the wheel's test, two minutes, was the last collected)."""
    items.sort(key=lambda item: item.get_closest_marker("long") is None)


@pytest.fixture(autouse=True)
def png_figures_only(request, monkeypatch):
    """Figures as PNG only in this process, except in the tests marked ``vector_figures``
    (which hold the SVG and PDF copies): the copies take most of a run's figure time, the
    PDF's TrueType subsetting above all, and the suite's other tests save hundreds."""
    if request.node.get_closest_marker("vector_figures") is None:
        monkeypatch.setattr(style, "FORMATS", (".png",))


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
