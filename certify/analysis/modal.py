"""A common contraction of the disagreement modes: P ≻ 0 and ρ < 1 with
(A + λBK)ᵀP(A + λBK) ⪯ ρ²P for every λ in a proved enclosure [λ_lo, λ_hi].

Float search, exact proof.  For a fixed ρ the condition is the pair of LMIs
S(λ_lo) ⪰ 0, S(λ_hi) ⪰ 0 with S(λ) = [[ρ²P, (A+λBK)ᵀP], [P(A+λBK), P]] (linear in P);
bisection on ρ finds the smallest feasible ρ (cvxpy + Clarabel; only the status
``optimal`` is used).  P is rationalised symmetric and ρ rounded up, and the claim is
proved by exact inertia (:func:`certify.trusted.tube.terminal.modal_contraction_holds`).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from certify.analysis.conic import solve_conic
from certify.trusted.core.exact import Matrix, format_rational, rationalise_matrix
from certify.trusted.tube.terminal import modal_contraction_holds

__all__ = ["ModalContraction", "modal_contraction"]


@dataclass(frozen=True, slots=True)
class ModalContraction:
    """A proved common contraction: V(Φz) ≤ ρ²V(z) on D for V(z) = zᵀ(I⊗P)z."""

    P: Matrix
    rho: Fraction
    lambda_lo: Fraction
    lambda_hi: Fraction
    rho_float: float
    enclosure: dict[str, Any] | None = None
    """The witness keys of the spectral enclosure (how λ_lo and λ_hi were proved)."""

    def enclosure_witness(self) -> dict[str, Any]:
        """λ_lo, λ_hi and their proof methods, for a witness that uses them."""
        return (
            dict(self.enclosure)
            if self.enclosure
            else {"lambda_lo": format_rational(self.lambda_lo), "lambda_hi": format_rational(self.lambda_hi)}
        )


REDUCED_ABOVE = 10
"""Above this state dimension the LMI is posed on the Schur complement ρ²P − FᵀPF ⪰ 0
(n×n cones; one Clarabel solve at n = 30: 25 s → 2 s) and the bisection stops at a
relative gap of 10⁻³ instead of 10⁻⁶ (the exact proof does not depend on either)."""


def _f(m: Matrix) -> np.ndarray:
    return np.array([[float(v) for v in r] for r in m], dtype=float)


def _lmi(A: np.ndarray, BK: np.ndarray, lams: tuple[float, float], rho: float) -> np.ndarray | None:
    import cvxpy as cp

    n = A.shape[0]
    P = cp.Variable((n, n), symmetric=True)
    cons = [P >> np.eye(n)]
    for lam in lams:
        F = A + lam * BK
        if n <= REDUCED_ABOVE:
            S = cp.bmat([[rho**2 * P, F.T @ P], [P @ F, P]])
            cons.append((S + S.T) / 2 >> 1e-9 * np.eye(2 * n))
        else:  # its Schur complement (P ≻ I), linear in P too: an n×n cone instead of 2n×2n
            S = rho**2 * P - F.T @ P @ F
            cons.append((S + S.T) / 2 >> 1e-9 * np.eye(n))
    prob = cp.Problem(cp.Minimize(cp.trace(P)), cons)
    if solve_conic(prob) != cp.OPTIMAL or P.value is None:
        return None
    return np.asarray((P.value + P.value.T) / 2)


def modal_contraction(
    A: Matrix, B: Matrix, K: Matrix, lo: Fraction, hi: Fraction, *, iterations: int = 24
) -> ModalContraction | None:
    """The smallest common contraction found by bisection, proved exactly; ``None`` when
    no ρ < 1 is feasible (or none is proved)."""
    a, bk = _f(A), _f(B) @ _f(K)
    lams = (float(lo), float(hi))
    rho_lo = max(float(max(abs(np.linalg.eigvals(a + lam * bk)))) for lam in lams)
    if rho_lo >= 1:
        return None
    low, high = rho_lo, 1.0
    best: tuple[float, np.ndarray] | None = None
    for _ in range(iterations):
        mid = (low + high) / 2
        P = _lmi(a, bk, lams, mid)
        if P is None:
            low = mid
        else:
            high, best = mid, (mid, P)
        if high - low < (1e-6 if a.shape[0] <= REDUCED_ABOVE else 1e-3) * high:
            break
    if best is None:
        return None
    rho_f, Pf = best
    Pq = rationalise_matrix(Pf.tolist(), digits=12, symmetric=True)
    for slack in (1e-9, 1e-7, 1e-5, 1e-3):
        rho = Fraction(min(rho_f * (1 + slack), 1 - 1e-12)).limit_denominator(10**12)
        if rho < 1 and modal_contraction_holds(A, B, K, Pq, rho, lo, hi):
            return ModalContraction(Pq, rho, lo, hi, rho_f)
    return None
