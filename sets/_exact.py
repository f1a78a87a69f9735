"""Small exact helpers for the set engine (rationals via ``fractions`` and FLINT).

``sets/`` knows nothing of agents, graphs or certificates; it uses only the trusted exact
core of ``certify`` (its LP-duality witness type and check).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import flint

__all__ = ["Q", "to_q", "is_exact_number", "dot", "solve_square", "independent_rows", "qvec", "qmat"]

Q = Fraction


def is_exact_number(v: Any) -> bool:
    """int or Fraction (not bool)."""
    return isinstance(v, int | Fraction) and not isinstance(v, bool)


def to_q(v: Any) -> Fraction:
    """An exact rational from int, Fraction, numpy integer or a finite float (exactly its
    binary value)."""
    if isinstance(v, Fraction):
        return v
    if isinstance(v, bool):
        raise TypeError("booleans are not numbers here")
    if isinstance(v, int):
        return Fraction(v)
    f = float(v)
    if not math.isfinite(f):
        raise ValueError(f"non-finite value {v!r}")
    if f == int(f) and abs(f) < 2**53:
        return Fraction(int(f))
    return Fraction(f)


def qvec(v: Sequence[Any]) -> tuple[Fraction, ...]:
    """A vector of rationals."""
    return tuple(to_q(x) for x in v)


def qmat(rows: Sequence[Sequence[Any]]) -> tuple[tuple[Fraction, ...], ...]:
    """A matrix of rationals."""
    return tuple(qvec(r) for r in rows)


def dot(a: Sequence[Fraction], b: Sequence[Fraction]) -> Fraction:
    """Exact inner product."""
    return sum((x * y for x, y in zip(a, b, strict=True)), Fraction(0))


def _fmpq_mat(rows: Sequence[Sequence[Fraction]]) -> Any:
    r, c = len(rows), len(rows[0]) if rows else 0
    return flint.fmpq_mat(r, c, [flint.fmpq(v.numerator, v.denominator) for row in rows for v in row])


def _to_fraction(v: Any) -> Fraction:
    return Fraction(int(v.p), int(v.q))


def solve_square(a: Sequence[Sequence[Fraction]], b: Sequence[Fraction]) -> tuple[Fraction, ...] | None:
    """The exact solution of a·x = b for square a, or ``None`` when a is singular."""
    n = len(a)
    if n == 0:
        return ()
    m = _fmpq_mat(a)
    try:
        x = m.solve(_fmpq_mat([[v] for v in b]))
    except ZeroDivisionError:
        return None
    return tuple(_to_fraction(x[i, 0]) for i in range(n))


def independent_rows(rows: Sequence[Sequence[Fraction]], order: Sequence[int]) -> list[int]:
    """Indices, in the given order, of a maximal linearly independent subset of the rows:
    the greedy choice (each row kept when it is independent of those kept before it).

    Exact: the pivot columns of a FLINT rref of the candidates as columns.  The greedy
    choice over a prefix of ``order`` is the choice over the whole order up to that
    prefix, and no row after a full-rank prefix is kept, so the prefixes grow (2n, 4n, …
    rows) until the rank is full or the order is used up: the answer is the whole order's,
    at the cost of the rows it needs (a polytope's support point needs n of thousands)."""
    order = list(order)
    if not order:
        return []
    n = len(rows[0])
    size = 2 * n
    while True:
        head = order[:size]
        cols = _fmpq_mat([[rows[i][k] for i in head] for k in range(n)])  # n × len(head)
        red, rank = cols.rref()
        if rank == n or size >= len(order):
            break
        size *= 2
    pivots: list[int] = []
    c = 0
    for r in range(rank):
        while red[r, c] == 0:
            c += 1
        pivots.append(head[c])
        c += 1
    return pivots
