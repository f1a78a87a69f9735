"""Rigorous eigenvalue enclosures of A with FLINT's Arb ball arithmetic (no floats).

The characteristic polynomial is exact (over Q: FLINT, or Faddeev–LeVerrier when small); its roots are
enclosed in complex balls by ``fmpq_poly.complex_roots`` at 400 bits.  A ball either
proves a modulus comparison or says that it cannot; nothing is decided by rounding.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import flint

from certify.trusted.core.exact import Matrix, charpoly, format_rational, is_schur

__all__ = ["spectral_class", "unstable_product", "PRECISION_BITS"]

PRECISION_BITS = 400


@contextmanager
def _precision(bits: int) -> Iterator[None]:
    old = flint.ctx.prec
    flint.ctx.prec = bits
    try:
        yield
    finally:
        flint.ctx.prec = old


def _roots(A: Matrix) -> list[Any]:
    """Arb enclosures of the eigenvalues of A, with multiplicity (call under ``_precision``)."""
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
    ``"undetermined"``.  The ``class`` and ``method`` entries are exact; the float
    ``eigenvalues`` and ``spectral_radius`` are for reading."""
    with _precision(PRECISION_BITS):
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


def unstable_product(A: Matrix) -> Any:
    """Π |λ_u(A)| over eigenvalues outside the closed unit disc, as an Arb ball.

    Raises
    ------
    ValueError
        If an eigenvalue modulus is too close to 1 to classify.
    """
    with _precision(PRECISION_BITS):
        prod = flint.arb(1)
        for z in _roots(A):
            m = abs(z)
            if m > 1:
                prod *= m
            elif not m < 1 and not (m - 1).upper() <= flint.arb(2) ** -200:
                raise ValueError("an eigenvalue modulus is too close to 1 to classify")
        return prod


def below(ball: Any, bound: Any) -> bool:
    """True when the Arb ball lies strictly below the rational ``bound`` (proved)."""
    with _precision(PRECISION_BITS):
        return bool(ball < flint.arb(flint.fmpq(bound.numerator, bound.denominator)))
