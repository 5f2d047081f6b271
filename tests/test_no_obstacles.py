"""Without obstacles, MODEL.md §13 changes nothing: every step file in tests/data answers as it
did before obstacles existed, and a paper-exp1 run's arrays are the same, bit for bit.

The reference answers and arrays were written by this file's ``--write`` on the commit before
obstacles were added (main at fb30ac0); rewrite them only on purpose:

    python tests/test_no_obstacles.py --write

``scp`` here is its Python loop (``compiled=False``), the iteration fb30ac0's scp ran: the
compiled step answers differently by design, and is held to this loop and to SNOPT in
tests/test_scp_compiled.py. The answers of the step files added with the compiled step were
written by that loop (``--write-missing``).
"""

import json
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parent / "data"
ANSWERS = DATA / "no-obstacles-answers.json"
RUN = DATA / "no-obstacles-paper-exp1-scp.npz"
RUN_STEPS = 40
RUN_ARRAYS = ("planned", "estimate", "covariance", "predicted_mean", "predicted_cov",
              "x_start", "objective", "trace_P", "trace_Oinv", "status", "robots", "targets",
              "gamma", "delta", "states", "failures", "motion", "motion_time")
TIMINGS = ("solve_time_s", "setup_time_s")
CONTROLLERS = ("scp", "snopt")
SNOPT_RECORDED_WITH = "1.51.1"
"""The drake whose SNOPT wrote the references' ``snopt`` answers. Another release's SNOPT may
stop elsewhere (drake 1.31's, on the lowest releases pyproject.toml accepts, stops at its
iteration limit on two team-30x10 files where 1.51's converges): those answers are compared
only under this drake."""
ROBOT_RISK = 0.002


def step_files() -> list[Path]:
    return sorted([DATA / "paper-exp1-step0.json", *(DATA / "episode-steps").glob("*.json")])


def perturbed(problem) -> np.ndarray:
    """A fixed x within the move limit of x0, not x0 itself."""
    angles = np.arange(problem.n_robots) * 2.1
    return problem.robots + 0.3 * np.stack([np.cos(angles), np.sin(angles)], axis=1)


def answers() -> dict:
    return {case: answers_of(case) for case in cases()}


def cases() -> list[str]:
    """Every step file as it is, and with the per-robot risk bound of MODEL.md §12 on."""
    names = [path.relative_to(DATA).as_posix() for path in step_files()]
    return names + [f"{name} rho3={ROBOT_RISK}" for name in names]


def load_case(case: str):
    from mjtrack.model.problem import StepProblem

    name, _, rho3 = case.partition(" rho3=")
    data = json.loads((DATA / name).read_text())
    if rho3:
        data["params"]["rho3"] = float(rho3)
    return StepProblem.from_dict(data)


def create(name: str, n_robots: int, n_targets: int):
    """The controller ``name``; ``scp`` as its Python loop (see the module's docstring)."""
    from mjtrack.controllers.scp import SCPController

    from mjtrack import controllers

    if name == "scp":
        return SCPController(n_robots, n_targets, compiled=False)
    return controllers.create(name, n_robots, n_targets)


def paper_exp1_run():
    from mjtrack import scenario as scenarios
    from mjtrack.sim.episode import run_episode

    sc = scenarios.load("paper-exp1").with_options(steps=RUN_STEPS)
    return run_episode(sc, create("scp", sc.n_robots, sc.n_targets))


def without_new_fields(answer: dict) -> dict:
    """An answer less the fields obstacles added, which must be null without them."""
    for key in ("clearance", "visibility"):
        assert answer.pop(key) is None, f"{key} must be null without obstacles"
    return untimed(answer)


def untimed(answer: dict) -> dict:
    """An answer less the times in its diagnostics (OSQP's time)."""
    if "diagnostics" in answer:
        answer["diagnostics"] = {key: value for key, value in answer["diagnostics"].items()
                                 if not key.endswith("_time_s")}
    return answer


@pytest.mark.parametrize("case", cases())
def test_step_files_without_obstacles_answer_as_before(case):
    expected = json.loads(ANSWERS.read_text())[case]
    got = json.loads(json.dumps(answers_of(case)))
    for key, answer in got.items():
        if key == "snopt" and version("drake") != SNOPT_RECORDED_WITH:
            continue
        assert without_new_fields(answer) == untimed(expected[key]), f"{case}: {key}"


def answers_of(case: str) -> dict:
    from mjtrack.controllers.base import answer

    problem = load_case(case)
    entry = {"x0": answer("x0", None, problem.robots, problem.evaluate(problem.robots)),
             "perturbed": answer("x", None, perturbed(problem),
                                 problem.evaluate(perturbed(problem)))}
    for name in CONTROLLERS:
        controller = create(name, problem.n_robots, problem.n_targets)
        result = controller.plan(problem).to_json(name)
        entry[name] = {key: value for key, value in result.items() if key not in TIMINGS}
    return entry


def test_a_paper_exp1_run_without_obstacles_is_the_same_bit_for_bit():
    log = paper_exp1_run()
    with np.load(RUN) as stored:
        for name in RUN_ARRAYS:
            np.testing.assert_array_equal(getattr(log, name), stored[name], err_msg=name,
                                          strict=True)
    assert log.visible.all() and not log.contacts.any()


if __name__ == "__main__":
    if sys.argv[1:] == ["--write-missing"]:
        known = json.loads(ANSWERS.read_text())
        for case in cases():
            if case not in known:
                # as fb30ac0 wrote them: without the fields obstacles added
                known[case] = {key: without_new_fields(json.loads(json.dumps(answer)))
                               for key, answer in answers_of(case).items()}
        ANSWERS.write_text(json.dumps(known, indent=1) + "\n")
        sys.exit(0)
    if sys.argv[1:] != ["--write"]:
        sys.exit(__doc__)
    ANSWERS.write_text(json.dumps(answers(), indent=1) + "\n")
    log = paper_exp1_run()
    np.savez_compressed(RUN, **{name: getattr(log, name) for name in RUN_ARRAYS})
    print(f"wrote {ANSWERS} and {RUN}")
