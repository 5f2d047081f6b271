"""The ``mjtrack`` command line: headless runs, videos, step files, scenarios."""

import argparse
import json
import sys

import numpy as np

from mjtrack import scenario as scenarios
from mjtrack.errors import InputError, RenderBackendError
from mjtrack.model.problem import RESULT_FORMAT, StepProblem

EXIT_BAD_INPUT = 2
EXIT_NO_RENDERER = 3


def _fail(message: str) -> None:
    print(f"mjtrack: error: {message}", file=sys.stderr)


def _is_step_file(name: str) -> bool:
    return name.endswith(".json")


def cmd_scenarios(args) -> int:
    for name in scenarios.bundled_names():
        sc = scenarios.load(name)
        print(f"{name:14s} N={sc.n_robots} M={sc.n_targets} steps={sc.steps}  "
              f"{' '.join(sc.description.split())[:90]}")
    return 0


def _describe(problem: StepProblem, title: str) -> str:
    gamma = "\n".join("    " + " ".join(str(int(g)) for g in row) for row in problem.gamma)
    lines = [
        title,
        f"  N = {problem.n_robots} robots, M = {problem.n_targets} targets, "
        f"U = {problem.sensors.count} sensor types",
        f"  Gamma (working sensors, robots x types):\n{gamma}",
        f"  Delta (sensing margin) = {problem.sensing_margin:.6g}"
        + (" (fixed)" if problem.delta is not None else "")
        + ("" if problem.observable else "  [team cannot observe the targets]"),
        f"  program: {'risk-aware' if problem.risk_aware else 'no-risk ablation'}, "
        f"d_m = {problem.params.d_m:g}, d_n = {problem.params.d_n:g}, T = {problem.params.horizon}",
    ]
    return "\n".join(lines)


def cmd_check(args) -> int:
    status = 0
    for name in args.files:
        try:
            if _is_step_file(name):
                print(_describe(StepProblem.load(name), f"{name}: a valid mjtrack-step/1 file"))
            else:
                sc = scenarios.load(name)
                problem = sc.team_model().problem(
                    sc.robot_starts(), sc.gamma_deploy(), sc.target_starts(),
                    np.tile(sc.initial_cov * np.eye(2), (sc.n_targets, 1, 1)))
                print(_describe(problem, f"{name}: a valid scenario '{sc.name}', "
                                         f"{sc.steps} steps, seed {sc.seed}"))
        except InputError as error:
            _fail(f"{name}: {error}")
            status = EXIT_BAD_INPUT
    return status


def answer_json(problem: StepProblem, x, controller: str, status, extra: dict) -> dict:
    """STEP_FORMAT.md's answer object, evaluated exactly at x."""
    out = {"format": RESULT_FORMAT, "controller": controller, "status": status,
           "x": np.asarray(x).tolist()}
    out.update(problem.evaluate(x).to_json())
    out.update(extra)
    return out


def each_step_file(files, outcome: dict):
    """Yield (name, StepProblem) of each valid file; a bad one gets its one-line error and
    sets ``outcome["status"]`` to 2, and the others are still read."""
    for name in files:
        try:
            problem = StepProblem.load(name)
        except InputError as error:
            _fail(f"{name}: {error}")
            outcome["status"] = EXIT_BAD_INPUT
            continue
        yield name, problem


def cmd_step_eval(args) -> int:
    outcome = {"status": 0}
    for name, problem in each_step_file(args.files, outcome):
        print(json.dumps(answer_json(problem, problem.robots, "x0", None, {"file": name})))
    return outcome["status"]


def cmd_controllers(args) -> int:
    from mjtrack import controllers

    for name in controllers.names():
        try:
            cls = controllers.get(name)
            doc = (cls.__doc__ or "").strip().splitlines()[0]
        except InputError as error:
            doc = f"(unavailable: {error.problem})"
        print(f"{name:8s} {doc}")
    return 0


def cmd_solve_step(args) -> int:
    from mjtrack import controllers

    cls = controllers.get(args.controller)
    outcome = {"status": 0}
    built: dict = {}
    for _, problem in each_step_file(args.files, outcome):
        size = (problem.n_robots, problem.n_targets)
        if size not in built:
            built[size] = cls(*size)
        result = built[size].plan(problem)
        print(json.dumps(result.to_json(args.controller)), flush=True)
    return outcome["status"]


def cmd_run(args) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from mjtrack import controllers
    from mjtrack.plots import save_figures
    from mjtrack.sim.episode import run_episode

    sc = scenarios.load(args.scenario).with_options(
        risk_aware=False if args.no_risk else None, seed=args.seed, steps=args.steps,
        robot_risk=args.robot_risk)
    cls = controllers.get(args.controller)
    controller = cls(sc.n_robots, sc.n_targets)
    out = Path(args.out or f"renders/{sc.name}-{args.controller.replace(':', '_')}"
                           f"{'' if sc.program.risk_aware else '-no-risk'}"
                           f"{'' if args.robot_risk is None else f'-rho3-{args.robot_risk:g}'}"
                           f"-{sc.seed}")
    with tqdm(total=sc.steps, unit="step", desc=sc.name, disable=args.quiet) as bar:
        log = run_episode(sc, controller, args.controller, progress=lambda _: bar.update(1))
    log.save(out)
    save_figures(log, out)
    if args.dump_step is not None:
        if not 0 <= args.dump_step < log.steps:
            raise InputError("--dump-step", f"must be a step in 0..{log.steps - 1}")
        log.step_problem(args.dump_step).save(out / f"step-{args.dump_step:04d}.json")
    summary = log.summary()
    print(f"{'interrupted after' if log.interrupted else 'ran'} {log.steps} steps: "
          f"{summary['failures']} sensor failures, final Δ = {summary['final_delta']:.4g}, "
          f"mean team Tr(P) = {summary['mean_trace_P']:.4g}, "
          f"median solve {1e3 * (summary['solve_time_median_s'] or 0):.2f} ms")
    print(f"log, summary and plots in {out}/")
    if args.render is not None and log.steps:
        from mjtrack.render import EpisodeVideo

        video = EpisodeVideo([log], **video_options(args))
        _write_video(video, Path(args.render or f"{out}.mp4"), args.quiet)
    return 130 if log.interrupted else 0


def parse_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` in pixels."""
    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError:
        raise InputError("--size",
                         f"expected WIDTHxHEIGHT such as 1280x720, got {text!r}") from None
    return width, height


def video_options(args) -> dict:
    return {"fps": args.fps, "size": parse_size(args.size), "trail": args.trail,
            "speed": args.speed}


def _write_video(video, out, quiet: bool) -> None:
    import time

    from tqdm import tqdm

    started = time.perf_counter()
    with tqdm(total=video.n_frames, unit="frame", desc=out.name, disable=quiet) as bar:
        video.write(out, progress=lambda _: bar.update(1))
    elapsed = time.perf_counter() - started
    print(f"video {out}: {video.n_frames} frames, {video.size[0]}x{video.size[1]}, "
          f"rendered in {elapsed:.1f} s ({video.n_frames / elapsed:.1f} frames/s)")


def cmd_render(args) -> int:
    from pathlib import Path

    from mjtrack.render import EpisodeVideo
    from mjtrack.sim.log import EpisodeLog

    options = video_options(args)

    def load(folder):
        if not (Path(folder) / "episode.npz").is_file():
            raise InputError("LOG_DIR", f"{folder} holds no episode log (episode.npz); "
                                        "write one with 'mjtrack run'")
        return EpisodeLog.load(folder)

    folders = [Path(folder) for folder in args.logs]
    if args.side_by_side:
        if len(folders) != 2:
            raise InputError("--side-by-side", f"needs two LOG_DIRs, got {len(folders)}")
        out = Path(args.out or folders[0].parent / f"{folders[0].name}-vs-{folders[1].name}.mp4")
        video = EpisodeVideo([load(f) for f in folders], labels=args.labels, **options)
        _write_video(video, out, args.quiet)
        return 0
    if args.out and len(folders) > 1:
        raise InputError("--out", "names one video; give one LOG_DIR or use --side-by-side")
    for folder in folders:
        out = Path(args.out or folder.with_name(folder.name + ".mp4"))
        _write_video(EpisodeVideo([load(folder)], labels=args.labels, **options), out,
                     args.quiet)
    return 0


def cmd_reproduce(args) -> int:
    import time

    from tqdm import tqdm

    from mjtrack.experiments.reproduce import Reproduction

    def bar(part, total):
        return tqdm(total=total, unit="frame" if part.endswith("video") else "run",
                    desc=part, disable=args.quiet)

    started = time.perf_counter()
    reproduction = Reproduction(args.out, seeds=args.seeds, workers=args.workers,
                                dask=args.dask, steps=args.steps, deltas=args.deltas,
                                rho3=args.rho3, video_size=parse_size(args.size),
                                progress=bar)
    summary = reproduction.run(args.experiments)
    for experiment in ("exp1", "exp2"):
        for arm, figures in summary.get(experiment, {}).items():
            print(f"{experiment} {arm:10s}: {figures['seeds']} runs, failures "
                  f"{_stat(figures['failures'])}, final Δ {_stat(figures['final_delta'])}, "
                  f"mean Tr(P) {_stat(figures['mean_trace_P'])}, distance "
                  f"{_stat(figures['mean_distance'])}, unobservable in "
                  f"{figures['unobservable_runs']}, losing a robot in "
                  f"{figures['runs_losing_a_robot']}")
    if "tradeoff" in summary:
        for mode, curve in summary["tradeoff"].items():
            print(f"tradeoff {mode}: " + "  ".join(
                f"Δ={d:g}: {q:.3g}/{s:.3g}" for d, q, s in
                zip(curve["delta"], curve["tracking_quality"], curve["safety"], strict=True))
                + "  (Tr(P)⁻¹ / Tr(O_Π))")
    print(f"figures, video and summary.json in {args.out}/ "
          f"({time.perf_counter() - started:.0f} s)")
    return 0


def _stat(stat: dict) -> str:
    if stat["mean"] is None:
        return "n/a"
    return f"{stat['mean']:.3g} ± {stat['std']:.2g}"


def add_run_options(p) -> None:
    """The options of 'mjtrack run' that change the run itself: 'run' takes them, and so
    does each '--arm' of 'compare' (its seeds are compare's, its output compare's)."""
    p.add_argument("--controller", default="scp",
                   help="a registered name (see 'mjtrack controllers') or package.module:Class")
    p.add_argument("--no-risk", action="store_true", help="the paper's no-risk ablation")
    p.add_argument("--robot-risk", type=float, metavar="RHO3",
                   help="bound each robot's expected detections per step by RHO3 (MODEL.md §12)")
    p.add_argument("--steps", type=int)


def cmd_compare(args) -> int:
    from tqdm import tqdm

    from mjtrack.experiments.compare import Comparison, parse_arms, table

    def bar(part, total):
        return tqdm(total=total, unit="frame" if part.endswith("video") else "run",
                    desc=part, disable=args.quiet)

    comparison = Comparison(args.scenarios, parse_arms(args.arms, add_run_options), args.out,
                            seeds=args.seeds, steps=args.steps, workers=args.workers,
                            dask=args.dask, video=args.video, progress=bar)
    result = comparison.run()
    for name in comparison.scenarios:
        print(table(name, result[name]) + "\n")
    print(f"compare.json, figures{' and videos' if args.video else ''} in {args.out}/ "
          f"({result['meta']['wall_s']:.0f} s)")
    return 0


def add_video_options(p) -> None:
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT, even (default 1280x720)")
    p.add_argument("--trail", type=int, default=40,
                   help="control steps of trail behind each body (default 40)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="simulated seconds per video second (default 1)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mjtrack", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("scenarios", help="list the bundled scenarios")
    p.set_defaults(func=cmd_scenarios)

    p = sub.add_parser("check", help="validate scenario (.yaml or name) or step (.json) files")
    p.add_argument("files", nargs="+")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("step-eval", help="evaluate step files at their x0, one JSON line each")
    p.add_argument("files", nargs="+")
    p.set_defaults(func=cmd_step_eval)

    p = sub.add_parser("solve-step", help="solve step files, one JSON answer per line")
    p.add_argument("files", nargs="+")
    p.add_argument("--controller", default="scp",
                   help="a registered name (see 'mjtrack controllers') or package.module:Class")
    p.set_defaults(func=cmd_solve_step)

    p = sub.add_parser("run", help="run one episode headless: log, summary and plots")
    p.add_argument("scenario", help="a bundled scenario's name or a scenario file")
    add_run_options(p)
    p.add_argument("--seed", type=int)
    p.add_argument("--out", help="output folder (default renders/<scenario>-<controller>-<seed>)")
    p.add_argument("--dump-step", type=int, metavar="T",
                   help="also write step T's problem as a step file")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--render", nargs="?", const="", metavar="FILE.mp4",
                   help="also render the episode's video (default <out>.mp4)")
    add_video_options(p)
    p.set_defaults(func=cmd_run, labels=None)

    p = sub.add_parser("render", help="render episode logs as MP4 videos (offscreen)")
    p.add_argument("logs", nargs="+", metavar="LOG_DIR", help="folders written by 'mjtrack run'")
    p.add_argument("--out", help="the video file (default LOG_DIR.mp4 beside the folder)")
    p.add_argument("--side-by-side", action="store_true",
                   help="two LOG_DIRs in one video, left and right, on one framing")
    p.add_argument("--labels", nargs="+", metavar="LABEL", help="one caption per LOG_DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_video_options(p)
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("reproduce", help="the paper's experiments as ensembles: figures, "
                                         "video, summary.json")
    p.add_argument("experiments", nargs="+", choices=["exp1", "exp2", "tradeoff", "all"])
    p.add_argument("--seeds", type=int, help="runs per arm (default 10 for exp1 and exp2, "
                                             "3 per Δ for tradeoff)")
    p.add_argument("--out", default="renders/reproduce", help="default renders/reproduce")
    p.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--dask", metavar="tcp://HOST:PORT",
                   help="run on this Dask scheduler instead (pip install 'mjtrack[dask]')")
    p.add_argument("--steps", type=int, help="shorten every run to this many steps")
    p.add_argument("--deltas", type=float, nargs="+", metavar="Δ",
                   help="the trade-off's fixed Δ values (default 0.05 … 3)")
    p.add_argument("--rho3", type=float,
                   help="the robot-risk arm's per-robot bound ρ3 (default 0.002)")
    p.add_argument("--size", default="1920x720",
                   help="the exp1 video's WIDTHxHEIGHT, 3 even-width panes (default 1920x720)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("compare", help="arms of run options against each other on paired "
                                       "seeds: compare.json, tables, ensemble bands")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO")
    p.add_argument("--arm", action="append", required=True, dest="arms",
                   metavar="LABEL='RUN OPTIONS'",
                   help="an arm: a label and what 'mjtrack run' would take, e.g. "
                        "no-risk='--no-risk' or mine='--controller pkg.mod:Class'")
    p.add_argument("--seeds", type=int, default=10, help="paired runs per arm (default 10)")
    p.add_argument("--out", default="renders/compare", help="default renders/compare")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    where.add_argument("--dask", metavar="tcp://HOST:PORT", help="run on this Dask scheduler")
    p.add_argument("--steps", type=int, help="shorten every run to this many steps")
    p.add_argument("--video", action="store_true",
                   help="also the side-by-side video of run 0 of the first two arms")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("controllers", help="list the registered controllers")
    p.set_defaults(func=cmd_controllers)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as error:
        _fail(str(error))
        return EXIT_BAD_INPUT
    except RenderBackendError as error:
        _fail(str(error))
        return EXIT_NO_RENDERER
    except KeyboardInterrupt:
        _fail("interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
