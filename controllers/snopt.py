"""``snopt``: the paper's own approach, the program of MODEL.md §8 as one nonlinear program
solved by SNOPT through pydrake (the optional extra ``mjtrack[snopt]``), fed the model's
analytic gradients. Variables z = [x (2N), δ1 (M), δ2 (1, risk-aware and observable only)].
"""

import numpy as np

from mjtrack.model.problem import StepProblem

from .base import Controller, Solution, project_to_move_limit


def _pydrake():
    try:
        from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
        from pydrake.solvers import MathematicalProgram, SnoptSolver, SolutionResult, SolverOptions
    except ImportError:
        raise ImportError("the snopt controller needs pydrake: pip install 'mjtrack[snopt]'"
                          ) from None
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
        prog = MathematicalProgram()
        x_var = prog.NewContinuousVariables(2 * n, "x")
        d1 = prog.NewContinuousVariables(m, "delta1")
        d2 = prog.NewContinuousVariables(1, "delta2") if risk else None
        delta = problem.delta_eff

        def with_gradient(function):
            def evaluate(z):
                if z.dtype != object:
                    return function(z)[0]
                value, jacobian = function(extract_value(z).ravel())
                return initialize(value, jacobian @ extract_gradient(z)).ravel()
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

        prog.AddConstraint(with_gradient(move), np.zeros(n), np.full(n, params.d_m ** 2),
                           x_var)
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

        evaluation = problem.evaluate(x0)
        guess = np.concatenate([x0.ravel(), evaluation.delta1] + ([[evaluation.delta2]]
                                                                  if risk else []))
        options = SolverOptions()
        solver_id = self.solver.solver_id()
        options.SetOption(solver_id, "Major optimality tolerance", self.tolerance)
        options.SetOption(solver_id, "Major feasibility tolerance", 1e-10)
        options.SetOption(solver_id, "Major iterations limit", self.iteration_limit)
        result = self.solver.Solve(prog, guess, options)
        outcome = result.get_solution_result()
        x = np.asarray(result.GetSolution(x_var), dtype=float).reshape(n, 2)
        if not np.all(np.isfinite(x)):
            x = x0.copy()
        x = project_to_move_limit(problem, x)
        infeasible_start = problem.spacing_violation(x0) > 0
        # From a start that breaks spacing SNOPT ends "infeasible" or "cannot be improved"
        # (info 41) at the least violation it can reach: that is the answer, not an error.
        failed = not result.is_success() and not infeasible_start
        details = result.get_solver_details()
        return Solution(
            x=x, iterations=int(getattr(details, "info", 0)),
            solver_error=failed and outcome != SolutionResult.kIterationLimit,
            max_iterations=outcome == SolutionResult.kIterationLimit,
            diagnostics={"snopt_result": str(outcome).split(".")[-1],
                         "snopt_info": int(getattr(details, "info", 0))})
