"""``snopt``: the paper's own approach, the program of MODEL.md §8 as one nonlinear program
solved by SNOPT through pydrake (the optional extra ``mjtrack[snopt]``), fed the model's
analytic gradients. Variables z = [x (2N), δ1 (M), δ2 (1, risk-aware and observable only),
δ3 (one per robot under the per-robot risk bound of MODEL.md §12, when it is on)]. Among
obstacles (MODEL.md §13) the tracking and per-robot risk rows carry the soft visibility (the
model's f_j and log h_i with their analytic gradients) and each of the step's clearance rows
is a constraint sd_o(x_i) ≥ its bound.

pydrake does not pass on SNOPT's iteration count, so ``iterations`` is reported as 0 (unknown);
the diagnostics carry SNOPT's exit ``snopt_info`` and the number of ``evaluations`` of the
program's functions. A Ctrl-C during the solve (SNOPT stops with "terminated during function
evaluation") is raised as the KeyboardInterrupt it is.
"""

import numpy as np

from mjtrack.extras import install_hint
from mjtrack.model.problem import StepProblem
from mjtrack.signals import held

from .base import Controller, Solution, project_to_move_limit

INTERRUPTED_INFO = (71, 72, 73, 74)
"""SNOPT's exits "terminated during function / constraint / objective evaluation" and "from
the monitor routine": a solve stopped by an interrupt, not an answer."""


def _pydrake():
    try:
        from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
        from pydrake.solvers import MathematicalProgram, SnoptSolver, SolutionResult, SolverOptions
    except ImportError:
        raise ImportError(install_hint("snopt")) from None
    return (ExtractGradient, ExtractValue, InitializeAutoDiff, MathematicalProgram,
            SnoptSolver, SolutionResult, SolverOptions)


class SnoptController(Controller):
    """SNOPT from x0 (one start, no warm start), as the paper did."""

    name = "snopt"

    def __init__(self, n_robots: int, n_targets: int, *, tolerance: float = 1e-8,
                 iteration_limit: int = 1000):
        super().__init__(n_robots, n_targets)
        self._drake = _pydrake()
        self.tolerance = tolerance
        self.iteration_limit = iteration_limit
        self.solver = self._drake[4]()
        if not self.solver.available():
            raise ImportError("pydrake is installed but its SNOPT solver is not available")

    def solve(self, problem: StepProblem) -> Solution:
        (extract_gradient, extract_value, initialize, MathematicalProgram, _, SolutionResult,
         SolverOptions) = self._drake
        n, m = self.n_robots, self.n_targets
        params = problem.params
        risk = problem.has_risk_constraint
        bounded = np.flatnonzero(problem.robot_risk_bounded)
        prog = MathematicalProgram()
        x_var = prog.NewContinuousVariables(2 * n, "x")
        d1 = prog.NewContinuousVariables(m, "delta1")
        d2 = prog.NewContinuousVariables(1, "delta2") if risk else None
        d3 = prog.NewContinuousVariables(len(bounded), "delta3") if len(bounded) else None
        delta = problem.delta_eff
        interrupted = []
        evaluations = [0]

        def with_gradient(function):
            def evaluate(z):
                # pydrake turns an exception in a callback into a RuntimeError: remember a
                # Ctrl-C here so that it can be raised as what it is after the solve.
                try:
                    evaluations[0] += 1
                    if z.dtype != object:
                        return function(z)[0]
                    value, jacobian = function(extract_value(z).ravel())
                    return initialize(value, jacobian @ extract_gradient(z)).ravel()
                except KeyboardInterrupt:
                    interrupted.append(True)
                    raise
            return evaluate

        x0 = problem.robots

        def move(z):
            offset = z.reshape(n, 2) - x0
            jacobian = np.zeros((n, 2 * n))
            for i in range(n):
                jacobian[i, 2 * i: 2 * i + 2] = 2 * offset[i]
            return np.einsum("na,na->n", offset, offset), jacobian

        pair_i, pair_k = problem.pairs

        def spacing(z):
            x = z.reshape(n, 2)
            separation = x[pair_i] - x[pair_k]
            jacobian = np.zeros((len(pair_i), 2 * n))
            for q, (i, k) in enumerate(zip(pair_i, pair_k, strict=True)):
                jacobian[q, 2 * i: 2 * i + 2] = 2 * separation[q]
                jacobian[q, 2 * k: 2 * k + 2] = -2 * separation[q]
            return np.einsum("pa,pa->p", separation, separation), jacobian

        def tracking(z):
            f, grad = problem.tracking_error(z[: 2 * n].reshape(n, 2), gradient=True)
            return f - z[2 * n:], np.hstack([grad.reshape(m, -1), -np.eye(m)])

        def sog(z):
            g, grad = problem.sog_trace_inverse(z[: 2 * n].reshape(n, 2), gradient=True)
            return np.array([g - z[-1]]), np.append(grad.ravel(), -1.0)[None]

        prog.AddConstraint(with_gradient(move), np.zeros(n), problem.move_limit ** 2, x_var)
        if len(pair_i):
            prog.AddConstraint(with_gradient(spacing), np.full(len(pair_i), params.d_n ** 2),
                               np.full(len(pair_i), np.inf), x_var)
        prog.AddConstraint(with_gradient(tracking), np.full(m, -np.inf), np.asarray(params.rho1),
                           np.concatenate([x_var, d1]))
        prog.AddBoundingBoxConstraint(0.0, np.inf, d1)
        prog.AddLinearCost(np.full(m, params.w1 * delta), 0.0, d1)
        if risk:
            prog.AddConstraint(with_gradient(sog), [-np.inf], [params.rho2],
                               np.concatenate([x_var, d2]))
            prog.AddBoundingBoxConstraint(0.0, np.inf, d2)
            prog.AddQuadraticCost(np.array([[2.0 * params.w2 / delta]]), np.zeros(1), d2)
        if d3 is not None:
            columns = np.stack([2 * bounded, 2 * bounded + 1], axis=1)

            def robot_risk(z):
                log_h, grad = problem.log_robot_risk(z[: 2 * n].reshape(n, 2), gradient=True)
                jacobian = np.zeros((len(bounded), 2 * n + len(bounded)))
                rows = np.arange(len(bounded))[:, None]
                jacobian[rows, columns] = grad[bounded]
                jacobian[:, 2 * n:] = -np.eye(len(bounded))
                return log_h[bounded] - z[2 * n:], jacobian

            prog.AddConstraint(with_gradient(robot_risk), np.full(len(bounded), -np.inf),
                               np.full(len(bounded), np.log(params.rho3)),
                               np.concatenate([x_var, d3]))
            prog.AddBoundingBoxConstraint(0.0, np.inf, d3)
            prog.AddQuadraticCost(2.0 * params.robot_risk_weight / delta * np.eye(len(bounded)),
                                  np.zeros(len(bounded)), d3)

        rows = problem.clearance_rows
        if rows is not None and rows.count:
            clearance_columns = np.stack([2 * rows.robot, 2 * rows.robot + 1], axis=1)

            def clearance(z):
                value, grad = problem.clearance_constraints(z.reshape(n, 2), gradient=True)
                jacobian = np.zeros((rows.count, 2 * n))
                jacobian[np.arange(rows.count)[:, None], clearance_columns] = grad
                return value, jacobian

            prog.AddConstraint(with_gradient(clearance), np.asarray(rows.bound),
                               np.full(rows.count, np.inf), x_var)

        evaluation = problem.evaluate(x0)
        guess = np.concatenate([x0.ravel(), evaluation.delta1]
                               + ([[evaluation.delta2]] if risk else [])
                               + ([evaluation.delta3[bounded]] if d3 is not None else []))
        options = SolverOptions()
        solver_id = self.solver.solver_id()
        options.SetOption(solver_id, "Major optimality tolerance", self.tolerance)
        options.SetOption(solver_id, "Major feasibility tolerance", 1e-10)
        options.SetOption(solver_id, "Major iterations limit", self.iteration_limit)
        try:
            with held():
                result = self.solver.Solve(prog, guess, options)
        except RuntimeError:
            if interrupted:
                raise KeyboardInterrupt from None
            raise
        info = int(getattr(result.get_solver_details(), "info", 0))
        if interrupted or info in INTERRUPTED_INFO:
            raise KeyboardInterrupt
        outcome = result.get_solution_result()
        x = np.asarray(result.GetSolution(x_var), dtype=float).reshape(n, 2)
        if not np.all(np.isfinite(x)):
            x = x0.copy()
        x = project_to_move_limit(problem, x)
        infeasible_start = (problem.spacing_violation(x0) > 0
                            or problem.clearance_violation(x0) > 0)
        # From a start that breaks spacing (or clearance) SNOPT ends "infeasible" or "cannot be
        # improved" (info 41) at the least violation it can reach: that is the answer, not an
        # error.
        failed = not result.is_success() and not infeasible_start
        return Solution(
            x=x, iterations=0,
            solver_error=failed and outcome != SolutionResult.kIterationLimit,
            max_iterations=outcome == SolutionResult.kIterationLimit,
            diagnostics={"snopt_result": str(outcome).split(".")[-1], "snopt_info": info,
                         "evaluations": evaluations[0]})
