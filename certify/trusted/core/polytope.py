"""Small exact polytopes {x ∈ Rⁿ : Hx ≤ h} with h > 0: boundedness and vertices.

The per-agent input and disturbance sets are low-dimensional (n, m ≤ 30) with few rows,
so both questions are settled by exact enumeration instead of an LP:

- **Boundedness.**  P is bounded iff its recession cone C = {d : Hd ≤ 0} is {0}.  If
  rank H < n, C contains a line (a null vector of H).  Otherwise C is pointed, and a
  nonzero pointed polyhedral cone has an extreme ray, which spans the null space of
  n − 1 linearly independent rows of H; so it suffices to test ±d for the null vector d
  of every (n − 1)-subset of rows of rank n − 1.
- **Vertices.**  A vertex of a bounded P is the unique solution of n linearly
  independent active rows; every n-subset is solved exactly and kept when feasible.  A
  bounded P is the convex hull of its vertices, so h_P(d) = max_v dᵀv exactly.

The enumeration costs C(rows, n) exact solves; inputs are limited so that this stays
below :data:`~certify.trusted.core.limits.MAX_VERTEX_SUBSETS`.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from itertools import combinations
from math import comb

from certify.trusted.core.exact import Matrix, Vector, rank, solve
from certify.trusted.core.exact.linalg import _row_echelon
from certify.trusted.core.limits import MAX_VERTEX_SUBSETS

__all__ = ["enumeration_size", "recession_direction", "vertices", "support_by_vertices", "is_box"]


def enumeration_size(rows: int, dim: int) -> int:
    """C(rows, dim), the number of subsets :func:`vertices` solves."""
    return comb(rows, dim)


def _dot(a: Sequence[Fraction], b: Sequence[Fraction]) -> Fraction:
    return sum((x * y for x, y in zip(a, b, strict=True)), Fraction(0))


def _null_vector(rows: Sequence[Sequence[Fraction]], dim: int) -> Vector | None:
    """A nonzero vector in the null space of ``rows`` (None if it is {0})."""
    if not rows:
        return tuple(Fraction(int(k == 0)) for k in range(dim))
    red, pivots = _row_echelon(tuple(tuple(r) for r in rows))
    free = next((c for c in range(dim) if c not in pivots), None)
    if free is None:
        return None
    x = [Fraction(0)] * dim
    x[free] = Fraction(1)
    for r, p in enumerate(pivots):
        x[p] = -red[r][free]
    return tuple(x)


def recession_direction(H: Matrix) -> Vector | None:
    """A nonzero d with Hd ≤ 0 (so {Hx ≤ h} is unbounded along d), or ``None`` when the
    polytope is bounded.

    Raises
    ------
    ValueError
        If the enumeration would exceed the limit.

    >>> from certify.trusted.core.exact import from_rows
    >>> recession_direction(from_rows([[1], [-1]])) is None
    True
    >>> recession_direction(from_rows([[1, 0], [-1, 0], [0, 1]]))
    (Fraction(0, 1), Fraction(-1, 1))
    """
    dim = len(H[0])
    if rank(H) < dim:
        d = _null_vector(H, dim)
        assert d is not None
        return d
    if enumeration_size(len(H), dim - 1) > MAX_VERTEX_SUBSETS:
        raise ValueError(f"C({len(H)}, {dim - 1}) subsets exceed the exact enumeration limit of {MAX_VERTEX_SUBSETS}")
    for idx in combinations(range(len(H)), dim - 1):
        d = _null_vector([H[i] for i in idx], dim)
        if d is None:
            continue
        for cand in (d, tuple(-v for v in d)):
            if all(_dot(row, cand) <= 0 for row in H):
                return cand
    return None


def vertices(H: Matrix, h: Sequence[Fraction]) -> list[Vector]:
    """The vertices of the bounded polytope {Hx ≤ h}, exactly, in a fixed order.

    Raises
    ------
    ValueError
        If the enumeration would exceed the limit.
    """
    dim = len(H[0])
    if enumeration_size(len(H), dim) > MAX_VERTEX_SUBSETS:
        raise ValueError(f"C({len(H)}, {dim}) subsets exceed the exact enumeration limit of {MAX_VERTEX_SUBSETS}")
    found: set[Vector] = set()
    for idx in combinations(range(len(H)), dim):
        sub = tuple(H[i] for i in idx)
        try:
            x = solve(sub, tuple((h[i],) for i in idx))
        except ValueError:
            continue
        v = tuple(r[0] for r in x)
        if all(_dot(row, v) <= b for row, b in zip(H, h, strict=True)):
            found.add(v)
    return sorted(found)


def support_by_vertices(V: Sequence[Vector], d: Sequence[Fraction]) -> Fraction:
    """h_P(d) = max over the vertices of dᵀv (P bounded and nonempty)."""
    return max(_dot(v, d) for v in V)


def is_box(H: Matrix, h: Sequence[Fraction]) -> list[Fraction] | None:
    """The half-widths b when {Hx ≤ h} is the symmetric box |x_k| ≤ b_k written as
    H = [I; −I], h = [b; b], else ``None``."""
    n = len(H[0])
    if len(H) != 2 * n:
        return None
    for k in range(n):
        e = tuple(Fraction(int(j == k)) for j in range(n))
        if tuple(H[k]) != e or tuple(H[n + k]) != tuple(-v for v in e) or h[k] != h[n + k]:
            return None
    return list(h[:n])
