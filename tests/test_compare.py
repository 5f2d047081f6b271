"""``mjtrack compare``: compare.json against figures computed by hand from the runs' logs,
paired arms, the printed table, and bad arms refused before anything runs."""

import json
import math
import statistics

import numpy as np
import pytest

from mjtrack import scenario as scenarios
from mjtrack.cli import add_run_options, build_parser, main
from mjtrack.errors import InputError
from mjtrack.experiments.compare import Comparison, parse_arm, parse_arms, table
from mjtrack.experiments.ensemble import run_seed
from mjtrack.experiments.reproduce import ARM_FIELDS

STEPS = 5
SEEDS = 2
ARM_TEXTS = ["paper=--controller scp", "no-risk=--no-risk",
             "robot-risk=--robot-risk 0.002 --controller mjtrack.controllers.scp:SCPController"]


@pytest.fixture(scope="module")
def harsh_file(tmp_path_factory):
    """paper-exp1 with failures a thousand times likelier: robots lose all their sensors."""
    text = scenarios.resolve("paper-exp1").read_text()
    text = text.replace("name: paper-exp1", "name: harsh").replace(
        "failure_scale: 1.0", "failure_scale: 1000.0")
    path = tmp_path_factory.mktemp("scenario") / "harsh.yaml"
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def compared(tmp_path_factory, harsh_file):
    out = tmp_path_factory.mktemp("compare")
    comparison = Comparison(["paper-exp1", harsh_file], parse_arms(ARM_TEXTS, add_run_options),
                            out, seeds=SEEDS, steps=STEPS, workers=1, keep_logs=SEEDS,
                            say=lambda _: None)
    result = comparison.run()
    return comparison, result, json.loads((out / "compare.json").read_text()), out


def population_std(values):
    mean = sum(values) / len(values)
    return math.sqrt(sum((v - mean) ** 2 for v in values) / len(values))


def by_hand(log):
    n = log.robots.shape[1]
    team = [sum(np.trace(log.covariance[t, j]) for j in range(log.covariance.shape[1]))
            for t in range(log.steps)]
    per_robot = [sum(min(math.dist(log.robots[t, i], target) for target in log.targets[t])
                     for t in range(log.steps + 1)) / (log.steps + 1) for i in range(n)]
    unobservable = [t for t in range(log.steps + 1) if log.delta[t] <= 0]
    lost_robots = [i for i in range(n) if log.gamma[0, i].sum() > 0 and log.gamma[-1, i].sum() == 0]
    return {"failures": len(log.failures), "final_delta": float(log.delta[-1]),
            "mean_trace_P": sum(team) / len(team), "closest_robot_distance": min(per_robot),
            "unobservable": bool(unobservable), "loses_a_robot": bool(lost_robots)}


def test_compare_json_matches_the_runs_logs_by_hand(compared):
    comparison, result, written, out = compared
    assert written == json.loads(json.dumps(result))
    assert set(written) == {"paper-exp1", "harsh", "meta"}
    for name in ("paper-exp1", "harsh"):
        assert list(written[name]) == ["paper", "no-risk", "robot-risk"]
        assert (out / f"{name}-bands.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        for label, arm in written[name].items():
            assert set(ARM_FIELDS) | {"median_solve_ms", "failed_runs"} <= set(arm)
            logs = [run.log for run in comparison.ensembles[name].runs[label]]
            assert len(logs) == arm["seeds"] == SEEDS and arm["failed_runs"] == 0
            hand = [by_hand(log) for log in logs]
            for key in ("failures", "final_delta", "mean_trace_P", "closest_robot_distance"):
                values = [h[key] for h in hand]
                assert arm[key]["mean"] == pytest.approx(sum(values) / SEEDS, rel=1e-12)
                assert arm[key]["std"] == pytest.approx(population_std(values), abs=1e-12)
            assert arm["unobservable_runs"] == sum(h["unobservable"] for h in hand)
            assert arm["runs_losing_a_robot"] == sum(h["loses_a_robot"] for h in hand)
            times = [1e3 * t for log in logs for t in log.solve_time if math.isfinite(t)]
            assert arm["median_solve_ms"] == pytest.approx(statistics.median(times), rel=1e-12)
    assert written["harsh"]["no-risk"]["runs_losing_a_robot"] == SEEDS
    assert written["paper-exp1"]["paper"]["runs_losing_a_robot"] == 0
    meta = written["meta"]
    assert meta["seeds"] == SEEDS and meta["steps"] == STEPS
    assert meta["arms"]["robot-risk"] == {
        "controller": "mjtrack.controllers.scp:SCPController", "options": {"robot_risk": 0.002}}
    assert meta["scenarios"]["harsh"]["run_seeds"] == [run_seed(0, k) for k in range(SEEDS)]


def test_arms_run_as_their_options_say_on_paired_seeds(compared):
    comparison = compared[0]
    for name in ("paper-exp1", "harsh"):
        runs = comparison.ensembles[name].runs
        for k in range(SEEDS):
            logs = {label: runs[label][k].log for label in runs}
            assert {log.seed for log in logs.values()} == {run_seed(0, k)}
            first = logs["paper"]
            for log in logs.values():
                assert np.array_equal(log.targets, first.targets)
                assert log.steps == STEPS
            assert logs["paper"].risk_aware and not logs["no-risk"].risk_aware
            assert logs["robot-risk"].team.params.rho3 == 0.002
            assert logs["paper"].team.params.rho3 is None
        assert not np.array_equal(runs["paper"][0].log.targets, runs["paper"][1].log.targets)


def test_an_arm_takes_the_options_of_mjtrack_run():
    words = ["--controller", "snopt", "--no-risk", "--robot-risk", "0.01", "--steps", "7"]
    arm = parse_arm("x=" + " ".join(words), add_run_options)
    assert arm.controller == "snopt"
    assert dict(arm.options) == {"risk_aware": False, "robot_risk": 0.01, "steps": 7}
    run = build_parser().parse_args(["run", "paper-exp1", *words])
    assert (run.controller, run.no_risk, run.robot_risk, run.steps) == ("snopt", True, 0.01, 7)
    assert parse_arm("plain=", add_run_options).options == ()


def test_robot_risk_off_turns_a_scenarios_bound_off_in_run_and_in_an_arm(tmp_path):
    """cluttered-exp1 bundles ρ3 = 0.002 (MODEL.md §12); ``--robot-risk off`` runs it without,
    and so does an arm with it; a number still sets ρ3."""
    bundled = scenarios.load("cluttered-exp1")
    assert bundled.program.parameters.rho3 == 0.002
    arm = parse_arm("softvis=--robot-risk off", add_run_options)
    assert dict(arm.options) == {"robot_risk": "off"}
    assert arm.scenario(bundled).program.parameters.rho3 is None
    assert arm.scenario(bundled).team_model().problem(
        bundled.robot_starts(), bundled.gamma_deploy(), bundled.target_starts(),
        np.tile(np.eye(2), (2, 1, 1))).has_robot_risk_constraint is False
    assert bundled.with_options(robot_risk=0.01).program.parameters.rho3 == 0.01
    with pytest.raises(InputError, match="robot_risk: must be a positive number or 'off'"):
        bundled.with_options(robot_risk="none")
    out = tmp_path / "run"
    assert main(["run", "cluttered-exp1", "--robot-risk", "off", "--steps", "2", "--controller",
                 "hold", "--out", str(out), "--quiet"]) == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["team"]["params"]["rho3"] is None
    assert meta["config"]["program"]["parameters"]["rho3"] is None


@pytest.mark.parametrize("arms, message", [
    (["ok=--no-risk", "bad=--outt x"], "--arm bad: '--outt x': not a run option"),
    (["bad=--out x"], "--arm bad: '--out x': not a run option"),
    (["bad=--render"], "--arm bad: '--render': not a run option"),
    (["bad=--seed 3"], "--arm bad: '--seed 3': not a run option"),
    (["bad=--controller nope"], "--arm bad: controller: unknown controller 'nope'"),
    (["bad=--controller no_such_module:Cls"], "--arm bad: controller: no_such_module:Cls: "
                                              "cannot import"),
    (["bad=--robot-risk high"], "--arm bad: argument --robot-risk: must be a positive number "
                                "or 'off', got 'high'"),
    (["bad=--robot-risk Off"], "--arm bad: argument --robot-risk: must be a positive number "
                               "or 'off', got 'Off'"),
    (["bad=--robot-risk 0"], "--arm bad: --robot-risk: must be positive"),
    (["bad=--robot-risk 1e300"], "--arm bad: --robot-risk: 1e+300 exceeds the limit"),
    (["bad=--steps 0"], "--arm bad: --steps:"),
    (["bad=--no-risk 'open"], "--arm bad: cannot split"),
    (["twice=--no-risk", "twice=--controller hold"], "--arm twice: label given twice"),
    (["no label here"], "--arm no label here: expected LABEL='RUN OPTIONS'"),
    (["=--no-risk"], "--arm =--no-risk: expected LABEL='RUN OPTIONS'"),
])
def test_bad_arms_exit_2_before_anything_runs(tmp_path, capsys, arms, message):
    out = tmp_path / "out"
    argv = ["compare", "paper-exp1", "--seeds", "1", "--out", str(out), "--quiet"]
    for arm in arms:
        argv += ["--arm", arm]
    assert main(argv) == 2
    captured = capsys.readouterr()
    [line] = captured.err.strip().splitlines()
    assert line.startswith(f"mjtrack: error: {message}"), line
    assert captured.out == "" and not out.exists()


def test_cli_compare_prints_a_table_per_scenario(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["compare", "paper-exp1", "paper-exp2", "--arm", "still=--controller hold",
                 "--arm", "scp-no-risk=--no-risk --steps 2", "--seeds", "1", "--steps", "3",
                 "--workers", "1", "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    written = json.loads((out / "compare.json").read_text())
    for name in ("paper-exp1", "paper-exp2"):
        lines = printed.split(f"{name}: 1 paired seeds per arm")[1].strip().splitlines()
        assert lines[1].split()[:3] == ["arm", "sensors", "lost"]
        for row, label in zip(lines[2:4], ("still", "scp-no-risk"), strict=True):
            arm = written[name][label]
            cells = row.split("  ")
            assert cells[0] == label
            assert f"{arm['failures']['mean']:.3g} ± {arm['failures']['std']:.2g}" in row
            assert f"{arm['mean_trace_P']['mean']:.3g} ± " in row
            assert f"  {arm['runs_losing_a_robot']}/1  " in row
            assert row.rstrip().endswith(f"{arm['median_solve_ms']:.3g}")
    assert written["meta"]["arms"]["scp-no-risk"]["options"] == {"risk_aware": False,
                                                                 "steps": 2}


def test_the_table_prints_a_std_below_rounding_as_zero():
    arm = {"seeds": 3, "failed_runs": 1, "unobservable_runs": 0, "runs_losing_a_robot": 2,
           "median_solve_ms": None,
           "failures": {"mean": 3.0, "std": 0.0},
           "final_delta": {"mean": 0.318, "std": 5.6e-17},
           "mean_trace_P": {"mean": 2.68, "std": 0.0589},
           "closest_robot_distance": {"mean": None, "std": None}}
    lines = table("s", {"a": arm}).splitlines()
    assert lines[0].startswith("s: 4 paired seeds per arm")
    cells = [cell.strip() for cell in lines[2].split("  ") if cell.strip()]
    assert cells == ["a", "3 ± 0", "0.318 ± 0", "2.68 ± 0.059", "0/3", "2/3", "n/a", "n/a"]


@pytest.mark.parametrize("name", ["FailingInit", "ExitingInit"])
def test_an_arm_whose_controller_cannot_be_built_stops_before_anything_runs(tmp_path, capsys,
                                                                             name):
    out = tmp_path / "out"
    code = main(["compare", "paper-exp1", "--seeds", "1", "--out", str(out), "--quiet",
                 "--arm", "ok=", "--arm", f"mine=--controller faulty_controllers:{name}"])
    assert code == 1
    captured = capsys.readouterr()
    [line] = captured.err.strip().splitlines()
    assert line.startswith("mjtrack: error: --arm mine: controller faulty_controllers:"), line
    assert captured.out == "" and not out.exists()


def test_a_failed_run_is_written_around_and_makes_the_status_1(tmp_path, capsys):
    """Every run that finished is in compare.json; the one that raised is listed, and the
    command does not exit 0 as if all had run."""
    from test_experiments import Flaky

    Flaky.builds = 0
    out = tmp_path / "out"
    code = main(["compare", "paper-exp1", "--seeds", "3", "--steps", "3", "--workers", "1",
                 "--out", str(out), "--quiet",
                 "--arm", "flaky=--controller test_experiments:Flaky"])
    captured = capsys.readouterr()
    assert code == 1
    assert "paper-exp1: run 0 of flaky (seed" in captured.out  # as reproduce lists them
    assert "flaky controller" in captured.out
    [line] = captured.err.strip().splitlines()
    assert line == ("mjtrack: error: 1 run failed (listed above); the figures and summaries "
                    "hold the others")
    arm = json.loads((out / "compare.json").read_text())["paper-exp1"]["flaky"]
    assert arm["seeds"] == 2 and arm["failed_runs"] == 1
