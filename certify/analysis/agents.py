"""Agent analysis (docs/theory.md §3): controllability, the spectral class of A, semi-stability
and the consensusability condition for single-input agents."""

from __future__ import annotations

from certify.analysis.graph import SpectralEnclosure
from certify.certificate import Certificate, Status, Timer, issue, maker
from certify.trusted.core import ids
from certify.trusted.core.exact import Matrix, charpoly, format_rational
from certify.trusted.core.proofs import (
    controllability_matrix,
    is_controllable,
    semistability,
)
from certify.trusted.core.roots import below, spectral_class, unstable_product

__all__ = [
    "spectral_class",
    "certify_controllable",
    "certify_semistable",
    "certify_consensusable",
    "unstable_product",
]


def certify_controllable(A: Matrix, B: Matrix) -> Certificate:
    """system.controllable: rank [B, AB, …, A^{n−1}B] = n over Q."""
    with Timer() as t:
        ok = is_controllable(A, B)
    return issue(
        ids.SYSTEM_CONTROLLABLE,
        Status.PASS if ok else Status.FAIL,
        method="exact rank over Q (Gauss–Jordan elimination)",
        witness={"controllability_matrix_columns": len(controllability_matrix(A, B)[0])},
        reason="" if ok else "(A, B) is not controllable: the rank is below n",
        elapsed=t.seconds,
    )


def certify_semistable(A: Matrix) -> Certificate:
    """system.semistable (docs/theory.md §3)."""
    with Timer() as t:
        ok, why = semistability(A)
    return issue(
        ids.SYSTEM_SEMISTABLE,
        Status.PASS if ok else Status.FAIL,
        method="exact: p(1) = 0 ≠ p'(1), Schur–Cohn test of p(z)/(z − 1)",
        witness={"charpoly": [format_rational(c) for c in charpoly(A)]},
        reason="" if ok else why,
        elapsed=t.seconds,
    )


def certify_consensusable(A: Matrix, B: Matrix, enc: SpectralEnclosure) -> Certificate:
    """system.consensusable (information; m = 1): Π|λ_u(A)| < (λM + λ2)/(λM − λ2).

    Proved with the certified enclosure: λM/λ2 ≤ λ_hi/λ_lo, and the right side decreases
    in λM/λ2, so Π|λ_u| < (λ_hi + λ_lo)/(λ_hi − λ_lo) implies the condition.
    """
    done = maker(
        ids.SYSTEM_CONSENSUSABLE,
        method="rigorous Arb enclosure of the unstable eigenvalues against the certified spectrum enclosure",
    )
    with Timer() as t:
        if len(B[0]) != 1:
            return done(Status.INCONCLUSIVE, reason="the criterion is stated for single-input agents (m = 1)")
        if enc.lower is None or enc.upper is None:
            return done(Status.INCONCLUSIVE, reason="no spectrum enclosure")
        try:
            prod = unstable_product(A)
        except ValueError as exc:
            return done(Status.INCONCLUSIVE, reason=str(exc))
        lo, hi = enc.lower, enc.upper
        bound = (hi + lo) / (hi - lo) if hi != lo else None
        ok = bound is None or below(prod, bound)
    info = {"unstable_product": float(prod.mid()), "bound": float(bound) if bound else None}
    if ok:
        return done(
            Status.PASS,
            witness={"bound": format_rational(bound) if bound else "inf"},
            elapsed=t.seconds,
            info=info,
        )
    return done(
        Status.INCONCLUSIVE,
        reason=(
            f"Π|λ_u(A)| ≈ {float(prod.mid()):.6g} is not below (λ_hi + λ_lo)/(λ_hi − λ_lo) ≈ "
            f"{float(bound or 0):.6g}: no common gain may exist for this graph (m = 1)"
        ),
        elapsed=t.seconds,
        info=info,
    )
