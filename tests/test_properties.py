"""Property-based tests (Hypothesis) of the contract of issue 11 on generated input: scenario
dicts, step files, command lines and faulty plug-in controllers. Whatever is generated, the
answer is one line ``mjtrack: error: …`` and exit 2, or a valid answer: never a traceback,
never NaN or Infinity in the JSON, never ``optimal`` with an x that is not admissible."""

import copy
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import DATA
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from mjtrack.controllers.base import STATUSES, Controller, Solution

import mjtrack.experiments.reproduce
import mjtrack.sim.episode
from mjtrack import scenario as scenarios
from mjtrack.cli import main
from mjtrack.errors import InputError
from mjtrack.model.problem import StepProblem
from mjtrack.textio import dumps

STEP = DATA / "paper-exp1-step0.json"
SCALE = float(os.environ.get("MJTRACK_HYPOTHESIS_SCALE", "1"))
"""Multiplies every test's examples: 1 in the suite (about 10 s), more for a longer hunt."""
SETTINGS = {"deadline": None, "database": None,
            "suppress_health_check": [HealthCheck.function_scoped_fixture, HealthCheck.too_slow]}


def examples(count: int) -> int:
    return max(1, int(count * SCALE))


LEAVES = st.one_of(
    st.integers(-5, 5),
    st.integers(-10**40, 10**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 0.5, 1e300, -1e300, 1e-300, 2**63, 1e9, 1e10, 150, 1e6]),
    st.text(max_size=6),
    st.none(),
    st.booleans(),
)
FACTORS = st.sampled_from([0.0, -1.0, 1e-300, 1e-9, 0.5, 2.0, 10.0, 1e3, 1e6, 1e9, 1e12,
                           1e300, float("inf"), float("nan")])
VALUES = st.recursive(
    LEAVES, lambda inner: st.lists(inner, max_size=4)
    | st.dictionaries(st.text(max_size=4), inner, max_size=3), max_leaves=12)


def paths(node, prefix=()):
    """Every path (keys and indices) into a nested document."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for key, value in node.items():
            out += paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            out += paths(value, (*prefix, index))
    return out


@st.composite
def mutated(draw, base):
    """``base`` with one to three of its entries replaced, deleted or joined by a stray key."""
    data = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        where = draw(st.sampled_from(paths(data) or [()]))
        if not where:
            break
        parent = data
        try:
            for key in where[:-1]:
                parent = parent[key]
            action = draw(st.sampled_from(["scale", "scale", "replace", "delete", "add"]))
            old = parent[where[-1]]
            if action == "scale" and isinstance(old, int | float) and not isinstance(old, bool):
                parent[where[-1]] = type(old)(old * draw(FACTORS)) if isinstance(
                    old, float) else draw(st.sampled_from([old * 10**k for k in range(0, 13, 3)]
                                                          + [0, -old, old + 1]))
            elif action in ("scale", "replace"):
                parent[where[-1]] = draw(VALUES)
            elif action == "delete":
                del parent[where[-1]]
            elif isinstance(parent, dict):
                parent[draw(st.text(min_size=1, max_size=5))] = draw(VALUES)
        except (KeyError, IndexError, TypeError):
            continue
    return data


def on_step_file(command: str, data) -> int:
    """``mjtrack COMMAND FILE``'s exit status, FILE a temporary step file holding ``data``."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "step.json"
        path.write_text(json.dumps(data))
        return main([command, str(path)])


def contract(code: int, captured, *, answers_on_success=None) -> list:
    """The shared assertions; returns the answers parsed from standard output."""
    event(f"exit {code}")
    assert "Traceback" not in captured.err
    assert code in (0, 1, 2), (code, captured.err)
    if code == 2:
        lines = captured.err.strip().splitlines()
        assert lines and all(line.startswith("mjtrack: error: ") for line in lines), captured.err
    answers = []
    if answers_on_success is not None:
        for line in captured.out.strip().splitlines():
            answers.append(json.loads(line, parse_constant=_no_constant))
    return answers


def _no_constant(name):
    raise AssertionError(f"{name} in the JSON output")


def admissible(problem: StepProblem, x) -> bool:
    """Independently of the controller contract's code: N×2, finite, each robot within d_m."""
    x = np.asarray(x, dtype=float)
    return (x.shape == problem.robots.shape and bool(np.all(np.isfinite(x)))
            and bool(np.all(np.hypot(*(x - problem.robots).T)
                            <= problem.params.d_m * (1 + 1e-7) + 1e-7)))


SCENARIO = yaml.safe_load(scenarios.resolve("paper-exp1").read_text())
STEP_DICT = json.loads(STEP.read_text())


@settings(max_examples=examples(400), **SETTINGS)
@given(mutated(SCENARIO))
def test_scenario_dicts_load_or_name_a_field(data):
    try:
        sc = scenarios.from_dict(data)
    except InputError as error:
        assert str(error)
        event("refused")
        return
    event("accepted")
    problem = sc.team_model().problem(sc.robot_starts(), sc.gamma_deploy(), sc.target_starts(),
                                      np.tile(sc.initial_cov * np.eye(2), (sc.n_targets, 1, 1)))
    evaluation = problem.evaluate(problem.robots)
    assert np.isfinite(evaluation.objective) and np.all(np.isfinite(evaluation.trace_P))


@settings(max_examples=examples(150), **SETTINGS)
@given(data=mutated(SCENARIO))
def test_scenario_files_checked_by_the_cli(data, capsys):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "s.yaml"
        path.write_text(yaml.safe_dump(data, allow_unicode=True))
        code = main(["check", str(path)])
    captured = capsys.readouterr()
    contract(code, captured)
    assert code in (0, 2)
    if code == 0:
        assert "a valid scenario" in captured.out


@settings(max_examples=examples(300), **SETTINGS)
@given(data=mutated(STEP_DICT))
def test_step_files_evaluated_by_the_cli(data, capsys):
    code = on_step_file("step-eval", data)
    captured = capsys.readouterr()
    answers = contract(code, captured, answers_on_success=True)
    assert code in (0, 2)
    assert len(answers) == (1 if code == 0 else 0)


@settings(max_examples=examples(150), **SETTINGS)
@given(data=mutated(STEP_DICT), controller=st.sampled_from(["scp", "hold"]))
def test_step_files_solved_by_the_cli(data, controller, capsys):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "step.json"
        path.write_text(json.dumps(data))
        code = main(["solve-step", str(path), "--controller", controller])
        problem = StepProblem.load(path) if code != 2 else None
    captured = capsys.readouterr()
    answers = contract(code, captured, answers_on_success=True)
    if code == 2:
        assert answers == []
        return
    (answer,) = answers
    assert answer["status"] in STATUSES
    assert (code == 1) == (answer["status"] == "controller_error")
    if answer["status"] != "controller_error":
        assert admissible(problem, answer["x"])


WORDS = st.sampled_from([
    "check", "step-eval", "solve-step", "run", "render", "reproduce", "controllers",
    "scenarios", "bogus", "paper-exp1", "paper-exp2", str(STEP), "missing.json", "x.yaml",
    "--controller", "scp", "hold", "faulty_controllers:Raises", "nope:Nope", "--steps",
    "--seed", "--out", "--fps", "--size", "--trail", "--speed", "--seeds", "--workers",
    "--dask", "--deltas", "--no-risk", "--dump-step", "--labels", "--side-by-side",
    "--debug", "exp1", "tradeoff", "all", "0", "1", "-1", "2", "1e11", "nan", "inf",
    "100000000000", "64x48", "0x0", "100000x100000", "tcp://h:p", "tcp://localhost:1", "",
    "\x00", "../../x", "-", "--",
])


NUMBERS = st.one_of(st.integers(-3, 10**12).map(str), st.floats().map(repr),
                    st.sampled_from(["1e11", "nan", "inf", "-0", "0x10", "", "1_000", "٣"]))
SIZES = st.one_of(st.sampled_from(["64x48", "1280x720", "0x0", "65x48", "100000x100000",
                                   "x", "64X48", "64x48x2", "-64x48", "9" * 40 + "x2"]),
                  st.text(max_size=8))
VIDEO = st.sampled_from(["--fps", "--speed", "--trail"]).flatmap(
    lambda flag: NUMBERS.map(lambda value: [flag, value])) | SIZES.map(lambda v: ["--size", v])


@st.composite
def command_lines(draw):
    """A command and options drawn from what that command takes, with hostile values."""
    command = draw(st.sampled_from(["check", "step-eval", "solve-step", "run", "render",
                                    "reproduce"]))
    files = st.sampled_from([str(STEP), "paper-exp1", "paper-exp2", "missing.json", "x.yaml",
                             "/", "\x00", "a" * 300])
    options = {
        "check": st.just([]), "step-eval": st.just([]),
        "solve-step": st.sampled_from(["scp", "hold", "faulty_controllers:NanX", "x:",
                                       ":", "nope"]).map(lambda c: ["--controller", c]),
        "run": st.one_of(
            st.sampled_from(["--steps", "--seed", "--dump-step"]).flatmap(
                lambda flag: NUMBERS.map(lambda value: [flag, value])),
            st.sampled_from([["--no-risk"], ["--out", "out/run"], ["--out", "/proc/x"],
                             ["--controller", "hold"], ["--controller", "bad:Bad"]])),
        "render": st.one_of(VIDEO, st.sampled_from([["--side-by-side"], ["--out", "v.mp4"],
                                                    ["--labels", "a", "b"]])),
        "reproduce": st.one_of(
            st.sampled_from(["--seeds", "--workers", "--steps", "--deltas"]).flatmap(
                lambda flag: NUMBERS.map(lambda value: [flag, value])),
            st.text(max_size=12).map(lambda address: ["--dask", address]),
            SIZES.map(lambda v: ["--size", v]), st.just(["--out", "/proc/x"])),
    }[command]
    if command == "reproduce":
        positional = draw(st.lists(st.sampled_from(["exp1", "exp2", "tradeoff", "all", "x"]),
                                   min_size=1, max_size=2))
    elif command == "render":
        positional = draw(st.lists(st.sampled_from(["NOWHERE", "log", "/"]), min_size=1,
                                   max_size=2))
    elif command == "run":
        positional = [draw(files)]
    else:
        positional = draw(st.lists(files, min_size=1, max_size=3))
    extra = [word for group in draw(st.lists(options, max_size=3)) for word in group]
    return [command, *positional, *extra]


@settings(max_examples=examples(250), **SETTINGS)
@given(argv=st.one_of(command_lines(), st.lists(WORDS, min_size=0, max_size=7)))
def test_command_lines(argv, capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)

    def short_run(scenario, controller, name="", progress=None):
        return real_run(scenario.with_options(steps=1), controller, name)

    def no_reproduction(self, which):
        raise InputError("reproduce", "stopped by the test before any ensemble ran")

    monkeypatch.setattr(mjtrack.sim.episode, "run_episode", short_run)
    monkeypatch.setattr(mjtrack.experiments.reproduce.Reproduction, "run", no_reproduction)
    if "run" in argv[:1]:
        argv = [*argv, "--quiet"]
        argv = [word for word in argv if word != "--render"]
    code = main(argv)
    captured = capsys.readouterr()
    contract(code, captured)
    if argv[:1] in (["step-eval"], ["solve-step"]):
        for line in captured.out.strip().splitlines():
            json.loads(line, parse_constant=_no_constant)


real_run = mjtrack.sim.episode.run_episode

EXCEPTIONS = st.sampled_from([ValueError, RuntimeError, ZeroDivisionError, SystemExit,
                              RecursionError, TypeError, np.linalg.LinAlgError, MemoryError])
PROBLEM = StepProblem.load(STEP)
X0 = PROBLEM.robots


def candidate_x():
    within = st.lists(st.floats(-0.23, 0.23), min_size=4, max_size=4).map(
        lambda v: X0 + np.reshape(v, (2, 2)))
    anything = st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=4,
                        max_size=4).map(lambda v: X0 + np.reshape(v, (2, 2)))
    shapes = st.integers(0, 5).flatmap(
        lambda n: st.lists(st.floats(-1, 1), min_size=n, max_size=n)).map(np.array)
    return st.one_of(within, anything, shapes, VALUES)


@st.composite
def behaviours(draw):
    kind = draw(st.sampled_from(["solution", "solution", "solution", "raise", "other"]))
    if kind == "raise":
        return ("raise", draw(EXCEPTIONS))
    if kind == "other":
        return ("return", draw(VALUES))
    return ("return", Solution(
        x=draw(candidate_x()),
        iterations=draw(st.one_of(st.integers(0, 100), LEAVES)),
        solver_error=draw(st.one_of(st.booleans(), LEAVES)),
        max_iterations=draw(st.one_of(st.booleans(), LEAVES)),
        diagnostics=draw(st.one_of(st.dictionaries(st.text(max_size=3), VALUES, max_size=3),
                                   st.just({"a": np.eye(2), "o": object()}))),
    ))


@settings(max_examples=examples(400), **SETTINGS)
@given(behaviours())
def test_faulty_plugins_are_reported_never_trusted(behaviour):
    action, value = behaviour

    class Generated(Controller):
        def solve(self, problem):
            if action == "raise":
                raise value("generated fault")
            return value

    result = Generated(2, 2).plan(PROBLEM)
    text = dumps(result.to_json("generated"))
    answer = json.loads(text, parse_constant=_no_constant)
    assert answer["status"] in STATUSES
    event(answer["status"])
    given_x = getattr(value, "x", None) if isinstance(value, Solution) else None
    trusted = (isinstance(value, Solution) and isinstance(
        value.iterations, int | np.integer) and not isinstance(value.iterations, bool)
        and value.iterations >= 0 and _array_or_none(given_x) is not None
        and admissible(PROBLEM, _array_or_none(given_x)))
    if result.status == "controller_error":
        assert np.array_equal(result.x, X0) and result.error
        assert not trusted or _flag_error(value)
    else:
        assert trusted and np.array_equal(result.x, _array_or_none(given_x))
    assert np.array_equal(PROBLEM.robots, X0)


def _array_or_none(x):
    if x is None or isinstance(x, str | bytes):
        return None
    try:
        if np.ma.is_masked(x) or np.asarray(x).dtype.kind == "c":
            return None
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError, OverflowError):
        return None


def _flag_error(solution) -> bool:
    """Whether bool() of the solution's flags fails (a malformed Solution)."""
    try:
        bool(solution.solver_error), bool(solution.max_iterations)
    except Exception:  # noqa: BLE001
        return True
    return False


@pytest.fixture(autouse=True)
def _quiet_numpy():
    with np.errstate(all="ignore"):
        yield
