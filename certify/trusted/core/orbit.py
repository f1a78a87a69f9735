"""Upper bounds of sup_k a·Aᵏm over an undisturbed orbit, exactly (docs/theory.md §6.7).

Three cases give a proved bound μ ≥ sup_{k≥0} a·Aᵏm:

* ``periodic``: A^p m = m for some p ≤ MAX_PERIOD; μ is the largest of the p values (attained).
* ``schur``: with Z the projector onto ker(A − I) along the other generalised eigenspaces
  (Z = 0 when 1 is no eigenvalue; None when it is a defective one), Aᵏm = Zm + Āᵏ(m − Zm)
  with Ā = A − Z, and Ā contracts: ‖Ā^q‖_∞ = γ < 1.  Then μ = a·Zm + max(the first
  ORBIT_TERMS values, max_{r<q} ‖aĀ^{T+r}‖₁·‖m − Zm‖_∞).
* ``quadratic``: a given P ≻ 0 with AᵀPA = P; μ = √(mᵀPm·aP⁻¹aᵀ) rounded up.

The producers choose the case (and find P); the checker recomputes the bound from the
case's name and, for the ellipsoid, the stored P, which it proves invariant itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from functools import cache
from typing import Any

from certify.trusted.core.exact import (
    Matrix,
    charpoly,
    identity,
    is_symmetric,
    matmul,
    poly_divide_linear,
    poly_eval,
    solve,
    sqrt_upper,
)
from certify.trusted.core.proofs import is_positive_definite

__all__ = [
    "ORBIT_TERMS",
    "MAX_PERIOD",
    "MAX_POWER",
    "ORBIT_CASES",
    "row_times",
    "inf_norm",
    "contraction",
    "period",
    "fixed_projector",
    "invariant_form",
    "orbit_sup",
    "orbit_point",
]

ORBIT_TERMS = 60
"""Exact terms of the orbit before the contraction's tail."""

MAX_PERIOD = 12
"""Longest period looked for."""

MAX_POWER = 2000
"""Most powers of A tried for a contraction."""

ORBIT_CASES = ("periodic", "schur", "quadratic")


def row_times(v: Sequence[Fraction], A: Matrix) -> list[Fraction]:
    """The row vector vA."""
    n = len(A)
    return [sum((v[i] * A[i][j] for i in range(n)), Fraction(0)) for j in range(len(A[0]))]


def _times(A: Matrix, x: Sequence[Fraction]) -> list[Fraction]:
    return [sum((a * b for a, b in zip(row, x, strict=True)), Fraction(0)) for row in A]


def _dot(a: Sequence[Fraction], b: Sequence[Fraction]) -> Fraction:
    return sum((x * y for x, y in zip(a, b, strict=True)), Fraction(0))


def inf_norm(A: Matrix) -> Fraction:
    """‖A‖_∞, the largest absolute row sum."""
    return max(sum((abs(x) for x in row), Fraction(0)) for row in A)


def _flint(A: Matrix) -> Any:
    import flint

    return flint.fmpq_mat([[flint.fmpq(v.numerator, v.denominator) for v in row] for row in A])


def _fraction(v: Any) -> Fraction:
    return Fraction(int(v.p), int(v.q))


@cache
def contraction(A: Matrix) -> tuple[int, Fraction] | None:
    """The smallest q ≤ MAX_POWER with ‖A^q‖_∞ ≤ 1/2, or the best γ < 1 found; None if none.

    The powers are exact in FLINT's rationals (their digits grow linearly with q: with
    Fraction a contraction of 0.9999 took over 100 s), and the answer is cached per A."""
    Af = _flint(A)
    P = Af
    rows, cols = P.nrows(), P.ncols()
    best: tuple[int, Any] | None = None
    half = _flint(((Fraction(1, 2),),))[0, 0]
    for q in range(1, MAX_POWER + 1):
        g = max(sum((abs(P[i, j]) for j in range(cols)), 0 * half) for i in range(rows))
        if g < 1 and (best is None or g < best[1]):
            best = (q, g)
        if g <= half:
            return q, _fraction(g)
        P = P * Af
    return None if best is None else (best[0], _fraction(best[1]))


def period(A: Matrix, m: Sequence[Fraction]) -> int | None:
    """The smallest p ≤ MAX_PERIOD with A^p m = m (None if none)."""
    x = list(m)
    for p in range(1, MAX_PERIOD + 1):
        x = _times(A, x)
        if x == list(m):
            return p
    return None


def fixed_projector(A: Matrix) -> Matrix | None:
    """Z = q(A)/q(1), with det(zI − A) = (z − 1)^μ·q(z) and q(1) ≠ 0: the projector onto
    ker(A − I) along the other generalised eigenspaces when the eigenvalue 1 is semisimple
    (checked: (A − I)Z = 0); the zero matrix when 1 is no eigenvalue; None when it is defective."""
    n = len(A)
    q = charpoly(A)
    while poly_eval(q, Fraction(1)) == 0:
        q = poly_divide_linear(q, Fraction(1))
    if len(q) == n + 1:  # 1 is no eigenvalue
        return tuple(tuple(Fraction(0) for _ in range(n)) for _ in range(n))
    # q(A) by Horner, coefficients lowest degree first
    Q: Matrix = tuple(tuple(Fraction(0) for _ in range(n)) for _ in range(n))
    eye = identity(n)
    for c in reversed(q):
        Q = matmul(Q, A)
        Q = tuple(tuple(Q[i][j] + c * eye[i][j] for j in range(n)) for i in range(n))
    scale = poly_eval(q, Fraction(1))
    Z = tuple(tuple(v / scale for v in row) for row in Q)
    AZ = matmul(A, Z)
    if AZ != Z:
        return None
    return Z


def invariant_form(A: Matrix, P: Matrix) -> bool:
    """P symmetric positive definite with AᵀPA = P, exactly."""
    if not is_symmetric(P) or not is_positive_definite(P):
        return False
    At = tuple(tuple(A[j][i] for j in range(len(A))) for i in range(len(A[0])))
    return matmul(matmul(At, P), A) == P


@cache
def _fixed_part(A: Matrix) -> tuple[Matrix, Matrix] | None:
    """(Z, Ā = A − Z) of :func:`fixed_projector`, once per A."""
    Z = fixed_projector(A)
    if Z is None:
        return None
    n = len(A)
    return Z, tuple(tuple(A[i][j] - Z[i][j] for j in range(n)) for i in range(n))


def _schur_sup(A: Matrix, m: Sequence[Fraction], a: Sequence[Fraction]) -> Fraction | None:
    parts = _fixed_part(A)
    if parts is None:
        return None
    Z, Ab = parts
    got = contraction(Ab)
    if got is None:
        return None
    q, _gamma = got
    fixed = _times(Z, m)
    rest = [x - y for x, y in zip(m, fixed, strict=True)]
    x_inf = max((abs(c) for c in rest), default=Fraction(0))
    Abf, restf = _flint(Ab), _flint(tuple((v,) for v in rest))
    row = _flint((tuple(a),))  # the row aĀ^k, exactly in FLINT's rationals
    best: Any = None
    for _k in range(ORBIT_TERMS):
        v = (row * restf)[0, 0]
        best = v if best is None or v > best else best
        row = row * Abf
    assert best is not None
    xf = _flint(((x_inf,),))[0, 0]
    for _r in range(q):  # k = T + r + jq: |a·Ā^k m| ≤ ‖aĀ^{T+r}‖₁ γ^j ‖m‖_∞ ≤ ‖aĀ^{T+r}‖₁ ‖m‖_∞
        best = max(best, sum((abs(row[0, j]) for j in range(row.ncols())), 0 * xf) * xf)
        row = row * Abf
    return _dot(a, fixed) + _fraction(best)


def orbit_sup(
    A: Matrix, m: Sequence[Fraction], a: Sequence[Fraction], case: str, P: Matrix | None = None
) -> Fraction | None:
    """μ ≥ sup_k a·Aᵏm by the named case (module docstring); None when the case does not
    apply (no period, a defective eigenvalue 1 or no contraction, P not invariant)."""
    if case == "periodic":
        p = period(A, m)
        if p is None:
            return None
        x, best = list(m), _dot(a, m)
        for _k in range(p - 1):
            x = _times(A, x)
            best = max(best, _dot(a, x))
        return best
    if case == "schur":
        return _schur_sup(A, m, a)
    if case == "quadratic":
        if P is None or not invariant_form(A, P):
            return None
        y = solve(P, tuple((v,) for v in a))
        qa = sum((x * r[0] for x, r in zip(a, y, strict=True)), Fraction(0))
        qm = sum((m[i] * P[i][j] * m[j] for i in range(len(m)) for j in range(len(m))), Fraction(0))
        return sqrt_upper(qa * qm)
    raise ValueError(f"unknown orbit case {case!r}")


def orbit_point(A: Matrix, m: Sequence[Fraction], k: int) -> list[Fraction]:
    """Aᵏm, exactly."""
    x = list(m)
    for _ in range(k):
        x = _times(A, x)
    return x
