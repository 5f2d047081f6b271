"""Scenario files: the bundled ones, and one clear error for each kind of bad input."""

import copy
import os

import numpy as np
import pytest
import yaml
from conftest import set_path
from hypothesis import given, settings
from hypothesis import strategies as st

from mjtrack import scenario as scenarios
from mjtrack.errors import InputError
from mjtrack.paths import nominal_trajectory, scripted_inputs


def test_bundled_scenarios_load_with_the_papers_values():
    assert {"paper-exp1", "paper-exp2"} <= set(scenarios.bundled_names())
    exp1, exp2 = scenarios.load("paper-exp1"), scenarios.load("paper-exp2")
    assert exp1.gamma_deploy().tolist() == [[1, 1, 1], [1, 1, 1]]
    assert exp2.gamma_deploy().tolist() == [[1, 1, 1], [1, 1, 1], [0, 0, 1], [1, 1, 0]]
    p1, p2 = exp1.program.parameters, exp2.program.parameters
    assert (p1.d_m, p1.d_n, p1.rho1, p1.rho2, p1.w1, p1.w2) == (0.33, 2.0, (0.5, 0.5), 0.1, 1, 100)
    assert (p2.rho1, p2.w2) == ((0.45, 0.45), 500)
    assert exp1.targets[0].risk_c == 3.0 and np.allclose(exp2.targets[0].risk_sigma, 4 * np.eye(2))
    assert exp1.substeps == 50 and exp1.steps == 150


def test_paths_follow_model_md(exp1):
    line = nominal_trajectory(exp1.targets[0], 150)
    assert np.allclose(line[10], [0.4, 0.0])
    circle = nominal_trajectory(exp1.targets[1], 200)
    assert np.allclose(np.linalg.norm(circle - [4.0, 2.0], axis=1), 1.5)
    assert np.allclose(circle[0], circle[200]) and np.allclose(circle[100], [4.0, 3.5])
    inputs = scripted_inputs(exp1.targets[1], 200, np.random.default_rng(0))
    assert np.allclose(exp1.targets[1].start + inputs.cumsum(axis=0), circle[1:])


def base():
    return yaml.safe_load(scenarios.resolve("paper-exp1").read_text())


_set = set_path


BAD = [
    ("unknown key", _set(["speed"], 1), "speed"),
    ("unknown target key", _set(["targets", 0, "colour"], "red"), "targets[0].colour"),
    ("wrong shape", _set(["robots", 0, "start"], [1, 2, 3]), "robots[0].start"),
    ("unknown sensor", _set(["robots", 0, "sensors"], ["h9"]), "robots[0].sensors[0]"),
    ("cannot observe", lambda d: _set(["robots", 1, "sensors"], ["h1"])(
        _set(["robots", 0, "sensors"], ["h1"])(d)), "robots[*].sensors"),
    ("risk peak above 1", _set(["targets", 0, "risk", "c"], 30.0), "targets[*].risk.c[0]"),
    ("sigma not SPD", _set(["targets", 0, "risk", "sigma"], [[1, 0], [0, -2]]),
     "targets[0].risk.sigma"),
    ("w not positive", _set(["sensors", 0, "w"], -1), "sensors[0].w"),
    ("lam not positive", _set(["sensors", 1, "lam"], 0), "sensors[1].lam"),
    ("c not positive", _set(["targets", 1, "risk", "c"], 0), "targets[1].risk.c"),
    ("d_m not positive", _set(["program", "d_m"], 0), "program.d_m"),
    ("horizon not integer", _set(["program", "horizon"], 2.5), "program.horizon"),
    ("NaN", _set(["program", "rho2"], float("nan")), "program.rho2"),
    ("infinity", _set(["robots", 0, "start"], [float("inf"), 0]), "robots[0].start"),
    ("period not a multiple", _set(["control_period"], 0.0333), "control_period"),
    ("robots too close", _set(["robots", 1, "start"], [-2.0, -4.0]), "robots[1].start"),
    ("path leaves the arena", _set(["targets", 0, "path", "velocity"], [1.0, 0]),
     "targets[0].path"),
    ("unknown path kind", _set(["targets", 0, "path"], {"kind": "spiral"}),
     "targets[0].path.kind"),
    ("boolean for a number", _set(["program", "w2"], True), "program.w2"),
    ("steps not an integer", _set(["steps"], "many"), "steps"),
]


@pytest.mark.parametrize(("case", "mutate", "field"), BAD, ids=[b[0] for b in BAD])
def test_bad_scenario_names_the_field(case, mutate, field):
    with pytest.raises(InputError) as caught:
        scenarios.from_dict(mutate(copy.deepcopy(base())))
    assert caught.value.field == field, str(caught.value)


def test_not_yaml_and_unknown_name(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("sensors: [unclosed\n")
    with pytest.raises(InputError, match="not valid YAML"):
        scenarios.load(path)
    with pytest.raises(InputError, match="paper-exp1"):
        scenarios.load("paper-exp3")


def test_options_override_without_mutating(exp1):
    changed = exp1.with_options(risk_aware=False, seed=5, steps=3)
    assert (changed.program.risk_aware, changed.seed, changed.steps) == (False, 5, 3)
    assert exp1.program.risk_aware and exp1.seed == 0


@pytest.mark.parametrize("options, field", [
    ({"steps": 0}, "steps"), ({"steps": 2.5}, "steps"), ({"seed": -1}, "seed"),
    ({"delta": 0.0}, "delta"), ({"failure_scale": -1.0}, "failure_scale"),
    ({"risk_aware": "yes"}, "risk_aware"), ({"steps": 100000}, "targets[0].path"),
])
def test_bad_options_name_the_field(exp1, options, field):
    with pytest.raises(InputError) as caught:
        exp1.with_options(**options)
    assert caught.value.field == field


def test_waypoint_and_random_walk_paths():
    target = scenarios.Target(
        start=(0.0, 0.0),
        path=scenarios.TargetPath(kind="waypoints", points=((1.0, 0.0), (1.0, 1.0)), speed=0.25,
                                  loop=True),
        process_noise=np.eye(2), filter_q=np.eye(2), transition=np.eye(2), risk_c=1.0,
        risk_sigma=np.eye(2))
    path = nominal_trajectory(target, 12)
    assert np.allclose(path[4], [1.0, 0.0]) and np.allclose(path[8], [1.0, 1.0])
    assert np.allclose(np.linalg.norm(np.diff(path[:8], axis=0), axis=1), 0.25)
    walk = scenarios.Target(**{**target.__dict__,
                               "path": scenarios.TargetPath(kind="random_walk", step_std=0.1)})
    steps = scripted_inputs(walk, 5000, np.random.default_rng(3))
    assert steps.std() == pytest.approx(0.1, rel=0.05)
    assert np.array_equal(steps, scripted_inputs(walk, 5000, np.random.default_rng(3)))


@settings(max_examples=60, deadline=None, database=None)
@given(option=st.sampled_from(["robot_risk", "delta", "failure_scale"]),
       value=st.floats(min_value=1e-12, max_value=1e300))
def test_run_options_accepted_give_step_files_the_step_format_accepts(option, value,
                                                                      tmp_path_factory):
    """``--robot-risk 1e300`` used to be taken by a run whose ``--dump-step`` file
    ``solve-step`` then refused (params.rho3 beyond the limit of 1e9)."""
    from mjtrack.model.problem import StepProblem

    exp1 = scenarios.load("paper-exp1")
    try:
        sc = exp1.with_options(**{option: value})
    except InputError as error:
        assert error.field == option and "limit" in error.problem
        return
    problem = sc.team_model().problem(sc.robot_starts(), sc.gamma_deploy(), sc.target_starts(),
                                      np.tile(sc.initial_cov * np.eye(2), (2, 1, 1)))
    path = tmp_path_factory.mktemp("dump") / "step.json"
    problem.save(path)
    StepProblem.load(path)


@pytest.mark.parametrize("name", ["", "  ", None, 123, b"paper-exp1"])
def test_a_scenario_that_is_no_name_nor_path_is_refused_naming_it(name):
    """'' used to be read as the folder '.' (".: no such scenario file"), and a number or
    bytes failed in pathlib with a TypeError."""
    with pytest.raises(InputError) as refused:
        scenarios.load(name)
    assert refused.value.field == "scenario" and repr(name)[:80] in refused.value.problem


def test_a_folder_named_like_a_bundled_scenario_does_not_hide_it(tmp_path, monkeypatch):
    """`mjtrack run paper-exp1 --out paper-exp1` left a folder that made the next
    `mjtrack run paper-exp1` fail with "paper-exp1: no such scenario file"."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper-exp1").mkdir()
    (tmp_path / "mine").mkdir()
    assert scenarios.load("paper-exp1").n_robots == 2
    with pytest.raises(InputError, match="is a folder, not a scenario file") as refused:
        scenarios.load("mine")
    assert refused.value.field == "mine"


def test_a_file_that_exists_but_is_no_regular_file_is_not_called_missing(tmp_path):
    """/dev/null was refused as "no such scenario file"; a missing file still is."""
    with pytest.raises(InputError, match="is not a regular file") as refused:
        scenarios.load(os.devnull)
    assert refused.value.field == os.devnull
    with pytest.raises(InputError, match="no such scenario file"):
        scenarios.load(tmp_path / "missing.yaml")
