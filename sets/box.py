"""Axis-aligned boxes {x : lower ≤ x ≤ upper}; exact closed-form support function."""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

from sets._errors import SetError
from sets._exact import is_exact_number, to_q
from sets.base import ConvexSet, Number

__all__ = ["Box"]


class Box(ConvexSet):
    """The box [lower, upper] ⊂ R^n.

    >>> Box([-1, -2], [1, 2]).support([1, -1])
    Fraction(3, 1)
    """

    def __init__(self, lower: Sequence[Any], upper: Sequence[Any]) -> None:
        if len(lower) != len(upper) or not lower:
            raise SetError(f"lower has {len(lower)} entries, upper has {len(upper)}; they must match (≥ 1)")
        self._exact = all(is_exact_number(v) for v in list(lower) + list(upper))
        conv = to_q if self._exact else float
        self.lower = tuple(conv(v) for v in lower)
        self.upper = tuple(conv(v) for v in upper)
        for i, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True)):
            if not lo <= hi:
                raise SetError(f"lower[{i}] = {lo} exceeds upper[{i}] = {hi}")

    @classmethod
    def symmetric(cls, radius: Sequence[Any]) -> Box:
        """[−r, r]."""
        return cls([-v for v in radius], list(radius))

    @property
    def dim(self) -> int:
        return len(self.lower)

    @property
    def exact(self) -> bool:
        return self._exact

    def support(self, d: Sequence[Any]) -> Number:
        self._check_direction(d)
        if self._exact:
            dq = [to_q(v) for v in d]
            return sum((max(a * lo, a * hi) for a, lo, hi in zip(dq, self.lower, self.upper, strict=True)), Fraction(0))
        return float(sum(max(float(a) * lo, float(a) * hi) for a, lo, hi in zip(d, self.lower, self.upper, strict=True)))

    def contains(self, x: Sequence[Any]) -> bool:
        self._check_direction(x)
        conv = to_q if self._exact else float
        return all(lo <= conv(v) <= hi for v, lo, hi in zip(x, self.lower, self.upper, strict=True))

    def _maximiser(self, d: Sequence[Any]) -> tuple[Number, ...]:
        conv = to_q if self._exact else float
        return tuple(hi if conv(a) >= 0 else lo for a, lo, hi in zip(d, self.lower, self.upper, strict=True))

    def concretize(self) -> Any:
        """The box as an :class:`~sets.hpolytope.HPolytope` (2n rows)."""
        return self.to_hpolytope()

    def to_hpolytope(self) -> Any:
        """The same box as an :class:`~sets.hpolytope.HPolytope` (2n rows)."""
        from sets.hpolytope import HPolytope

        n = self.dim
        zero, one = (Fraction(0), Fraction(1)) if self._exact else (0.0, 1.0)
        rows = [[one if j == i else zero for j in range(n)] for i in range(n)]
        rows += [[-one if j == i else zero for j in range(n)] for i in range(n)]
        return HPolytope(rows, list(self.upper) + [-v for v in self.lower])

    def vertices(self) -> list[tuple[Number, ...]]:
        """All 2^n corners (low dimension only)."""
        out: list[tuple[Number, ...]] = [()]
        for lo, hi in zip(self.lower, self.upper, strict=True):
            out = [v + (c,) for v in out for c in ((lo,) if lo == hi else (lo, hi))]
        return out

    def __repr__(self) -> str:
        return f"Box(lower={list(self.lower)}, upper={list(self.upper)})"
