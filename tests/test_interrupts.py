"""Ctrl-C stops a run at once, even while a native solver holds its own SIGINT handler, and
keeps the steps done (exit 130)."""

import json
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import numpy.linalg
import pytest
from conftest import ROOT
from test_filter import SENSORS, hand_update, make_filter, sample

from mjtrack.signals import held

LONG = """
name: long
sensors:
  - {name: h1, h: [1, 0], w: 1.8, lam: 0.1}
  - {name: h2, h: [0, 1], w: 1.8, lam: 0.1}
  - {name: h3, h: [1, 1], w: 1.8, lam: 0.1}
robots:
  - {start: [-3.0, -4.0], sensors: [h1, h2, h3]}
  - {start: [3.0, -4.0], sensors: [h1, h2, h3]}
targets:
  - {start: [0.0, 0.0], path: {kind: circle, center: [0.0, 1.5], period: 200},
     risk: {c: 3.0, sigma: [[2, 0], [0, 2]]}}
  - {start: [4.0, 0.5], path: {kind: circle, center: [4.0, 2.0], period: 200},
     risk: {c: 3.0, sigma: [[2, 0], [0, 2]]}}
program: {d_m: 0.33, d_n: 2.0, rho1: [0.5, 0.5], rho2: 0.1, w1: 1.0, w2: 100.0, horizon: 1}
steps: 20000
"""


def test_sigint_is_held_within_the_block_and_raised_on_leaving():
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with held():
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
            time.sleep(0.05)
            reached.append("end of block")
    assert reached == ["end of block"]


def test_ctrl_c_inside_filterpys_update_is_raised_after_a_right_update(monkeypatch, rng):
    """filterpy's update wraps inv(S) in a bare ``except:``: a Ctrl-C landing there used to be
    lost, and the update went on with K = P Hᵀ ⊘ S (a run of 20,000 steps did not stop)."""
    robots = np.array([[-3.0, -4.0], [3.0, -4.0]])
    gamma = np.ones((2, 3), dtype=np.int8)
    truth = np.array([[0.2, 0.1], [4.0, 0.5]])
    filt = make_filter([[0.0, 0.0], [4.2, 0.4]], [np.eye(2), 2 * np.eye(2)])
    filt.predict()
    prior_mean, prior_cov = filt.mean.copy(), filt.cov.copy()
    z = sample(gamma, SENSORS, robots, truth, rng)
    inverse, landed = numpy.linalg.inv, []

    def ctrl_c_inside(matrix):
        if not landed:
            landed.append(True)
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
            time.sleep(0.01)  # an unblocked SIGINT is raised here, inside filterpy's try
        return inverse(matrix)

    monkeypatch.setattr(numpy.linalg, "inv", ctrl_c_inside)
    with pytest.raises(KeyboardInterrupt):
        filt.update(gamma, robots, z)
    assert landed
    for j in range(2):
        mean, cov = hand_update(prior_mean[j], prior_cov[j], z[j], gamma, robots, SENSORS)
        assert np.allclose(filt.mean[j], mean, atol=1e-12)
        assert np.allclose(filt.cov[j], cov, atol=1e-12)


def _start_run(tmp_path):
    """``mjtrack run`` of a long scenario in a child process, returned once it is stepping
    (its progress bar has counted a step), with its standard error gathered in the
    background."""
    scenario = tmp_path / "long.yaml"
    scenario.write_text(LONG)
    # a child started from Python keeps SIGINT's default disposition (a shell's background
    # job would ignore it)
    child = subprocess.Popen([sys.executable, "-m", "mjtrack.cli", "run", str(scenario),
                              "--out", str(tmp_path / "run")], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stepping, errors = threading.Event(), []

    def gather():
        for chunk in iter(lambda: child.stderr.read(64), ""):
            errors.append(chunk)
            if stepped(errors) > 0:
                stepping.set()
        stepping.set()

    threading.Thread(target=gather, daemon=True).start()
    assert stepping.wait(60), "the run never started stepping"
    return child, errors


def stepped(errors: list[str]) -> int:
    """The most steps the run's progress bar has shown so far (0 before it shows any)."""
    return max(map(int, re.findall(r"(\d+)/20000", "".join(errors))), default=0)


STEPS_AFTER_THE_SIGNAL = 500
"""How many steps past what its bar last showed a stopped run may log: the bar lags by its
refresh interval and the pipe's buffering (up to about 100 steps seen, at several hundred
steps a second), never by the thousands a lost signal runs on (counted in steps, not
seconds, so that a loaded machine does not fail it)."""


@pytest.mark.parametrize("extra", [0.1, 0.55, 1.0])
def test_ctrl_c_during_a_run_stops_it_at_once_and_keeps_the_steps(tmp_path, extra):
    child, errors = _start_run(tmp_path)
    time.sleep(extra)
    shown = stepped(errors)
    child.send_signal(signal.SIGINT)
    stdout = child.stdout.read()
    child.wait(timeout=120)
    stderr = "".join(errors)
    assert child.returncode == 130, (stdout, stderr[-2000:])
    assert "interrupted after" in stdout
    assert "Solver interrupted" not in stderr, "OSQP's own handler took the signal"
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["interrupted"] and 0 < summary["steps"] < 20000
    assert summary["steps"] <= shown + STEPS_AFTER_THE_SIGNAL, (summary["steps"], shown)
