"""``scp``: sequential convex programming on the per-step program (MODEL.md §8).

At each iterate x: linearise f_j, g, the per-robot risk log h_i (MODEL.md §12, when on) and
the spacing constraints, model the move disc by its
tangent half-plane plus its own curvature in the QP's Hessian, solve the QP
(:mod:`.subproblem`), pull the step radially back onto the disc, and accept it by a merit
function of the EXACT objective and exact spacing violation (never the linearised ones); a
trust region shrinks on rejection and grows on good agreement. A second-order correction
re-solves once when the radial projection breaks spacing.

Tie-break (MODEL.md §8 allows one): ε·‖x − x0‖² with ε = ``tie_break``, so that among equally
good x the robots move least. It enters the merit but never the reported objective.
"""

import numpy as np

from mjtrack.model.problem import StepProblem

from .base import Controller, Solution, project_to_move_limit
from .subproblem import INFINITY, CvxpySubproblem, Layout, OsqpSubproblem, QPData


class SCPController(Controller):
    """Sequential convex programming with OSQP updated in place (``backend="osqp"``) or the
    cvxpy reference formulation (``backend="cvxpy"``, slower, for checking)."""

    name = "scp"

    def __init__(self, n_robots: int, n_targets: int, *, max_iterations: int = 40,
                 tolerance: float = 1e-9, tie_break: float = 1e-6, backend: str = "osqp"):
        super().__init__(n_robots, n_targets)
        if backend not in ("osqp", "cvxpy"):
            raise ValueError(f"backend must be 'osqp' or 'cvxpy', got {backend!r}")
        self.max_iterations = max_iterations
        self.tolerance = tolerance
        self.tie_break = tie_break
        self.backend = backend
        self._subproblems: dict = {}
        self._previous: tuple[np.ndarray, np.ndarray] | None = None

    def reset(self) -> None:
        self._previous = None

    # --- the exact merit and the QP model of it --------------------------------------

    def _penalty(self, problem: StepProblem) -> float:
        """ν, the price of spacing violation: far above any multiplier the objective has."""
        robot_risk = (problem.params.robot_risk_weight / problem.delta_eff
                      if problem.has_robot_risk_constraint else 0.0)
        return 10.0 * (1.0 + problem.params.w1 * problem.delta_eff * problem.n_targets
                      + problem.params.w2 / problem.delta_eff + robot_risk)

    def _merit(self, problem: StepProblem, x: np.ndarray, nu: float) -> float:
        f = problem.tracking_error(x)
        g = problem.sog_trace_inverse(x) if problem.has_risk_constraint else 0.0
        log_h = problem.log_robot_risk(x) if problem.has_robot_risk_constraint else None
        _, _, objective = problem.objective_terms(f, g, log_h)
        offset = x - problem.robots
        return (objective + self.tie_break * float(np.sum(offset * offset))
                + nu * problem.spacing_violation(x))

    def _objective_gradient(self, problem: StepProblem, lin, delta1, delta2) -> np.ndarray:
        """∂/∂x of k1 + k2 where slacks are positive (N×p): the direction each robot wants."""
        active = delta1 > 0
        grad = problem.params.w1 * problem.delta_eff * lin.grad_f[active].sum(axis=0)
        if problem.has_risk_constraint and delta2 > 0:
            grad = grad + 2.0 * problem.params.w2 / problem.delta_eff * delta2 * lin.grad_g
        if problem.has_robot_risk_constraint:
            delta3 = problem.robot_risk_slack(lin.log_h)
            grad = grad + (2.0 * problem.params.robot_risk_weight / problem.delta_eff
                           * delta3[:, None] * lin.grad_log_h)
        return grad

    # --- one step ----------------------------------------------------------------------

    def _subproblem(self, problem: StepProblem, pairs: np.ndarray):
        key = (problem.has_risk_constraint, problem.has_robot_risk_constraint, pairs.tobytes())
        if key not in self._subproblems:
            layout = Layout(self.n_robots, self.n_targets, problem.has_risk_constraint, pairs,
                            problem.has_robot_risk_constraint)
            cls = OsqpSubproblem if self.backend == "osqp" else CvxpySubproblem
            self._subproblems = {key: cls(layout)}
        return self._subproblems[key]

    def _screened_pairs(self, problem: StepProblem) -> np.ndarray:
        """Pairs that can come within d_n this step (all others cannot break spacing)."""
        i, k = problem.pairs
        gap = np.linalg.norm(problem.robots[i] - problem.robots[k], axis=1)
        close = gap < problem.params.d_n + 2.0 * problem.params.d_m + 1e-9
        return np.stack([i[close], k[close]], axis=1).astype(np.int64).reshape(-1, 2)

    def _start(self, problem: StepProblem, nu: float) -> np.ndarray:
        """The best by merit of x0, the previous step's move repeated (a warm start) and the
        steepest-descent point on the move disc."""
        x0 = problem.robots
        candidates = [x0]
        if self._previous is not None and self._previous[0].shape == x0.shape:
            candidates.append(project_to_move_limit(problem, x0 + self._previous[1]
                                                    - self._previous[0]))
        lin = problem.linearise(x0)
        delta1, delta2, _ = problem.objective_terms(lin.f, lin.g if np.isfinite(lin.g) else 0.0,
                                                    lin.log_h)
        grad = self._objective_gradient(problem, lin, delta1, delta2)
        norm = np.linalg.norm(grad, axis=1, keepdims=True)
        steepest = x0 - problem.params.d_m * grad / np.where(norm > 0, norm, 1.0)
        candidates.append(project_to_move_limit(problem, steepest))
        merits = [self._merit(problem, c, nu) for c in candidates]
        return candidates[int(np.argmin(merits))].copy()

    def _qp_data(self, problem, x, lin, pairs, mu, trust, nu, normals_at=None) -> QPData:
        params = problem.params
        x0 = problem.robots
        offset = x - x0
        radius = np.linalg.norm(offset, axis=1)
        on = radius > 1e-9
        unit = np.where(on[:, None], offset / np.where(on, radius, 1.0)[:, None], 0.0)
        curvature = np.where(on, mu / np.where(on, radius, 1.0), 0.0)
        hessian = (curvature[:, None, None] * (np.eye(2) - unit[:, :, None] * unit[:, None, :])
                   + 2.0 * self.tie_break * np.eye(2))

        if len(pairs):
            base = x if normals_at is None else normals_at
            separation = base[pairs[:, 0]] - base[pairs[:, 1]]
            length = np.linalg.norm(separation, axis=1)
            normal = np.where(length[:, None] > 1e-12,
                              separation / np.maximum(length, 1e-12)[:, None], [1.0, 0.0])
            current = np.einsum("pa,pa->p", normal, x[pairs[:, 0]] - x[pairs[:, 1]])
            spacing_rhs = params.d_n - current
        else:
            normal, spacing_rhs = np.zeros((0, 2)), np.zeros(0)

        lower = np.maximum(-trust, -params.d_m - offset).ravel()
        upper = np.minimum(trust, params.d_m - offset).ravel()
        risk = problem.has_risk_constraint
        robot_risk = {}
        if problem.has_robot_risk_constraint:
            robot_risk = dict(
                grad_log_h=lin.grad_log_h,
                rhs_log_h=np.where(problem.robot_risk_bounded,
                                   np.log(params.rho3) - lin.log_h, INFINITY),
                delta3_curvature=2.0 * params.robot_risk_weight / problem.delta_eff)
        return QPData(
            hessian=hessian,
            q_dx=(2.0 * self.tie_break * offset).ravel(),
            delta1_cost=params.w1 * problem.delta_eff,
            delta2_curvature=2.0 * params.w2 / problem.delta_eff,
            grad_f=lin.grad_f.reshape(self.n_targets, -1),
            rhs_f=np.asarray(params.rho1) - lin.f,
            grad_g=lin.grad_g.ravel() if risk else None,
            rhs_g=params.rho2 - lin.g if risk else 0.0,
            move_normal=unit,
            move_rhs=np.where(on, params.d_m - radius, INFINITY),
            spacing_normal=normal, spacing_rhs=spacing_rhs, spacing_cost=nu,
            dx_lower=lower, dx_upper=upper, **robot_risk)

    def _model_merit(self, problem, data: QPData, pairs: np.ndarray, dx: np.ndarray,
                     nu: float, lin_f, lin_g, offset) -> float:
        """The QP's own model of the merit at step dx (dx = 0: the merit at x)."""
        params = problem.params
        step = dx.reshape(-1, 2)
        f = lin_f + data.grad_f @ dx
        value = params.w1 * problem.delta_eff * float(np.maximum(0.0, f - params.rho1).sum())
        if data.grad_g is not None:
            g = lin_g + data.grad_g @ dx
            value += params.w2 / problem.delta_eff * max(0.0, g - params.rho2) ** 2
        if data.grad_log_h is not None:
            excess = np.einsum("na,na->n", data.grad_log_h, step) - data.rhs_log_h
            value += data.delta3_curvature / 2.0 * float(np.sum(np.maximum(0.0, excess) ** 2))
        if len(data.spacing_rhs):
            i, k = pairs[:, 0], pairs[:, 1]
            lhs = np.einsum("pa,pa->p", data.spacing_normal, step[i] - step[k])
            value += nu * max(0.0, float(np.max(data.spacing_rhs - lhs)))
        curvature = np.einsum("na,nab,nb->", step, data.hessian - 2 * self.tie_break * np.eye(2),
                              step)
        moved = offset + step
        return value + 0.5 * curvature + self.tie_break * float(np.sum(moved * moved))

    def solve(self, problem: StepProblem) -> Solution:
        nu = self._penalty(problem)
        pairs = self._screened_pairs(problem)
        qp = self._subproblem(problem, pairs)
        osqp_before = getattr(qp, "osqp_time_s", 0.0)

        x = self._start(problem, nu)
        merit = self._merit(problem, x, nu)
        trust = problem.params.d_m
        mu = np.zeros(self.n_robots)
        solver_error = False
        converged = False
        iterations = 0
        qp_solves = 0
        for iteration in range(1, self.max_iterations + 1):
            iterations = iteration
            lin = problem.linearise(x)
            lin_g = lin.g if problem.has_risk_constraint else 0.0
            if not np.any(mu):
                delta1, delta2, _ = problem.objective_terms(lin.f, lin_g, lin.log_h)
                grad = self._objective_gradient(problem, lin, delta1, delta2)
                offset = x - problem.robots
                radius = np.linalg.norm(offset, axis=1)
                unit = offset / np.maximum(radius, 1e-12)[:, None]
                mu = np.maximum(0.0, -np.einsum("na,na->n", unit, grad))
            data = self._qp_data(problem, x, lin, pairs, mu, trust, nu)
            solution = qp.solve(data)
            qp_solves += 1
            if not solution.ok:
                solver_error = True
                break
            offset = x - problem.robots
            predicted = (self._model_merit(problem, data, pairs, np.zeros_like(solution.dx), nu,
                                           lin.f, lin_g, offset)
                         - self._model_merit(problem, data, pairs, solution.dx, nu, lin.f,
                                             lin_g, offset))
            if predicted <= self.tolerance * max(1.0, abs(merit)):
                converged = True
                break
            trial = project_to_move_limit(problem, x + solution.dx.reshape(-1, 2))
            if (len(pairs) and problem.spacing_violation(trial)
                    > max(problem.spacing_violation(x), 1e-12)):
                corrected = qp.solve(self._qp_data(problem, x, lin, pairs, mu, trust, nu,
                                                   normals_at=trial))
                qp_solves += 1
                if corrected.ok:
                    alternative = project_to_move_limit(problem,
                                                        x + corrected.dx.reshape(-1, 2))
                    if self._merit(problem, alternative, nu) < self._merit(problem, trial, nu):
                        trial = alternative
            trial_merit = self._merit(problem, trial, nu)
            ratio = (merit - trial_merit) / predicted
            step_length = float(np.max(np.abs(trial - x)))
            if ratio >= 0.1:
                x, merit = trial, trial_merit
                mu = solution.move_duals
                if ratio > 0.75 and step_length >= 0.5 * trust:
                    trust = min(2.0 * trust, 2.0 * problem.params.d_m)
            else:
                trust = 0.25 * min(trust, max(step_length, 1e-3 * trust))
            if trust < 1e-10 or (ratio >= 0.1 and step_length < 1e-10):
                converged = True
                break

        self._previous = (problem.robots.copy(), x.copy())
        return Solution(
            x=x, iterations=iterations, solver_error=solver_error,
            max_iterations=not converged and not solver_error,
            diagnostics={"qp_solves": qp_solves,
                         "osqp_time_s": getattr(qp, "osqp_time_s", 0.0) - osqp_before,
                         "screened_pairs": int(len(pairs))})
