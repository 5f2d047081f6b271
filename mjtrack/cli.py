"""The ``mjtrack`` command line: headless runs, videos, step files, scenarios.

Every command either does its job or prints one line ``mjtrack: error: …`` and exits with
2 (bad input), 1 (a failure other than input: a controller that could not be built or gave
no admissible answer, a run that diverged, a run of an ensemble that failed while the others
were written), 3 (no OpenGL backend) or 130 (interrupted).
Given several files or log folders, each gets its answer or its line and the exit status is
the worst of them. Nothing a dependency prints reaches standard output, which carries only
mjtrack's own output (JSON answers, one per line, for ``step-eval`` and ``solve-step``).
"""

import argparse
import importlib.util
import os
import re
import sys
import textwrap
import warnings

import numpy as np
from tqdm import tqdm

from mjtrack import limits, outputs, signals
from mjtrack import scenario as scenarios
from mjtrack import validation as v
from mjtrack.arguments import NumbersAsValues, robot_risk
from mjtrack.errors import ControllerError, DivergenceError, InputError, RenderBackendError
from mjtrack.extras import install_hint
from mjtrack.model.problem import StepProblem
from mjtrack.provenance import library_version, version_text
from mjtrack.textio import dumps

EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2
EXIT_NO_RENDERER = 3
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 128 + 13
"""As a Unix tool killed by SIGPIPE: the reader of standard output went away."""

_stdout = sys.stdout
"""Where :func:`say` writes: standard output as it was when the command started."""


class StdoutError(OSError):
    """Standard output could not take mjtrack's output (a full device, a closed terminal)."""


def say(text: str) -> None:
    """mjtrack's own output, on standard output (which dependencies cannot reach)."""
    try:
        print(text, file=_stdout, flush=True)
    except BrokenPipeError:
        raise
    except OSError as error:
        raise StdoutError(error.errno, f"cannot write to standard output "
                                       f"({error.strerror or error})") from None


def _fail(message: str) -> None:
    print(f"mjtrack: error: {' '.join(str(message).split())}", file=sys.stderr, flush=True)


def _note(message: str) -> None:
    print(f"mjtrack: note: {message}", file=sys.stderr, flush=True)


def _is_step_file(name: str) -> bool:
    return name.endswith(".json")


def each(items, job) -> int:
    """Run ``job(item)`` for every item; a failing one gets its line (named by the item) and
    the others still run. Returns the worst exit status."""
    worst = 0
    for item in items:
        try:
            status = job(item) or 0
        except InputError as error:
            _fail(error if error.field == str(item) else f"{item}: {error}")
            status = EXIT_BAD_INPUT
        except RenderBackendError:
            raise
        except Exception as error:  # noqa: BLE001 - one failure must not lose the others
            _debug_traceback()
            _fail(f"{item}: {_describe_error(error)}")
            status = EXIT_FAILURE
        worst = max(worst, status)
    return worst


def first_sentence(text: str, width: int = 100) -> str:
    """The first sentence of a description or docstring on one line, without reST markup,
    shortened at a word boundary to ``width`` characters."""
    flat = " ".join(text.replace("``", "").replace("`", "").split())
    sentence = re.split(r"(?<=[.!?])\s", flat, maxsplit=1)[0]
    return textwrap.shorten(sentence, width, placeholder="…")


def plural(count: int, noun: str) -> str:
    return f"{count} {noun}{'' if count == 1 else 's'}"


def cmd_scenarios(args) -> int:
    rows = []
    for name in scenarios.bundled_names():
        sc = scenarios.load(name)
        rows.append((name, f"N={sc.n_robots} M={sc.n_targets} steps={sc.steps}",
                     first_sentence(sc.description)))
    widths = [max(len(row[k]) for row in rows) for k in range(2)]
    for name, size, text in rows:
        say(f"{name:<{widths[0]}}  {size:<{widths[1]}}  {text}")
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
        f"{problem.params.describe_move_limit()}, d_n = {problem.params.d_n:g}, "
        f"T = {problem.params.horizon}",
    ]
    if problem.obstacles is not None:
        params = problem.params
        lines.append(f"  {problem.obstacles.count} obstacles (r_c = {params.clearance:g}, "
                     f"κ = {params.visibility_kappa:g}, m = {params.visibility_margin:g})")
    return "\n".join(lines)


def _check_one(name: str) -> int:
    if _is_step_file(name):
        say(_describe(StepProblem.load(name), f"{name}: a valid mjtrack-step/1 file"))
        return 0
    sc = scenarios.load(name)
    problem = sc.team_model().problem(
        sc.robot_starts(), sc.gamma_deploy(), sc.target_starts(),
        np.tile(sc.initial_cov * np.eye(2), (sc.n_targets, 1, 1)))
    say(_describe(problem, f"{name}: a valid scenario '{sc.name}', {sc.steps} steps, "
                           f"seed {sc.seed}"))
    return 0


def cmd_check(args) -> int:
    return each(args.files, _check_one)


def cmd_step_eval(args) -> int:
    from mjtrack.controllers.base import answer

    def evaluate(name):
        problem = StepProblem.load(name)
        say(dumps(answer("x0", None, problem.robots, problem.evaluate(problem.robots),
                         file=name)))

    return each(args.files, evaluate)


def cmd_controllers(args) -> int:
    from mjtrack import controllers

    names = controllers.names()
    width = max(map(len, names))
    for name in names:
        try:
            doc = first_sentence(controllers.get(name).__doc__ or "")
        except InputError as error:
            doc = f"(unavailable: {error.problem})"
        say(f"{name:<{width}}  {doc}")
    return 0


def cmd_solve_step(args) -> int:
    """Each file is answered by a controller built for it alone, so that its answer depends on
    the file and never on the files before it."""
    from mjtrack import controllers
    from mjtrack.controllers.registry import build

    cls = controllers.get(args.controller)

    def solve(name):
        problem = StepProblem.load(name)
        controller = build(cls, problem.n_robots, problem.n_targets, args.controller)
        result = controller.plan(problem)
        say(dumps(result.to_json(args.controller)))
        if result.status == "controller_error":
            _fail(f"{name}: controller {args.controller}: {result.error}")
            return EXIT_FAILURE
        return 0

    return each(args.files, solve)


def run_folder(sc, controller: str, platform: str | None = None) -> str:
    """The default output folder name of a run:
    ``<scenario>-<controller>[-no-risk][-rho3-RHO3][-obstacle-blind][-point]-<seed>``, made a
    safe file name (``platform``: the run's ``--platform``)."""
    rho3 = sc.program.parameters.rho3
    return outputs.safe_name(f"{sc.name}-{controller}{'' if sc.program.risk_aware else '-no-risk'}"
                             f"{'' if rho3 is None else f'-rho3-{rho3:g}'}"
                             f"{'-obstacle-blind' if sc.program.obstacle_blind else ''}"
                             f"{'' if platform is None else f'-{platform}'}"
                             f"-{sc.seed}")


def cmd_run(args) -> int:
    from pathlib import Path

    from mjtrack import controllers
    from mjtrack.controllers.registry import build

    seed = None if args.seed is None else v.integer(args.seed, "--seed", minimum=0,
                                                    maximum=limits.SEED)
    steps = None if args.steps is None else v.integer(args.steps, "--steps", minimum=1,
                                                      maximum=limits.STEPS)
    sc = scenarios.load(args.scenario).with_options(
        risk_aware=False if args.no_risk else None, seed=seed, steps=steps,
        robot_risk=args.robot_risk, obstacle_blind=True if args.obstacle_blind else None,
        platform=args.platform)
    if args.dump_step is not None and not 0 <= args.dump_step < sc.steps:
        raise InputError("--dump-step", f"must be a step in 0..{sc.steps - 1}")
    video = None
    if args.render is not None:
        from mjtrack.render.video import check_options

        video = video_options(args)
        check_options(panes=1, **video)
    out = Path(args.out) if args.out else Path("renders") / run_folder(sc, args.controller,
                                                                       args.platform)
    outputs.writable_folder(out, "--out")
    render_to = Path(args.render) if args.render else outputs.beside(out, ".mp4", "--render")
    if video is not None:
        outputs.writable_file(render_to, "--render")
    cls = controllers.get(args.controller)
    controller = build(cls, sc.n_robots, sc.n_targets, args.controller)

    out.mkdir(parents=True, exist_ok=True)
    with outputs.locked(out):
        log = _run_into(out, sc, controller, args)
    summary = log.summary()
    say(f"{'interrupted after' if log.interrupted else 'ran'} {log.steps} steps: "
        f"{summary['failures']} sensor failures, final Δ = {_number(summary['final_delta'])}, "
        f"mean team Tr(P) = {_number(summary['mean_trace_P'])}, "
        f"median solve {_number(1e3 * (summary['solve_time_median_s'] or 0), '.2f')} ms")
    say(f"log, summary and plots in {out}/")
    if log.interrupted:
        return signals.exit_status()
    if video is not None and log.steps:
        from mjtrack.render import EpisodeVideo

        _write_video(EpisodeVideo([log], **video), render_to, args.quiet)
    return 0


def _run_into(out, sc, controller, args):
    """Run the episode into the locked folder ``out``: the journal as it goes (what a dying
    process leaves), then the log, figures and header, and the journal removed."""
    from mjtrack.sim.episode import run_episode
    from mjtrack.sim.journal import Journal
    from mjtrack.sim.log import discard

    outputs.clear_stale(out)
    # from here the folder is this run's: an earlier log in it no longer loads
    discard(out)
    journal = Journal(out)
    try:
        with tqdm(total=sc.steps, unit="step", desc=sc.name, disable=args.quiet) as bar:
            log = run_episode(sc, controller, args.controller,
                              progress=lambda _: bar.update(1), journal=journal)
    except DivergenceError as error:
        journal.close()
        if error.log is not None:
            _save_run(error.log, out, args, journal)
            say(f"the {error.log.steps} steps before it: log, summary and plots in {out}/")
        raise
    except OSError:
        journal.close()
        if journal.steps:
            say(f"the {journal.steps} steps before it are in {journal.path} ('mjtrack "
                f"render {out}' reads them)")
        raise
    journal.close()
    _save_run(log, out, args, journal)
    return log


def _save_run(log, out, args, journal=None) -> None:
    """The log, its figures, the dumped step, then its header; Ctrl-C, SIGTERM and SIGHUP
    wait until it is saved (seconds), so that a second one never leaves half a folder."""
    from mjtrack.plots import save_figures

    with signals.held():
        # an earlier run's dumped step would pass for this run's
        for stale in out.glob("step-*.json"):
            if re.fullmatch(r"step-\d{4,}\.json", stale.name):
                stale.unlink()

        dumped = (out / f"step-{args.dump_step:04d}.json"
                  if args.dump_step is not None and args.dump_step < log.steps else None)

        def belongings(folder):
            save_figures(log, folder)
            if dumped is not None:
                with outputs.replacing(dumped) as temporary:
                    log.step_problem(args.dump_step).save(temporary)

        log.save(out, before_header=belongings)
        if journal is not None:
            journal.remove()
    if dumped is not None:
        say(f"step {args.dump_step}'s problem: {dumped} (mjtrack solve-step {dumped})")


def _number(value, spec: str = ".4g") -> str:
    return "n/a" if value is None else format(value, spec)


def parse_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` in pixels."""
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() and len(p.strip()) <= 6 for p in parts):
        raise InputError("--size", f"expected WIDTHxHEIGHT such as 1280x720, got {text[:40]!r}")
    width, height = (int(part) for part in parts)
    return width, height


def video_options(args) -> dict:
    return {"fps": args.fps, "size": parse_size(args.size), "trail": args.trail,
            "speed": args.speed, "camera": args.camera}


def _write_video(video, out, quiet: bool) -> None:
    import time

    started = time.perf_counter()
    with tqdm(total=video.n_frames, unit="frame", desc=out.name, disable=quiet) as bar, \
            signals.undisguised():
        video.write(out, progress=lambda _: bar.update(1))
    elapsed = time.perf_counter() - started
    say(f"video {out}: {video.n_frames} frames, {video.size[0]}x{video.size[1]}, "
        f"rendered in {elapsed:.1f} s ({video.n_frames / max(elapsed, 1e-9):.1f} frames/s)")


def load_log(folder):
    """The episode log in ``folder``; whatever is wrong with it is one InputError."""
    from pathlib import Path

    from mjtrack.sim.journal import NAME
    from mjtrack.sim.log import EpisodeLog

    folder = Path(folder)
    if not (folder / "episode.npz").is_file() and not (folder / NAME).is_file():
        raise InputError(str(folder), "holds no episode log (episode.npz); write one with "
                                      "'mjtrack run'")
    try:
        log = EpisodeLog.load(folder)
    except InputError:
        raise
    except Exception as error:  # noqa: BLE001 - a corrupt or foreign file is bad input
        raise InputError(str(folder), f"holds no readable episode log "
                                      f"({_describe_error(error)})") from None
    made, now = log.header.versions.get("mujoco"), library_version("mujoco")
    if made and made != now:
        _note(f"{folder} was made with MuJoCo {made}; rendering it with {now}")
    return log


def cmd_render(args) -> int:
    from pathlib import Path

    from mjtrack.render import EpisodeVideo
    from mjtrack.render.video import check_options

    options = video_options(args)
    folders = [Path(folder) for folder in args.logs]
    if args.side_by_side:
        if len(folders) != 2:
            raise InputError("--side-by-side", f"needs two LOG_DIRs, got {len(folders)}")
        check_options(panes=2, **options)
        if args.out:
            out = Path(args.out)
        else:
            first, second = (outputs.named(folder, "--out") for folder in folders)
            out = first.parent / (outputs.safe_name(f"{first.name}-vs-{second.name}") + ".mp4")
        outputs.writable_file(out, "--out")
        video = EpisodeVideo([load_log(f) for f in folders], labels=args.labels, **options)
        _write_video(video, out, args.quiet)
        return 0
    if args.out and len(folders) > 1:
        raise InputError("--out", "names one video; give one LOG_DIR or use --side-by-side")
    check_options(panes=1, **options)

    def render(folder):
        out = Path(args.out) if args.out else outputs.beside(folder, ".mp4", "--out")
        outputs.writable_file(out, "--out")
        _write_video(EpisodeVideo([load_log(folder)], labels=args.labels, **options), out,
                     args.quiet)

    return each(folders, render)


def _check_ensemble_options(args) -> None:
    """--seeds, --workers, --steps and --dask of an ensemble command, before anything runs."""
    if args.seeds is not None:
        v.integer(args.seeds, "--seeds", minimum=1, maximum=limits.SEEDS)
    if args.workers is not None:
        v.integer(args.workers, "--workers", minimum=1, maximum=limits.WORKERS)
    if args.steps is not None:
        v.integer(args.steps, "--steps", minimum=1, maximum=limits.STEPS)
    if args.dask is not None:
        outputs.check_dask_address(args.dask)
        if importlib.util.find_spec("distributed") is None:
            raise InputError("--dask", install_hint("dask"))


def cmd_reproduce(args) -> int:
    import time

    from mjtrack.experiments.ensemble import format_stat
    from mjtrack.experiments.reproduce import Reproduction
    from mjtrack.render.video import check_options

    _check_ensemble_options(args)
    if args.deltas is not None:
        limits.at_most(len(args.deltas), limits.DELTAS, "--deltas", f"{len(args.deltas)} values")
        for delta in args.deltas:
            limits.within(delta, (1e-9, limits.MAGNITUDE), "--deltas")
    size = parse_size(args.size)
    check_options(fps=30.0, size=size, trail=40, speed=1.0, panes=3)
    outputs.writable_folder(args.out, "--out")

    def bar(part, total):
        return tqdm(total=total, unit="frame" if part.endswith("video") else "run",
                    desc=part, disable=args.quiet)

    started = time.perf_counter()
    reproduction = Reproduction(args.out, seeds=args.seeds, workers=args.workers,
                                dask=args.dask, steps=args.steps, deltas=args.deltas,
                                rho3=args.rho3, video_size=size, video=not args.no_video,
                                progress=bar, say=say)
    summary = reproduction.run(args.experiments)
    for experiment in ("exp1", "exp2", "obstacles"):
        for arm, figures in summary.get(experiment, {}).items():
            unseen = (f", a target unseen in {format_stat(figures['unseen_steps'])} steps"
                      if experiment == "obstacles" else "")
            say(f"{experiment} {arm:10s}: {plural(figures['seeds'], 'run')}, failures "
                f"{format_stat(figures['failures'])}, final Δ "
                f"{format_stat(figures['final_delta'])}, mean Tr(P) "
                f"{format_stat(figures['mean_trace_P'])}, distance "
                f"{format_stat(figures['mean_distance'])}, unobservable in "
                f"{figures['unobservable_runs']}, losing a robot in "
                f"{figures['runs_losing_a_robot']}{unseen}")
    if "tradeoff" in summary:
        for mode, curve in summary["tradeoff"].items():
            say(f"tradeoff {mode}: " + "  ".join(
                f"Δ={d:g}: {_number(q, '.3g')}/{_number(s, '.3g')}" for d, q, s in
                zip(curve["delta"], curve["tracking_quality"], curve["safety"], strict=True))
                + "  (Tr(P)⁻¹ / Tr(O_Π))")
    say(f"figures, {'' if args.no_video else 'video, '}summary.json and report.html in "
        f"{args.out}/ "
        f"({time.perf_counter() - started:.0f} s)")
    return _failed_runs(reproduction.failures)


class _Parser(NumbersAsValues):
    """argparse with its errors as one line and exit status 2, like every other bad input."""

    def error(self, message):
        raise InputError("", f"{self.prog}: {message}")


def add_run_options(p) -> None:
    """The options of 'mjtrack run' that change the run itself: 'run' takes them, and so
    does each '--arm' of 'compare' (its seeds are compare's, its output compare's)."""
    p.add_argument("--controller", default="scp",
                   help="a registered name (see 'mjtrack controllers') or package.module:Class")
    p.add_argument("--no-risk", action="store_true", help="the paper's no-risk ablation")
    p.add_argument("--robot-risk", type=robot_risk, metavar="RHO3",
                   help="bound each robot's expected detections per step by RHO3 (docs/model.md "
                        "§12); 'off' turns a scenario's bound off")
    p.add_argument("--obstacle-blind", action="store_true",
                   help="the program ignores the obstacles (no clearance, v = 1); the world "
                        "keeps them (docs/model.md §13)")
    p.add_argument("--platform", choices=["point"],
                   help="every robot the paper's point, a single integrator, its reach and "
                        "height kept (docs/model.md §14)")
    p.add_argument("--steps", type=int)


def cmd_compare(args) -> int:
    from mjtrack.experiments.compare import Comparison, parse_arms, table

    def bar(part, total):
        return tqdm(total=total, unit="frame" if part.endswith("video") else "run",
                    desc=part, disable=args.quiet)

    _check_ensemble_options(args)
    outputs.writable_folder(args.out, "--out")
    comparison = Comparison(args.scenarios, parse_arms(args.arms, add_run_options), args.out,
                            seeds=args.seeds, steps=args.steps, workers=args.workers,
                            dask=args.dask, video=args.video, progress=bar, say=say)
    result = comparison.run()
    for name in comparison.scenarios:
        say(table(name, result[name]) + "\n")
    say(f"compare.json, figures{' and videos' if args.video else ''} in {args.out}/ "
        f"({result['meta']['wall_s']:.0f} s)")
    return _failed_runs(comparison.failures)


def _failed_runs(failures) -> int:
    """An ensemble command's status: 1 when some of its runs failed (each already said on
    its own line, and left out of the figures), as for several files."""
    if not failures:
        return 0
    _fail(f"{len(failures)} run{'s' if len(failures) > 1 else ''} failed (listed above); the "
          "figures and summaries hold the others")
    return EXIT_FAILURE


def add_video_options(p) -> None:
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT, even (default 1280x720)")
    p.add_argument("--trail", type=int, default=40,
                   help="control steps of trail behind each body (default 40)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="simulated seconds per video second (default 1)")
    p.add_argument("--camera", choices=["top", "perspective"], default="top",
                   help="top-down (default) or a tilted 3-D view of the same episode")


DESCRIPTION = """\
Adaptive and risk-aware target tracking with heterogeneous robot teams, simulated in MuJoCo.
'mjtrack COMMAND -h' shows a command's options."""

EPILOG = """\
exit status: 0 done, 1 a failure that is not bad input, 2 bad input, 3 no OpenGL backend for a
video, 128+N stopped by signal N (130: Ctrl-C); what was finished is kept.
example: mjtrack run paper-exp1 --render"""


def build_parser() -> argparse.ArgumentParser:
    debug = argparse.ArgumentParser(add_help=False)
    debug.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="show the traceback of a failure (also MJTRACK_DEBUG=1)")
    parser = _Parser(prog="mjtrack", description=DESCRIPTION, epilog=EPILOG,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of a failure (also MJTRACK_DEBUG=1)")
    parser.add_argument("--version", action=_Version, nargs=0,
                        help="print the versions of mjtrack, Python and the libraries")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")

    def command(name, **kwargs):
        return sub.add_parser(name, parents=[debug], **kwargs)

    p = command("scenarios", help="list the bundled scenarios")
    p.set_defaults(func=cmd_scenarios)

    p = command("check", help="validate scenario (.yaml or name) or step (.json) files")
    p.add_argument("files", nargs="+")
    p.set_defaults(func=cmd_check)

    p = command("step-eval", help="evaluate step files at their x0, one JSON line each")
    p.add_argument("files", nargs="+")
    p.set_defaults(func=cmd_step_eval)

    p = command("solve-step", help="solve step files, one JSON answer per line")
    p.add_argument("files", nargs="+")
    p.add_argument("--controller", default="scp",
                   help="a registered name (see 'mjtrack controllers') or package.module:Class")
    p.set_defaults(func=cmd_solve_step)

    p = command("run", help="run one episode headless: log, summary and plots")
    p.add_argument("scenario", help="a bundled scenario's name or a scenario file")
    add_run_options(p)
    p.add_argument("--seed", type=int)
    p.add_argument("--out", help="output folder (default renders/<scenario>-<controller>"
                                 "[-no-risk][-rho3-RHO3][-obstacle-blind][-point]-<seed>)")
    p.add_argument("--dump-step", type=int, metavar="T",
                   help="also write step T's problem as a step file")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--render", nargs="?", const="", metavar="FILE.mp4",
                   help="also render the episode's video (default <out>.mp4)")
    add_video_options(p)
    p.set_defaults(func=cmd_run, labels=None)

    p = command("render", help="render episode logs as MP4 videos (offscreen)")
    p.add_argument("logs", nargs="+", metavar="LOG_DIR", help="folders written by 'mjtrack run'")
    p.add_argument("--out", help="the video file (default LOG_DIR.mp4 beside the folder)")
    p.add_argument("--side-by-side", action="store_true",
                   help="two LOG_DIRs in one video, left and right, on one framing")
    p.add_argument("--labels", nargs="+", metavar="LABEL", help="one caption per LOG_DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_video_options(p)
    p.set_defaults(func=cmd_render)

    p = command("reproduce", help="the paper's experiments (and the obstacles one) as "
                                  "ensembles: figures, videos, summary.json, report.html")
    p.add_argument("experiments", nargs="+",
                   choices=["exp1", "exp2", "tradeoff", "obstacles", "all"])
    p.add_argument("--seeds", type=int, help="runs per arm (default 10 for exp1, exp2 and "
                                             "obstacles, 3 per Δ for tradeoff)")
    p.add_argument("--out", default="renders/reproduce", help="default renders/reproduce")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int,
                       help="local worker processes (default: all cores)")
    where.add_argument("--dask", metavar="tcp://HOST:PORT",
                       help="run on this Dask scheduler instead (pip install 'mjtrack[dask]')")
    p.add_argument("--steps", type=int, help="shorten every run to this many steps")
    p.add_argument("--deltas", type=float, nargs="+", metavar="Δ",
                   help="the trade-off's fixed Δ values (default 0.05 … 3)")
    p.add_argument("--rho3", type=float,
                   help="the per-robot bound ρ3 of exp1's and exp2's robot-risk arm and of "
                        "the obstacles arms that keep it (default 0.002)")
    p.add_argument("--size", default="1920x720",
                   help="the videos' WIDTHxHEIGHT, 3 even-width panes (default 1920x720)")
    p.add_argument("--no-video", action="store_true",
                   help="skip the side-by-side videos of exp1 and obstacles (the longest "
                        "part of each)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_reproduce)

    p = command("compare", help="arms of run options against each other on paired "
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

    p = command("controllers", help="list the registered controllers")
    p.set_defaults(func=cmd_controllers)
    return parser


class _Version(argparse.Action):
    """``--version``: every version :mod:`mjtrack.provenance` records, then exit 0."""

    def __call__(self, parser, namespace, values, option_string=None):
        say(version_text())
        parser.exit()


_debug = False


def _debug_traceback() -> None:
    if _debug:
        import traceback

        traceback.print_exc(file=sys.stderr)


def _describe_error(error: BaseException) -> str:
    if isinstance(error, ControllerError | DivergenceError):
        return str(error)
    if isinstance(error, MemoryError):
        return "out of memory"
    if isinstance(error, StdoutError):
        return error.strerror
    if isinstance(error, OSError) and error.filename is not None:
        return f"{error.filename}: {error.strerror or error}"
    text = " ".join(str(error).split())[:500]
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


def main(argv=None) -> int:
    """Run one command; returns its exit status (see the module's docstring)."""
    global _debug, _stdout
    _debug = os.environ.get("MJTRACK_DEBUG", "") not in ("", "0")
    try:
        args = build_parser().parse_args(argv)
    except InputError as error:
        _fail(str(error))
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # --help or --version into a pipe closed early
        outputs.silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as error:
        _fail(_describe_error(error if isinstance(error, StdoutError)
                              else StdoutError(error.errno, f"cannot write to standard output "
                                                            f"({error.strerror or error})")))
        return EXIT_FAILURE
    _debug = _debug or getattr(args, "debug", False)
    if args.command is None:
        build_parser().print_help(file=_stdout)
        return 0
    signals.install()
    # tqdm's monitor thread would start able to take SIGINT (see mjtrack.signals)
    tqdm.monitor_interval = 0
    with outputs.private_stdout() as stream, warnings.catch_warnings(), \
            np.errstate(all="ignore" if not _debug else "warn"):
        if not _debug:
            warnings.simplefilter("ignore")
        saved, _stdout = _stdout, stream
        try:
            return _run(args)
        finally:
            _stdout = saved


# Options checked by the library under their parameter names, reported as the flags typed.
FLAGS = {"robot_risk": "--robot-risk", "rho3": "--rho3", "fps": "--fps", "speed": "--speed",
         "size": "--size", "trail": "--trail", "seeds": "--seeds", "workers": "--workers",
         "deltas": "--deltas"}


def _run(args) -> int:
    try:
        return args.func(args)
    except InputError as error:
        _debug_traceback()
        _fail(str(InputError(FLAGS[error.field], error.problem) if error.field in FLAGS
                  else error))
        return EXIT_BAD_INPUT
    except RenderBackendError as error:
        _debug_traceback()
        _fail(str(error))
        return EXIT_NO_RENDERER
    except KeyboardInterrupt as error:
        _debug_traceback()
        _fail("interrupted" + (f" ({error.args[0]})" if isinstance(error, signals.Interrupted)
                               and error.signum != signals.signal.SIGINT else ""))
        return signals.exit_status(error)
    except BrokenPipeError:
        outputs.silence_stdout()
        return EXIT_BROKEN_PIPE
    except SystemExit as exit_:
        _debug_traceback()
        _fail(f"a component called sys.exit({exit_.code!r})")
        return EXIT_FAILURE
    except BaseException as error:  # noqa: BLE001 - any other failure is one line, exit 1
        _debug_traceback()
        _fail(_describe_error(error))
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
