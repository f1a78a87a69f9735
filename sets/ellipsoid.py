"""Ellipsoids {x : (x − c)ᵀ S⁻¹ (x − c) ≤ 1}, S ≻ 0 (for the distributed scheme's
quadratic terminal sets).  Support values are irrational in general, so the exact tests
compare squares: h(d) ≤ β ⇔ β − dᵀc ≥ 0 and (β − dᵀc)² ≥ dᵀSd.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

from sets._errors import SetError
from sets._exact import dot, is_exact_number, qmat, qvec, solve_square
from sets.base import Containment, ConvexSet
from sets.hpolytope import HPolytope

__all__ = ["Ellipsoid"]


class Ellipsoid(ConvexSet):
    """E(c, S) = {x : (x − c)ᵀS⁻¹(x − c) ≤ 1} with S symmetric positive definite.

    >>> E = Ellipsoid([0, 0], [[4, 0], [0, 1]])
    >>> E.support_at_most([1, 0], 2), E.support_at_most([1, 0], Fraction(199, 100))
    (True, False)
    """

    def __init__(self, center: Sequence[Any], shape: Sequence[Sequence[Any]]) -> None:
        n = len(center)
        if n < 1 or len(shape) != n or any(len(r) != n for r in shape):
            raise SetError(f"shape must be {n}×{n} for a centre of length {n}")
        if not all(is_exact_number(v) for v in center) or not all(is_exact_number(v) for r in shape for v in r):
            raise SetError("Ellipsoid takes exact (int or Fraction) data")
        self.center = qvec(center)
        self.shape = qmat(shape)
        if any(self.shape[i][j] != self.shape[j][i] for i in range(n) for j in range(i)):
            raise SetError("shape must be symmetric")
        # positive definite: all leading principal minors positive (exact, small n)
        for k in range(1, n + 1):
            if _det([r[:k] for r in self.shape[:k]]) <= 0:
                raise SetError("shape must be positive definite")

    @property
    def dim(self) -> int:
        return len(self.center)

    @property
    def exact(self) -> bool:
        return False  # support values are square roots

    def support(self, d: Sequence[Any]) -> float:
        """dᵀc + √(dᵀSd) (float; use :meth:`support_at_most` for exact comparisons)."""
        self._check_direction(d)
        dq = qvec(d)
        return float(dot(dq, self.center)) + math.sqrt(float(_quad(self.shape, dq)))

    def support_at_most(self, d: Sequence[Any], beta: Any) -> bool:
        """Exact test of h(d) ≤ β."""
        dq = qvec(d)
        slack = Fraction(beta) - dot(dq, self.center)
        return slack >= 0 and slack * slack >= _quad(self.shape, dq)

    def contains(self, x: Sequence[Any]) -> bool:
        """Exact membership: (x − c)ᵀS⁻¹(x − c) ≤ 1."""
        self._check_direction(x)
        v = [a - b for a, b in zip(qvec(x), self.center, strict=True)]
        z = solve_square(self.shape, v)
        assert z is not None
        return dot(v, z) <= 1

    def is_subset(self, other: Any) -> Containment:
        """E ⊆ P (see :meth:`is_inside`)."""
        return self.is_inside(other)

    def is_inside(self, P: HPolytope) -> Containment:
        """E ⊆ P, exactly, row by row; a failing row gives a boundary point of E (float)."""
        if not P.exact:
            raise SetError("is_inside needs an exact polytope")
        for j, (g, b) in enumerate(zip(P.H, P.h, strict=True)):
            if not self.support_at_most(g, b):
                Sg = [dot(r, g) for r in self.shape]
                scale = math.sqrt(float(dot(g, Sg)))
                x = tuple(float(c) + float(s) / scale for c, s in zip(self.center, Sg, strict=True))
                return Containment(False, (), x, j)
        return Containment(True, tuple(P.h))


def _quad(S: Sequence[Sequence[Fraction]], d: Sequence[Fraction]) -> Fraction:
    return dot(d, [dot(r, d) for r in S])


def _det(a: Sequence[Sequence[Fraction]]) -> Fraction:
    m = [list(r) for r in a]
    n = len(m)
    det = Fraction(1)
    for c in range(n):
        p = next((i for i in range(c, n) if m[i][c] != 0), None)
        if p is None:
            return Fraction(0)
        if p != c:
            m[c], m[p] = m[p], m[c]
            det = -det
        det *= m[c][c]
        for i in range(c + 1, n):
            f = m[i][c] / m[c][c]
            m[i] = [x - f * y for x, y in zip(m[i], m[c], strict=True)]
    return det
