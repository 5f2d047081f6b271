"""Without obstacles, MODEL.md §13 changes nothing: every step file in tests/data answers as it
did before obstacles existed, and a paper-exp1 run's arrays are the same, bit for bit, on a
machine that rounds as the one that wrote the references (see ``rounds_as_recorded``; elsewhere
within the bounds of ``differences``).

The reference answers and arrays were written by this file's ``--write`` on the commit before
obstacles were added (main at fb30ac0); rewrite them only on purpose:

    python tests/test_no_obstacles.py --write

``scp`` here is its Python loop (``compiled=False``), the iteration fb30ac0's scp ran: the
compiled step answers differently by design, and is held to this loop and to SNOPT in
tests/test_scp_compiled.py. The answers of the step files added with the compiled step were
written by that loop (``--write-missing``).
"""

import functools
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


def recorded() -> dict:
    return json.loads(ANSWERS.read_text())


@functools.cache
def rounds_as_recorded() -> bool:
    """Whether this machine's arithmetic is the references' to the last bit: every evaluation
    of every file (at x0 and at ``perturbed``) equals the recorded one bit for bit.

    numpy picks its elementary functions' kernels by CPU (on AVX-512 its exp and log are
    SVML's), so the same code evaluates the same program an ulp or two apart on another
    machine, and an iterative solver's path may branch on that: the SCP's Python loop on
    OSQP's inexact answers (the crawl the compiled step ended) and SNOPT stop elsewhere on a
    few files. There, a bit-for-bit comparison would say nothing about the code."""
    references = recorded()
    return all(without_new_fields(got) == untimed(references[case][key])
               for case in cases() for key, got in evaluations_of(case).items())


def differences(got, expected, rtol: float, path: str = "") -> list[str]:
    """Where ``got`` and ``expected`` (decoded JSON) differ: numbers by more than
    rtol·max(1, |expected|), anything else at all."""
    if isinstance(expected, dict) and isinstance(got, dict):
        if got.keys() != expected.keys():
            return [f"{path}: keys {sorted(got.keys() ^ expected.keys())}"]
        return [d for key in expected
                for d in differences(got[key], expected[key], rtol, f"{path}.{key}")]
    if isinstance(expected, list) and isinstance(got, list):
        if len(got) != len(expected):
            return [f"{path}: {len(got)} entries, recorded {len(expected)}"]
        return [d for i, (a, b) in enumerate(zip(got, expected, strict=True))
                for d in differences(a, b, rtol, f"{path}[{i}]")]
    if isinstance(expected, float) and isinstance(got, float | int):
        return [] if abs(got - expected) <= rtol * max(1.0, abs(expected)) else [
            f"{path}: {got!r}, recorded {expected!r}"]
    return [] if got == expected else [f"{path}: {got!r}, recorded {expected!r}"]


@pytest.mark.parametrize("case", cases())
def test_step_files_without_obstacles_answer_as_before(case):
    """Bit for bit where the machine rounds as the references' did. Elsewhere: every number of
    the evaluations within 1e-12 relative; each controller's status as recorded, its answer as
    feasible and its objective within 1e-4·max(1, |obj|) (the loose bound is for the few
    files whose solver path branches on an ulp; the suite-wide test below holds the rest to
    1e-6)."""
    expected = recorded()[case]
    got = {key: without_new_fields(answer) for key, answer in answers_of(case).items()
           if key != "snopt" or version("drake") == SNOPT_RECORDED_WITH}
    if rounds_as_recorded():
        for key, answer in got.items():
            assert answer == untimed(expected[key]), f"{case}: {key}"
        return
    for key in ("x0", "perturbed"):
        assert not differences(got[key], expected[key], 1e-12), f"{case}: {key}"
    for key in set(got) & set(CONTROLLERS):
        answer, reference = got[key], expected[key]
        assert answer["status"] == reference["status"], f"{case}: {key}"
        assert answer["max_violation"] <= reference["max_violation"] + 1e-9, f"{case}: {key}"
        gap = abs(answer["objective"] - reference["objective"])
        assert gap <= 1e-4 * max(1.0, abs(reference["objective"])), f"{case}: {key}"


def test_almost_every_answer_is_as_recorded_to_1e_6():
    """On a machine that rounds otherwise, at least 95% of the controllers' answers (over every
    file and both controllers) agree with the recorded ones in every field but the counts of
    the solver's path (``iterations``, ``diagnostics``), numbers to 1e-6·max(1, |recorded|):
    a change of the program would move far more of them."""
    if rounds_as_recorded():
        pytest.skip("this machine rounds as the references' did: every answer is compared "
                    "bit for bit")
    references = recorded()
    compared = agreeing = 0
    for case in cases():
        for key, answer in answers_of(case).items():
            if key not in CONTROLLERS or (key == "snopt"
                                          and version("drake") != SNOPT_RECORDED_WITH):
                continue
            compared += 1
            agreeing += not differences(point_of(without_new_fields(answer)),
                                        point_of(references[case][key]), 1e-6)
    assert agreeing >= 0.95 * compared, f"{agreeing} of {compared} answers as recorded"


def point_of(answer: dict) -> dict:
    """An answer less the counts of the path its solver took."""
    return {key: value for key, value in answer.items()
            if key not in ("iterations", "diagnostics")}


def evaluations_of(case: str) -> dict:
    """The program evaluated at x0 and at ``perturbed`` as answers, decoded from their JSON."""
    from mjtrack.controllers.base import answer

    problem = load_case(case)
    return json.loads(json.dumps({
        "x0": answer("x0", None, problem.robots, problem.evaluate(problem.robots)),
        "perturbed": answer("x", None, perturbed(problem), problem.evaluate(perturbed(problem))),
    }))


def answers_of(case: str) -> dict:
    """The evaluations and each controller's answer, decoded from their JSON, less times."""
    problem = load_case(case)
    entry = evaluations_of(case)
    for name in CONTROLLERS:
        controller = create(name, problem.n_robots, problem.n_targets)
        result = controller.plan(problem).to_json(name)
        entry[name] = {key: value for key, value in result.items() if key not in TIMINGS}
    return json.loads(json.dumps(entry))


def test_a_paper_exp1_run_without_obstacles_is_the_same_bit_for_bit():
    """Bit for bit where the machine rounds as the references' did; elsewhere every integer,
    string and NaN as recorded and every other number within 1e-9·(1 + |recorded|)."""
    log = paper_exp1_run()
    exact = rounds_as_recorded()
    with np.load(RUN) as stored:
        for name in RUN_ARRAYS:
            got, expected = getattr(log, name), stored[name]
            if exact or expected.dtype.kind != "f":
                np.testing.assert_array_equal(got, expected, err_msg=name, strict=True)
            else:
                assert got.dtype == expected.dtype, name
                np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9, err_msg=name)
    assert log.visible.all() and not log.contacts.any()


if __name__ == "__main__":
    if sys.argv[1:] == ["--write-missing"]:
        known = json.loads(ANSWERS.read_text())
        for case in cases():
            if case not in known:
                # as fb30ac0 wrote them: without the fields obstacles added
                known[case] = {key: without_new_fields(answer)
                               for key, answer in answers_of(case).items()}
        ANSWERS.write_text(json.dumps(known, indent=1) + "\n")
        sys.exit(0)
    if sys.argv[1:] != ["--write"]:
        sys.exit(__doc__)
    ANSWERS.write_text(json.dumps(answers(), indent=1) + "\n")
    log = paper_exp1_run()
    np.savez_compressed(RUN, **{name: getattr(log, name) for name in RUN_ARRAYS})
    print(f"wrote {ANSWERS} and {RUN}")
