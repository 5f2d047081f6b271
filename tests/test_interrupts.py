"""Ctrl-C stops a run at once, even while a native solver holds its own SIGINT handler, and
keeps the steps done (exit 130)."""

import json
import signal
import subprocess
import sys
import threading
import time

import pytest
from conftest import ROOT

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


@pytest.mark.parametrize("delay", [2.0, 2.6, 3.2])
def test_ctrl_c_during_a_run_stops_it_at_once_and_keeps_the_steps(tmp_path, delay):
    scenario = tmp_path / "long.yaml"
    scenario.write_text(LONG)
    out = tmp_path / "run"
    # a child started from Python keeps SIGINT's default disposition (a shell's background
    # job would ignore it)
    child = subprocess.Popen([sys.executable, "-m", "mjtrack.cli", "run", str(scenario),
                              "--quiet", "--out", str(out)], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    sent = time.monotonic()
    child.send_signal(signal.SIGINT)
    stdout, stderr = child.communicate(timeout=60)
    assert child.returncode == 130, (stdout, stderr)
    assert time.monotonic() - sent < 5.0
    assert "interrupted after" in stdout
    assert "Solver interrupted" not in stderr, "OSQP's own handler took the signal"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] and 0 < summary["steps"] < 20000
