"""Ensembles and the reproduction: aggregation by hand, determinism across workers and on
Dask, failed runs, and every figure and summary field of a reduced ``reproduce all``."""

import json
import math

import imageio.v2 as imageio
import numpy as np
import pytest
from mjtrack.controllers import Controller, HoldController

from mjtrack import scenario as scenarios
from mjtrack.errors import DivergenceError, InputError
from mjtrack.experiments import Arm, run_ensemble, run_seed
from mjtrack.experiments.reproduce import ARM_FIELDS, Reproduction
from mjtrack.sim.log import EpisodeLog

ARM_NAMES = ["risk-aware", "no-risk", "robot-risk"]

STEPS = 5
ARMS = (Arm.of("calm"), Arm.of("harsh", failure_scale=1e6))


def tiny():
    return scenarios.load("paper-exp1").with_options(steps=STEPS)


@pytest.fixture(scope="module")
def in_process():
    return run_ensemble(tiny(), ARMS, 3, workers=1, keep_logs=3)


def by_hand(logs):
    """Per-run figures and per-step means written out with loops."""
    runs = []
    for log in logs:
        team = [sum(np.trace(log.covariance[t, j]) for j in range(2)) for t in range(STEPS)]
        distance = [[min(math.dist(log.robots[t, i], log.targets[t, j]) for j in range(2))
                     for i in range(2)] for t in range(STEPS + 1)]
        lost = [sum(1 for step in log.failures[:, 0] if step < t) for t in range(STEPS + 1)]
        unobservable = [t for t in range(STEPS + 1) if log.delta[t] <= 0]
        per_robot = [sum(distance[t][i] for t in range(STEPS + 1)) / (STEPS + 1)
                     for i in range(2)]
        robots_lost = sum(1 for i in range(2)
                          if log.gamma[0, i].sum() > 0 and log.gamma[-1, i].sum() == 0)
        runs.append({"team": team, "distance": distance, "lost": lost,
                     "robots_lost": robots_lost,
                     "failures": len(log.failures), "final_delta": log.delta[-1],
                     "mean_trace_P": sum(team) / STEPS,
                     "mean_distance": sum(map(sum, distance)) / (2 * (STEPS + 1)),
                     "closest_robot_distance": min(per_robot),
                     "farthest_robot_distance": max(per_robot),
                     "first": unobservable[0] if unobservable else None,
                     "first_failure": min(log.failures[:, 0]) + 1 if len(log.failures)
                     else None})
    return runs


def population_std(values):
    mean = sum(values) / len(values)
    return math.sqrt(sum((v - mean) ** 2 for v in values) / len(values))


def test_aggregates_match_a_hand_computation(in_process):
    for arm in ("calm", "harsh"):
        logs = [run.log for run in in_process.runs[arm]]
        hand = by_hand(logs)
        bands = in_process.bands(arm)
        for t in range(STEPS):
            values = [run["team"][t] for run in hand]
            assert bands["team_trace_P"]["mean"][t] == pytest.approx(np.mean(values), rel=1e-12)
            assert bands["team_trace_P"]["std"][t] == pytest.approx(population_std(values),
                                                                    rel=1e-9, abs=1e-12)
        for t in range(STEPS + 1):
            lost = [run["lost"][t] for run in hand]
            assert bands["failures"]["mean"][t] == pytest.approx(np.mean(lost))
            for i in range(2):
                values = [run["distance"][t][i] for run in hand]
                assert bands["distance"]["mean"][t, i] == pytest.approx(np.mean(values))
        summary = in_process.summary(arm)
        assert summary["seeds"] == 3
        for name in ("failures", "final_delta", "mean_trace_P", "mean_distance",
                     "closest_robot_distance", "farthest_robot_distance"):
            values = [run[name] for run in hand]
            assert summary[name]["mean"] == pytest.approx(np.mean(values), rel=1e-12)
            assert summary[name]["std"] == pytest.approx(population_std(values), abs=1e-12)
        failed = [run["first_failure"] for run in hand if run["first_failure"] is not None]
        assert summary["first_failure_step"]["mean"] == (pytest.approx(np.mean(failed))
                                                         if failed else None)
        assert summary["runs_losing_a_robot"] == sum(run["robots_lost"] > 0 for run in hand)
        assert [r.figures["robots_lost"] for r in in_process.runs[arm]] == [
            run["robots_lost"] for run in hand]
        times = np.concatenate([log.solve_time for log in logs])
        assert in_process.median_solve_ms(arm) == pytest.approx(
            1e3 * np.median(times[np.isfinite(times)]))
        firsts = [run["first"] for run in hand if run["first"] is not None]
        assert summary["unobservable_runs"] == len(firsts)
        if firsts:
            assert summary["first_unobservable_step"]["mean"] == pytest.approx(np.mean(firsts))
        else:
            assert summary["first_unobservable_step"] == {"mean": None, "std": None}
    assert in_process.summary("harsh")["unobservable_runs"] == 3
    assert in_process.summary("calm")["unobservable_runs"] == 0
    assert in_process.summary("harsh")["runs_losing_a_robot"] == 3


def test_runs_share_seeds_across_arms_and_depend_only_on_the_index(in_process):
    for k in range(3):
        seeds = {in_process.runs[arm][k].seed for arm in ("calm", "harsh")}
        assert seeds == {run_seed(tiny().seed, k)}
        assert in_process.runs["calm"][k].log.seed == run_seed(tiny().seed, k)
    assert len({run_seed(0, k) for k in range(100)}) == 100


def assert_same(a, b):
    for arm in a.arms:
        assert a.summary(arm) == b.summary(arm)
        for name, band in a.bands(arm).items():
            assert np.array_equal(band["mean"], b.bands(arm)[name]["mean"]), name
            assert np.array_equal(band["std"], b.bands(arm)[name]["std"]), name


def test_two_workers_give_the_same_ensemble_as_one(in_process):
    pooled = run_ensemble(tiny(), ARMS, 3, workers=2)
    assert not pooled.failures
    assert_same(in_process, pooled)


def test_a_dask_local_cluster_gives_the_same_ensemble(in_process):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        on_dask = run_ensemble(tiny(), ARMS, 3, dask=cluster.scheduler_address)
    assert not on_dask.failures
    assert_same(in_process, on_dask)


def test_an_unreachable_dask_scheduler_is_one_clear_error(monkeypatch):
    pytest.importorskip("distributed")
    from mjtrack.experiments import ensemble

    monkeypatch.setattr(ensemble, "DASK_CONNECT_TIMEOUT", "1s")
    with pytest.raises(InputError) as error:
        run_ensemble(tiny(), ARMS, 1, dask="tcp://127.0.0.1:9")
    assert error.value.field == "--dask" and "cannot reach" in error.value.problem


class Flaky(HoldController):
    """Holds position; its second construction in a process raises."""

    builds = 0

    def __init__(self, n, m):
        super().__init__(n, m)
        Flaky.builds += 1
        if Flaky.builds == 2:
            raise RuntimeError("flaky controller")


class Exploding(Controller):
    def __init__(self, n, m):
        raise RuntimeError("exploding controller")

    def solve(self, problem):
        raise AssertionError("never built")


def test_one_failed_run_is_reported_and_the_rest_complete():
    Flaky.builds = 0
    seen = []
    ensemble = run_ensemble(tiny(), [Arm.of("flaky", controller="test_experiments:Flaky")],
                            3, workers=1, progress=seen.append)
    assert [run.index for run in ensemble.runs["flaky"]] == [0, 2]
    [failure] = ensemble.failures
    assert (failure.arm, failure.index) == ("flaky", 1)
    assert "flaky controller" in failure.error
    assert ensemble.summary("flaky")["seeds"] == 2
    assert ensemble.summary("flaky")["failed_runs"] == 1
    assert len(seen) == 3


def test_failed_runs_in_the_pool_do_not_lose_the_others():
    arms = [Arm.of("good", controller="hold"),
            Arm.of("bad", controller="test_experiments:Exploding")]
    ensemble = run_ensemble(tiny(), arms, 2, workers=2)
    assert len(ensemble.runs["good"]) == 2 and ensemble.runs["bad"] == []
    assert [f.index for f in ensemble.failures] == [0, 1]
    assert all("exploding controller" in f.error for f in ensemble.failures)
    with pytest.raises(InputError, match="no run of this arm finished"):
        ensemble.bands("bad")


@pytest.mark.parametrize("call, field", [
    (lambda: run_ensemble(tiny(), ARMS, 0), "seeds"),
    (lambda: run_ensemble(tiny(), [Arm.of("a"), Arm.of("a")], 1), "arms"),
    (lambda: run_ensemble(tiny(), ARMS, 1, workers=0), "workers"),
    (lambda: Arm.of("a", speed=2), "arms.a"),
    (lambda: Reproduction("x", deltas=[0.5, -1]), "deltas"),
    (lambda: Reproduction("x", seeds=0), "seeds"),
    (lambda: Reproduction("x", steps=0), "steps"),
    (lambda: Reproduction("x", rho3=0.0), "rho3"),
    (lambda: Reproduction("x", rho3=2e9), "rho3"),
    (lambda: Reproduction("x", deltas=[0.5, 1e300]), "deltas[1]"),
    (lambda: Reproduction("x", deltas=[1, 0.5, 1.0]), "deltas"),
    (lambda: Reproduction("x", video_size=(320, 240)), "size"),
])
def test_bad_ensemble_input_names_the_field(call, field):
    with pytest.raises(InputError) as error:
        call()
    assert error.value.field == field


@pytest.mark.long
def test_reduced_reproduce_all_writes_every_figure_and_field(tmp_path):
    bars = {}

    class Bar:
        def __init__(self, part, total):
            self.total, self.done, self.closed = total, 0, False
            bars[part] = self

        def update(self, n):
            self.done += n

        def close(self):
            self.closed = True

    summary = Reproduction(tmp_path, seeds=2, steps=4, deltas=(0.1, 1.0), workers=1,
                           rho3=0.003, video_size=(384, 240), progress=Bar,
                           say=lambda _: None).run(["all"])
    assert set(bars) == {"exp1", "exp1 video", "exp2", "tradeoff", "obstacles",
                         "obstacles video"}
    assert all(bar.done == bar.total and bar.closed for bar in bars.values())
    assert bars["tradeoff"].total == 2 * 2 * 2 and bars["exp1 video"].total == 13
    assert bars["obstacles"].total == 2 * 3 and bars["obstacles video"].total == 13
    for name in ("exp1/trails.png", "exp1/trace_P.png", "exp1/comparison.png",
                 "exp1/distance.png", "exp1/ensemble.png", "exp2/ensemble.png",
                 "tradeoff/tradeoff.png", "obstacles/trails.png", "obstacles/ensemble.png",
                 "obstacles/unseen.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    for experiment in ("exp1", "obstacles"):
        video = imageio.get_reader(tmp_path / experiment / "side_by_side.mp4")
        assert video.get_data(0).shape == (240, 384, 3)
        video.close()
    for arm, rho3, program_sees in (("obstacle-blind", 0.003, False), ("visibility", None, True),
                                    ("visibility+robot-risk", 0.003, True)):
        log = EpisodeLog.load(tmp_path / "obstacles" / f"{arm}-run0")
        assert log.scenario == "cluttered-exp1" and log.team.params.rho3 == rho3
        assert (log.team.obstacles is not None) == program_sees
    for arm in ARM_NAMES:
        log = EpisodeLog.load(tmp_path / "exp1" / f"{arm}-run0")
        assert log.team.params.rho3 == (0.003 if arm == "robot-risk" else None)
        assert log.risk_aware == (arm != "no-risk")
    written = json.loads((tmp_path / "summary.json").read_text())
    assert written == json.loads(json.dumps(summary))
    for experiment in ("exp1", "exp2"):
        assert list(written[experiment]) == ARM_NAMES
        for arm in written[experiment].values():
            assert set(ARM_FIELDS) <= set(arm)
            assert arm["seeds"] == 2 and isinstance(arm["unobservable_runs"], int)
            assert isinstance(arm["runs_losing_a_robot"], int)
            for name in ("failures", "final_delta", "mean_trace_P", "mean_distance",
                         "first_unobservable_step"):
                assert set(arm[name]) == {"mean", "std"}
            assert isinstance(arm["mean_trace_P"]["mean"], float)
    assert list(written["obstacles"]) == ["obstacle-blind", "visibility",
                                          "visibility+robot-risk"]
    for arm in written["obstacles"].values():
        assert set(ARM_FIELDS) <= set(arm) and arm["seeds"] == 2
        for name in ("unseen_steps", "longest_unseen", "obstacle_contacts",
                     "blocked_detection_share"):
            assert set(arm[name]) == {"mean", "std"}
    assert written["meta"]["seeds"]["obstacles"] == 2
    assert set(written["meta"]["timings_s"]) >= {"obstacles", "obstacles video"}
    assert set(written["tradeoff"]) == {"failures_off", "failures_on"}
    for curve in written["tradeoff"].values():
        assert curve["delta"] == [0.1, 1.0]
        assert len(curve["tracking_quality"]) == len(curve["safety"]) == 2
        assert all(q > 0 for q in curve["tracking_quality"])
    assert written["tradeoff"]["failures_off"]["failures"] == [0.0, 0.0]
    assert written["meta"]["rho3"] == 0.003


def test_cli_reproduce_prints_the_headline_figures(tmp_path, capsys):
    from mjtrack.cli import main

    assert main(["reproduce", "exp2", "--seeds", "2", "--steps", "3", "--workers", "1",
                 "--out", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "summary.json").read_text())
    arm = summary["exp2"]["no-risk"]
    assert f"exp2 no-risk   : 2 runs, failures {arm['failures']['mean']:.3g}" in out
    assert set(summary) == {"exp2", "meta"}


def test_cli_reproduce_with_a_failed_run_writes_the_others_and_exits_1(tmp_path, capsys,
                                                                    monkeypatch):
    from mjtrack.cli import main
    from mjtrack.experiments import ensemble

    run_task = ensemble.run_task

    def failing_once(task):
        if task.arm.name == "no-risk" and task.index == 1:
            raise RuntimeError("a run that fails")
        return run_task(task)

    monkeypatch.setattr(ensemble, "run_task", failing_once)
    assert main(["reproduce", "exp2", "--seeds", "2", "--steps", "3", "--workers", "1",
                 "--out", str(tmp_path), "--quiet"]) == 1
    captured = capsys.readouterr()
    assert "exp2: run 1 of no-risk (seed" in captured.out
    assert captured.err.strip() == ("mjtrack: error: 1 run failed (listed above); the figures "
                                    "and summaries hold the others")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["exp2"]["no-risk"]["failed_runs"] == 1
    assert summary["exp2"]["no-risk"]["seeds"] == 1 and summary["exp2"]["risk-aware"]["seeds"] == 2


def test_a_run_that_diverges_in_the_pool_is_reported_as_itself():
    """DivergenceError and InputError could not be unpickled (their __init__ takes two
    arguments): the first one raised in a worker broke the pool, and every run after it
    failed with BrokenProcessPool."""
    from dataclasses import replace

    sc = tiny().with_options(steps=150)
    exploding = replace(sc, targets=tuple(replace(t, transition=1e3 * np.eye(2))
                                          for t in sc.targets))
    ensemble = run_ensemble(exploding, [Arm.of("held", controller="hold")], 3, workers=2)
    assert [f.index for f in ensemble.failures] == [0, 1, 2]
    assert all(f.error.startswith("DivergenceError: the run diverged at step")
               for f in ensemble.failures), ensemble.failures


@pytest.mark.parametrize("error", [InputError("targets.cov[1]", "is not symmetric"),
                                   DivergenceError(7, "Tr(P_1)", log="a log")])
def test_errors_cross_process_boundaries_as_they_are(error):
    import pickle

    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is type(error) and str(copy) == str(error)
    fields = ("field", "problem") if isinstance(error, InputError) else ("step", "quantity")
    assert [getattr(copy, name) for name in fields] == [getattr(error, name) for name in fields]


def test_reproductions_deltas_may_be_any_sequence_of_numbers(tmp_path):
    """A numpy array of Δ raised numpy's "truth value of an array is ambiguous"."""
    assert Reproduction(tmp_path, deltas=np.array([0.5, 1.0])).deltas == (0.5, 1.0)
    assert Reproduction(tmp_path, deltas=[]).deltas == Reproduction(tmp_path).deltas
    for bad in (5.0, ["a"]):
        with pytest.raises(InputError) as refused:
            Reproduction(tmp_path, deltas=bad)
        assert refused.value.field == "deltas"
