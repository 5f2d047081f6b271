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


@settings(max_examples=60, deadline=None)
@given(dtype=st.sampled_from(["int64", "int8", "float32", "float64", "complex128", "object"]),
       offset=hnp.arrays(np.float64, (2, 2), elements=st.floats(-1, 1, width=32)),
       imaginary=st.sampled_from([0.0, 1e-3]), mask=st.booleans())
def test_an_x_of_any_numeric_kind_is_taken_as_its_real_value_or_refused(
        dtype, offset, imaginary, mask, problem):
    x = problem.robots + offset * problem.params.d_m
    if dtype.startswith("complex"):
        x = x + 1j * imaginary
    x = x.astype(dtype)
    if mask:
        x = np.ma.masked_array(x, mask=np.eye(2, dtype=bool))
    controller = _Given(2, 2)
    controller.x = x
    result = controller.plan(problem)
    exact = np.asarray(x.data if mask else x).astype(complex)
    admissible = (not mask and not dtype.startswith("complex")
                  and float(problem.move_excess(exact.real).max())
                  <= MOVE_TOLERANCE * max(1.0, problem.params.d_m))
    if admissible:
        assert result.status != "controller_error", result.error
        assert np.array_equal(result.x, exact.real) and result.x.dtype == np.float64
    else:
        assert result.status == "controller_error"
        assert np.array_equal(result.x, problem.robots)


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
