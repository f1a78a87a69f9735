"""Agent analysis (SPEC §3): controllability, the spectral class of A, semi-stability
and the consensusability condition for single-input agents."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import flint

from certify.analysis.graph import SpectralEnclosure
from certify.certificate import Certificate, Status, Timer
from certify.trusted.exact import Matrix, charpoly, format_rational, is_schur
from certify.trusted.proofs import (
    controllability_matrix,
    is_controllable,
    semistability,
)

__all__ = [
    "spectral_class",
    "certify_controllable",
    "certify_semistable",
    "certify_consensusable",
    "unstable_product",
]


@contextmanager
def _precision(bits: int) -> Iterator[None]:
    old = flint.ctx.prec
    flint.ctx.prec = bits
    try:
        yield
    finally:
        flint.ctx.prec = old


def _roots(A: Matrix) -> list[Any]:
    """Rigorous Arb enclosures of the eigenvalues of A (call under ``_precision``)."""
    p = charpoly(A)
    poly = flint.fmpq_poly([flint.fmpq(c.numerator, c.denominator) for c in p])
    out: list[Any] = []
    roots: Any = poly.complex_roots()  # (acb, multiplicity) pairs
    for z, mult in roots:
        out.extend([z] * mult)
    return out


def spectral_class(A: Matrix) -> dict[str, Any]:
    """Classify A as ``"stable"`` (Schur, exact Schur–Cohn), ``"unstable"`` (an eigenvalue
    proved outside the closed unit disc by rigorous Arb root enclosures), ``"marginal"``
    (max |λ| = 1: not Schur and every enclosure within 2⁻²⁰⁰ of the closed disc), or
    ``"undetermined"``."""
    with _precision(400):
        return _spectral_class(A)


def _spectral_class(A: Matrix) -> dict[str, Any]:
    p = charpoly(A)
    roots = _roots(A)
    moduli = [abs(z) for z in roots]
    info: dict[str, Any] = {
        "charpoly": [format_rational(c) for c in p],
        "eigenvalues": [[float(z.real.mid()), float(z.imag.mid())] for z in roots],
        "spectral_radius": max(float(m.mid()) for m in moduli) if moduli else 0.0,
    }
    if is_schur(p):
        return {"class": "stable", "method": "exact Schur–Cohn test", **info}
    if any(m > 1 for m in moduli):
        return {"class": "unstable", "method": "rigorous root enclosures (Arb)", **info}
    tol = flint.arb(2) ** -200
    if all((m - 1).upper() <= tol for m in moduli):
        return {"class": "marginal", "method": "Schur–Cohn (not Schur) and Arb enclosures", **info}
    return {"class": "undetermined", "method": "root enclosures did not decide", **info}


def certify_controllable(A: Matrix, B: Matrix) -> Certificate:
    """system.controllable: rank [B, AB, …, A^{n−1}B] = n over Q."""
    with Timer() as t:
        ok = is_controllable(A, B)
    n = len(A)
    return Certificate(
        id="system.controllable",
        title="Controllable agent",
        statement=f"rank [B, AB, …, A^{n - 1}B] = {n}",
        status=Status.PASS if ok else Status.FAIL,
        method="exact rank over Q (Gauss–Jordan elimination)",
        witness={"controllability_matrix_columns": len(controllability_matrix(A, B)[0])},
        reason="" if ok else "(A, B) is not controllable: the rank is below n",
        elapsed=t.seconds,
    )


def certify_semistable(A: Matrix, *, required: bool) -> Certificate:
    """system.semistable (SPEC §3)."""
    with Timer() as t:
        ok, why = semistability(A)
    return Certificate(
        id="system.semistable",
        title="Semi-stable agent",
        statement="every eigenvalue of A has |λ| < 1 except a simple λ = 1",
        status=Status.PASS if ok else Status.FAIL,
        method="exact: p(1) = 0 ≠ p'(1), Schur–Cohn test of p(z)/(z − 1)",
        witness={"charpoly": [format_rational(c) for c in charpoly(A)]},
        reason="" if ok else why,
        elapsed=t.seconds,
        required=required,
    )


def unstable_product(A: Matrix) -> Any:
    """Π |λ_u(A)| over eigenvalues outside the closed unit disc, as an Arb ball."""
    with _precision(400):
        return _unstable_product(A)


def _unstable_product(A: Matrix) -> Any:
    prod = flint.arb(1)
    for z in _roots(A):
        m = abs(z)
        if m > 1:
            prod *= m
        elif not m < 1 and not (m - 1).upper() <= flint.arb(2) ** -200:
            raise ValueError("an eigenvalue modulus is too close to 1 to classify")
    return prod


def certify_consensusable(A: Matrix, B: Matrix, enc: SpectralEnclosure) -> Certificate:
    """system.consensusable (information; m = 1): Π|λ_u(A)| < (λM + λ2)/(λM − λ2).

    Proved with the certified enclosure: λM/λ2 ≤ λ_hi/λ_lo, and the right side decreases
    in λM/λ2, so Π|λ_u| < (λ_hi + λ_lo)/(λ_hi − λ_lo) implies the condition.
    """
    base = dict(
        id="system.consensusable",
        title="Consensusable by a common gain (m = 1)",
        statement="Π|λ_u(A)| < (λM + λ2)/(λM − λ2)",
        method="rigorous Arb enclosure of the unstable eigenvalues against the certified spectrum enclosure",
        required=False,
        depends_on=("graph.spectrum",),
    )
    with Timer() as t:
        if len(B[0]) != 1:
            return Certificate(
                status=Status.INCONCLUSIVE,
                reason="the criterion is stated for single-input agents (m = 1)",
                **base,  # type: ignore[arg-type]
            )
        if enc.lower is None or enc.upper is None:
            return Certificate(status=Status.INCONCLUSIVE, reason="no spectrum enclosure", **base)  # type: ignore[arg-type]
        try:
            prod = unstable_product(A)
        except ValueError as exc:
            return Certificate(status=Status.INCONCLUSIVE, reason=str(exc), **base)  # type: ignore[arg-type]
        lo, hi = enc.lower, enc.upper
        bound = (hi + lo) / (hi - lo) if hi != lo else None
        bound_arb = flint.arb(flint.fmpq(bound.numerator, bound.denominator)) if bound else None
        with _precision(400):
            ok = bound_arb is None or prod < bound_arb
    info = {"unstable_product": float(prod.mid()), "bound": float(bound) if bound else None}
    if ok:
        return Certificate(
            status=Status.PASS,
            margin=(float(bound) - float(prod.mid())) if bound else None,
            witness={"bound": format_rational(bound) if bound else "inf"},
            elapsed=t.seconds,
            info=info,
            **base,  # type: ignore[arg-type]
        )
    return Certificate(
        status=Status.INCONCLUSIVE,
        exact=False,
        reason=(
            f"Π|λ_u(A)| ≈ {float(prod.mid()):.6g} is not below (λ_hi + λ_lo)/(λ_hi − λ_lo) ≈ "
            f"{float(bound or 0):.6g}: no common gain may exist for this graph (m = 1)"
        ),
        elapsed=t.seconds,
        info=info,
        **base,  # type: ignore[arg-type]
    )
