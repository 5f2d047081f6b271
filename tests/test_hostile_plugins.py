"""Plug-in controllers that misbehave outside ``solve`` raising (issue 11's second hunt):
a warm start or reset that raises or exits, a Solution whose fields are not what they claim
(complex or masked x, a flag whose truth raises, negative iterations), diagnostics too long
to carry. Each gets an honest ``controller_error`` (or, for reset, one line before the run)
and never stops a run or reaches an answer as something other than strict JSON."""

import json

import hostile_plugins
import numpy as np
import pytest
from conftest import DATA
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from mjtrack.controllers import Controller, Solution
from mjtrack.controllers.base import DIAGNOSTICS_CHARS, MOVE_TOLERANCE

from mjtrack import scenario as scenarios
from mjtrack.cli import main
from mjtrack.errors import ControllerError
from mjtrack.model.problem import StepProblem
from mjtrack.sim.episode import run_episode

STEP = DATA / "paper-exp1-step0.json"


@pytest.fixture(scope="module")
def problem():
    return StepProblem.load(STEP)


@pytest.mark.parametrize(("name", "needle"), [
    ("ComplexX", "complex"), ("MaskedX", "masked"), ("ExitingFlag", "SystemExit: 9"),
    ("NegativeIterations", ">= 0, got -5"), ("RaisesCustom", "Custom: mine"),
    ("RaisesGeneratorExit", "GeneratorExit")])
def test_a_malformed_solution_is_a_controller_error(name, needle, problem):
    result = getattr(hostile_plugins, name)(2, 2).plan(problem)
    assert result.status == "controller_error" and needle in result.error, result.error
    assert np.array_equal(result.x, problem.robots)


@pytest.mark.parametrize("name", ["LongIntDiagnostics", "HugeDiagnostics"])
def test_diagnostics_too_long_for_an_answer_are_a_note(name, capsys):
    assert main(["solve-step", str(STEP), "--controller", f"hostile_plugins:{name}"]) == 0
    out = capsys.readouterr().out
    assert len(out) < DIAGNOSTICS_CHARS
    answer = json.loads(out)
    assert answer["status"] == "optimal" and "error" in answer["diagnostics"]


class _Given(Controller):
    """Answers whatever x the test hands it."""

    x = None

    def solve(self, problem):
        return Solution(x=self.x)


def _as_dtype(x: np.ndarray, dtype: str):
    """x converted to ``dtype`` as a plug-in might hand it over: text and bytes of the
    numbers, dates from them, a record of two fields, a boolean mask."""
    if dtype == "structured":
        out = np.zeros(x.shape[0], dtype=[("x", float), ("y", float)])
        out["x"], out["y"] = x[:, 0], x[:, 1]
        return out
    if dtype == "datetime64[s]":
        return x.astype(np.int64).astype(dtype)
    return x.astype(dtype)


REAL = ["int64", "int8", "uint16", "float16", "float32", "float64"]
NOT_REAL = ["complex128", "object", "bool", "<U32", "|S32", "datetime64[s]", "timedelta64[s]",
            "structured"]


@settings(max_examples=80, deadline=None)
@given(dtype=st.sampled_from(REAL + NOT_REAL),
       offset=hnp.arrays(np.float64, (2, 2), elements=st.floats(-1, 1, width=32)),
       imaginary=st.sampled_from([0.0, 1e-3]), mask=st.booleans())
def test_an_x_is_taken_by_what_it_is_real_numbers_or_refused(
        dtype, offset, imaginary, mask, problem):
    """Only floating and integer dtypes are answers: numpy turns text, bytes, booleans, dates,
    objects and records into floats too, and plan() believed them (40 'optimal' steps)."""
    x = problem.robots + offset * problem.params.d_m
    if dtype.startswith("complex"):
        x = x + 1j * imaginary
    x = _as_dtype(x, dtype)
    if mask:
        x = np.ma.masked_array(x, mask=np.ones(x.shape, dtype=bool) if dtype == "structured"
                               else np.eye(2, dtype=bool))
    controller = _Given(2, 2)
    controller.x = x
    result = controller.plan(problem)
    if dtype in REAL and not mask:
        exact = np.asarray(x).astype(float)
        admissible = (float(problem.move_excess(exact).max())
                      <= MOVE_TOLERANCE * max(1.0, problem.params.d_m))
    else:
        admissible = False
    if admissible:
        assert result.status != "controller_error", result.error
        assert np.array_equal(result.x, exact) and result.x.dtype == np.float64
    else:
        assert result.status == "controller_error"
        assert np.array_equal(result.x, problem.robots)
        if dtype in NOT_REAL and not mask:
            assert "number" in result.error, result.error


@pytest.mark.parametrize(("x", "needle"), [
    (lambda p: p.robots.astype(str), "x holds text, not numbers"),
    (lambda p: p.robots.astype(bytes), "x holds bytes, not numbers"),
    (lambda p: np.ones(p.robots.shape, dtype=bool), "x holds booleans, not numbers"),
    (lambda p: p.robots.astype(np.int64).astype("datetime64[D]"), "x holds dates"),
    (lambda p: p.robots.astype(object), "x holds Python objects"),
    (lambda p: [[str(v) for v in row] for row in p.robots], "x holds text")])
def test_the_issue_s_string_bytes_boolean_date_answers_are_controller_errors(x, needle, problem,
                                                                            tmp_path):
    controller = _Given(2, 2)
    controller.x = x(problem)
    result = controller.plan(problem)
    assert result.status == "controller_error" and needle in result.error, result.error


@pytest.fixture(scope="module")
def short():
    return scenarios.load("paper-exp1").with_options(steps=2)


@pytest.mark.parametrize(("name", "needle"), [
    ("WarmExits", "SystemExit: 4"), ("WarmGeneratorExit", "GeneratorExit"),
    ("WarmWrongShape", "shape (3,)"), ("WarmNan", "NaN"), ("WarmString", "a str"),
    ("WarmComplex", "real numbers")])
def test_a_broken_warm_start_is_a_controller_error_and_the_run_goes_on(name, needle, short):
    log = run_episode(short, getattr(hostile_plugins, name)(2, 2))
    assert log.steps == 2 and not log.interrupted
    assert list(log.status) == ["controller_error"] * 2
    assert all(needle in error for error in log.error), list(log.error)
    assert np.isnan(log.x_start).all(), "a refused warm start is not logged as one"


@pytest.mark.parametrize(("name", "needle"), [
    ("ResetRaises", "RuntimeError: reset broken"), ("ResetExits", "SystemExit: 5")])
def test_a_broken_reset_is_one_controller_error_before_the_run(name, needle, short):
    with pytest.raises(ControllerError, match=f"controller {name}: reset\\(\\) failed.*{needle}"):
        run_episode(short, getattr(hostile_plugins, name)(2, 2), name)


@pytest.mark.parametrize("name", ["CustomInInit", "GeneratorExitInInit"])
def test_a_constructor_raising_any_base_exception_names_the_controller(name, capsys):
    step = str(STEP)
    assert main(["solve-step", step, step, "--controller", f"hostile_plugins:{name}"]) == 1
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert captured.out == "" and len(lines) == 2, captured.err
    assert all(f"controller hostile_plugins:{name}: building it" in line for line in lines)


def test_a_plug_in_cannot_poison_what_later_steps_of_its_team_read():
    """(P_j⁻)⁻¹ and h_lᵀh_l were writable arrays: a plug-in that wrote into them changed every
    later step's program unseen by plan()'s snapshot. (The team's per-Γ and risk terms, read
    by every later step too, are read-only arrays in plain dicts: a step problem can still be
    copied and pickled.)"""
    sc = scenarios.load("paper-exp1").with_options(steps=4)
    poisoned = run_episode(sc, hostile_plugins.PoisonsTheTeam(2, 2))
    clean = run_episode(sc, hostile_plugins.HoldController(2, 2))
    assert np.array_equal(poisoned.objective, clean.objective)
    assert np.array_equal(poisoned.trace_Oinv, clean.trace_Oinv)
    assert list(poisoned.status) == list(clean.status)


@settings(max_examples=60, deadline=None)
@given(offset=hnp.arrays(np.float64, (2, 2), elements=st.floats(-1, 1)),
       gap=st.floats(0.5, 1.5))
def test_an_answer_that_breaks_spacing_where_x0_kept_it_is_never_optimal(offset, gap):
    """The status comes from the exact evaluation, not the Solution's claim: a feasible x0
    and an x closer than d_n is solver_error (solve-step said optimal, max_violation 0.45),
    and the robots hold at x0, the best admissible move left."""
    from mjtrack.generate import random_problem

    problem = random_problem(np.random.default_rng(3), 2, 2, near_start=True)
    d_n, d_m = problem.params.d_n, problem.params.d_m
    robots = np.array([[0.0, 0.0], [d_n + gap * d_m, 0.0]])
    problem = problem.team.problem(robots, problem.gamma, problem.target_mean,
                                   problem.target_cov)
    controller = _Given(2, 2)
    controller.x = robots + offset * d_m / np.sqrt(2)
    result = controller.plan(problem)
    assert problem.spacing_violation(robots) == 0.0
    if problem.spacing_violation(controller.x) > 1e-9:
        assert result.status == "solver_error" and "robots 0 and 1" in result.diagnostics["held"]
        assert np.array_equal(result.x, robots) and result.evaluation.max_violation == 0.0
    else:
        assert np.array_equal(result.x, controller.x)
        assert result.status in ("optimal", "unobservable")
