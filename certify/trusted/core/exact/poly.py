"""Exact univariate polynomials (coefficient tuples, lowest degree first).

The characteristic polynomial of a rational matrix and the Schur–Cohn test decide, in
exact arithmetic, whether every root lies strictly inside the unit disc.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

from certify.trusted.core.exact.linalg import Matrix, identity, matmul, shape

__all__ = ["charpoly", "charpoly_faddeev", "is_schur", "poly_eval", "poly_deriv", "poly_divide_linear", "trim"]

Poly = tuple[Fraction, ...]


def trim(p: Sequence[Fraction]) -> Poly:
    """Drop zero leading coefficients (the zero polynomial becomes ``()``)."""
    q = list(p)
    while q and q[-1] == 0:
        q.pop()
    return tuple(Fraction(c) for c in q)


def charpoly(a: Matrix) -> Poly:
    """det(zI − A), monic, exact over Q: FLINT's ``fmpq_mat.charpoly`` above 4×4, the
    Faddeev–LeVerrier recursion (:func:`charpoly_faddeev`) below (the recursion is O(n⁴)
    Fraction products: 5 s at n = 30, FLINT 8 ms; a test checks that they agree).

    >>> from certify.trusted.core.exact.linalg import from_rows
    >>> charpoly(from_rows([[0, 1], [-1, 0]]))      # z² + 1
    (Fraction(1, 1), Fraction(0, 1), Fraction(1, 1))
    """
    n, c = shape(a)
    if n != c:
        raise ValueError(f"charpoly needs a square matrix, got {n}×{c}")
    if n <= 4:
        return charpoly_faddeev(a)
    import flint

    m = flint.fmpq_mat(n, n, [flint.fmpq(v.numerator, v.denominator) for row in a for v in row])
    got = [Fraction(int(q.p), int(q.q)) for q in m.charpoly().coeffs()]
    return tuple(got + [Fraction(0)] * (n + 1 - len(got)))


def charpoly_faddeev(a: Matrix) -> Poly:
    """det(zI − A) by the Faddeev–LeVerrier recursion over Q (pure Python)."""
    n, c = shape(a)
    if n != c:
        raise ValueError(f"charpoly needs a square matrix, got {n}×{c}")
    coeffs = [Fraction(0)] * (n + 1)
    coeffs[n] = Fraction(1)
    mk = tuple(tuple(Fraction(0) for _ in range(n)) for _ in range(n))
    eye = identity(n)
    for k in range(1, n + 1):
        prev = coeffs[n - k + 1]
        mk = tuple(tuple(x + prev * e for x, e in zip(r, er, strict=True)) for r, er in zip(matmul(a, mk), eye, strict=True))
        am = matmul(a, mk)
        coeffs[n - k] = -sum((am[i][i] for i in range(n)), Fraction(0)) / k
    return tuple(coeffs)


def poly_eval(p: Sequence[Fraction], z: Fraction) -> Fraction:
    """p(z) by Horner's rule."""
    acc = Fraction(0)
    for c in reversed(p):
        acc = acc * z + c
    return acc


def poly_deriv(p: Sequence[Fraction]) -> Poly:
    """p'(z)."""
    return tuple(Fraction(i) * c for i, c in enumerate(p))[1:]


def poly_divide_linear(p: Sequence[Fraction], r: Fraction) -> Poly:
    """p(z)/(z − r), which must divide exactly (raises ``ValueError`` otherwise)."""
    p = trim(p)
    if not p:
        return ()
    n = len(p) - 1
    q = [Fraction(0)] * n
    acc = Fraction(0)
    for i in range(n, 0, -1):
        acc = acc * r + p[i]
        q[i - 1] = acc
    if acc * r + p[0] != 0:
        raise ValueError(f"z − {r} does not divide the polynomial")
    return tuple(q)


def _trim_flint(p: Sequence[Any]) -> tuple[Any, ...]:
    """Drop trailing zero coefficients (FLINT rationals)."""
    k = len(p)
    while k and p[k - 1] == 0:
        k -= 1
    return tuple(p[:k])


def is_schur(p: Sequence[Fraction]) -> bool:
    """True iff every root of p lies strictly inside the unit circle (Schur–Cohn test).

    The Schur transform ``Tp(z) = (a_n p(z) − a_0 p*(z)) / z`` with p*(z) = zⁿ p(1/z)
    has degree n − 1, and when |a_0| < |a_n| p is Schur iff Tp is (Rouché's theorem on
    the unit circle, where |p*| = |p|).  When |a_0| ≥ |a_n| the product of the roots has
    modulus ≥ 1 and p is not Schur.  Exact over Q.

    >>> is_schur((Fraction(1, 4), Fraction(0), Fraction(1)))    # z² + 1/4
    True
    >>> is_schur((Fraction(1), Fraction(0), Fraction(1)))       # z² + 1
    False
    """
    import flint

    trimmed = trim(p)
    if not trimmed:
        raise ValueError("the zero polynomial has no roots to test")
    # the same recursion in FLINT's rationals: Fraction's Python gcds took 115 s at degree 78
    q: Sequence[Any] = tuple(flint.fmpq(v.numerator, v.denominator) for v in map(Fraction, trimmed))
    while len(q) > 1:
        a0, an = q[0], q[-1]
        if abs(a0) >= abs(an):
            return False
        rev = q[::-1]
        t = [an * x - a0 * y for x, y in zip(q, rev, strict=True)]
        if t[0] != 0:  # pragma: no cover - algebraically zero
            raise AssertionError("Schur transform is not divisible by z")
        q = _trim_flint(t[1:])
        if not q:  # pragma: no cover - |a_0| < |a_n| keeps the leading coefficient nonzero
            raise AssertionError("the Schur transform vanished")
        # a nonzero scale changes no root: made monic, the coefficients stay the size of the
        # transform's roots instead of squaring at every step (30 steps: > 60 s → 8 ms)
        lead = q[-1]
        q = tuple(v / lead for v in q)
    return True
