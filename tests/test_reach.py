"""Each robot's own reach d_m,i (MODEL.md §14) in the program: the step file's per-robot
``params.d_m``, the move limit of the model, the controllers and the clearance rows."""

import copy
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mjtrack.controllers.base import HoldController, inadmissible, project_to_move_limit
from mjtrack.controllers.scp import SCPController

from mjtrack.errors import InputError
from mjtrack.generate import random_problem
from mjtrack.model.obstacles import Footprints, signed_distance
from mjtrack.model.problem import LEAST_VIOLATION_SLACK, StepProblem

try:
    from mjtrack.controllers.snopt import SnoptController

    SnoptController(1, 1)
    HAVE_SNOPT = True
except ImportError:
    HAVE_SNOPT = False


def far_team(reach):
    """Three robots far below two targets, each of which wants to close in: every robot's
    best move runs to the edge of its own reach."""
    problem = random_problem(np.random.default_rng(4), 3, 2, risk_aware=False)
    data = problem.to_dict()
    data["robots"] = [[-8.0, -12.0], [0.0, -12.0], [8.0, -12.0]]
    data["targets"]["mean"] = [[-2.0, 2.0], [2.0, 2.0]]
    data["params"]["d_m"] = reach
    return StepProblem.from_dict(data)


def test_a_list_of_reaches_round_trips_and_a_single_number_is_written_as_before():
    problem = far_team([0.1, 0.2, 0.33])
    assert problem.params.d_m == (0.1, 0.2, 0.33)
    assert problem.move_limit.tolist() == [0.1, 0.2, 0.33]
    again = StepProblem.from_dict(json.loads(json.dumps(problem.to_dict())))
    assert again.params == problem.params
    scalar = far_team(0.33)
    assert scalar.to_dict()["params"]["d_m"] == 0.33
    assert scalar.move_limit.tolist() == [0.33] * 3


@pytest.mark.parametrize("reach", [[0.1, 0.2], [0.1, 0.2, 0.3, 0.4], [0.1, 0.0, 0.2],
                                   [0.1, -0.2, 0.2], [0.1, True, 0.2], [0.1, "0.2", 0.2],
                                   [0.1, float("nan"), 0.2], [0.1, float("inf"), 0.2], []])
def test_bad_lists_of_reaches_are_refused_naming_the_field(reach):
    data = far_team(0.33).to_dict()
    data["params"]["d_m"] = reach
    with pytest.raises(InputError) as caught:
        StepProblem.from_dict(data)
    assert caught.value.field.startswith("params.d_m"), str(caught.value)


@settings(deadline=None, max_examples=60)
@given(st.one_of(st.floats(allow_nan=True), st.booleans(), st.text(max_size=3), st.none(),
                 st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                                    st.integers(-3, 3), st.booleans(), st.text(max_size=2)),
                          max_size=5)))
def test_any_d_m_is_either_each_robots_positive_reach_or_refused_on_one_line(value):
    data = far_team(0.33).to_dict()
    data["params"]["d_m"] = copy.deepcopy(value)
    try:
        problem = StepProblem.from_dict(data)
    except InputError as error:
        assert error.field.startswith("params.d_m")
        assert "\n" not in str(error)
        return
    limit = problem.move_limit
    assert limit.shape == (3,) and np.all(np.isfinite(limit)) and np.all(limit > 0)
    expected = value if isinstance(value, list) else [value] * 3
    assert limit.tolist() == [float(d) for d in expected]


def test_the_move_limit_the_projection_and_admissibility_are_each_robots_own():
    problem = far_team([0.1, 0.2, 0.33])
    x = problem.robots + np.array([[0.3, 0.0], [0.0, 0.3], [0.3, 0.0]])
    assert problem.move_excess(x) == pytest.approx([0.2, 0.1, -0.03], abs=1e-12)
    projected = project_to_move_limit(problem, x)
    assert np.linalg.norm(projected - problem.robots, axis=1) == pytest.approx(
        [0.1, 0.2, 0.3], rel=1e-9)
    assert inadmissible(problem, projected) == ""
    assert "robot 0's d_m = 0.1" in inadmissible(problem, x)
    assert problem.max_violation(x) == pytest.approx(0.2, abs=1e-12)


def test_hold_conforms_with_reaches_of_its_own():
    problem = far_team([0.1, 0.2, 0.33])
    assert np.array_equal(HoldController(3, 2).plan(problem).x, problem.robots)


def controllers():
    yield SCPController
    if HAVE_SNOPT:
        yield SnoptController


@pytest.mark.parametrize("cls", list(controllers()), ids=lambda c: c.name)
def test_each_robot_moves_to_the_edge_of_its_own_reach_and_no_further(cls):
    reach = [0.05, 0.2, 0.33]
    result = cls(3, 2).plan(far_team(reach))
    assert result.status == "optimal"
    moved = np.linalg.norm(result.x - far_team(reach).robots, axis=1)
    assert moved == pytest.approx(reach, rel=1e-6)


def test_scp_answers_a_list_of_equal_reaches_bit_for_bit_as_the_single_number():
    for seed in range(3):
        problem = random_problem(np.random.default_rng(seed), 3, 2, paper="exp2",
                                 near_start=True)
        data = problem.to_dict()
        data["params"]["d_m"] = [problem.params.d_m] * 3
        listed = StepProblem.from_dict(data)
        one, many = SCPController(3, 2).plan(problem), SCPController(3, 2).plan(listed)
        assert np.array_equal(one.x, many.x)
        assert one.evaluation.objective == many.evaluation.objective
        assert one.status == many.status


def test_a_clearance_out_of_a_robots_own_reach_gets_its_least_violation_row():
    """Robot 0 (reach 0.05) starts 0.2 from a disc, robot 1 (reach 0.33) 0.2 from another:
    r_c = 0.4 is out of robot 0's reach this step (its row asks sd_o ≥ 0.2 + 0.05 − 1e-6)
    and within robot 1's (its row asks r_c)."""
    problem = random_problem(np.random.default_rng(1), 2, 1, risk_aware=False)
    data = problem.to_dict()
    data["robots"] = [[0.0, 0.0], [10.0, 0.0]]
    data["obstacles"] = [{"kind": "disc", "center": [0.0, 1.2], "radius": 1.0},
                         {"kind": "disc", "center": [10.0, 1.2], "radius": 1.0}]
    data["params"]["d_m"] = [0.05, 0.33]
    problem = StepProblem.from_dict(data)
    rows = problem.clearance_rows
    bounds = dict(zip(rows.robot.tolist(), rows.bound.tolist(), strict=True))
    start = signed_distance(problem.robots, Footprints.of(discs=[((0.0, 1.2), 1.0)]))[0, 0]
    assert bounds[0] == pytest.approx(start + 0.05 - LEAST_VIOLATION_SLACK, abs=1e-12)
    assert bounds[1] == problem.params.clearance


def test_the_compiled_step_takes_each_robots_own_reach_as_its_python_loop_does():
    """Robots with reaches of their own (the checker's kind of problem, paper-exp2's
    constants): the compiled step (DAQP) and its Python loop agree to rounding, and both keep
    every robot within its own reach, some of them on its edge."""
    on_edge = 0
    for seed in range(4):
        problem = random_problem(np.random.default_rng(seed), 4, 2, paper="exp2",
                                 own_reach=True, near_start=True)
        compiled = SCPController(4, 2, backend="daqp").plan(problem)
        loop = SCPController(4, 2, backend="daqp", compiled=False).plan(problem)
        assert compiled.status == loop.status
        assert np.max(np.abs(compiled.x - loop.x)) <= 1e-9
        for answer in (compiled, loop):
            assert np.all(problem.move_excess(answer.x) <= 1e-9)
        on_edge += int(np.sum(problem.move_excess(compiled.x) > -1e-6))
    assert on_edge >= 4
