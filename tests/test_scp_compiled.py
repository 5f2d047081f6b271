"""The compiled scp step (controllers.scp_kernel) against its Python reference loop, against
the answers of the scp the compiled step replaced (the Python loop on OSQP, kept as
``compiled=False``), against SNOPT, and the compile cost kept out of users' way."""

import json
import os
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from conftest import snopt_reference
from mjtrack.controllers.scp import ExactSCPController, SCPController

from mjtrack import controllers
from mjtrack.model.problem import StepProblem

DATA = Path(__file__).parent / "data"
STEPS = sorted((DATA / "episode-steps").glob("*.json"))
SNOPT_FILE = DATA / "episode-steps-snopt.json"
"""SNOPT's objective and max_violation on each step file, recorded by running this module as
a script (:func:`snopt_reference`), so that the test does not need drake."""
STOPS_SHORT = {"paper-exp2-norisk-s0-t0135-base.json"}
"""Where the SCP stops short of SNOPT: both backends stop converged (their QP predicts no
decrease left) at 0.165290 while SNOPT reaches 0.165212, and the cvxpy reference, on another
path, creeps on towards it (0.165269 at its 100-iteration limit, 0.165219 after 400); the scp
they replaced stops at 0.165310. Held to the scp it replaced only."""


@cache
def snopt_answers() -> dict:
    return json.loads(SNOPT_FILE.read_text())


def tolerance(value: float) -> float:
    return 1e-6 * max(1.0, abs(value))


def plan(problem, **options):
    return SCPController(problem.n_robots, problem.n_targets, **options).plan(problem)


def test_the_step_files_cover_every_scenario_and_arm():
    names = [path.name for path in STEPS]
    for scenario in ("paper-exp1", "paper-exp2", "team-30x10"):
        for arm in ("risk", "norisk", "robotrisk"):
            assert sum(name.startswith(f"{scenario}-{arm}-") for name in names) >= 2
    assert set(snopt_answers()) == set(names)


@pytest.mark.parametrize("path", STEPS, ids=lambda p: p.stem)
def test_compiled_exact_backend_is_its_python_loop(path):
    """Same QP solver (DAQP), same iteration: the compiled step and the Python loop agree to
    rounding (the kernels' terms agree with numpy's to 1e-12, so no step decides apart)."""
    problem = StepProblem.load(path)
    compiled = plan(problem, backend="daqp")
    reference = plan(problem, backend="daqp", compiled=False)
    assert compiled.status == reference.status
    assert compiled.iterations == reference.iterations
    assert compiled.diagnostics["qp_solves"] == reference.diagnostics["qp_solves"]
    assert np.max(np.abs(compiled.x - reference.x)) <= 1e-9
    assert abs(compiled.evaluation.objective - reference.evaluation.objective) <= 1e-12 * max(
        1.0, abs(reference.evaluation.objective))


@pytest.mark.parametrize("backend", ["osqp", "daqp"])
@pytest.mark.parametrize("path", STEPS, ids=lambda p: p.stem)
def test_never_worse_than_the_scp_it_replaced_nor_than_snopt(path, backend):
    problem = StepProblem.load(path)
    compiled = plan(problem, backend=backend)
    before = plan(problem, backend="osqp", compiled=False).evaluation.objective
    objective = compiled.evaluation.objective
    assert objective <= before + tolerance(before)
    snopt = snopt_answers()[path.name]
    if snopt["max_violation"] <= 1e-7 and path.name not in STOPS_SHORT:
        assert objective <= snopt["objective"] + tolerance(snopt["objective"])
        assert compiled.evaluation.max_violation <= 1e-7
    assert compiled.status in ("optimal", "unobservable", "infeasible_start")


@pytest.mark.parametrize("path", STEPS[::4], ids=lambda p: p.stem)
def test_both_backends_agree_with_the_cvxpy_reference(path):
    problem = StepProblem.load(path)
    reference = plan(problem, backend="cvxpy").evaluation.objective
    for backend in ("osqp", "daqp"):
        objective = plan(problem, backend=backend).evaluation.objective
        assert objective <= reference + tolerance(reference)


def test_scp_exact_is_registered_and_runs_daqp_compiled():
    controller = controllers.create("scp-exact", 2, 2)
    assert isinstance(controller, ExactSCPController)
    assert controller.backend == "daqp" and controller.compiled
    assert controllers.create("scp", 2, 2).backend == "osqp"
    with pytest.raises(ValueError, match="backend"):
        SCPController(2, 2, backend="gurobi")
    with pytest.raises(ValueError, match="cvxpy"):
        SCPController(2, 2, backend="cvxpy", compiled=True)


def _python(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, **env}, timeout=600, check=False)


def test_commands_that_solve_nothing_never_import_numba(tmp_path):
    step = DATA / "paper-exp1-step0.json"
    code = ("import sys\nfrom mjtrack.cli import main\n"
            f"for argv in (['scenarios'], ['check', {str(step)!r}, 'paper-exp1'],\n"
            f"             ['step-eval', {str(step)!r}], ['controllers']):\n"
            "    assert main(argv) == 0, argv\n"
            "assert 'numba' not in sys.modules, 'numba imported'\n")
    result = _python(code)
    assert result.returncode == 0, result.stderr


def test_a_fresh_process_loads_the_kernels_from_the_cache():
    """Once compiled (by this test session's first scp), another process — an ensemble
    worker, say — loads the kernels from numba's cache without compiling, and says nothing."""
    plan(StepProblem.load(DATA / "paper-exp1-step0.json"))
    code = ("from mjtrack.controllers import compiled, scp_kernel\n"
            "compiled.warm()\n"
            "stats = scp_kernel.scp_step.stats\n"
            "assert not stats.cache_misses and stats.cache_hits, stats\n")
    result = _python(code)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


if __name__ == "__main__":
    SNOPT_FILE.write_text(json.dumps(snopt_reference(STEPS), indent=1) + "\n")


def test_scp_exact_from_the_command_line(capsys):
    from mjtrack.cli import main

    step = str(DATA / "paper-exp1-step0.json")
    answers = {}
    for name in ("scp", "scp-exact"):
        assert main(["solve-step", step, "--controller", name]) == 0
        answers[name] = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert answers["scp-exact"]["controller"] == "scp-exact"
    assert answers["scp-exact"]["status"] == answers["scp"]["status"] == "optimal"
    assert abs(answers["scp-exact"]["objective"] - answers["scp"]["objective"]) <= tolerance(
        answers["scp"]["objective"])


def test_a_cold_cache_is_announced_in_one_line(monkeypatch, capsys):
    from mjtrack.controllers import compiled

    monkeypatch.setattr(compiled, "_warm", False)
    monkeypatch.setattr(compiled, "_cached", lambda dispatcher: False)
    compiled.warm()
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and "compiling" in lines[0] and "once" in lines[0]
    compiled.warm()
    assert capsys.readouterr().err == ""


def test_an_ensemble_prepares_the_kernels_before_its_workers_start(monkeypatch):
    from mjtrack.controllers import compiled

    from mjtrack.experiments import ensemble

    calls = []
    monkeypatch.setattr(compiled, "warm", lambda: calls.append("warm"))
    ensemble.prepare([ensemble.Arm.of("a"), ensemble.Arm.of("b", controller="scp-exact"),
                      ensemble.Arm.of("c", controller="hold"),
                      ensemble.Arm.of("d", controller="no.such:Controller")])
    assert calls == ["warm", "warm"]
