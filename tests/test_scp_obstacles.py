"""scp among obstacles (MODEL.md §13) on step files dumped from obstacle episodes
(benchmarks/generate_steps.py --obstacles: cluttered-exp1 in the three arms of ``mjtrack
reproduce obstacles``, street-grid in the same three): against SNOPT's
recorded answers, the compiled step against its Python loop, every trial and every answer
collision-free, and in closed loop."""

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from conftest import snopt_reference
from mjtrack.controllers.scp import SCPController, _clearance_rows

from mjtrack import controllers
from mjtrack import scenario as scenarios
from mjtrack.model.problem import StepProblem
from mjtrack.sim.episode import run_episode

DATA = Path(__file__).parent / "data"
STEPS = sorted((DATA / "obstacle-steps").glob("*.json"))
SNOPT_FILE = DATA / "obstacle-steps-snopt.json"
"""SNOPT's objective and max_violation on each step file, recorded by running this module as
a script (:func:`snopt_reference`), so that the test does not need drake."""
ARMS = ("cluttered-exp1-blind", "cluttered-exp1-softvis", "cluttered-exp1-program",
        "street-grid-blind", "street-grid-softvis", "street-grid-program")
SHARE_WITHIN = 0.95
"""The share of files on which scp's objective must be within 1e-6·max(1, |obj|) of SNOPT's
or better; on none may it be worse by more than 1e-3 relative."""


@cache
def snopt_answers() -> dict:
    return json.loads(SNOPT_FILE.read_text())


@cache
def answers(backend: str) -> dict:
    out = {}
    for path in STEPS:
        problem = StepProblem.load(path)
        out[path.name] = (problem, SCPController(problem.n_robots, problem.n_targets,
                                                 backend=backend).plan(problem))
    return out


def gap(objective: float, reference: float) -> float:
    return (objective - reference) / max(1.0, abs(reference))


def test_the_step_files_cover_both_scenarios_every_arm_and_broken_starts():
    names = [path.name for path in STEPS]
    for arm in ARMS:
        assert sum(name.startswith(f"{arm}-") for name in names) >= 4, arm
    assert set(snopt_answers()) == set(names)
    problems = [StepProblem.load(path) for path in STEPS]
    assert all(p.obstacles is not None for p in problems)
    assert sum(p.clearance_violation(p.robots) > 0 for p in problems) >= 2
    assert sum(p.clearance_rows.count > 0 for p in problems) >= 10


@pytest.mark.parametrize("path", STEPS, ids=lambda p: p.stem)
def test_compiled_exact_backend_is_its_python_loop(path):
    """Same QP solver (DAQP), same iteration: the compiled step and the Python loop take the
    same iterations and QP solves to the same objective, to rounding (the kernels' obstacle
    terms are the numpy model's to the last bit, f_j to 1e-16: test_kernels.py). Where the
    objective is flat along some direction, x may drift along it by more than the rounding
    (1e-9 allows for that in street-grid's few such files)."""
    problem = StepProblem.load(path)
    compiled = SCPController(problem.n_robots, problem.n_targets, backend="daqp").plan(problem)
    reference = SCPController(problem.n_robots, problem.n_targets, backend="daqp",
                              compiled=False).plan(problem)
    assert compiled.status == reference.status
    assert compiled.iterations == reference.iterations
    assert compiled.diagnostics["qp_solves"] == reference.diagnostics["qp_solves"]
    objective = reference.evaluation.objective
    assert abs(compiled.evaluation.objective - objective) <= 1e-9 * max(1.0, abs(objective))
    assert np.max(np.abs(compiled.x - reference.x)) <= (
        1e-9 if path.name.startswith("cluttered") else 1e-3)


@pytest.mark.parametrize("backend", ["osqp", "daqp"])
def test_the_objective_against_snopt_on_the_obstacle_step_files(backend):
    gaps = {name: gap(result.evaluation.objective, snopt_answers()[name]["objective"])
            for name, (_, result) in answers(backend).items()}
    values = np.array(list(gaps.values()))
    assert np.mean(values <= 1e-6) >= SHARE_WITHIN, sorted(gaps.items(), key=lambda g: -g[1])[:6]
    assert values.max() <= 1e-3, max(gaps, key=gaps.get)


@pytest.mark.parametrize("backend", ["osqp", "daqp"])
def test_every_answer_is_collision_free_where_x0_is(backend):
    """r_c kept wherever x0 keeps it (a start that breaks it ends no worse, with the least
    violation where r_c is out of reach); the hard constraints as SNOPT keeps them."""
    for name, (problem, result) in answers(backend).items():
        start = problem.clearance_violation(problem.robots)
        at_x = problem.clearance_violation(result.x)
        assert at_x <= (1e-9 if start == 0.0 else start), name
        assert result.status in ("optimal", "infeasible_start", "max_iterations"), name
        if snopt_answers()[name]["max_violation"] <= 1e-7:
            assert result.evaluation.max_violation <= 1e-7, name


@pytest.mark.parametrize("path", [p for p in STEPS if "blind" in p.name or "grid" in p.name][::3],
                         ids=lambda p: p.stem)
def test_every_trial_keeps_the_clearance_rows_its_iterate_keeps(path, monkeypatch):
    """The QP's point lies in the clearance rows' half-planes, which lie in the free space
    (sd_o is convex); the trial, pulled onto the move disc and back into them, keeps every
    row the iterate keeps: every point the iteration moves to is collision-free."""
    seen = []
    trial = SCPController._trial

    def checked(self, problem, x, lin, dx):
        out = trial(self, problem, x, lin, dx)
        rows = _clearance_rows(problem)
        if rows is not None:
            kept = lin.clearance >= rows.bound
            values = problem.clearance_constraints(out)
            assert np.all(values[kept] >= rows.bound[kept] - 1e-12)
            seen.append(int(kept.sum()))
        return out

    monkeypatch.setattr(SCPController, "_trial", checked)
    problem = StepProblem.load(path)
    SCPController(problem.n_robots, problem.n_targets, compiled=False).plan(problem)
    if _clearance_rows(problem) is not None:
        assert seen


@pytest.mark.parametrize("name, steps", [("cluttered-exp1", 150), ("street-grid", 60)])
def test_an_episode_under_scp_keeps_clear_of_every_obstacle(name, steps):
    sc = scenarios.load(name).with_options(steps=steps)
    log = run_episode(sc, controllers.create("scp", sc.n_robots, sc.n_targets))
    team = sc.team_model()
    for t in range(log.steps):
        problem = log.step_problem(t)
        start = problem.clearance_violation(problem.robots)
        assert problem.clearance_violation(log.planned[t]) <= max(1e-9, start), t
    assert not log.contacts[:, :sc.n_robots].any()
    assert set(np.unique(log.status)) <= {"optimal", "max_iterations"}
    assert team.obstacles is not None


if __name__ == "__main__":
    SNOPT_FILE.write_text(json.dumps(snopt_reference(STEPS), indent=1) + "\n")
