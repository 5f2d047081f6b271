"""The ``mjtrack`` command line: headless runs, step files, scenarios."""

import argparse
import json
import sys

import numpy as np

from mjtrack import scenario as scenarios
from mjtrack.errors import InputError
from mjtrack.model.problem import RESULT_FORMAT, StepProblem

EXIT_BAD_INPUT = 2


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
                problem = sc.step_problem(sc.robot_starts(), sc.gamma_deploy(),
                                          sc.target_starts(),
                                          np.tile(sc.initial_cov * np.eye(2),
                                                  (sc.n_targets, 1, 1)))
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


def cmd_step_eval(args) -> int:
    status = 0
    for name in args.files:
        try:
            problem = StepProblem.load(name)
        except InputError as error:
            _fail(f"{name}: {error}")
            status = EXIT_BAD_INPUT
            continue
        print(json.dumps(answer_json(problem, problem.robots, "x0", None, {"file": name})))
    return status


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
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as error:
        _fail(str(error))
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        _fail("interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
