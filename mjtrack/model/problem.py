"""One instance of the per-step program (MODEL.md §8) and its exact evaluation.

    minimize    w1·Δ_eff·‖δ1‖₁ + (w2/Δ_eff)·δ2² [+ (w3/Δ_eff)·‖δ3‖²]
    subject to  ‖x_i − x_i0‖ ≤ d_m,i,  ‖x_i − x_k‖ ≥ d_n,
                f_j(x) ≤ ρ1_j + δ1_j,  g(x) ≤ ρ2 + δ2,  δ ≥ 0
                [log h_i(x_i) ≤ log ρ3 + δ3_i: the per-robot risk of MODEL.md §12, when set]
                [sd_o(x_i) ≥ r_c, and the soft visibility v_ij in f_j and h_i: the obstacles
                 of MODEL.md §13, when there are any]

with d_m,i each robot's own reach (MODEL.md §14; d_m for every robot unless the step says
otherwise).

A :class:`StepProblem` is read from and written to the ``mjtrack-step/1`` file
(STEP_FORMAT.md). Its arrays are read-only; everything that does not depend on x (Δ, the
Gramian blocks, the prior information) is computed once, on first use.
"""

import json
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from mjtrack import limits, textio
from mjtrack import validation as v
from mjtrack.errors import InputError
from mjtrack.model import sym2
from mjtrack.model.gramian import (
    SogTerms,
    horizon_sum,
    observable,
    sog,
    sog_gradient,
    sog_hessian,
    sog_terms,
    transition_powers,
)
from mjtrack.model.margin import effective_margin, minimal_observable_count, sensing_margin
from mjtrack.model.obstacles import Footprints, counted, signed_distance
from mjtrack.model.risk import immunity_from_offsets, immunity_gradient_from_offsets, risk_peak
from mjtrack.model.robot_risk import (
    log_robot_risk_gradient,
    log_robot_risk_hessian_from_terms,
    log_robot_risk_terms,
    robot_risk,
    robot_risk_slack,
)
from mjtrack.model.sensors import SensorCatalogue, robot_gram
from mjtrack.model.tracking import (
    TrackingTerms,
    tracking_gradient,
    tracking_hessian,
    tracking_terms,
)
from mjtrack.model.visibility import (
    log_visibility,
    log_visibility_gradient,
    sight_clearance,
    visibility_curvature,
)

STEP_FORMAT = "mjtrack-step/1"
RESULT_FORMAT = "mjtrack-step-result/1"
DIM = 2
CLEARANCE = 0.4
"""r_c's default (m): a robot's radius plus a margin (MODEL.md §13)."""
VISIBILITY = {"kappa": 10.0, "margin": 0.3}
"""κ (1/m) and m (m) of the soft visibility's default (MODEL.md §13)."""
LEAST_VIOLATION_SLACK = 1e-6
"""How far below sd_o(x0_i) + d_m,i the row of a clearance out of reach in one step lies."""
DROP_MARGIN = 0.05
"""A clearance row whose robot cannot come within this of r_c this step is dropped."""


@dataclass(frozen=True)
class ProgramParameters:
    """The program's constants: move limit d_m (one number for the whole team, or per robot
    its own reach d_m,i of MODEL.md §14: a tuple of N numbers), spacing d_n, tracking bounds
    ρ1 (M), SOG bound ρ2, weights w1, w2, SOG horizon T and the floor of Δ_eff; the per-robot
    risk bound ρ3 (None: off) and its weight w3 (None: w2) of MODEL.md §12, and the failure
    scale s; the clearance r_c and the soft visibility's κ and m of MODEL.md §13 (used where
    there are obstacles)."""

    d_m: float | tuple[float, ...]
    d_n: float
    rho1: tuple[float, ...]
    rho2: float
    w1: float
    w2: float
    horizon: int
    delta_floor: float = 0.01
    rho3: float | None = None
    w3: float | None = None
    failure_scale: float = 1.0
    clearance: float = CLEARANCE
    visibility_kappa: float = VISIBILITY["kappa"]
    visibility_margin: float = VISIBILITY["margin"]

    KEYS = ("d_m", "d_n", "rho1", "rho2", "w1", "w2", "horizon", "delta_floor")
    OPTIONAL_KEYS = ("delta_floor", "rho3", "w3", "failure_scale", "clearance", "visibility")

    @property
    def robot_risk_weight(self) -> float:
        """w3, which is w2 unless set."""
        return self.w2 if self.w3 is None else self.w3

    def move_limits(self, n_robots: int) -> np.ndarray:
        """d_m,i per robot (N): the team's d_m repeated, or each robot's own."""
        if isinstance(self.d_m, tuple):
            if len(self.d_m) != n_robots:
                raise ValueError(f"d_m holds {len(self.d_m)} reaches for {n_robots} robots")
            return np.array(self.d_m, dtype=float)
        return np.full(n_robots, float(self.d_m))

    @property
    def largest_move(self) -> float:
        """The largest d_m,i: how far any robot may move in one step."""
        return float(max(self.d_m)) if isinstance(self.d_m, tuple) else float(self.d_m)

    def describe_move_limit(self) -> str:
        """d_m as a person reads it: ``d_m = 0.33``, or the range of the robots' own."""
        if isinstance(self.d_m, tuple):
            return (f"d_m = {min(self.d_m):g}–{max(self.d_m):g} (per robot: "
                    + ", ".join(f"{d:g}" for d in self.d_m) + ")")
        return f"d_m = {self.d_m:g}"

    @classmethod
    def from_dict(cls, data, field_name: str, n_targets: int,
                  n_robots: int | None = None) -> "ProgramParameters":
        """Validated constants; ``d_m`` may be a list of ``n_robots`` numbers where the team
        size is known (a step file's ``params``), else it is one number."""
        data = v.require_mapping(data, field_name)
        v.check_keys(data, field_name, required=cls.KEYS[:-1], optional=cls.OPTIONAL_KEYS)
        rho1 = v.array(data["rho1"], f"{field_name}.rho1", (n_targets,))
        if np.any(rho1 < 0):
            raise InputError(f"{field_name}.rho1", "must be non-negative")
        rho3, w3 = data.get("rho3"), data.get("w3")
        return cls(
            d_m=_move_limit(data["d_m"], f"{field_name}.d_m", n_robots),
            d_n=v.number(data["d_n"], f"{field_name}.d_n", nonnegative=True),
            rho1=tuple(float(r) for r in rho1),
            rho2=v.number(data["rho2"], f"{field_name}.rho2", nonnegative=True),
            w1=v.number(data["w1"], f"{field_name}.w1", nonnegative=True),
            w2=v.number(data["w2"], f"{field_name}.w2", nonnegative=True),
            horizon=v.integer(data["horizon"], f"{field_name}.horizon", minimum=1),
            delta_floor=v.number(
                data.get("delta_floor", 0.01), f"{field_name}.delta_floor", positive=True
            ),
            rho3=None if rho3 is None else v.number(rho3, f"{field_name}.rho3", positive=True),
            w3=None if w3 is None else v.number(w3, f"{field_name}.w3", nonnegative=True),
            failure_scale=v.number(data.get("failure_scale", 1.0),
                                   f"{field_name}.failure_scale", nonnegative=True),
            clearance=v.number(data.get("clearance", CLEARANCE), f"{field_name}.clearance",
                               nonnegative=True),
            **_visibility(data.get("visibility"), f"{field_name}.visibility"),
        )

    @property
    def obstacle_defaults(self) -> bool:
        """Whether r_c, κ and m are their defaults."""
        return (self.clearance == CLEARANCE and self.visibility_kappa == VISIBILITY["kappa"]
                and self.visibility_margin == VISIBILITY["margin"])

    def to_dict(self, obstacles: bool = False) -> dict:
        """The ``params`` of a step file; r_c, κ and m are written where there are
        ``obstacles`` or where they are not their defaults (so a file without obstacles is
        written as it was before obstacles existed)."""
        out = {
            "d_m": list(self.d_m) if isinstance(self.d_m, tuple) else self.d_m,
            "d_n": self.d_n,
            "rho1": list(self.rho1),
            "rho2": self.rho2,
            "w1": self.w1,
            "w2": self.w2,
            "horizon": self.horizon,
            "delta_floor": self.delta_floor,
            "rho3": self.rho3,
            "w3": self.w3,
            "failure_scale": self.failure_scale,
        }
        if obstacles or not self.obstacle_defaults:
            out["clearance"] = self.clearance
            out["visibility"] = {"kappa": self.visibility_kappa,
                                 "margin": self.visibility_margin}
        return out


def _move_limit(value, field_name: str, n_robots: int | None) -> float | tuple[float, ...]:
    """``d_m``: one positive number, or (where the team size is known) a list of N positive
    numbers, each robot's own reach (MODEL.md §14)."""
    if isinstance(value, list) and n_robots is not None:
        limits_ = v.array(value, field_name, (n_robots,))
        v.positive_entries(limits_, field_name)
        return tuple(float(d) for d in limits_)
    if isinstance(value, list):
        raise InputError(field_name, "must be one positive number here (each robot's own "
                                     "reach comes from its platform)")
    return v.number(value, field_name, positive=True)


def _visibility(data, field_name: str) -> dict:
    """κ and m of ``params.visibility`` (each optional), as ProgramParameters' fields."""
    if data is None:
        data = {}
    data = v.require_mapping(data, field_name)
    v.check_keys(data, field_name, optional=("kappa", "margin"))
    return {"visibility_kappa": v.number(data.get("kappa", VISIBILITY["kappa"]),
                                         f"{field_name}.kappa", positive=True),
            "visibility_margin": v.number(data.get("margin", VISIBILITY["margin"]),
                                          f"{field_name}.margin", nonnegative=True)}


@dataclass(frozen=True)
class Evaluation:
    """The answer fields of STEP_FORMAT.md, all computed exactly at x.

    ``trace_Oinv`` is g(x), +∞ on an unobservable step (null in JSON); ``delta1``, ``delta2``
    (and ``delta3``, None while the per-robot bound is off) are the least slacks that make x
    feasible and ``objective`` is k1 + k2 + k3 with them; ``robot_risk`` is h_i(x) (MODEL.md
    §12), always reported. Where there are obstacles (MODEL.md §13), ``clearance`` is per robot
    min_o sd_o(x_i) − r_c over the obstacles it must clear (+∞, null in JSON, where it must
    clear none) and ``visibility`` v_ij (N×M); both None without obstacles.
    """

    objective: float
    trace_P: np.ndarray
    trace_Oinv: float
    delta1: np.ndarray
    delta2: float
    sensing_margin: float
    max_violation: float
    robot_risk: np.ndarray
    delta3: np.ndarray | None
    clearance: np.ndarray | None = None
    visibility: np.ndarray | None = None

    def to_json(self) -> dict:
        return {
            "delta1": self.delta1.tolist(),
            "delta2": self.delta2,
            "objective": self.objective,
            "trace_P": self.trace_P.tolist(),
            "trace_Oinv": self.trace_Oinv if np.isfinite(self.trace_Oinv) else None,
            "sensing_margin": self.sensing_margin,
            "max_violation": self.max_violation,
            "delta3": None if self.delta3 is None else self.delta3.tolist(),
            "robot_risk": self.robot_risk.tolist(),
            "clearance": (None if self.clearance is None
                          else [c if np.isfinite(c) else None for c in self.clearance.tolist()]),
            "visibility": None if self.visibility is None else self.visibility.tolist(),
        }


@dataclass(frozen=True)
class Linearisation:
    """f_j, g and their gradients at one x: what a first-order controller needs.

    ``grad_f`` is M×N×p, ``grad_g`` N×p (zero where g is dropped); ``log_h`` (N) and
    ``grad_log_h`` (N×p, robot i's row ∇_{x_i} log h_i) only while the per-robot bound is on.

    Where there are obstacles (MODEL.md §13; None otherwise), f_j and log h_i carry the soft
    visibility, and: ``sight_clearance`` d_ijo (N×M×O) and ``grad_sight_clearance``
    ∇_{x_i} d_ijo (N×M×O×p), what a linearising controller linearises; ``log_visibility``
    log v_ij (margin +m, N×M) and ``grad_log_visibility`` (N×M×p); ``clearance`` sd_o(x_i) of
    each row of :attr:`StepProblem.clearance_rows` (K) and ``grad_clearance`` ∇sd_o (K×p)."""

    f: np.ndarray
    grad_f: np.ndarray
    g: float
    grad_g: np.ndarray
    log_h: np.ndarray | None = None
    grad_log_h: np.ndarray | None = None
    terms: "_LocalTerms | None" = field(default=None, repr=False, compare=False)
    sight_clearance: np.ndarray | None = None
    grad_sight_clearance: np.ndarray | None = None
    log_visibility: np.ndarray | None = None
    grad_log_visibility: np.ndarray | None = None
    clearance: np.ndarray | None = None
    grad_clearance: np.ndarray | None = None


@dataclass(frozen=True)
class ClearanceRows:
    """The clearance rows of one step (MODEL.md §13), fixed by x0: robot ``robot[k]`` must
    keep sd_o(x_i) ≥ ``bound[k]`` from obstacle ``obstacle[k]``. The bound is r_c, or where r_c
    is out of reach this step (sd_o(x0_i) + d_m,i < r_c) the least violation sd_o(x0_i) + d_m,i
    − 1e-6; pairs that cannot bind (sd_o(x0_i) − d_m,i > r_c + 0.05) and obstacles lower than
    the robot have no row."""

    robot: np.ndarray
    obstacle: np.ndarray
    bound: np.ndarray

    @property
    def count(self) -> int:
        return len(self.robot)


@dataclass(frozen=True)
class _Visibility:
    """The soft visibility at one x (MODEL.md §13): d_ijo (N×M×O), log v_ij with margin +m
    (tracking) and with −m (per-robot risk), and with gradients ∇d, ∇log v, ∇log v⁻."""

    clearance: np.ndarray
    log_v: np.ndarray
    log_v_minus: np.ndarray
    grad_clearance: np.ndarray | None = None
    grad_log_v: np.ndarray | None = None
    grad_log_v_minus: np.ndarray | None = None


@dataclass(frozen=True)
class _LocalTerms:
    """What the values, gradients and Hessian blocks at one x share (so that
    :meth:`StepProblem.hessian_blocks` computes none of it again): f_j's terms, g's terms
    (None on an unobservable step), and while the per-robot bound is on the softmax weights of
    log h_i and the gradients ∇_{x_i}(π_j − log v⁻_ij) = Σ_j⁻¹(x_i − ê_j) − ∇log v⁻_ij (the
    visibility's only where there are obstacles)."""

    tracking: TrackingTerms
    sog: SogTerms | None
    robot_weights: np.ndarray | None
    immunity_gradient: np.ndarray | None


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.array(array)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class TeamModel:
    """What stays fixed over an episode, built once: the sensor catalogue h_l, w_l, λ_l, the
    deployed sensors Γ⁰, the targets' transitions A_j, their risk fields (c_j, Σ_j), the
    program's constants and the Δ rule (``delta`` fixes Δ by hand when not None, else it is
    computed from Γ by MODEL.md §7), and which program it is (``risk_aware`` False: the no-risk
    ablation). ``process_noise`` is the filter's Q_j (M×p×p) where the team tracks targets
    itself; a team read from a step file has none (its P⁻ is already predicted).
    ``obstacles`` are the footprints of MODEL.md §13 (None: none) and ``robot_height`` the
    sensors' heights z_i above the targets (N; None: all 0, ground robots).

    A :class:`StepProblem` is this plus the values of one step, the way cvxpy keeps a problem's
    structure apart from its parameters.
    """

    sensors: SensorCatalogue
    gamma_deploy: np.ndarray
    transition: np.ndarray
    risk_c: np.ndarray
    risk_sigma: np.ndarray
    params: ProgramParameters
    delta: float | None = None
    risk_aware: bool = True
    process_noise: np.ndarray | None = None
    obstacles: Footprints | None = None
    robot_height: np.ndarray | None = None

    def __post_init__(self):
        for name in ("gamma_deploy", "transition", "risk_c", "risk_sigma", "process_noise",
                     "robot_height"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _frozen(getattr(self, name)))
        if self.obstacles is not None and self.obstacles.count == 0:
            object.__setattr__(self, "obstacles", None)
        if isinstance(self.params.d_m, tuple) and len(self.params.d_m) != self.n_robots:
            raise ValueError(f"params.d_m holds {len(self.params.d_m)} reaches for "
                             f"{self.n_robots} robots")

    @cached_property
    def heights(self) -> np.ndarray:
        """z_i (N): ``robot_height``, or 0 for every robot."""
        if self.robot_height is None:
            return _frozen(np.zeros(self.n_robots))
        return self.robot_height

    @cached_property
    def obstacle_counts(self) -> np.ndarray | None:
        """Which obstacles count for which robot (N×O, H_o ≥ z_i); None without obstacles."""
        if self.obstacles is None:
            return None
        return _frozen(counted(self.obstacles, self.heights))

    @property
    def n_robots(self) -> int:
        return self.gamma_deploy.shape[0]

    @property
    def n_targets(self) -> int:
        return self.transition.shape[0]

    @cached_property
    def transition_powers(self) -> np.ndarray:
        """A_j^k for k = 0..T−1 (M×T×p×p)."""
        return _frozen(transition_powers(self.transition, self.params.horizon))

    @cached_property
    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Index arrays (i, k), i < k, of every robot pair."""
        return np.triu_indices(self.n_robots, 1)

    @cached_property
    def risk_terms(self) -> dict:
        """The risk fields' x-independent pieces, as 2×2 components (:mod:`.sym2`):
        log φ_j's peak log(c_j/(2π√det Σ_j)), Σ_j⁻¹, and the largest standard deviation of
        any Σ_j."""
        sigma = sym2.components(self.risk_sigma)
        return {"log_peak": _frozen(np.log(risk_peak(self.risk_c, self.risk_sigma))),
                "sigma_inv": _frozen(sym2.inverse(sigma)),
                "spread": float(np.sqrt(np.max(sym2.eigenvalues(sigma)[1])))}

    def sensor_terms(self, gamma: np.ndarray) -> dict:
        """What depends on the working sensors Γ alone, computed once per Γ an episode
        meets (Γ changes only when a sensor fails): Γ_il·w_l, the Gramian blocks
        G_ji = Σ_k (A_jᵀ)^k H_iᵀH_i A_j^k (M×N×p×p and as components) and whether the
        working sensors observe every target (MODEL.md §6)."""
        key = (gamma.shape, gamma.dtype.str, gamma.tobytes())
        terms = self._sensor_terms.get(key)
        if terms is None:
            grams = robot_gram(gamma, self.sensors)
            per_target = np.broadcast_to(grams[:, None],
                                         (self.n_robots, self.n_targets, DIM, DIM))
            blocks = horizon_sum(per_target, self.transition_powers).transpose(1, 0, 2, 3)
            terms = {"gain": _frozen(gamma * self.sensors.w), "blocks": _frozen(blocks),
                     "gram": _frozen(sym2.components(blocks)),
                     "observable": observable(grams.sum(axis=0), self.transition_powers)}
            if len(self._sensor_terms) >= 64:
                self._sensor_terms.pop(next(iter(self._sensor_terms)))
            self._sensor_terms[key] = terms
        return terms

    @cached_property
    def _sensor_terms(self) -> dict:
        return {}

    def sensing_margin(self, gamma: np.ndarray) -> float:
        """Δ of the working sensors Γ: fixed by ``delta``, else MODEL.md §7 against Γ⁰."""
        if self.delta is not None:
            return float(self.delta)
        return sensing_margin(gamma, self.gamma_deploy, self.sensors.outer,
                              self.transition_powers)

    def problem(self, robots, gamma, target_mean, target_cov, *, margin: float | None = None,
                x_start=None) -> "StepProblem":
        """The program of one step: positions x0, working sensors Γ, predicted ê⁻ and P⁻;
        ``margin`` is Δ when the caller already computed it by :meth:`sensing_margin`."""
        return StepProblem(team=self, gamma=gamma, robots=robots, target_mean=target_mean,
                           target_cov=target_cov, margin=margin, x_start=x_start)


@dataclass(frozen=True, eq=False)
class StepProblem:
    """MODEL.md §8 for one step: a :class:`TeamModel` and the values of this step.

    ``robots`` is x0, ``gamma`` the working sensors Γ, ``target_mean``, ``target_cov`` the
    PREDICTED ê_j⁻, P_j⁻ of the step being planned; ``margin`` is Δ when already known (else
    computed from Γ by the team's rule); ``x_start`` (N×p, optional) is where a controller may
    start its iterations (a warm start written into the problem, so that the answer depends
    on the problem alone). The team's fields read through: ``problem.params``,
    ``problem.sensors``, ``problem.risk_c`` …
    """

    team: TeamModel
    gamma: np.ndarray
    robots: np.ndarray
    target_mean: np.ndarray
    target_cov: np.ndarray
    margin: float | None = None
    x_start: np.ndarray | None = None

    def __post_init__(self):
        for name in ("gamma", "robots", "target_mean", "target_cov"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        if self.x_start is not None:
            object.__setattr__(self, "x_start", _frozen(self.x_start))

    def with_start(self, x_start) -> "StepProblem":
        """The same problem with the warm start ``x_start`` (None: none)."""
        return replace(self, x_start=x_start)

    sensors = property(lambda self: self.team.sensors, doc="The sensor catalogue.")
    gamma_deploy = property(lambda self: self.team.gamma_deploy, doc="Γ⁰ (N×U).")
    transition = property(lambda self: self.team.transition, doc="A_j (M×p×p).")
    risk_c = property(lambda self: self.team.risk_c, doc="c_j (M).")
    risk_sigma = property(lambda self: self.team.risk_sigma, doc="Σ_j (M×p×p).")
    params = property(lambda self: self.team.params, doc="The program's constants.")
    delta = property(lambda self: self.team.delta, doc="Δ fixed by hand, or None.")
    risk_aware = property(lambda self: self.team.risk_aware,
                          doc="False: the no-risk ablation.")
    obstacles = property(lambda self: self.team.obstacles,
                         doc="The footprints of MODEL.md §13, or None.")
    robot_height = property(lambda self: self.team.heights, doc="z_i (N).")

    @property
    def n_robots(self) -> int:
        return self.robots.shape[0]

    @property
    def n_targets(self) -> int:
        return self.target_mean.shape[0]

    @property
    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Index arrays (i, k), i < k, of every robot pair."""
        return self.team.pairs

    @cached_property
    def prior_information(self) -> np.ndarray:
        """(P_j⁻)⁻¹ (M×p×p), read-only."""
        return _frozen(np.linalg.inv(self.target_cov))

    @property
    def transition_powers(self) -> np.ndarray:
        return self.team.transition_powers

    @cached_property
    def gramian_blocks(self) -> np.ndarray:
        """G_ji = Σ_k (A_jᵀ)^k H_iᵀH_i A_j^k (M×N×p×p): the unweighted Gramian blocks of the
        SOG, which the immunities π_j(x_i) weight; they do not depend on x."""
        return self.team.sensor_terms(self.gamma)["blocks"]

    @cached_property
    def _model(self) -> dict:
        """The x-independent pieces of f_j and g as 2×2 components (:mod:`.sym2`), built once:
        Γ_il·w_l, λ, h_lᵀh_l, (P_j⁻)⁻¹, log φ_j's peak, Σ_j⁻¹ and G_ji (the team keeps those
        that do not change from step to step)."""
        sensor_terms = self.team.sensor_terms(self.gamma)
        risk_terms = self.team.risk_terms
        return {"gain": sensor_terms["gain"], "lam": self.sensors.lam,
                "outer": self.sensors.outer_components,
                "prior": _frozen(sym2.inverse(sym2.components(self.target_cov))),
                "log_peak": risk_terms["log_peak"], "sigma_inv": risk_terms["sigma_inv"],
                "gram": sensor_terms["gram"]}

    def _offsets(self, x: np.ndarray) -> np.ndarray:
        return x[:, None, :] - self.target_mean[None, :, :]

    def _tracking_terms(self, d: np.ndarray, seen: "_Visibility | None" = None) -> TrackingTerms:
        model = self._model
        visibility = None if seen is None else np.exp(seen.log_v)
        return tracking_terms(d, model["gain"], model["lam"], model["outer"], model["prior"],
                              visibility, self.team.robot_height)

    def _visibility(self, x: np.ndarray, *, gradient: bool = False) -> "_Visibility | None":
        """The soft visibility at x (MODEL.md §13); None without obstacles."""
        if self.obstacles is None:
            return None
        params, counts = self.params, self.team.obstacle_counts
        kappa, margin = params.visibility_kappa, params.visibility_margin
        found = sight_clearance(x, self.target_mean, self.obstacles, gradient=gradient)
        clearance, grad = found if gradient else (found, None)
        log_v, weights = log_visibility(clearance, kappa, margin, counts)
        log_v_minus, weights_minus = log_visibility(clearance, kappa, -margin, counts)
        if not gradient:
            return _Visibility(clearance, log_v, log_v_minus)
        return _Visibility(clearance, log_v, log_v_minus, grad,
                           log_visibility_gradient(weights, grad),
                           log_visibility_gradient(weights_minus, grad))

    def _exposure(self, pi: np.ndarray, seen: "_Visibility | None") -> np.ndarray:
        """−log(v⁻_ij φ_j(x_i)) = π_ij − log v⁻_ij, h_i's exponents (MODEL.md §12–13)."""
        return pi if seen is None else pi - seen.log_v_minus

    def _sog_terms(self, d: np.ndarray) -> SogTerms | None:
        """g's terms at the offsets d; None on an unobservable step (g = +∞ there)."""
        if not self.observable:
            return None
        model = self._model
        return sog_terms(d, model["log_peak"], model["sigma_inv"], model["gram"])

    def _immunity(self, d: np.ndarray, sog_terms: SogTerms | None) -> np.ndarray:
        if sog_terms is not None:
            return sog_terms.immunity
        return immunity_from_offsets(d, self._model["log_peak"], self._model["sigma_inv"])

    def values(self, x: np.ndarray):
        """f_j(x) (M), g(x) (+∞ on an unobservable step) and log h_i(x) (N), exactly (with the
        soft visibility where there are obstacles)."""
        d = self._offsets(x)
        sog = self._sog_terms(d)
        seen = self._visibility(x)
        log_h, _ = log_robot_risk_terms(self._exposure(self._immunity(d, sog), seen),
                                        self.params.failure_scale)
        return (self._tracking_terms(d, seen).f, np.inf if sog is None else sog.g, log_h)

    @cached_property
    def observable(self) -> bool:
        """Whether the working sensors observe every target (MODEL.md §6)."""
        return self.team.sensor_terms(self.gamma)["observable"]

    @cached_property
    def sensing_margin(self) -> float:
        """Δ: as given, else by the team's rule (fixed, or MODEL.md §7 from Γ)."""
        if self.margin is not None:
            return float(self.margin)
        return self.team.sensing_margin(self.gamma)

    @cached_property
    def delta_eff(self) -> float:
        """Δ_eff = max(Δ, Δ_floor)."""
        return effective_margin(self.sensing_margin, self.params.delta_floor)

    @property
    def has_risk_constraint(self) -> bool:
        """The SOG constraint is in the program: risk-aware and observable this step."""
        return self.risk_aware and self.observable

    @property
    def has_robot_risk_constraint(self) -> bool:
        """The per-robot bound of MODEL.md §12 is in the program: risk-aware and ρ3 set (it
        does not depend on observability)."""
        return self.risk_aware and self.params.rho3 is not None

    @cached_property
    def robot_risk_bounded(self) -> np.ndarray:
        """Per robot, whether its bound log h_i ≤ log ρ3 + δ3_i is a constraint: the bound is
        on, the robot has a working sensor (one with none is exempt), and s > 0 (with s = 0
        log h_i = −∞ and the bound holds everywhere)."""
        on = self.has_robot_risk_constraint and self.params.failure_scale > 0
        return _frozen(np.asarray(self.gamma).any(axis=1) & on)

    def log_robot_risk(self, x: np.ndarray, *, gradient: bool = False):
        """log h_i(x_i) (and ∇_{x_i} log h_i), MODEL.md §12; see
        :func:`mjtrack.model.robot_risk.log_robot_risk`. Among obstacles
        h_i = s·Σ_j v⁻_ij φ_j (MODEL.md §13)."""
        d = self._offsets(x)
        seen = self._visibility(x, gradient=gradient)
        log_h, weights = log_robot_risk_terms(self._exposure(self._immunity(d, None), seen),
                                              self.params.failure_scale)
        if not gradient:
            return log_h
        return log_h, log_robot_risk_gradient(weights, self._exposure_gradient(d, None, seen))

    def _exposure_gradient(self, d: np.ndarray, sog: SogTerms | None,
                           seen: "_Visibility | None") -> np.ndarray:
        """∇_{x_i}(π_ij − log v⁻_ij) (N×M×p), the visibility's part only among obstacles."""
        grad = (sog.immunity_gradient if sog is not None
                else immunity_gradient_from_offsets(d, self._model["sigma_inv"]))
        return grad if seen is None else grad - seen.grad_log_v_minus

    def robot_risk_slack(self, log_h: np.ndarray) -> np.ndarray | None:
        """δ3_i = max(0, log h_i − log ρ3), 0 for exempt robots; None while the bound is off."""
        if not self.has_robot_risk_constraint:
            return None
        return robot_risk_slack(log_h, self.params.rho3, self.robot_risk_bounded)

    def tracking_error(self, x: np.ndarray, *, gradient: bool = False):
        """f_j(x) = Tr P_j(x) (and ∂f_j/∂x_i); see :func:`mjtrack.model.tracking.tracking_error`.
        Among obstacles R⁻¹_ijl ← v_ij·R⁻¹_ijl (MODEL.md §13)."""
        seen = self._visibility(x, gradient=gradient)
        terms = self._tracking_terms(self._offsets(x), seen)
        if not gradient:
            return terms.f
        return terms.f, tracking_gradient(terms, self.sensors.lam, self.sensors.outer_components,
                                          None if seen is None else seen.grad_log_v)

    def sog_trace_inverse(self, x: np.ndarray, *, gradient: bool = False):
        """g(x) = Tr(O_Π(x)⁻¹) (and ∂g/∂x_i), +∞ on an unobservable step."""
        d = self._offsets(x)
        terms = self._sog_terms(d)
        g = np.inf if terms is None else terms.g
        if not gradient:
            return g
        if terms is None:
            return g, np.zeros((d.shape[0], DIM))
        return g, sog_gradient(terms, self._model["gram"])

    def sog_trace(self, x: np.ndarray) -> float:
        """Tr(O_Π(x)) = Σ_j Tr(O_j(x)), the safety of a configuration in the paper's trade-off
        figure: large when robots whose sensors work stay far from the targets."""
        gramians = sog(x, self.target_mean, self.risk_c, self.risk_sigma, self.gramian_blocks)
        return float(np.trace(gramians, axis1=1, axis2=2).sum())

    def linearise(self, x: np.ndarray) -> Linearisation:
        """f_j, g, log h_i (while the per-robot bound is on) and their gradients at x, with
        the terms :meth:`hessian_blocks` needs; among obstacles also d_ijo, log v_ij and the
        clearance rows' sd_o(x_i), with their gradients (see :class:`Linearisation`)."""
        d = self._offsets(x)
        model = self._model
        seen = self._visibility(x, gradient=True)
        tracking = self._tracking_terms(d, seen)
        sog = self._sog_terms(d)
        if sog is None:
            g, grad_g = np.inf, np.zeros((d.shape[0], DIM))
        else:
            g, grad_g = sog.g, sog_gradient(sog, model["gram"])
        log_h = grad_log_h = weights = v = None
        if self.has_robot_risk_constraint:
            v = self._exposure_gradient(d, sog, seen)
            log_h, weights = log_robot_risk_terms(self._exposure(self._immunity(d, sog), seen),
                                                  self.params.failure_scale)
            grad_log_h = log_robot_risk_gradient(weights, v)
        grad_f = tracking_gradient(tracking, model["lam"], model["outer"],
                                   None if seen is None else seen.grad_log_v)
        obstacles = {}
        if seen is not None:
            clearance, grad_clearance = self.clearance_constraints(x, gradient=True)
            obstacles = dict(sight_clearance=seen.clearance,
                             grad_sight_clearance=seen.grad_clearance,
                             log_visibility=seen.log_v, grad_log_visibility=seen.grad_log_v,
                             clearance=clearance, grad_clearance=grad_clearance)
        return Linearisation(f=tracking.f, grad_f=grad_f, g=g, grad_g=grad_g, log_h=log_h,
                             grad_log_h=grad_log_h, terms=_LocalTerms(tracking, sog, weights, v),
                             **obstacles)

    def hessian_blocks(self, lin: Linearisation, floor: float = 0.0):
        """Each robot's own second derivatives at the x of ``lin`` (this problem's
        :meth:`linearise`), as 2×2 components: ∂²f_j/∂x_i² (M×N×3; ``floor`` as in
        :func:`~mjtrack.model.tracking.tracking_hessian`), ∂²g/∂x_i² (N×3; None without the
        SOG constraint, 0 where g = +∞) and ∂²log h_i/∂x_i² (N×3; None while the per-robot
        bound is off). The blocks coupling two robots are not computed. Among obstacles the
        blocks of f_j and log h_i carry the soft visibility's curvature with the sight-line
        clearances d linear in x_i (MODEL.md §13: a linearising controller linearises d, not
        v), d's own curvature left out: a model of the Hessian there, for a controller's QP
        (:func:`~mjtrack.model.tracking.tracking_hessian`)."""
        terms, model = lin.terms, self._model
        curvature = {}
        if lin.sight_clearance is not None:
            params, counts = self.params, self.team.obstacle_counts
            curvature = dict(grad_log_visibility=lin.grad_log_visibility,
                             visibility_curvature=visibility_curvature(
                                 lin.sight_clearance, lin.grad_sight_clearance,
                                 params.visibility_kappa, params.visibility_margin, counts))
        hess_f = tracking_hessian(terms.tracking, model["lam"], model["outer"], floor=floor,
                                  **curvature)
        hess_g = None
        if self.has_risk_constraint:
            hess_g = (np.zeros((self.n_robots, 3)) if terms.sog.inverse is None
                      else sog_hessian(terms.sog, model["gram"]))
        hess_log_h = None
        if self.has_robot_risk_constraint:
            hess_log_h = log_robot_risk_hessian_from_terms(
                terms.robot_weights, terms.immunity_gradient, lin.grad_log_h,
                model["sigma_inv"])
            if lin.sight_clearance is not None:
                # exponents π − log v⁻: their curvature Σ⁻¹ + K⁻ with d linear
                exposed = visibility_curvature(
                    lin.sight_clearance, lin.grad_sight_clearance, params.visibility_kappa,
                    -params.visibility_margin, counts)
                hess_log_h = hess_log_h - np.einsum("ij,ijc->ic", terms.robot_weights, exposed)
        return hess_f, hess_g, hess_log_h

    @cached_property
    def move_limit(self) -> np.ndarray:
        """d_m,i per robot (N, read-only): each robot's reach this step (MODEL.md §14)."""
        return _frozen(self.params.move_limits(self.n_robots))

    def move_excess(self, x: np.ndarray) -> np.ndarray:
        """‖x_i − x_i0‖ − d_m,i per robot (positive where the move limit is broken)."""
        offset = x - self.robots
        return np.sqrt(np.einsum("na,na->n", offset, offset)) - self.move_limit

    def spacing_deficit(self, x: np.ndarray) -> np.ndarray:
        """d_n − ‖x_i − x_k‖ per pair i < k (positive where spacing is broken)."""
        i, k = self.pairs
        gap = x[i] - x[k]
        return self.params.d_n - np.sqrt(np.einsum("pa,pa->p", gap, gap))

    def spacing_violation(self, x: np.ndarray) -> float:
        deficit = self.spacing_deficit(x)
        return float(max(0.0, deficit.max())) if deficit.size else 0.0

    @cached_property
    def clearance_rows(self) -> ClearanceRows | None:
        """The clearance rows of this step (MODEL.md §13), fixed by x0; None without
        obstacles."""
        if self.obstacles is None:
            return None
        params = self.params
        start = signed_distance(self.robots, self.obstacles)
        move = self.move_limit[:, None]
        keep = self.team.obstacle_counts & (start - move <= params.clearance + DROP_MARGIN)
        robot, obstacle = np.nonzero(keep)
        reach = start[robot, obstacle] + self.move_limit[robot]
        bound = np.where(reach < params.clearance, reach - LEAST_VIOLATION_SLACK,
                         params.clearance)
        return ClearanceRows(_frozen(robot), _frozen(obstacle), _frozen(bound))

    def clearance_constraints(self, x: np.ndarray, *, gradient: bool = False):
        """sd_o(x_i) of every clearance row (K), and with ``gradient`` ∇sd_o(x_i) (K×p, robot
        i's own; a subgradient at kinks); a row holds where it is at least its bound."""
        rows = self.clearance_rows
        return signed_distance(x[rows.robot], self.obstacles.select(rows.obstacle),
                               gradient=gradient, paired=True)

    def clearance(self, x: np.ndarray) -> np.ndarray | None:
        """min_o sd_o(x_i) − r_c per robot (N) over the obstacles it must clear, whether or
        not their row was dropped (+∞ where there are none); None without obstacles."""
        if self.obstacles is None:
            return None
        distance = np.where(self.team.obstacle_counts, signed_distance(x, self.obstacles),
                            np.inf)
        return distance.min(axis=1) - self.params.clearance

    def clearance_violation(self, x: np.ndarray) -> float:
        """The largest amount by which a robot breaks r_c at x (0 when none does, and
        without obstacles)."""
        clearance = self.clearance(x)
        return 0.0 if clearance is None else float(max(0.0, -clearance.min()))

    def visibility(self, x: np.ndarray) -> np.ndarray | None:
        """v_ij(x_i) with margin +m (N×M), the visibility that weights f_j; None without
        obstacles."""
        seen = self._visibility(x)
        return None if seen is None else np.exp(seen.log_v)

    def max_violation(self, x: np.ndarray) -> float:
        """The largest violation of the move limit, the spacing constraints and, among
        obstacles, the clearance r_c at x."""
        worst = max(0.0, float(self.move_excess(x).max()), self.spacing_violation(x))
        return worst if self.obstacles is None else max(worst, self.clearance_violation(x))

    def objective_terms(self, f: np.ndarray, g: float, log_h: np.ndarray | None = None):
        """δ1, δ2 and k1 + k2 + k3 for exact values f_j(x), g(x) and, while the per-robot bound
        is on (then it is required), log h_i(x); k3 = (w3/Δ_eff)·Σ_i δ3_i²."""
        delta1 = np.maximum(0.0, f - np.asarray(self.params.rho1))
        delta2 = max(0.0, g - self.params.rho2) if self.has_risk_constraint else 0.0
        objective = (self.params.w1 * self.delta_eff * float(delta1.sum())
                     + self.params.w2 / self.delta_eff * delta2 * delta2)
        if self.has_robot_risk_constraint:
            if log_h is None:
                raise ValueError("objective_terms needs log h_i while the per-robot bound is on")
            delta3 = self.robot_risk_slack(log_h)
            objective += self.params.robot_risk_weight / self.delta_eff * float(delta3 @ delta3)
        return delta1, delta2, objective

    def evaluate(self, x, *, max_violation: float | None = None) -> Evaluation:
        """Every answer field of STEP_FORMAT.md, exactly at x (N×p); ``max_violation`` is
        :meth:`max_violation` at x when the caller has already computed it."""
        x = np.asarray(x, dtype=float)
        if x.shape != self.robots.shape:
            raise InputError("x", f"must have shape {self.robots.shape}, got {x.shape}")
        f, g, log_h = self.values(x)
        delta1, delta2, objective = self.objective_terms(f, g, log_h)
        clearance = self.clearance(x)
        return Evaluation(
            objective=float(objective),
            trace_P=f,
            trace_Oinv=float(g),
            delta1=delta1,
            delta2=float(delta2),
            sensing_margin=self.sensing_margin,
            max_violation=self.max_violation(x) if max_violation is None else max_violation,
            robot_risk=robot_risk(log_h),
            delta3=self.robot_risk_slack(log_h),
            clearance=clearance,
            visibility=self.visibility(x),
        )

    # --- the mjtrack-step/1 file -------------------------------------------------------

    TOP_KEYS = ("format", "sensors", "gamma", "robots", "targets", "risk", "params")
    OPTIONAL_KEYS = ("gamma_deploy", "delta", "risk_aware", "x_start", "obstacles",
                     "robot_height")

    @classmethod
    def from_dict(cls, data) -> "StepProblem":
        """Validate a decoded ``mjtrack-step/1`` document; every error names its field."""
        data = v.require_mapping(data, "step file")
        v.check_keys(data, "", required=cls.TOP_KEYS, optional=cls.OPTIONAL_KEYS)
        if data["format"] != STEP_FORMAT:
            raise InputError("format", f"must be {STEP_FORMAT!r}, got {data['format']!r}")

        sensors_data = v.require_mapping(data["sensors"], "sensors")
        v.check_keys(sensors_data, "sensors", required=("h", "w", "lam"))
        h = v.array(sensors_data["h"], "sensors.h", (None, DIM))
        u = h.shape[0]
        if u == 0:
            raise InputError("sensors.h", "must list at least one sensor type")
        w = v.array(sensors_data["w"], "sensors.w", (u,))
        lam = v.array(sensors_data["lam"], "sensors.lam", (u,))
        v.positive_entries(w, "sensors.w")
        v.positive_entries(lam, "sensors.lam")
        sensors = SensorCatalogue(h=_frozen(h), w=_frozen(w), lam=_frozen(lam))

        robots = v.array(data["robots"], "robots", (None, DIM))
        n = robots.shape[0]
        if n == 0:
            raise InputError("robots", "must list at least one robot")
        gamma = v.binary_matrix(data["gamma"], "gamma", (n, u))
        gamma_deploy = (v.binary_matrix(data["gamma_deploy"], "gamma_deploy", (n, u))
                        if data.get("gamma_deploy") is not None else gamma.copy())

        targets = v.require_mapping(data["targets"], "targets")
        v.check_keys(targets, "targets", required=("mean", "cov"), optional=("A",))
        mean = v.array(targets["mean"], "targets.mean", (None, DIM))
        m = mean.shape[0]
        if m == 0:
            raise InputError("targets.mean", "must list at least one target")
        cov = v.array(targets["cov"], "targets.cov", (m, DIM, DIM))
        for j in range(m):
            v.symmetric_positive_definite(cov[j], f"targets.cov[{j}]")
        transition = (v.array(targets["A"], "targets.A", (m, DIM, DIM))
                      if targets.get("A") is not None else np.tile(np.eye(DIM), (m, 1, 1)))

        risk = v.require_mapping(data["risk"], "risk")
        v.check_keys(risk, "risk", required=("c", "sigma"))
        c = v.array(risk["c"], "risk.c", (m,))
        v.positive_entries(c, "risk.c")
        sigma = v.array(risk["sigma"], "risk.sigma", (m, DIM, DIM))
        for j in range(m):
            v.symmetric_positive_definite(sigma[j], f"risk.sigma[{j}]")
        check_risk_peak(c, sigma, "risk")

        params = ProgramParameters.from_dict(data["params"], "params", m, n)
        delta = data.get("delta")
        if delta is not None:
            delta = v.number(delta, "delta")
        risk_aware = v.boolean(data.get("risk_aware", True), "risk_aware")
        x_start = (v.array(data["x_start"], "x_start", (n, DIM))
                   if data.get("x_start") is not None else None)
        obstacles = read_obstacles(data.get("obstacles"), "obstacles")
        robot_height = None
        if data.get("robot_height") is not None:
            robot_height = v.array(data["robot_height"], "robot_height", (n,))
            if np.any(robot_height < 0):
                raise InputError("robot_height", "must be non-negative")

        check_deployment(gamma, gamma_deploy, sensors, transition, params.horizon,
                         "gamma", "gamma_deploy")
        team = TeamModel(sensors=sensors, gamma_deploy=gamma_deploy, transition=transition,
                         risk_c=c, risk_sigma=sigma, params=params, delta=delta,
                         risk_aware=risk_aware, obstacles=obstacles, robot_height=robot_height)
        return cls(team=team, gamma=gamma, robots=robots, target_mean=mean, target_cov=cov,
                   x_start=x_start)

    def to_dict(self) -> dict:
        out = {
            "format": STEP_FORMAT,
            "sensors": {"h": self.sensors.h.tolist(), "w": self.sensors.w.tolist(),
                        "lam": self.sensors.lam.tolist()},
            "gamma": self.gamma.astype(int).tolist(),
            "gamma_deploy": self.gamma_deploy.astype(int).tolist(),
            "robots": self.robots.tolist(),
            "targets": {"mean": self.target_mean.tolist(), "cov": self.target_cov.tolist(),
                        "A": self.transition.tolist()},
            "risk": {"c": self.risk_c.tolist(), "sigma": self.risk_sigma.tolist()},
            "params": self.params.to_dict(obstacles=self.obstacles is not None),
            "delta": self.delta,
            "risk_aware": self.risk_aware,
        }
        if self.x_start is not None:
            out["x_start"] = self.x_start.tolist()
        if self.obstacles is not None:
            out["obstacles"] = obstacles_to_list(self.obstacles)
        if self.team.robot_height is not None:
            out["robot_height"] = self.team.robot_height.tolist()
        return out

    @classmethod
    def load(cls, path) -> "StepProblem":
        """Read and validate a step file, within the bounds of :mod:`mjtrack.limits`."""
        data = read_json(path)
        limits.check_step_file(data)
        problem = cls.from_dict(data)
        for j, matrix in enumerate(problem.transition):
            limits.check_growth(matrix, problem.params.horizon, f"targets.A[{j}]")
        return problem

    def save(self, path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n")


def read_json(path) -> object:
    """Decode a JSON file, turning every way it can fail into an InputError
    (:func:`mjtrack.textio.load_json`: encoding, NaN, duplicate keys, depth, size)."""
    return textio.load_json(path)


OBSTACLE_KEYS = {"disc": {"required": ("kind", "center", "radius"), "optional": ("height",)},
                 "rect": {"required": ("kind", "center", "half"), "optional": ("yaw", "height")}}


def read_obstacles(value, field_name: str) -> Footprints | None:
    """The ``obstacles`` of a step file or a scenario (MODEL.md §13), validated: a list of
    ``{"kind": "disc", "center": [x, y], "radius": r}`` and
    ``{"kind": "rect", "center": [x, y], "half": [hx, hy], "yaw": psi}``, each with an optional
    ``height`` (default: taller than anything). None (or an empty list) is no obstacles."""
    if value is None:
        return None
    if not isinstance(value, list):
        raise InputError(field_name, f"must be a list of obstacles, got {v._kind(value)}")
    limits.at_most(len(value), limits.OBSTACLES, field_name, f"{len(value)} obstacles")
    if not value:
        return None
    count = len(value)
    center, half = np.zeros((count, DIM)), np.zeros((count, DIM))
    radius, yaw, height = np.zeros(count), np.zeros(count), np.full(count, np.inf)
    for o, entry in enumerate(value):
        where = f"{field_name}[{o}]"
        entry = v.require_mapping(entry, where)
        kind = entry.get("kind")
        if not isinstance(kind, str) or kind not in OBSTACLE_KEYS:
            raise InputError(f"{where}.kind", f"must be 'disc' or 'rect', got {kind!r}")
        v.check_keys(entry, where, **OBSTACLE_KEYS[kind])
        center[o] = v.array(entry["center"], f"{where}.center", (DIM,))
        if kind == "disc":
            radius[o] = v.number(entry["radius"], f"{where}.radius", positive=True)
        else:
            half[o] = v.array(entry["half"], f"{where}.half", (DIM,))
            v.positive_entries(half[o], f"{where}.half")
            yaw[o] = v.number(entry.get("yaw", 0.0), f"{where}.yaw")
        if entry.get("height") is not None:
            height[o] = v.number(entry["height"], f"{where}.height", positive=True)
    return Footprints(center=center, half=half, radius=radius, yaw=yaw, height=height)


def obstacles_to_list(footprints: Footprints) -> list[dict]:
    """The footprints as :func:`read_obstacles` reads them."""
    out = []
    for o in range(footprints.count):
        center = footprints.center[o].tolist()
        if footprints.is_disc[o]:
            entry = {"kind": "disc", "center": center, "radius": float(footprints.radius[o])}
        else:
            entry = {"kind": "rect", "center": center, "half": footprints.half[o].tolist(),
                     "yaw": float(footprints.yaw[o])}
        if np.isfinite(footprints.height[o]):
            entry["height"] = float(footprints.height[o])
        out.append(entry)
    return out


def check_risk_peak(c: np.ndarray, sigma: np.ndarray, field_name: str) -> None:
    """φ_j is a probability: its peak c_j / (2π·sqrt(det Σ_j)) must not exceed 1."""
    peaks = risk_peak(c, sigma)
    for j, peak in enumerate(peaks):
        if peak > 1.0:
            raise InputError(f"{field_name}.c[{j}]",
                             f"risk peak c/(2π·sqrt(det Σ)) = {peak:.3g} exceeds 1; lower c or "
                             "widen sigma")


def check_deployment(gamma, gamma_deploy, sensors, transition, horizon, gamma_field,
                     deploy_field) -> None:
    """Γ ⊆ Γ⁰, and Γ⁰ must observe the targets (MODEL.md §7)."""
    extra = np.argwhere((gamma == 1) & (gamma_deploy == 0))
    if extra.size:
        i, kind = extra[0]
        raise InputError(f"{gamma_field}[{i}][{kind}]",
                         f"robot {i} has working sensor {kind}, which {deploy_field} lacks")
    powers = transition_powers(transition, horizon)
    types = np.flatnonzero(gamma_deploy.any(axis=0))
    if minimal_observable_count(types, sensors.outer, powers) is None:
        raise InputError(deploy_field, "the deployed sensors cannot observe the targets")
