"""``scp``: sequential convex programming on the per-step program (MODEL.md §8).

At each iterate x: linearise f_j, g, the per-robot risk log h_i (MODEL.md §12, when on) and
the spacing constraints, model the move disc by its
tangent half-plane plus its own curvature in the QP's Hessian, solve the QP
(:mod:`.subproblem`), pull the step radially back onto the disc, and accept it by a merit
function of the EXACT objective and exact spacing violation (never the linearised ones); a
trust region shrinks on rejection and grows on good agreement. A second-order correction
re-solves once when the radial projection breaks spacing.

Among obstacles (MODEL.md §13): each clearance row of the step
(:attr:`~mjtrack.model.problem.StepProblem.clearance_rows`: r_c, the least violation where
r_c is out of reach, far pairs dropped) is its linearisation, a half-plane inside the free
space since sd_o is convex, and hard while the iterate keeps it (:mod:`.subproblem`); a trial
that the radial pull onto the move disc takes out of such a half-plane is pulled back along
its step into it, and no start is taken that breaks the rows more than x0 does, so that every
iterate keeps the clearance x0 keeps. The merit adds ν times the rows' worst violation. Where
the radial pull breaks spacing or clearance, the second-order correction moves those rows by
the pull itself (the QP's own point kept them) rather than linearising spacing anew. The
tracking and per-robot risk rows are linearised through the sight-line clearance d (its
gradient ∇d by the chain rule into log v, never v itself), the QP's curvature is v's with d
linear (:meth:`~mjtrack.model.problem.StepProblem.hessian_blocks`), v is evaluated exactly in
the merit, and the trust region is at most 1/κ while a visibility term σ(κ(d ∓ m)) of the
program lies between 0.05 and 0.95, where v changes by orders of magnitude within a few 1/κ.
Without obstacles the iteration is the one it was before them, answer for answer.

Tie-break (MODEL.md §8 allows one): ε·‖x − x0‖² with ε = ``tie_break``, so that among equally
good x the robots move least. It enters the merit but never the reported objective.

An answer depends on its problem alone: the iterations start from the best by merit of x0,
``problem.x_start`` (when given) and the steepest-descent point; OSQP is set up afresh each
step. :meth:`SCPController.warm_start` says which start the controller's memory of the
previous step suggests, for the simulator to write into the problem as ``x_start``.

Two ways to run the same iteration: compiled (the default: :mod:`.scp_kernel`, one call per
step, the QP solved by OSQP or DAQP from compiled code) and this module's Python loop, the
readable reference that the compiled step is tested against (and the only one that takes the
cvxpy QP). QP backends: ``osqp`` (the default; each answer made exact on the active set OSQP
identifies where it can be, see :func:`.qp_kernel.exact_on_active_set`), ``daqp`` (an exact
dense active-set solver; registered as the controller ``scp-exact``) and ``cvxpy``
(Clarabel, for checking).
"""

import numpy as np

from mjtrack.model import sym2
from mjtrack.model.problem import ClearanceRows, StepProblem
from mjtrack.model.visibility import in_transition

from .base import Controller, Solution, hold_position, project_to_move_limit
from .subproblem import (
    INFINITY,
    CvxpySubproblem,
    DaqpSubproblem,
    Layout,
    OsqpSubproblem,
    QPData,
)

LARGEST_COORDINATE = 1e12
"""Beyond this, positions and distances lose the precision the program needs (a 0.33 m move
at 1e16 m is below one ulp): such a problem gets x0 and ``solver_error``."""

COUNTERS = ("osqp_time_s", "admm_iterations", "tight_admm_iterations")
"""What the OSQP subproblem counts (time inside OSQP, ADMM iterations, those of them in
solves run to the tight tolerance), reported per step in the diagnostics; 0 for the cvxpy
reference."""


BACKENDS = {"osqp": OsqpSubproblem, "daqp": DaqpSubproblem, "cvxpy": CvxpySubproblem}
"""The QP backends of the Python loop; ``osqp`` and ``daqp`` also run compiled."""


class SCPController(Controller):
    """Sequential convex programming. ``backend``: the QP solver, ``osqp`` (default), ``daqp``
    (exact) or ``cvxpy`` (the reference formulation, slower, for checking); ``compiled``
    (default True for osqp and daqp): run the step compiled (:mod:`.scp_kernel`), else this
    module's Python loop."""

    name = "scp"
    default_backend = "osqp"

    def __init__(self, n_robots: int, n_targets: int, *, max_iterations: int = 100,
                 tolerance: float = 1e-9, tie_break: float = 1e-6, backend: str | None = None,
                 compiled: bool | None = None):
        super().__init__(n_robots, n_targets)
        backend = self.default_backend if backend is None else backend
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(map(repr, BACKENDS))}, got "
                             f"{backend!r}")
        if compiled is None:
            compiled = backend != "cvxpy"
        if compiled and backend == "cvxpy":
            raise ValueError("backend 'cvxpy' runs in the Python loop only (compiled=False)")
        self.max_iterations = max_iterations
        self.tolerance = tolerance
        self.tie_break = tie_break
        self.backend = backend
        self.compiled = bool(compiled)
        self._subproblems: dict = {}
        self._previous: tuple[np.ndarray, np.ndarray] | None = None
        if self.compiled:
            from . import compiled as kernels

            self._kernels = kernels
            self._solver = kernels.solver(backend)

    @classmethod
    def prepare(cls) -> None:
        """Compile the kernels (first use after an install) or load them from numba's cache,
        before a pool of workers starts, so that the workers find them there
        (:func:`mjtrack.experiments.ensemble.prepare`)."""
        if cls.default_backend != "cvxpy":
            from . import compiled

            compiled.warm()

    def reset(self) -> None:
        self._previous = None

    def warm_start(self, problem: StepProblem) -> np.ndarray | None:
        """The start the previous step suggests: its move repeated from this x0, pulled onto
        the move disc; None before a first step or for another team size."""
        if self._previous is None or self._previous[0].shape != problem.robots.shape:
            return None
        x0, x = self._previous
        return project_to_move_limit(problem, problem.robots + (x - x0))

    # --- the exact merit and the QP model of it --------------------------------------

    def _penalty(self, problem: StepProblem) -> float:
        """ν, the price of spacing violation: far above any multiplier the objective has."""
        robot_risk = (problem.params.robot_risk_weight / problem.delta_eff
                      if _robot_risk_rows(problem) else 0.0)
        return 10.0 * (1.0 + problem.params.w1 * problem.delta_eff * problem.n_targets
                      + problem.params.w2 / problem.delta_eff + robot_risk)

    def _merit(self, problem: StepProblem, x: np.ndarray, nu: float, lin=None) -> float:
        """The exact merit at x, from the linearisation at x when the caller has it."""
        if lin is None:
            f, g, log_h = problem.values(x)
            g = g if problem.has_risk_constraint else 0.0
        else:
            f, g, log_h = lin.f, (lin.g if problem.has_risk_constraint else 0.0), lin.log_h
        _, _, objective = problem.objective_terms(f, g, log_h)
        offset = x - problem.robots
        merit = (objective + self.tie_break * float(np.einsum("na,na->", offset, offset))
                 + nu * problem.spacing_violation(x))
        if problem.obstacles is None:
            return merit
        return merit + nu * _clearance_violation(problem, x,
                                                 None if lin is None else lin.clearance)

    def _objective_gradient(self, problem: StepProblem, lin) -> np.ndarray:
        """∂/∂x of k1 + k2 where slacks are positive (N×p): the direction each robot wants."""
        params = problem.params
        active = lin.f > np.asarray(params.rho1)
        grad = params.w1 * problem.delta_eff * lin.grad_f[active].sum(axis=0)
        if problem.has_risk_constraint and lin.g > params.rho2:
            grad = grad + (2.0 * params.w2 / problem.delta_eff * (lin.g - params.rho2)
                           * lin.grad_g)
        if problem.has_robot_risk_constraint:
            delta3 = problem.robot_risk_slack(lin.log_h)
            grad = grad + (2.0 * params.robot_risk_weight / problem.delta_eff
                           * delta3[:, None] * lin.grad_log_h)
        return grad

    def _objective_curvature(self, problem: StepProblem, x: np.ndarray, lin, trust: float,
                             duals: np.ndarray | None = None) -> np.ndarray:
        """Each robot's 2×2 block of the Hessian of the Lagrangian that the QP's rows do not
        carry (N×2×2), clipped to positive semidefinite:

            Σ_j λ_j ∂²f_j/∂x_i² + λ_g ∂²g/∂x_i² + λ_i ∂²log h_i/∂x_i²,

        λ the multipliers of the tracking, SOG and per-robot risk rows of the last QP
        (``duals``), or before the first QP their values where the slacks are positive:
        λ_j = w1·Δ_eff where f_j > ρ1_j, λ_g = 2(w2/Δ_eff)(g − ρ2)₊, λ_i = 2(w3/Δ_eff)·δ3_i
        (the slacks' own squares give the Gauss-Newton parts). Blocks coupling two robots are
        left out, so the QP's model is block-diagonal; f_j's cone at a robot on an estimate
        gets the curvature of a step of the trust region's length (``trust``). With it, exact
        QPs reach an interior optimum in a few steps instead of zig-zagging along the trust
        region."""
        params = problem.params
        m = problem.n_targets
        hess_f, hess_g, hess_log_h = problem.hessian_blocks(lin, floor=trust)
        if duals is None:
            weight_f = np.where(lin.f > np.asarray(params.rho1),
                                params.w1 * problem.delta_eff, 0.0)
            weight_g = (2.0 * params.w2 / problem.delta_eff * max(0.0, lin.g - params.rho2)
                        if hess_g is not None else 0.0)
            weight_h = (2.0 * params.robot_risk_weight / problem.delta_eff
                        * problem.robot_risk_slack(lin.log_h)
                        if hess_log_h is not None else None)
        else:
            weight_f = duals[:m]
            weight_g = duals[m] if hess_g is not None else 0.0
            weight_h = duals[m + int(hess_g is not None):] if hess_log_h is not None else None
        blocks = np.einsum("j,jnc->nc", weight_f, hess_f)
        if hess_g is not None:
            blocks = blocks + weight_g * hess_g
        if weight_h is not None and len(weight_h):
            blocks = blocks + weight_h[:, None] * hess_log_h
        return sym2.matrix(sym2.psd_part(blocks))

    # --- one step ----------------------------------------------------------------------

    def _subproblem(self, problem: StepProblem, pairs: np.ndarray):
        rows = _clearance_rows(problem)
        clearance_robots = None if rows is None else np.asarray(rows.robot, np.int64)
        key = (problem.has_risk_constraint, _robot_risk_rows(problem), pairs.tobytes(),
               None if rows is None else clearance_robots.tobytes())
        if key not in self._subproblems:
            layout = Layout(self.n_robots, self.n_targets, problem.has_risk_constraint, pairs,
                            _robot_risk_rows(problem), clearance_robots)
            cls = BACKENDS[self.backend]
            if len(self._subproblems) >= 8:
                self._subproblems.pop(next(iter(self._subproblems)))
            self._subproblems[key] = cls(layout)
        qp = self._subproblems[key]
        qp.reset()
        return qp

    def _screened_pairs(self, problem: StepProblem, reach: np.ndarray) -> np.ndarray:
        """Pairs that can come within d_n this step (all others cannot break spacing)."""
        i, k = problem.pairs
        gap = problem.robots[i] - problem.robots[k]
        close = (np.sqrt(np.einsum("pa,pa->p", gap, gap))
                 < problem.params.d_n + (reach[i] + reach[k]) + 1e-9)
        return np.stack([i[close], k[close]], axis=1).astype(np.int64).reshape(-1, 2)

    def _reach(self, problem: StepProblem) -> np.ndarray:
        """The move radius that can matter, per robot (N): d_m,i, capped where the robots
        could reach past every target and every other robot with room to spare (a looser
        limit than that changes nothing a step can gain, and 1e300 would overflow the QP)."""
        points = np.vstack([problem.robots, problem.target_mean])
        span = float(np.max(points.max(axis=0) - points.min(axis=0)))
        cap = (2.0 * span + problem.n_robots * problem.params.d_n
               + 20.0 * problem.team.risk_terms["spread"] + 100.0)
        return np.minimum(problem.move_limit, cap)

    def _start(self, problem: StepProblem, reach: np.ndarray, nu: float, lin, merit: float):
        """The best by merit of x0 (its linearisation ``lin`` and merit given),
        ``problem.x_start`` (a warm start) and the steepest-descent point on the move disc;
        its merit, its linearisation and which robots it pins (N, or None). Among obstacles,
        where a robot's clearance is out of reach this step, x0 with that robot at its best
        point (:func:`_escapes`) comes second and the other starts put it there too; such a
        start pins the robot there for the step (its best point is unique, and the lens of
        points that keep its row with the row's 1e-6 to spare is too thin for linearised
        rows to move in). A start that breaks the clearance rows more than x0 does is
        none."""
        x0 = problem.robots
        candidates = [x0]
        if problem.x_start is not None:
            candidates.append(project_to_move_limit(problem, np.array(problem.x_start)))
        grad = self._objective_gradient(problem, lin)
        norm = np.sqrt(np.einsum("na,na->n", grad, grad))[:, None]
        steepest = x0 - reach[:, None] * grad / np.where(norm > 0, norm, 1.0)
        candidates.append(project_to_move_limit(problem, steepest))
        escapes = _escapes(problem)
        if escapes is not None:
            robots, points = escapes
            placed = [c.copy() for c in [x0, *candidates[1:]]]
            for c in placed:
                c[robots] = points
            candidates = [x0, *placed]
        lins = [lin] + [problem.linearise(c) for c in candidates[1:]]
        merits = [merit] + [self._merit(problem, c, nu, at)
                            for c, at in zip(candidates[1:], lins[1:], strict=True)]
        if problem.obstacles is not None:
            # A start that breaks the clearance rows more than x0 does is no start: from x0
            # every iterate keeps the rows x0 keeps.
            limit = _clearance_violation(problem, x0, lin.clearance)
            merits = [value if k == 0 or _clearance_violation(problem, c, at.clearance) <= limit
                      else np.inf
                      for k, (value, c, at) in enumerate(zip(merits, candidates, lins,
                                                             strict=True))]
        best = int(np.argmin(merits))
        pinned = None
        if escapes is not None and best > 0:
            pinned = np.zeros(problem.n_robots, dtype=bool)
            pinned[escapes[0]] = True
        return candidates[best].copy(), merits[best], lins[best], pinned

    def _qp_data(self, problem, x, lin, pairs, mu, trust, nu, reach, model_curvature=None,
                 normals_at=None, pinned=None, shift=None) -> QPData:
        params = problem.params
        x0 = problem.robots
        offset = x - x0
        radius = np.sqrt(np.einsum("na,na->n", offset, offset))
        on = radius > 1e-9
        safe = np.where(on, radius, 1.0)
        unit = np.where(on[:, None], offset / safe[:, None], 0.0)
        curvature = np.where(on, mu / safe, 0.0)
        hessian = (curvature[:, None, None] * (np.eye(2) - unit[:, :, None] * unit[:, None, :])
                   + 2.0 * self.tie_break * np.eye(2))
        if model_curvature is not None:
            hessian = hessian + model_curvature

        if len(pairs):
            base = x if normals_at is None else normals_at
            separation = base[pairs[:, 0]] - base[pairs[:, 1]]
            length = np.sqrt(np.einsum("pa,pa->p", separation, separation))
            normal = np.where(length[:, None] > 1e-12,
                              separation / np.maximum(length, 1e-12)[:, None], [1.0, 0.0])
            current = np.einsum("pa,pa->p", normal, x[pairs[:, 0]] - x[pairs[:, 1]])
            spacing_rhs = params.d_n - current
            if shift is not None:
                spacing_rhs = spacing_rhs - np.einsum(
                    "pa,pa->p", normal, shift[pairs[:, 0]] - shift[pairs[:, 1]])
        else:
            normal, spacing_rhs = np.zeros((0, 2)), np.zeros(0)

        lower = np.maximum(-trust, -reach[:, None] - offset)
        upper = np.minimum(trust, reach[:, None] - offset)
        if pinned is not None:
            lower[pinned] = upper[pinned] = 0.0
        lower, upper = lower.ravel(), upper.ravel()
        risk = problem.has_risk_constraint
        extra = {}
        if _robot_risk_rows(problem):
            extra = dict(
                grad_log_h=lin.grad_log_h,
                rhs_log_h=np.where(problem.robot_risk_bounded,
                                   np.log(params.rho3) - lin.log_h, INFINITY),
                delta3_curvature=2.0 * params.robot_risk_weight / problem.delta_eff)
        rows = _clearance_rows(problem)
        if rows is not None:
            rhs = rows.bound - lin.clearance
            if shift is not None:
                rhs = rhs - np.einsum("ka,ka->k", lin.grad_clearance, shift[rows.robot])
            extra.update(clearance_normal=lin.grad_clearance, clearance_rhs=rhs,
                         clearance_cap=max(0.0, float(rhs.max())))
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
            move_rhs=np.where(on, reach - radius, INFINITY),
            spacing_normal=normal, spacing_rhs=spacing_rhs, spacing_cost=nu,
            dx_lower=lower, dx_upper=upper, **extra)

    def _predicted_decrease(self, problem, data: QPData, pairs, dx, nu, lin_f, lin_g,
                            offset) -> float:
        """m(0) − m(dx) for the QP's own model m of the merit (its Hessian less the tie-break,
        plus the exact tie-break)."""
        params = problem.params
        step = dx.reshape(-1, 2)
        rho1 = np.asarray(params.rho1)
        f_new = lin_f + data.grad_f @ dx
        value = params.w1 * problem.delta_eff * float(
            np.maximum(0.0, lin_f - rho1).sum() - np.maximum(0.0, f_new - rho1).sum())
        if data.grad_g is not None:
            g_new = lin_g + data.grad_g @ dx
            value += params.w2 / problem.delta_eff * (max(0.0, lin_g - params.rho2) ** 2
                                                      - max(0.0, g_new - params.rho2) ** 2)
        if data.grad_log_h is not None:
            before = np.maximum(0.0, -data.rhs_log_h)
            after = np.maximum(0.0, np.einsum("na,na->n", data.grad_log_h, step)
                               - data.rhs_log_h)
            value += data.delta3_curvature / 2.0 * float(np.sum(before ** 2 - after ** 2))
        if len(data.spacing_rhs):
            i, k = pairs[:, 0], pairs[:, 1]
            lhs = np.einsum("pa,pa->p", data.spacing_normal, step[i] - step[k])
            value += nu * (max(0.0, float(np.max(data.spacing_rhs)))
                           - max(0.0, float(np.max(data.spacing_rhs - lhs))))
        if data.clearance_rhs is not None:
            lhs = np.einsum("ka,ka->k", data.clearance_normal,
                            step[problem.clearance_rows.robot])
            value += nu * (max(0.0, float(np.max(data.clearance_rhs)))
                           - max(0.0, float(np.max(data.clearance_rhs - lhs))))
        curvature = (np.einsum("na,nab,nb->", step, data.hessian, step)
                     - 2.0 * self.tie_break * float(np.einsum("na,na->", step, step)))
        moved = offset + step
        tie = self.tie_break * float(np.einsum("na,na->", offset, offset)
                                     - np.einsum("na,na->", moved, moved))
        return value - 0.5 * curvature + tie

    def _trial(self, problem: StepProblem, x: np.ndarray, lin, dx: np.ndarray) -> np.ndarray:
        """x + dx pulled radially onto the move disc; among obstacles, each robot that this
        leaves breaking a clearance row that x keeps (to rounding) pulled back towards x_i
        along its step until it is inside every half-plane sd_o(x_i) + ∇sd_o(x_i)·(y − x_i) ≥
        b_k of its rows that x keeps, which lie inside the free space (the QP's point is
        inside them up to the QP solver's tolerance, and the radial pull can cut one by a
        second-order amount)."""
        trial = project_to_move_limit(problem, x + dx.reshape(-1, 2))
        rows = _clearance_rows(problem)
        if rows is None:
            return trial
        margin = lin.clearance - rows.bound
        kept = margin >= -_rounding(problem)
        broken = kept & (problem.clearance_constraints(trial) < rows.bound)
        if not broken.any():
            return trial
        step = trial[rows.robot] - x[rows.robot]
        slope = np.einsum("ka,ka->k", lin.grad_clearance, step)
        limit = np.where(kept & (slope < 0.0),
                         np.maximum(margin, 0.0) / np.where(slope < 0.0, -slope, 1.0), np.inf)
        out = trial.copy()
        for i in np.unique(rows.robot[broken]):
            fraction = min(1.0, float(limit[rows.robot == i].min()))
            out[i] = x[i] + fraction * (trial[i] - x[i])
        return out

    def _broken(self, problem, x, lin, trial) -> bool:
        """Whether ``trial`` breaks spacing or a clearance row more than x does."""
        if problem.spacing_violation(trial) > max(problem.spacing_violation(x), 1e-12):
            return True
        rows = _clearance_rows(problem)
        return rows is not None and _clearance_violation(problem, trial) > max(
            _clearance_violation(problem, x, lin.clearance), 1e-12)

    def _in_transition(self, problem: StepProblem, lin) -> bool:
        """Whether a visibility term of the program is in transition at the x of ``lin``
        (MODEL.md §13, :func:`~mjtrack.model.visibility.in_transition`): a tracking term
        σ(κ(d − m)) of a robot with a working sensor or, while the per-robot risk rows are on,
        a term σ(κ(d + m)) of a bounded robot."""
        if lin.sight_clearance is None:
            return False
        params, counts = problem.params, problem.team.obstacle_counts
        kappa, margin = params.visibility_kappa, params.visibility_margin
        seeing = np.asarray(problem.gamma).any(axis=1)
        if (in_transition(lin.sight_clearance, kappa, margin, counts) & seeing).any():
            return True
        return _robot_risk_rows(problem) and bool(
            (in_transition(lin.sight_clearance, kappa, -margin, counts)
             & problem.robot_risk_bounded).any())

    def _sane(self, problem: StepProblem) -> bool:
        """Whether the problem's numbers leave the program the precision it needs."""
        scale = max(float(np.max(np.abs(problem.robots))),
                    float(np.max(np.abs(problem.target_mean))), problem.params.d_n)
        return scale <= LARGEST_COORDINATE

    def solve(self, problem: StepProblem) -> Solution:
        if not self._sane(problem):
            return Solution(x=hold_position(problem), solver_error=True,
                            diagnostics={"error": "coordinates or d_n beyond "
                                                  f"{LARGEST_COORDINATE:g}"})
        x, solution = self._step_compiled(problem) if self.compiled else self._iterate(problem)
        self._previous = (problem.robots.copy(), x.copy())
        return solution

    def _step_compiled(self, problem: StepProblem):
        """One step by :func:`.scp_kernel.scp_step`; the same answer as :meth:`_iterate`
        would give with the same QP backend, to rounding."""
        kernels = self._kernels
        program = kernels.program(problem, tie_break=self.tie_break, tolerance=self.tolerance,
                                  max_iterations=self.max_iterations,
                                  robot_risk_rows=_robot_risk_rows(problem))
        x, code, info = kernels.step(program, self._solver)
        steps = kernels.scp_kernel
        if code == steps.INTERRUPTED_STEP:
            raise KeyboardInterrupt
        diagnostics = {"qp_solves": int(info[1]), "osqp_time_s": float(info[2]),
                       "admm_iterations": int(info[3]), "tight_admm_iterations": int(info[4]),
                       "screened_pairs": int(info[5])}
        if problem.obstacles is not None:
            diagnostics["clearance_rows"] = int(info[6])
        if code == steps.BAD_START:
            x = hold_position(problem)
            return x, Solution(x=x, solver_error=True,
                               diagnostics={"error": "the merit is not finite at the start"})
        return x, Solution(x=x, iterations=int(info[0]),
                           solver_error=code == steps.SOLVER_ERROR,
                           max_iterations=code == steps.MAX_ITERATIONS,
                           diagnostics=diagnostics)

    def _iterate(self, problem: StepProblem):
        nu = self._penalty(problem)
        reach = self._reach(problem)
        pairs = self._screened_pairs(problem, reach)
        counted = {"screened_pairs": int(len(pairs))}
        if problem.obstacles is not None:
            counted["clearance_rows"] = problem.clearance_rows.count
        lin = problem.linearise(problem.robots)
        merit = self._merit(problem, problem.robots, nu, lin)
        if merit == 0.0:
            # Slacks, spacing violation and tie-break all 0: x0 is a global optimum.
            x = hold_position(problem)
            return x, Solution(x=x, diagnostics={"qp_solves": 0, "osqp_time_s": 0.0,
                                                 "admm_iterations": 0,
                                                 "tight_admm_iterations": 0, **counted})
        qp = self._subproblem(problem, pairs)
        before = {name: getattr(qp, name, 0) for name in COUNTERS}
        x, merit, lin, pinned = self._start(problem, reach, nu, lin, merit)
        if not np.isfinite(merit):
            return hold_position(problem), Solution(
                x=hold_position(problem), solver_error=True,
                diagnostics={"error": "the merit is not finite at the start"})
        trust = float(reach.max())
        mu = np.zeros(self.n_robots)
        curvature = None
        solver_error = False
        failures = 0
        converged = False
        stalled = False
        iterations = 0
        qp_solves = 0
        cap = 1.0 / problem.params.visibility_kappa
        for iteration in range(1, self.max_iterations + 1):
            iterations = iteration
            if lin is None:
                lin = problem.linearise(x)
            if trust > cap and self._in_transition(problem, lin):
                trust = cap
            lin_g = lin.g if problem.has_risk_constraint else 0.0
            offset = x - problem.robots
            if not np.any(mu):
                grad = self._objective_gradient(problem, lin)
                radius = np.sqrt(np.einsum("na,na->n", offset, offset))
                unit = offset / np.maximum(radius, 1e-12)[:, None]
                mu = np.maximum(0.0, -np.einsum("na,na->n", unit, grad))
            if curvature is None:
                curvature = self._objective_curvature(problem, x, lin, trust)
            data = self._qp_data(problem, x, lin, pairs, mu, trust, nu, reach, curvature,
                                 pinned=pinned)
            solution = qp.solve(data)
            qp_solves += 1
            if solution.ok:
                predicted = self._predicted_decrease(problem, data, pairs, solution.dx, nu,
                                                     lin.f, lin_g, offset)
                if (predicted < -self.tolerance * max(1.0, abs(merit))
                        and not getattr(qp, "exact", False)):
                    # Worse than dx = 0 in its own model: a loose solve whose polish found the
                    # wrong vertex. Solved again to the tight tolerance.
                    solution = qp.solve(data, tight=True)
                    qp_solves += 1
                    if solution.ok:
                        predicted = self._predicted_decrease(problem, data, pairs, solution.dx,
                                                             nu, lin.f, lin_g, offset)
            if not solution.ok:
                # The QP is feasible by construction (elastic spacing), so a failure is OSQP's
                # (a false infeasibility alarm, say): rebuilt, on a smaller trust region.
                failures += 1
                if failures >= 3:
                    solver_error = True
                    break
                trust *= 0.25
                continue
            if predicted <= self.tolerance * max(1.0, abs(merit)):
                if solution.finished:
                    converged = True
                    break
                # An unfinished QP proves nothing about x: it is retried on a smaller region.
                trust *= 0.25
                if trust < 1e-10:
                    stalled = True
                    break
                continue
            trial = self._trial(problem, x, lin, solution.dx)
            if problem.obstacles is not None and self._broken(problem, x, lin, trial):
                raw = x + solution.dx.reshape(-1, 2)
                shift = project_to_move_limit(problem, raw) - raw
                corrected = qp.solve(self._qp_data(problem, x, lin, pairs, mu, trust, nu, reach,
                                                   curvature, pinned=pinned, shift=shift))
                qp_solves += 1
                if corrected.ok:
                    alternative = self._trial(problem, x, lin, corrected.dx)
                    if self._merit(problem, alternative, nu) < self._merit(problem, trial, nu):
                        trial = alternative
            elif (len(pairs) and problem.spacing_violation(trial)
                    > max(problem.spacing_violation(x), 1e-12)):
                corrected = qp.solve(self._qp_data(problem, x, lin, pairs, mu, trust, nu, reach,
                                                   curvature, normals_at=trial, pinned=pinned))
                qp_solves += 1
                if corrected.ok:
                    alternative = self._trial(problem, x, lin, corrected.dx)
                    if self._merit(problem, alternative, nu) < self._merit(problem, trial, nu):
                        trial = alternative
            # The trial's linearisation gives its exact merit and, once accepted, the next QP.
            trial_lin = problem.linearise(trial)
            trial_merit = self._merit(problem, trial, nu, trial_lin)
            ratio = (merit - trial_merit) / predicted
            step_length = float(np.max(np.abs(trial - x)))
            if ratio >= 0.1:
                x, merit, lin = trial, trial_merit, trial_lin
                curvature = self._objective_curvature(problem, x, lin, trust,
                                                      solution.model_duals)
                mu = solution.move_duals
                if ratio > 0.75 and step_length >= 0.5 * trust:
                    trust = min(2.0 * trust, 2.0 * float(reach.max()))
                if step_length < 1e-10:
                    converged = True
                    break
            else:
                trust = 0.25 * min(trust, max(step_length, 1e-3 * trust))
                if trust < 1e-10:
                    stalled = True  # a collapsed trust region: no step the model trusts
                    break

        return x, Solution(
            x=x, iterations=iterations, solver_error=solver_error,
            max_iterations=(stalled or not converged) and not solver_error,
            diagnostics={"qp_solves": qp_solves,
                         **{name: getattr(qp, name, 0) - before[name] for name in COUNTERS},
                         **counted})


def _clearance_rows(problem: StepProblem) -> ClearanceRows | None:
    """The step's clearance rows (MODEL.md §13), None where there are none."""
    rows = problem.clearance_rows
    return rows if rows is not None and rows.count else None


def _rounding(problem: StepProblem) -> float:
    """How far below its bound a clearance row may lie at an iterate and still count as kept:
    the rounding of sd_o at the problem's coordinates."""
    return 1e-12 * max(1.0, float(np.max(np.abs(problem.robots))))


def _escapes(problem: StepProblem):
    """The robots whose clearance is out of reach this step (a least-violation row, MODEL.md
    §13) and each one's best point (robots K, points K×2), or None: x0_i moved the whole
    move limit along ∇sd_o(x0_i) of its nearest such obstacle, where sd_o grows by d_m,i (the
    unique best point with one obstacle). The lens of points that keep the row is about
    1e-6 thin, too thin for the iterations to reach from outside it."""
    rows = _clearance_rows(problem)
    if rows is None:
        return None
    least = rows.bound < problem.params.clearance
    if not least.any():
        return None
    start, grad = problem.clearance_constraints(problem.robots, gradient=True)
    robots = np.unique(rows.robot[least])
    points = np.empty((len(robots), 2))
    for k, i in enumerate(robots):
        mine = np.flatnonzero(least & (rows.robot == i))
        row = mine[np.argmin(start[mine])]
        direction = grad[row] / max(float(np.sqrt(grad[row] @ grad[row])), 1e-300)
        points[k] = problem.robots[i] + problem.move_limit[i] * direction
    moved = problem.robots.copy()
    moved[robots] = points
    return robots, project_to_move_limit(problem, moved)[robots]


def _clearance_violation(problem: StepProblem, x: np.ndarray,
                         values: np.ndarray | None = None) -> float:
    """max(0, max_k b_k − sd_o(x_i)) over the step's clearance rows, against their own bounds
    (r_c, or the least violation where r_c is out of reach): how far x breaks them; 0
    without rows. ``values`` are the rows' sd_o(x_i) where the caller has them."""
    rows = _clearance_rows(problem)
    if rows is None:
        return 0.0
    if values is None:
        values = problem.clearance_constraints(x)
    return float(max(0.0, np.max(rows.bound - values)))


def _robot_risk_rows(problem: StepProblem) -> bool:
    """Whether the QP carries per-robot risk rows: the bound is on and some robot can still
    be detected (with s = 0 or no working sensor left, every row would be void)."""
    return problem.has_robot_risk_constraint and bool(problem.robot_risk_bounded.any())


class ExactSCPController(SCPController):
    """``scp`` with the exact QP backend, DAQP (registered as ``scp-exact``)."""

    name = "scp-exact"
    default_backend = "daqp"
