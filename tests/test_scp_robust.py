"""The scp controller on the problems episodes pose, on extreme input, and as a pure function
of its input (issues 10–12)."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import osqp
import pytest
from mjtrack.controllers import subproblem as sp
from mjtrack.controllers.scp import SCPController

from mjtrack.model.problem import StepProblem

EPISODE_STEPS = sorted((Path(__file__).parent / "data" / "episode-steps").glob("*.json"))
PAPER_STEP = Path(__file__).parent / "data" / "paper-exp1-step0.json"

def scp_for(problem, **options):
    return SCPController(problem.n_robots, problem.n_targets, **options)


def relative_gap(a: float, b: float) -> float:
    return abs(a - b) / max(1.0, abs(b))


def test_episode_step_files_cover_every_class():
    names = [path.name for path in EPISODE_STEPS]
    for kind in ("paper-exp1-risk", "paper-exp1-norisk", "paper-exp2-risk", "paper-exp2-norisk"):
        assert any(name.startswith(kind) for name in names)


STOPS_SHORT = "paper-exp2-norisk-s0-t0135-base"
"""The one step file where scp stops converged short of the reference: its QP predicts no
decrease left at 0.165290, while the cvxpy reference creeps on (0.165269 at its iteration
limit); see tests/test_scp_compiled.py."""


@pytest.mark.parametrize("path", [
    pytest.param(path, marks=pytest.mark.xfail(strict=True, reason=STOPS_SHORT))
    if path.stem == STOPS_SHORT else path for path in EPISODE_STEPS], ids=lambda p: p.stem)
def test_scp_agrees_with_the_cvxpy_reference_on_episode_steps(path):
    problem = StepProblem.load(path)
    fast = scp_for(problem).plan(problem)
    reference = scp_for(problem, backend="cvxpy").plan(problem)
    assert fast.status == reference.status
    assert relative_gap(fast.evaluation.objective, reference.evaluation.objective) <= 1e-6


def test_an_answer_does_not_depend_on_the_problems_solved_before():
    first, second = (StepProblem.load(p) for p in EPISODE_STEPS[3:5])
    alone = scp_for(second).plan(second)
    controller = scp_for(first)
    controller.plan(first)
    after = controller.plan(second)
    assert np.array_equal(alone.x, after.x)


def test_a_written_warm_start_reproduces_the_answer_of_a_controller_with_memory():
    problem = StepProblem.load(EPISODE_STEPS[3])
    controller = scp_for(problem)
    assert controller.warm_start(problem) is None
    moved = controller.plan(problem).x
    following = replace(problem, robots=moved)
    start = controller.warm_start(following)
    assert start is not None and np.all(following.move_excess(start) <= 1e-9)
    with_start = replace(following, x_start=start)
    remembered = controller.plan(with_start)
    fresh = scp_for(problem).plan(StepProblem.from_dict(json.loads(
        json.dumps(with_start.to_dict()))))
    assert np.array_equal(remembered.x, fresh.x)


def test_a_collapsed_trust_region_is_a_stall_not_an_optimum(monkeypatch):
    problem = StepProblem.load(PAPER_STEP)
    # every step the QP proposes then looks far worse than predicted: the trust region shrinks
    monkeypatch.setattr(SCPController, "_predicted_decrease", lambda self, *args: 1e9)
    result = scp_for(problem, compiled=False).plan(problem)
    assert result.status == "max_iterations"
    assert problem.max_violation(result.x) <= 1e-9


def test_an_osqp_failure_does_not_poison_the_next_problem(monkeypatch):
    problem = StepProblem.load(EPISODE_STEPS[3])
    clean = scp_for(problem, compiled=False).plan(problem)
    controller = scp_for(problem, compiled=False)
    real_run = sp.OsqpSubproblem._run

    def failing(self, settings):
        raise ValueError(7)  # how OSQP's extension reports an error code

    monkeypatch.setattr(sp.OsqpSubproblem, "_run", failing)
    broken = controller.plan(problem)
    assert broken.status == "solver_error"
    assert problem.max_violation(broken.x) <= 1e-9
    monkeypatch.setattr(sp.OsqpSubproblem, "_run", real_run)
    assert np.array_equal(controller.plan(problem).x, clean.x)


@pytest.mark.parametrize("path", EPISODE_STEPS[:4])
def test_the_extension_path_solves_as_osqps_python_interface(path):
    """OsqpSubproblem drives OSQP's extension directly; osqp.OSQP, with its own checks, given
    the same matrices and settings, must find the same QP solution bit for bit."""
    problem = StepProblem.load(path)
    controller = scp_for(problem)
    reach = controller._reach(problem)
    nu = controller._penalty(problem)
    pairs = controller._screened_pairs(problem, reach)
    lin = problem.linearise(problem.robots)
    x, _, lin, pinned = controller._start(problem, reach, nu, lin,
                                          controller._merit(problem, problem.robots, nu, lin))
    curvature = controller._objective_curvature(problem, x, lin, reach)
    data = controller._qp_data(problem, x, lin, pairs, np.zeros(problem.n_robots), reach, nu,
                               reach, curvature, pinned=pinned)
    qp = sp.OsqpSubproblem(sp.Layout(problem.n_robots, problem.n_targets,
                                     problem.has_risk_constraint, pairs))
    p_values, q, a_values, lower, upper = qp._values(data)
    qp._p_matrix.data, qp._a_matrix.data = p_values, a_values
    reference = osqp.OSQP(algebra="builtin")
    reference.setup(P=qp._p_matrix.copy(), q=q, A=qp._a_matrix.copy(), l=lower, u=upper,
                    **{**sp.OsqpSubproblem.SETTINGS, **sp.OsqpSubproblem.TIGHT})
    expected = reference.solve(raise_error=False)
    result = qp._solve(data, tight=True)
    assert result.status == str(expected.info.status)
    assert np.array_equal(result.x, expected.x) and np.array_equal(result.y, expected.y)


def test_osqp_interrupted_becomes_keyboard_interrupt(monkeypatch):
    problem = StepProblem.load(PAPER_STEP)
    real_run = sp.OsqpSubproblem._run

    def interrupted(self, settings):
        return replace(real_run(self, settings), status="interrupted")

    monkeypatch.setattr(sp.OsqpSubproblem, "_run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        scp_for(problem, compiled=False).plan(problem)


def paper_dict():
    return json.loads(PAPER_STEP.read_text())


def extreme_problems():
    d_n = paper_dict()
    d_n["params"]["d_n"] = 1e300
    far = paper_dict()
    far["robots"] = [[1e300, -1e300], [-1e300, 1e300]]
    far["targets"]["mean"] = [[1e300, 0.0], [0.0, 1e300]]
    huge_c = paper_dict()
    huge_c["risk"] = {"c": [1e200, 1e200], "sigma": [[[1e200, 0], [0, 1e200]]] * 2}
    d_m = paper_dict()
    d_m["params"]["d_m"] = 1e300
    return {"d_n": d_n, "far": far, "huge_c": huge_c, "d_m": d_m}


@pytest.mark.parametrize("case", sorted(extreme_problems()))
def test_extreme_but_valid_problems_get_an_honest_admissible_answer(case, capfd):
    problem = StepProblem.from_dict(extreme_problems()[case])
    result = scp_for(problem).plan(problem)
    assert capfd.readouterr().out == ""
    assert np.all(np.isfinite(result.x))
    assert np.all(problem.move_excess(result.x) <= 1e-9 * max(1.0, problem.params.d_m))
    if result.status == "optimal":
        assert np.isfinite(result.evaluation.objective)
    if not np.isfinite(result.evaluation.objective):
        assert result.status == "solver_error"


def test_a_looser_move_limit_is_never_worse():
    # The program is nonconvex: from x0 alone a looser limit may lead the SCP to another local
    # optimum, so each looser problem starts from the tighter one's answer (x_start), which
    # its merit descent may only improve on (up to the tie-break ε‖x − x0‖²); d_m = 1e300
    # checks that the reach cap keeps the QP in range.
    objectives = {}
    start = None
    for d_m in (0.33, 10.0, 1e300):
        data = paper_dict()
        data["params"]["d_m"] = d_m
        problem = StepProblem.from_dict(data)
        if start is not None:
            problem = problem.with_start(start)
        result = scp_for(problem).plan(problem)
        assert result.status == "optimal"
        objectives[d_m] = result.evaluation.objective
        start = result.x
    assert objectives[10.0] <= objectives[0.33] + 1e-6
    assert objectives[1e300] <= objectives[10.0] + 1e-6 * max(1.0, objectives[10.0])


def test_subproblem_refuses_data_out_of_range():
    problem = StepProblem.load(PAPER_STEP)
    controller = scp_for(problem)
    reach = problem.move_limit
    pairs = controller._screened_pairs(problem, reach)
    data = controller._qp_data(problem, problem.robots, problem.linearise(problem.robots),
                               pairs, np.zeros(2), float(reach.max()), 1e3, reach)
    data.rhs_f = np.full_like(data.rhs_f, np.nan)
    layout = sp.Layout(2, 2, problem.has_risk_constraint, pairs)
    assert not sp.OsqpSubproblem(layout).solve(data).ok


def test_x0_of_merit_zero_is_answered_without_a_qp():
    """With every slack 0 and spacing met at x0, x0 is a global optimum (merit ≥ 0 and the
    tie-break is 0 there): answered without a QP. Spacing broken at x0 keeps the QPs."""
    data = paper_dict()
    data["params"]["rho1"] = [1e6, 1e6]
    data["params"]["rho2"] = 1e6
    easy = StepProblem.from_dict(data)
    assert easy.evaluate(easy.robots).objective == 0.0
    answer = scp_for(easy).plan(easy)
    assert np.array_equal(answer.x, easy.robots)
    assert answer.diagnostics["qp_solves"] == 0 and answer.status == "optimal"
    data["robots"] = [[0.0, -4.0], [0.5, -4.0]]
    crowded = StepProblem.from_dict(data)
    answer = scp_for(crowded).plan(crowded)
    assert answer.diagnostics["qp_solves"] > 0
    assert crowded.spacing_violation(answer.x) < crowded.spacing_violation(crowded.robots)


def test_the_admm_counts_of_a_step_are_that_steps_own(monkeypatch):
    """The subproblem's counters run on across steps; each step reports its own share (the
    Python loop's OSQP subproblem; the compiled step counts per step by construction)."""
    runs = []
    original = sp.OsqpSubproblem._run

    def counted(self, settings):
        result = original(self, settings)
        runs[-1].append((self.solver.info.iter, settings is self._tight))
        return result

    monkeypatch.setattr(sp.OsqpSubproblem, "_run", counted)
    problems = [StepProblem.load(path) for path in EPISODE_STEPS[:5]]
    controller = scp_for(problems[0], compiled=False)
    for problem in problems:
        runs.append([])
        answer = controller.plan(problem)
        assert answer.diagnostics["admm_iterations"] == sum(i for i, _ in runs[-1])
        assert answer.diagnostics["tight_admm_iterations"] == sum(i for i, t in runs[-1] if t)
    assert sum(len(step) for step in runs) > 0
