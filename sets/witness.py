"""Exact LP-duality witnesses.

For P = {x : Hx ≤ h} and a direction a, a vector y ≥ 0 with Hᵀy = a proves
h_P(a) = max_{x∈P} aᵀx ≤ hᵀy (weak duality).  :func:`verify_dual` checks such a witness
exactly; :func:`rebuild_dual` builds one over the rationals from the active rows of a
float LP's final basis (the float multipliers are never trusted), falling back to the
rows with positive float multipliers when the basis is degenerate or rank-deficient.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import flint
import numpy as np

from sets._exact import _fmpq_mat, dot, independent_rows, solve_square
from sets._lp import LPResult

__all__ = ["DualWitness", "verify_dual", "rebuild_dual", "exact_pivots", "repair_float_dual", "primal_vertex"]

Mat = Sequence[Sequence[Fraction]]


@dataclass(frozen=True, slots=True)
class DualWitness:
    """y ≥ 0 (sparse: row index → multiplier) with Hᵀy = a; ``bound`` = hᵀy.

    The library's own witness type: sets/ depends on nothing of mascert's certificates.
    mascert's checker reads the same JSON form with its own reader and checks it with its
    own code (its trusted base shares no code with the producers)."""

    y: dict[int, Fraction]
    bound: Fraction

    def to_json(self) -> dict[str, object]:
        """Rationals as "p/q" strings, rows as decimal keys."""

        def q(v: Fraction) -> str:
            return str(v.numerator) if v.denominator == 1 else f"{v.numerator}/{v.denominator}"

        return {"y": {str(i): q(v) for i, v in sorted(self.y.items())}, "bound": q(self.bound)}


def verify_dual(
    H: Mat,
    h: Sequence[Fraction],
    a: Sequence[Fraction],
    w: DualWitness,
    beta: Fraction | None = None,
    *,
    rows_q: Sequence[Sequence[Any]] | None = None,
) -> bool:
    """Exact check of weak duality: y ≥ 0 on rows of H, Hᵀy = a, hᵀy = w.bound and (if
    given) w.bound ≤ β.  ``rows_q``: H's rows as FLINT rationals, when the caller has them
    (the same values; only the conversion is saved)."""
    if any(v < 0 or not 0 <= i < len(H) for i, v in w.y.items()):
        return False
    n = len(a)
    if any(len(H[i]) != n for i in w.y):
        return False
    support = [i for i, v in w.y.items() if v]
    if support:  # Hᵀy = a on the support, as one exact FLINT product
        if rows_q is not None:
            rows = flint.fmpq_mat(len(support), n, [v for i in support for v in rows_q[i]])
        else:
            rows = _fmpq_mat([H[i] for i in support])
        y = _fmpq_mat([[w.y[i] for i in support]])
        got = (y * rows).entries()
        if any(g != flint.fmpq(q.numerator, q.denominator) for g, q in zip(got, (Fraction(v) for v in a), strict=True)):
            return False
    elif any(v != 0 for v in a):
        return False
    if sum((v * h[i] for i, v in w.y.items()), Fraction(0)) != w.bound:
        return False
    return beta is None or w.bound <= beta


def _solve_on(H: Mat, a: Sequence[Fraction], rows: list[int]) -> dict[int, Fraction] | None:
    """y supported on ``rows`` (independent) with Σ y_i H_i = a, if one exists."""
    n = len(a)
    k = len(rows)
    if k == 0:
        return {} if all(v == 0 for v in a) else None
    if k == n:
        sol = solve_square([[H[r][j] for r in rows] for j in range(n)], a)
        if sol is None:
            return None
        return dict(zip(rows, sol, strict=True))
    # fewer rows than dimensions: solve the normal equations (exact least squares) and
    # accept only an exact solution
    G = [[dot(H[r], H[s]) for s in rows] for r in rows]
    rhs = [dot(H[r], a) for r in rows]
    sol = solve_square(G, rhs)
    if sol is None:
        return None
    y = dict(zip(rows, sol, strict=True))
    for j in range(n):
        if sum((v * H[i][j] for i, v in y.items()), Fraction(0)) != a[j]:
            return None
    return y


def rebuild_dual(
    H: Mat,
    h: Sequence[Fraction],
    a: Sequence[Fraction],
    lp: LPResult,
    *,
    row_scale: Sequence[float] | np.ndarray | None = None,
    Hq: Any = None,
) -> DualWitness | None:
    """An exact dual witness for max aᵀx on {Hx ≤ h} from a float LP result, or None.

    Tried in turn: exact simplex pivots from the final basis (:func:`exact_pivots`), the
    active rows as they are and a maximal independent subset of them, a maximal independent
    subset of the rows with positive float multipliers (largest first), and finally the
    float multipliers themselves repaired exactly (:func:`repair_float_dual`) — together
    these handle degenerate, rank-deficient and slightly infeasible bases.  ``row_scale``
    gives the factors the LP's rows were divided by (the multipliers are unscaled with it);
    ``Hq`` is H as a FLINT matrix when the caller has it cached.
    """

    def candidates() -> Iterator[list[int]]:
        if len(lp.active) == len(a):
            yield list(lp.active)
        if lp.active:
            yield independent_rows(H, list(lp.active))
        duals = lp.duals
        if duals is not None:
            top = float(max(duals.max(), 0.0))
            support = [
                int(i) for i in sorted(range(len(duals)), key=lambda i: -duals[i]) if duals[i] > 1e-12 * max(top, 1.0)
            ]
            yield independent_rows(H, support)

    tried: list[list[int]] = []
    if len(lp.active) == len(a):
        polished = exact_pivots(H, h, a, list(lp.active), Hq=Hq)
        if polished is not None:
            return polished
    for rows in candidates():
        if rows in tried:
            continue
        tried.append(rows)
        y = _solve_on(H, a, rows)
        if y is None or any(v < 0 for v in y.values()):
            continue
        y = {i: v for i, v in y.items() if v != 0}
        w = DualWitness(y, sum((v * h[i] for i, v in y.items()), Fraction(0)))
        if verify_dual(H, h, a, w):
            return w
    if lp.duals is not None:
        scale = np.ones(len(H)) if row_scale is None else np.asarray(row_scale, dtype=float)
        return repair_float_dual(H, h, a, lp.duals / scale)
    return None


def repair_float_dual(H: Mat, h: Sequence[Fraction], a: Sequence[Fraction], duals: np.ndarray) -> DualWitness | None:
    """Round float multipliers to rationals (negatives to 0), then correct the residual
    a − Hᵀỹ exactly on n independent rows carrying the largest multipliers.  Succeeds when
    those multipliers dominate the (tiny) correction, which is the usual case for a
    well-posed LP; the result is verified exactly or discarded."""
    n = len(a)
    yt = {i: Fraction(float(v)) for i, v in enumerate(duals) if v > 0}
    order = sorted(yt, key=lambda i: -yt[i])
    S = independent_rows(H, order + [i for i in range(len(H)) if i not in yt])
    if len(S) < n:
        return None
    resid = [a[k] - sum((v * H[i][k] for i, v in yt.items()), Fraction(0)) for k in range(n)]
    delta = solve_square([[H[r][k] for r in S] for k in range(n)], resid)
    if delta is None:
        return None
    y = dict(yt)
    for r, dv in zip(S, delta, strict=True):
        y[r] = y.get(r, Fraction(0)) + dv
    if any(v < 0 for v in y.values()):
        return None
    y = {i: v for i, v in y.items() if v != 0}
    w = DualWitness(y, sum((v * h[i] for i, v in y.items()), Fraction(0)))
    return w if verify_dual(H, h, a, w) else None


def exact_pivots(
    H: Mat, h: Sequence[Fraction], a: Sequence[Fraction], basis: list[int], *, max_pivots: int = 200, Hq: Any = None
) -> DualWitness | None:
    """Finish a float simplex exactly: from a basis (n tight rows) whose vertex is feasible
    over Q, run exact primal simplex pivots with Bland's rule until the multipliers are
    nonnegative.  A float basis that is optimal only up to rounding (dual degenerate,
    multipliers like −1e−30) needs a pivot or two.  Returns None when the basis is singular
    or its vertex is infeasible over Q (then other reconstructions are tried)."""
    n = len(a)
    m = len(H)
    if len(basis) != n:
        return None
    if Hq is None:
        Hq = _fmpq_mat(H)  # callers with a fixed polytope pass its cached FLINT matrix
    hq = [flint.fmpq(v.numerator, v.denominator) for v in h]
    aq = _fmpq_mat([[v] for v in a])
    B = list(basis)
    try:
        HB = _fmpq_mat([H[r] for r in B])
        x = HB.solve(_fmpq_mat([[h[r]] for r in B]))
    except ZeroDivisionError:
        return None
    Hx = Hq * x
    if any(Hx[i, 0] > hq[i] for i in range(m)):
        return None
    for _ in range(max_pivots):
        HB = _fmpq_mat([H[r] for r in B])
        try:
            y = HB.transpose().solve(aq)
        except ZeroDivisionError:
            return None
        negative = [(B[p], p) for p in range(n) if y[p, 0] < 0]
        if not negative:
            w = DualWitness(
                {B[p]: Fraction(int(y[p, 0].p), int(y[p, 0].q)) for p in range(n) if y[p, 0] != 0},
                Fraction(0),
            )
            w = DualWitness(w.y, sum((v * h[i] for i, v in w.y.items()), Fraction(0)))
            return w if verify_dual(H, h, a, w) else None
        _, p = min(negative)  # Bland: smallest row index leaves
        e = _fmpq_mat([[Fraction(int(k == p))] for k in range(n)])
        d = HB.solve(e) * -1  # leave row B[p], keep the others tight
        Hd = Hq * d
        Hx = Hq * x
        best: tuple[Any, int] | None = None
        inB = set(B)
        for j in range(m):
            if j in inB or Hd[j, 0] <= 0:
                continue
            tau = (hq[j] - Hx[j, 0]) / Hd[j, 0]
            if best is None or tau < best[0] or (tau == best[0] and j < best[1]):
                best = (tau, j)
        if best is None:
            return None  # unbounded direction: the LP was not optimal
        tau, j = best
        x = x + d * tau
        B[p] = j
    return None


def primal_vertex(H: Mat, h: Sequence[Fraction], rows: Sequence[int]) -> tuple[Fraction, ...] | None:
    """The point where the given n rows are tight, if they are independent."""
    n = len(H[0])
    if len(rows) != n:
        return None
    return solve_square([list(H[r]) for r in rows], [h[r] for r in rows])
