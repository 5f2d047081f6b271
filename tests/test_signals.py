"""Faults that cost finished work (issue 22): SIGTERM and SIGHUP stop a command as Ctrl-C
does, a plug-in cannot keep Ctrl-C from being heard, a process that dies mid-run leaves its
finished steps readable, and a plug-in that kills its worker fails its own runs only."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_interrupts import LONG

from mjtrack.cli import main
from mjtrack.sim.journal import NAME, Journal
from mjtrack.sim.log import EpisodeLog

TESTS = Path(__file__).resolve().parent


def _child(args, tmp_path, **env):
    """``mjtrack ARGS`` in a child process tagged (in its environment, which its own
    children inherit) so that every process it leaves can be found."""
    tag = uuid.uuid4().hex
    environment = {**os.environ, "PYTHONPATH": str(TESTS), "MJTRACK_TEST_TAG": tag, **env}
    child = subprocess.Popen([sys.executable, "-m", "mjtrack.cli", *args], cwd=tmp_path,
                             env=environment, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    return child, tag


def _tagged(tag) -> list[int]:
    """The processes alive whose environment carries ``tag``."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if f"MJTRACK_TEST_TAG={tag}".encode() in (entry / "environ").read_bytes():
                    state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
                    if state != "Z":
                        found.append(int(entry.name))
            except OSError:
                pass
    return found


def _wait_for(child, needle, seconds=120):
    """Gather the child's standard error until ``needle`` appears in it."""
    seen, ready = [], threading.Event()

    def gather():
        try:
            for chunk in iter(lambda: child.stderr.read(64), ""):
                seen.append(chunk)
                if needle in "".join(seen[-4:]):
                    ready.set()
        except ValueError:  # the test's communicate() closed the pipe
            pass
        ready.set()

    threading.Thread(target=gather, daemon=True).start()
    assert ready.wait(seconds), f"never saw {needle!r}"
    return seen


@pytest.fixture(scope="module")
def long_scenario(tmp_path_factory):
    path = tmp_path_factory.mktemp("scenario") / "long.yaml"
    path.write_text(LONG)
    return path


@pytest.mark.parametrize(("signum", "controller"), [
    (signal.SIGTERM, "hold"), (signal.SIGHUP, "hold"),
    (signal.SIGINT, "signal_plugins:SwallowsCtrlC")])
def test_a_signal_stops_a_run_and_keeps_its_steps(signum, controller, tmp_path,
                                                 long_scenario):
    """SIGTERM or SIGHUP killed a run at once with no log; a plug-in's own SIGINT handler
    made Ctrl-C go unheard for the rest of a 20,000-step run."""
    child, _ = _child(["run", str(long_scenario), "--out", "run", "--controller", controller],
                      tmp_path)
    _wait_for(child, "/20000")
    time.sleep(1.0)
    sent = time.monotonic()
    child.send_signal(signum)
    stdout, _ = child.communicate(timeout=60)
    assert child.returncode == 128 + signum, stdout
    assert time.monotonic() - sent < 20
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["interrupted"] and 0 < summary["steps"] < 20000
    assert "interrupted after" in stdout
    assert not (tmp_path / "run" / NAME).exists(), "the journal stays beside the saved log"


def test_a_plugin_that_ends_its_process_at_step_20_leaves_19_steps(tmp_path):
    child, _ = _child(["run", "paper-exp1", "--out", "run", "--quiet", "--controller",
                       "signal_plugins:DiesAtStep20"], tmp_path)
    child.communicate(timeout=120)
    assert child.returncode == 7
    log = EpisodeLog.load(tmp_path / "run")
    assert log.steps == 19 and log.interrupted
    assert list(log.status) == ["optimal"] * 19
    assert main(["render", str(tmp_path / "run"), "--quiet", "--size", "64x48",
                 "--fps", "2"]) == 0


def test_sigterm_to_compare_leaves_no_worker_and_no_resource_tracker(tmp_path,
                                                                    long_scenario):
    """SIGTERM to reproduce or compare left its pool workers and the resource tracker
    running forever."""
    child, tag = _child(["compare", str(long_scenario), "--arm", "a=--controller hold",
                         "--seeds", "4", "--workers", "2", "--out", "out"], tmp_path)
    time.sleep(12)  # the workers are spawned and running
    assert len(_tagged(tag)) >= 3, "the pool never started"
    child.send_signal(signal.SIGTERM)
    child.communicate(timeout=60)
    assert child.returncode == 128 + signal.SIGTERM
    deadline = time.monotonic() + 10
    while _tagged(tag) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _tagged(tag) == [], "processes of the command outlived it"


@pytest.mark.long
def test_a_plugin_that_kills_its_worker_fails_its_own_runs_only(tmp_path):
    """In compare, a plug-in arm that killed its worker made the other arms' runs fail."""
    child, _ = _child(["compare", "paper-exp1", "--arm", "good=--controller hold",
                       "--arm", "bad=--controller signal_plugins:KillsItsWorker", "--seeds",
                       "3", "--steps", "3", "--workers", "2", "--out", "out", "--quiet"],
                      tmp_path)
    stdout, stderr = child.communicate(timeout=300)
    assert child.returncode == 1, stderr
    assert stdout.count("failed: RuntimeError: its worker process died") == 3, stdout
    result = json.loads((tmp_path / "out" / "compare.json").read_text())
    assert result["paper-exp1"]["good"]["seeds"] == 3
    assert result["paper-exp1"]["bad"]["seeds"] == 0
    assert result["paper-exp1"]["bad"]["failed_runs"] == 3


@pytest.mark.long
@settings(max_examples=5, deadline=None)
@given(signum=st.sampled_from([signal.SIGINT, signal.SIGTERM, signal.SIGHUP]),
       step=st.integers(1, 8))
def test_any_of_the_three_signals_at_any_step_keeps_the_steps_before_it(signum, step):
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        child, _ = _child(["run", "paper-exp1", "--out", "run", "--quiet", "--steps", "10",
                           "--controller", "signal_plugins:SignalsItself"], Path(folder),
                          SIGNUM=str(int(signum)), STEP=str(step))
        child.communicate(timeout=120)
        assert child.returncode == 128 + signum
        log = EpisodeLog.load(Path(folder) / "run")
        # the signal lands inside step STEP's solve: the steps before it are whole
        assert log.interrupted and step - 1 <= log.steps <= step


@pytest.fixture(scope="module")
def journalled(tmp_path_factory):
    """A 6-step run's journal and its saved log, for the truncation property."""
    from mjtrack.controllers import HoldController

    from mjtrack import scenario as scenarios
    from mjtrack.sim.episode import run_episode

    folder = tmp_path_factory.mktemp("journal")
    journal = Journal(folder)
    log = run_episode(scenarios.load("paper-exp1").with_options(steps=6),
                      HoldController(2, 2), journal=journal)
    journal.close()
    return (folder / NAME).read_bytes(), log


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.floats(0.0, 1.0))
def test_a_journal_cut_anywhere_reads_back_its_whole_steps_exactly(journalled, cut, tmp_path):
    """Wherever the process died (the file ends there), the log holds exactly the steps
    whose frames are whole, equal to the run's, or the folder is refused in one line."""
    from mjtrack.errors import InputError

    data, log = journalled
    folder = tmp_path / f"cut{int(cut * 1e9)}"
    folder.mkdir(exist_ok=True)
    (folder / NAME).write_bytes(data[: int(len(data) * cut)])
    try:
        recovered = EpisodeLog.load(folder)
    except InputError as error:
        assert "journal" in str(error) and "header" in str(error)
        return
    k = recovered.steps
    assert recovered.interrupted and 0 <= k <= log.steps
    for name in ("planned", "estimate", "covariance", "objective", "status", "trace_P"):
        assert np.array_equal(getattr(recovered, name), getattr(log, name)[:k])
    assert np.array_equal(recovered.robots, log.robots[: k + 1])
    if cut == 1.0:
        assert k == log.steps
