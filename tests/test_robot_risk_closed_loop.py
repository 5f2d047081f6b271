"""The per-robot risk bound in closed loop (MODEL.md §12): paper-exp1 no longer spends a robot,
and 'mjtrack run --robot-risk' carries ρ3 into the program it solves."""

import json

import numpy as np

from mjtrack import controllers
from mjtrack import scenario as scenarios
from mjtrack.cli import main
from mjtrack.sim.episode import run_episode


def lost_and_emptied(rho3, seed, steps):
    sc = scenarios.load("paper-exp1").with_options(seed=seed, steps=steps, robot_risk=rho3)
    log = run_episode(sc, controllers.create("scp", sc.n_robots, sc.n_targets), "scp")
    assert "controller_error" not in log.status
    return len(log.failures), bool(np.any(log.gamma[-1].sum(axis=1) == 0))


def test_exp1_with_the_bound_loses_fewer_sensors_and_no_robot():
    # without the bound the nearer robot drives in and loses all three sensors by step ~30
    seeds, steps = (0, 1), 60
    paper = [lost_and_emptied(None, seed, steps) for seed in seeds]
    bounded = [lost_and_emptied(0.002, seed, steps) for seed in seeds]
    assert all(emptied for _, emptied in paper)
    assert not any(emptied for _, emptied in bounded)
    assert sum(lost for lost, _ in bounded) < sum(lost for lost, _ in paper)


def test_run_cli_robot_risk_reaches_the_step_problem(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "paper-exp1", "--steps", "3", "--out", str(out), "--quiet",
                 "--robot-risk", "0.002", "--dump-step", "1"]) == 0
    step = json.loads((out / "step-0001.json").read_text())
    assert step["params"]["rho3"] == 0.002 and step["params"]["failure_scale"] == 1.0
    assert main(["run", "paper-exp1", "--steps", "3", "--out", str(tmp_path / "bad"),
                 "--quiet", "--robot-risk", "0"]) == 2
    assert "mjtrack: error: --robot-risk: must be positive" in capsys.readouterr().err
