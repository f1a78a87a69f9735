"""Exact symmetric LDLᵀ factorisation with 1×1 and 2×2 pivots, and inertia.

For a symmetric rational matrix A the routine eliminates one index (a 1×1 pivot) or, when
the chosen diagonal entry is zero but its row is not, a pair of indices (a 2×2 pivot
``[[0, b], [b, c]]`` with determinant −b² < 0).  A row that is entirely zero contributes a
zero eigenvalue.  So every symmetric matrix — definite, semidefinite or indefinite — is
factored as

    A = L D Lᵀ,

L unit lower triangular after a symmetric permutation, D block diagonal, and by Sylvester's
law of inertia A and D have the same numbers of positive, negative and zero eigenvalues.

The matrix is stored as a list of sparse rows (``dict`` column → value) and the next pivot
is the active index of smallest current degree (dynamic minimum degree), so banded and
tree-like matrices — Laplacians of paths and cycles — factor in linear time.  Arithmetic
is exact; :func:`inertia` runs the same elimination on FLINT rationals for speed.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import flint

from certify.trusted.core.exact.linalg import Matrix, Vector, quad_form, shape

__all__ = ["LDL", "ldl", "inertia", "definiteness_counterexample", "inertia_sparse", "float_solver"]


@dataclass(frozen=True, slots=True)
class LDL:
    """An exact factorisation A = L D Lᵀ.

    Attributes
    ----------
    n : int
        The dimension.
    blocks : tuple
        The pivot blocks in elimination order: each ``(indices, values)`` with ``indices``
        a 1- or 2-tuple of original indices and ``values`` the block (a rational for 1×1,
        ``(a, b, c)`` for the symmetric 2×2 block ``[[a, b], [b, c]]``).
    lower : dict
        ``lower[(i, k)] = L[i, k]`` for i eliminated after k (the unit diagonal is implied).
    """

    n: int
    blocks: tuple[tuple[tuple[int, ...], Any], ...]
    lower: dict[tuple[int, int], Any] = field(repr=False)

    @property
    def inertia(self) -> tuple[int, int, int]:
        """(positive, negative, zero) eigenvalue counts, by Sylvester's law."""
        return _block_inertia(self.blocks)

    def reconstruct(self) -> Matrix:
        """L D Lᵀ as a dense rational matrix (equal to A, exactly)."""
        n = self.n
        out = [[Fraction(0)] * n for _ in range(n)]
        col: dict[int, dict[int, Fraction]] = {}
        for (i, k), v in self.lower.items():
            col.setdefault(k, {})[i] = Fraction(v)
        for idx, vals in self.blocks:
            if len(idx) == 1:
                (k,) = idx
                d = Fraction(vals)
                entries = {k: Fraction(1), **col.get(k, {})}
                for i, li in entries.items():
                    for j, lj in entries.items():
                        out[i][j] += li * d * lj
            else:
                k, j2 = idx
                a, b, c = (Fraction(v) for v in vals)
                ek = {k: Fraction(1), **col.get(k, {})}
                ej = {j2: Fraction(1), **col.get(j2, {})}
                keys = set(ek) | set(ej)
                for r in keys:
                    lr = (ek.get(r, Fraction(0)), ej.get(r, Fraction(0)))
                    for s in keys:
                        ls = (ek.get(s, Fraction(0)), ej.get(s, Fraction(0)))
                        out[r][s] += lr[0] * (a * ls[0] + b * ls[1]) + lr[1] * (b * ls[0] + c * ls[1])
        return tuple(tuple(r) for r in out)

    def solve_lt(self, y: dict[int, Fraction]) -> Vector:
        """The x with Lᵀ x = y (y given sparsely by original index)."""
        x = [Fraction(0)] * self.n
        col: dict[int, list[tuple[int, Fraction]]] = {}
        for (i, k), v in self.lower.items():
            col.setdefault(k, []).append((i, Fraction(v)))
        for idx, _ in reversed(self.blocks):
            for k in idx:
                x[k] = y.get(k, Fraction(0)) - sum((v * x[i] for i, v in col.get(k, [])), Fraction(0))
        return tuple(x)


def _block_inertia(blocks: Sequence[tuple[tuple[int, ...], Any]]) -> tuple[int, int, int]:
    pos = neg = zero = 0
    for idx, vals in blocks:
        if len(idx) == 1:
            if vals > 0:
                pos += 1
            elif vals < 0:
                neg += 1
            else:
                zero += 1
        else:
            a, b, c = vals
            det = a * c - b * b
            if det < 0:
                pos, neg = pos + 1, neg + 1
            elif det > 0:
                pos, neg = (pos + 2, neg) if a + c > 0 else (pos, neg + 2)
            else:  # pragma: no cover - the pivot rule never forms a singular 2×2 block
                raise AssertionError("singular 2×2 pivot")
    return pos, neg, zero


def _eliminate(
    rows: list[dict[int, Any]], *, keep_factors: bool
) -> tuple[list[tuple[tuple[int, ...], Any]], dict[tuple[int, int], Any]]:
    """The elimination shared by :func:`ldl` and :func:`inertia` (modifies ``rows``)."""
    n = len(rows)
    for r in rows:
        for j in [j for j, v in r.items() if v == 0]:
            del r[j]
    active = [True] * n
    heap = [(len(rows[i]), i) for i in range(n)]
    heapq.heapify(heap)
    blocks: list[tuple[tuple[int, ...], Any]] = []
    lower: dict[tuple[int, int], Any] = {}

    def update(i: int, j: int, delta: Any) -> None:
        v = rows[i].get(j, 0) - delta
        if v == 0:
            rows[i].pop(j, None)
        else:
            rows[i][j] = v

    remaining = n
    while remaining:
        deg, k = heapq.heappop(heap)
        if not active[k] or deg != len(rows[k]):
            if active[k]:
                heapq.heappush(heap, (len(rows[k]), k))
            continue
        rk = rows[k]
        d = rk.get(k, 0)
        nbrs = [j for j in rk if j != k]
        if d != 0:
            active[k] = False
            remaining -= 1
            blocks.append(((k,), d))
            coef = {i: rk[i] / d for i in nbrs}
            for i in nbrs:
                rows[i].pop(k, None)
            for i in nbrs:
                li = coef[i]
                for j in nbrs:
                    if j >= i:
                        delta = li * rk[j]
                        update(i, j, delta)
                        if j != i:
                            update(j, i, delta)
                if keep_factors:
                    lower[(i, k)] = li
            rows[k] = {}
        elif not nbrs:
            active[k] = False
            remaining -= 1
            blocks.append(((k,), d))
        else:
            j2 = min(nbrs, key=lambda j: len(rows[j]))
            b = rk[j2]
            c = rows[j2].get(j2, 0)
            det = -b * b  # a = 0
            active[k] = active[j2] = False
            remaining -= 2
            blocks.append(((k, j2), (d, b, c)))
            others = sorted((set(nbrs) | set(rows[j2])) - {k, j2})
            # [l_ik, l_ij] = [a_ik, a_ij] · B⁻¹ with B⁻¹ = [[c, −b], [−b, 0]] / det
            coef2 = {}
            for i in others:
                aik, aij = rk.get(i, 0), rows[j2].get(i, 0)
                coef2[i] = ((aik * c - aij * b) / det, (-aik * b) / det)
            for i in others:
                rows[i].pop(k, None)
                rows[i].pop(j2, None)
            for i in others:
                l1, l2 = coef2[i]
                for j in others:
                    if j >= i:
                        delta = l1 * rk.get(j, 0) + l2 * rows[j2].get(j, 0)
                        if delta != 0:
                            update(i, j, delta)
                            if j != i:
                                update(j, i, delta)
                if keep_factors:
                    lower[(i, k)] = l1
                    lower[(i, j2)] = l2
            rows[k] = {}
            rows[j2] = {}
        touched = nbrs if d != 0 else [j for j in range(n) if active[j]]
        for i in touched:
            if active[i]:
                heapq.heappush(heap, (len(rows[i]), i))
    return blocks, lower


def _sparse_rows(a: Matrix | Sequence[dict[int, Any]], conv: Any) -> list[dict[int, Any]]:
    if a and isinstance(a[0], dict):
        rows = [{j: conv(v) for j, v in r.items()} for r in a]  # type: ignore[union-attr]
        n = len(rows)
        for i, sparse_row in enumerate(rows):
            for j, v in sparse_row.items():
                if not 0 <= j < n or rows[j].get(i, 0) != v:
                    raise ValueError("the sparse matrix is not symmetric")
        return rows
    r, c = shape(a)  # type: ignore[arg-type]
    if r != c:
        raise ValueError(f"LDLᵀ needs a square matrix, got {r}×{c}")
    m: Matrix = a  # type: ignore[assignment]
    for i in range(r):
        for j in range(i):
            if m[i][j] != m[j][i]:
                raise ValueError("LDLᵀ needs a symmetric matrix")
    return [{j: conv(v) for j, v in enumerate(row) if v != 0} for row in m]


def ldl(a: Matrix) -> LDL:
    """Exact LDLᵀ of a symmetric rational matrix (1×1 and 2×2 pivots).

    Examples
    --------
    >>> from certify.trusted.core.exact.linalg import from_rows
    >>> a = from_rows([[0, 1], [1, 0]])          # indefinite, zero diagonal
    >>> f = ldl(a)
    >>> f.inertia, f.reconstruct() == a
    ((1, 1, 0), True)
    """
    rows = _sparse_rows(a, Fraction)
    blocks, lower = _eliminate(rows, keep_factors=True)
    return LDL(len(rows), tuple(blocks), lower)


def _to_fmpq(v: Any) -> Any:
    if isinstance(v, flint.fmpq):
        return v
    q = Fraction(v)
    return flint.fmpq(q.numerator, q.denominator)


def inertia(a: Matrix) -> tuple[int, int, int]:
    """(positive, negative, zero) eigenvalue counts of a symmetric rational matrix.

    >>> from certify.trusted.core.exact.linalg import from_rows
    >>> inertia(from_rows([[2, 1], [1, 2]]))
    (2, 0, 0)
    """
    blocks, _ = _eliminate(_sparse_rows(a, _to_fmpq), keep_factors=False)
    return _block_inertia(blocks)


def inertia_sparse(rows: list[dict[int, Any]]) -> tuple[int, int, int]:
    """Inertia of a symmetric matrix given as sparse rows (``dict`` column → rational).

    The rows are converted to FLINT rationals; the input is not modified.
    """
    work = _sparse_rows(rows, _to_fmpq) if rows else []
    blocks, _ = _eliminate(work, keep_factors=False)
    return _block_inertia(blocks)


def definiteness_counterexample(a: Matrix) -> Vector | None:
    """A nonzero x with xᵀ A x ≤ 0, or ``None`` when A is positive definite.

    The vector comes from the LDLᵀ factors (x = L⁻ᵀ y for a nonpositive direction y of
    a pivot block) and is re-checked exactly before it is returned, so a returned vector
    always refutes A ≻ 0.  To refute A ≺ 0 pass −A.
    """
    f = ldl(a)
    for idx, vals in f.blocks:
        if len(idx) == 1:
            if vals <= 0:
                y = {idx[0]: Fraction(1)}
                break
        else:
            p, b, c = (Fraction(v) for v in vals)
            if p <= 0:
                y = {idx[0]: Fraction(1)}
            elif c <= 0:
                y = {idx[1]: Fraction(1)}
            else:
                y = {idx[0]: -b, idx[1]: p}
            break
    else:
        return None
    x = f.solve_lt(y)
    if quad_form(a, x) > 0 or not any(x):  # pragma: no cover - guaranteed by algebra
        raise AssertionError("LDLᵀ counterexample failed its exact re-check")
    return x


def float_solver(rows: Sequence[dict[int, Fraction]]) -> Any:
    """A solve x ≈ A⁻¹b in binary64 for a nonsingular symmetric matrix given as sparse
    rows: the same elimination on floats, then forward, block-diagonal and back
    substitution.  Only for guesses that are then proved exactly (its rounding is not
    analysed); None when a pivot is zero in floats."""
    work = [{j: float(v) for j, v in r.items()} for r in rows]
    blocks, lower = _eliminate(work, keep_factors=True)
    cols: dict[int, list[tuple[int, float]]] = {}
    for (i, k), v in lower.items():
        cols.setdefault(k, []).append((i, v))
    for idx, vals in blocks:
        if (vals == 0) if len(idx) == 1 else (vals[0] * vals[2] == vals[1] * vals[1]):
            return None

    def solve(b: Sequence[float]) -> list[float]:
        y = list(b)
        for idx, _ in blocks:  # L y = b
            for k in idx:
                for i, v in cols.get(k, ()):
                    y[i] -= v * y[k]
        for idx, vals in blocks:  # D z = y, in place
            if len(idx) == 1:
                y[idx[0]] /= vals
            else:
                (k, j), (a, c_, d) = idx, vals
                det = a * d - c_ * c_
                y[k], y[j] = (d * y[k] - c_ * y[j]) / det, (a * y[j] - c_ * y[k]) / det
        for idx, _ in reversed(blocks):  # Lᵀ x = z
            for k in idx:
                y[k] -= sum(v * y[i] for i, v in cols.get(k, ()))
        return y

    return solve
