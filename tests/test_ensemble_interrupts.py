"""Ctrl-C stops an ensemble (in process and in the pool) with exit 130, and ``compare`` and
``reproduce`` keep what finished before it."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from conftest import ROOT
from mjtrack.controllers import HoldController
from test_interrupts import LONG

import mjtrack.experiments.ensemble as ensemble
from mjtrack.cli import main
from mjtrack.experiments.reproduce import Reproduction


class CtrlCOnFourRobots(HoldController):
    """Holds position; Ctrl-C lands in its first solve of a four-robot team."""

    solves = 0

    def solve(self, problem):
        if problem.n_robots == 4:
            CtrlCOnFourRobots.solves += 1
            raise KeyboardInterrupt
        return super().solve(problem)


def test_ctrl_c_stops_an_in_process_compare_and_keeps_the_scenarios_done(tmp_path, capsys):
    """A run cut short used to count as a run: the ensemble went on to its last run, and the
    runs' unequal lengths then failed the bands (exit 1, nothing written)."""
    CtrlCOnFourRobots.solves = 0
    out = tmp_path / "compare"
    code = main(["compare", "paper-exp1", "paper-exp2", "--arm",
                 "c=--controller test_ensemble_interrupts:CtrlCOnFourRobots", "--seeds", "2",
                 "--steps", "3", "--workers", "1", "--out", str(out), "--quiet"])
    assert code == 130
    assert "interrupted" in capsys.readouterr().err
    assert CtrlCOnFourRobots.solves == 1  # paper-exp2's first run stopped, and no other ran
    written = json.loads((out / "compare.json").read_text())
    assert set(written) == {"paper-exp1", "meta"}
    assert written["paper-exp1"]["c"]["seeds"] == 2
    assert written["meta"]["interrupted"] == "paper-exp2"


def test_ctrl_c_while_a_scenarios_figures_are_drawn_leaves_that_scenario_out(tmp_path,
                                                                             monkeypatch):
    """Its numbers used to be written beside meta.interrupted naming it, as if finished."""
    from mjtrack.experiments import compare

    drawn = []

    def ctrl_c_on_the_second(ensemble_result, path):
        drawn.append(path.name)
        if len(drawn) == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(compare.figures, "ensemble_bands", ctrl_c_on_the_second)
    out = tmp_path / "compare"
    code = main(["compare", "paper-exp1", "paper-exp2", "--arm", "still=--controller hold",
                 "--seeds", "1", "--steps", "2", "--workers", "1", "--out", str(out),
                 "--quiet"])
    assert code == 130 and drawn == ["paper-exp1-bands.png", "paper-exp2-bands.png"]
    written = json.loads((out / "compare.json").read_text())
    assert set(written) == {"paper-exp1", "meta"}
    assert written["meta"]["interrupted"] == "paper-exp2"


def test_ctrl_c_in_the_tradeoff_keeps_the_finished_experiments(tmp_path, monkeypatch):
    run_task = ensemble.run_task

    def ctrl_c_in_the_tradeoff(task):
        if task.arm.name.startswith("delta="):
            raise KeyboardInterrupt
        return run_task(task)

    monkeypatch.setattr(ensemble, "run_task", ctrl_c_in_the_tradeoff)
    reproduction = Reproduction(tmp_path, seeds=1, steps=3, deltas=(1.0,), workers=1,
                                say=lambda _: None)
    try:
        reproduction.run(["exp2", "tradeoff"])
    except KeyboardInterrupt:
        pass
    else:
        raise AssertionError("the Ctrl-C was lost")
    written = json.loads((tmp_path / "summary.json").read_text())
    assert set(written) == {"exp2", "meta"} and written["meta"]["interrupted"] == "tradeoff"
    assert written["exp2"]["risk-aware"]["seeds"] == 1


def _workers(parent: int) -> list[int]:
    found = []
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            fields = dict(line.split(":\t", 1) for line in status.read_text().splitlines()
                          if ":\t" in line)
            command = (status.parent / "cmdline").read_bytes()
        except OSError:
            continue
        if int(fields.get("PPid", "0")) == parent and b"spawn_main" in command:
            found.append(int(status.parent.name))
    return found


def _cpu_seconds(pid: int) -> float:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / 100.0


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_ctrl_c_stops_the_pools_workers_in_their_runs(tmp_path):
    """Ctrl-C to the parent alone (``kill -INT``): shutting the pool down used to wait for
    the runs in progress, here episodes of 20,000 steps."""
    scenario = tmp_path / "long.yaml"
    scenario.write_text(LONG)
    child = subprocess.Popen([sys.executable, "-m", "mjtrack.cli", "compare", str(scenario),
                              "--arm", "a=", "--seeds", "4", "--workers", "2", "--out",
                              str(tmp_path / "out"), "--quiet"], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 90
        workers: list[int] = []
        # the workers are at the end of their imports (about 1 s of CPU each) or stepping
        while len(workers) < 2 or min(map(_cpu_seconds, workers)) < 1.5:
            assert time.monotonic() < deadline and child.poll() is None, "no workers ran"
            time.sleep(0.1)
            workers = _workers(child.pid)
        child.send_signal(signal.SIGINT)
        _, stderr = child.communicate(timeout=20)
        time.sleep(0.5)
        left = [pid for pid in workers if _running(pid)]
    finally:
        child.kill()
        for pid in workers:
            if _running(pid):
                os.kill(pid, signal.SIGKILL)
    assert child.returncode == 130, stderr[-2000:]
    assert not left, "workers kept running"
