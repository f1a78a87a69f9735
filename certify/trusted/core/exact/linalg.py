"""Dense rational matrices as tuples of tuples of :class:`~fractions.Fraction`.

Small and readable on purpose: these routines are part of the trusted core.  Matrices in
mascert's exact proofs are n×n with n the agent's state dimension (or a few times it),
so plain Python is fast enough and easy to audit.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from fractions import Fraction

__all__ = [
    "Matrix",
    "Vector",
    "add",
    "column",
    "from_rows",
    "identity",
    "is_symmetric",
    "kron",
    "matmul",
    "matvec",
    "neg",
    "quad_form",
    "rank",
    "scale",
    "shape",
    "solve",
    "sub",
    "transpose",
    "zeros",
]

Matrix = tuple[tuple[Fraction, ...], ...]
Vector = tuple[Fraction, ...]


def from_rows(rows: Iterable[Iterable[Fraction | int]]) -> Matrix:
    """Build a matrix from rows of rationals or integers (all rows the same length)."""
    m = tuple(tuple(Fraction(v) for v in r) for r in rows)
    if m and any(len(r) != len(m[0]) for r in m):
        raise ValueError("rows have different lengths")
    return m


def shape(a: Matrix) -> tuple[int, int]:
    """(rows, columns); an empty matrix is 0×0."""
    return (len(a), len(a[0]) if a else 0)


def zeros(r: int, c: int) -> Matrix:
    """The r×c zero matrix."""
    z = Fraction(0)
    return tuple(tuple(z for _ in range(c)) for _ in range(r))


def identity(n: int) -> Matrix:
    """The n×n identity."""
    return tuple(tuple(Fraction(int(i == j)) for j in range(n)) for i in range(n))


def transpose(a: Matrix) -> Matrix:
    """Aᵀ."""
    return tuple(zip(*a, strict=True)) if a else ()


def _check_same(a: Matrix, b: Matrix, op: str) -> None:
    if shape(a) != shape(b):
        raise ValueError(f"{op}: shapes {shape(a)} and {shape(b)} differ")


def add(a: Matrix, b: Matrix) -> Matrix:
    """A + B."""
    _check_same(a, b, "add")
    return tuple(tuple(x + y for x, y in zip(r, s, strict=True)) for r, s in zip(a, b, strict=True))


def sub(a: Matrix, b: Matrix) -> Matrix:
    """A − B."""
    _check_same(a, b, "sub")
    return tuple(tuple(x - y for x, y in zip(r, s, strict=True)) for r, s in zip(a, b, strict=True))


def neg(a: Matrix) -> Matrix:
    """−A."""
    return tuple(tuple(-x for x in r) for r in a)


def scale(s: Fraction | int, a: Matrix) -> Matrix:
    """s·A for a rational scalar s."""
    f = Fraction(s)
    return tuple(tuple(f * x for x in r) for r in a)


def matmul(a: Matrix, b: Matrix) -> Matrix:
    """A·B."""
    if shape(a)[1] != shape(b)[0]:
        raise ValueError(f"matmul: shapes {shape(a)} and {shape(b)} do not conform")
    bt = transpose(b)
    return tuple(tuple(sum((x * y for x, y in zip(r, c, strict=True)), Fraction(0)) for c in bt) for r in a)


def matvec(a: Matrix, x: Sequence[Fraction]) -> Vector:
    """A·x."""
    if shape(a)[1] != len(x):
        raise ValueError(f"matvec: {shape(a)} matrix and vector of length {len(x)}")
    return tuple(sum((v * w for v, w in zip(r, x, strict=True)), Fraction(0)) for r in a)


def quad_form(a: Matrix, x: Sequence[Fraction]) -> Fraction:
    """xᵀ A x."""
    return sum((xi * yi for xi, yi in zip(x, matvec(a, x), strict=True)), Fraction(0))


def column(x: Sequence[Fraction]) -> Matrix:
    """x as an n×1 matrix."""
    return tuple((Fraction(v),) for v in x)


def kron(a: Matrix, b: Matrix) -> Matrix:
    """The Kronecker product A ⊗ B."""
    (ra, ca), (rb, cb) = shape(a), shape(b)
    return tuple(tuple(a[i][j] * b[k][l] for j in range(ca) for l in range(cb)) for i in range(ra) for k in range(rb))


def is_symmetric(a: Matrix) -> bool:
    """Exact symmetry A = Aᵀ (square required)."""
    r, c = shape(a)
    return r == c and all(a[i][j] == a[j][i] for i in range(r) for j in range(i))


def _row_echelon(a: Matrix) -> tuple[list[list[Fraction]], list[int]]:
    """Gauss–Jordan elimination over Q; returns the reduced rows and pivot columns."""
    m = [list(r) for r in a]
    rows, cols = shape(a)
    pivots: list[int] = []
    r = 0
    for c in range(cols):
        p = next((i for i in range(r, rows) if m[i][c] != 0), None)
        if p is None:
            continue
        m[r], m[p] = m[p], m[r]
        inv = 1 / m[r][c]
        m[r] = [v * inv for v in m[r]]
        for i in range(rows):
            if i != r and m[i][c] != 0:
                f = m[i][c]
                m[i] = [v - f * w for v, w in zip(m[i], m[r], strict=True)]
        pivots.append(c)
        r += 1
        if r == rows:
            break
    return m, pivots


def rank(a: Matrix) -> int:
    """Exact rank over Q (Gauss–Jordan elimination).

    >>> rank(from_rows([[1, 2], [2, 4]]))
    1
    """
    return len(_row_echelon(a)[1]) if a else 0


def solve(a: Matrix, b: Matrix) -> Matrix:
    """The exact solution X of A·X = B for square nonsingular A.

    Raises
    ------
    ValueError
        If A is not square or is singular.
    """
    n, c = shape(a)
    if n != c:
        raise ValueError(f"solve: A is {n}×{c}, not square")
    if shape(b)[0] != n:
        raise ValueError(f"solve: B has {shape(b)[0]} rows, A has {n}")
    aug = tuple(ra + rb for ra, rb in zip(a, b, strict=True))
    m, pivots = _row_echelon(aug)
    if pivots[:n] != list(range(n)):
        raise ValueError("solve: A is singular")
    return tuple(tuple(r[n:]) for r in m[:n])
