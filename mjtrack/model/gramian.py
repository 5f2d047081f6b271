"""The safety-aware observability Gramian (SOG) and its trace-inverse (MODEL.md §6).

    O_j(x) = Σ_{k=0}^{T−1} (A_jᵀ)^k [ Σ_i π_j(x_i; ê_j⁻) H_ijᵀ H_ij ] A_j^k,
    g(x)   = Tr(O_Π(x)⁻¹) = Σ_j Tr(O_j(x)⁻¹).
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mjtrack.model import sym2
from mjtrack.model.risk import (
    immunity,
    immunity_from_offsets,
    immunity_gradient_from_offsets,
    offsets,
    risk_peak,
)

RANK_TOLERANCE = 1e-9


def transition_powers(transition: np.ndarray, horizon: int) -> np.ndarray:
    """A_j^k for k = 0..T−1 (M×T×p×p)."""
    m, p, _ = transition.shape
    powers = np.empty((m, horizon, p, p))
    powers[:, 0] = np.eye(p)
    for k in range(1, horizon):
        powers[:, k] = powers[:, k - 1] @ transition
    return powers


def horizon_sum(matrices: np.ndarray, powers: np.ndarray) -> np.ndarray:
    """Σ_k (A_jᵀ)^k S A_j^k for S of shape (…, M, p, p) broadcast against M targets."""
    return np.einsum("jkba,...jbc,jkcd->...jad", powers, matrices, powers)


def positive_definite(s: np.ndarray) -> np.ndarray:
    """MODEL.md §7's rank test on symmetric 2×2 components (…×3): smallest eigenvalue
    > 1e-9·max(1, largest), elementwise."""
    low, high = sym2.eigenvalues(s)
    return low > RANK_TOLERANCE * np.maximum(1.0, high)


def observable(type_outer_sum: np.ndarray, powers: np.ndarray) -> bool:
    """Whether sensors with Σ hᵀh = ``type_outer_sum`` (p×p) observe every target.

    The unweighted Gramian Σ_k (A_jᵀ)^k (Σ hᵀh) A_j^k must pass the rank test for every j.
    """
    m = powers.shape[0]
    gramians = horizon_sum(np.broadcast_to(type_outer_sum, (m, *type_outer_sum.shape)), powers)
    return bool(np.all(positive_definite(sym2.components(gramians))))


def sog(
    x: np.ndarray,
    target_mean: np.ndarray,
    risk_c: np.ndarray,
    risk_sigma: np.ndarray,
    gramian_blocks: np.ndarray,
) -> np.ndarray:
    """O_j(x) for every target (M×p×p).

    ``gramian_blocks`` is Σ_k (A_jᵀ)^k H_iᵀH_i A_j^k per target and robot (M×N×p×p): it does not
    depend on x, so a problem computes it once.
    """
    pi = immunity(x, target_mean, risk_c, risk_sigma)
    return np.einsum("ij,jiab->jab", pi, gramian_blocks)


def sog_trace_inverse(
    x: np.ndarray,
    target_mean: np.ndarray,
    risk_c: np.ndarray,
    risk_sigma: np.ndarray,
    gramian_blocks: np.ndarray,
    *,
    gradient: bool = False,
):
    """g(x) = Σ_j Tr(O_j(x)⁻¹), and with ``gradient`` also ∂g/∂x_i (N×p): see
    :func:`team_sog_trace_inverse`."""
    return team_sog_trace_inverse(
        offsets(x, target_mean), np.log(risk_peak(risk_c, risk_sigma)),
        sym2.inverse(sym2.components(risk_sigma)), sym2.components(gramian_blocks),
        gradient=gradient)


@dataclass(frozen=True)
class SogTerms:
    """What g, its gradient and its Hessian blocks share at one x: the offsets d_ij = x_i − ê_j
    (N×M×p), Σ_j⁻¹ (M×3), the immunities π_ij (N×M) and Q_j = O_j(x)⁻¹ as components (M×3;
    None where some O_j is not positive definite, and then g = +∞)."""

    offsets: np.ndarray
    sigma_inv: np.ndarray
    immunity: np.ndarray
    inverse: np.ndarray | None

    @cached_property
    def immunity_gradient(self) -> np.ndarray:
        """v_ij = ∇_{x_i} π_j = Σ_j⁻¹ (x_i − ê_j) (N×M×p)."""
        return immunity_gradient_from_offsets(self.offsets, self.sigma_inv)

    @property
    def g(self) -> float:
        """g(x) = Σ_j Tr(O_j(x)⁻¹), +∞ when some O_j is singular."""
        return np.inf if self.inverse is None else float(sym2.trace(self.inverse).sum())


def sog_terms(d: np.ndarray, log_peak: np.ndarray, sigma_inv: np.ndarray,
              gram: np.ndarray) -> SogTerms:
    """The :class:`SogTerms` at the offsets d_ij = x_i − ê_j (N×M×p), from
    log(c_j/(2π√det Σ_j)) (M), Σ_j⁻¹ (M×3) and G_ji = Σ_k (A_jᵀ)^k H_iᵀH_i A_j^k (M×N×3),
    2×2 matrices as :mod:`~mjtrack.model.sym2` components. A Gramian that is not positive
    definite gives no inverse: the caller decides what an unobservable step means; nothing
    here produces NaN."""
    pi = immunity_from_offsets(d, log_peak, sigma_inv)
    gramians = np.einsum("ij,jic->jc", pi, gram)
    inverse = sym2.inverse(gramians) if np.all(positive_definite(gramians)) else None
    return SogTerms(d, sigma_inv, pi, inverse)


def sog_gradient(terms: SogTerms, gram: np.ndarray) -> np.ndarray:
    """∂g/∂x_i (N×p; 0 where g = +∞). From d(O⁻¹) = −O⁻¹ dO O⁻¹ and
    ∂π_j/∂x_i = Σ_j⁻¹ (x_i − ê_j):

        ∂g/∂x_i = −Σ_j Tr(O_j⁻² G_ji) · Σ_j⁻¹ (x_i − ê_j).
    """
    if terms.inverse is None:
        return np.zeros((terms.offsets.shape[0], terms.offsets.shape[2]))
    coupling = np.einsum("jc,jic->ij", sym2.pairing(sym2.square(terms.inverse)), gram)
    return -np.einsum("ij,ija->ia", coupling, terms.immunity_gradient)


def sog_hessian(terms: SogTerms, gram: np.ndarray) -> np.ndarray:
    """The diagonal blocks ∂²g/∂x_i² (N×3 components), for a finite g. With Q_j = O_j⁻¹,
    v_ij = Σ_j⁻¹ (x_i − ê_j) and ∂O_j/∂x_i = G_ji v_ijᵀ:

        ∂²g/∂x_i² = Σ_j 2 Tr(Q_j G_ji Q_j² G_ji) v_ij v_ijᵀ − Tr(Q_j² G_ji) Σ_j⁻¹.
    """
    inverse = terms.inverse
    square = sym2.pairing(sym2.square(inverse))
    coupling = np.einsum("jc,jic->ij", square, gram)
    # Tr(Q G Q² G) = Tr(Q² · G Q G)
    outer_weight = 2.0 * np.einsum("jic,jc->ij", sym2.congruence(gram, inverse[:, None]), square)
    vv = sym2.outer(terms.immunity_gradient)
    return (np.einsum("ij,ijc->ic", outer_weight, vv)
            - np.einsum("ij,jc->ic", coupling, terms.sigma_inv))


def team_sog_trace_inverse(d: np.ndarray, log_peak: np.ndarray, sigma_inv: np.ndarray,
                           gram: np.ndarray, *, gradient: bool = False):
    """g(x) = Σ_j Tr(O_j(x)⁻¹), and with ``gradient`` also ∂g/∂x_i (N×p,
    :func:`sog_gradient`), arguments as :func:`sog_terms`."""
    terms = sog_terms(d, log_peak, sigma_inv, gram)
    if not gradient:
        return terms.g
    return terms.g, sog_gradient(terms, gram)
