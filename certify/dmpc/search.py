"""Exact points found from float searches for the distributed scheme's certificates.

These routines *produce* witnesses (the exact optimum of an initialisation problem, a
basis of ker K); the checker never runs them, it only re-checks what they return with
:mod:`certify.trusted.dmpc.model`.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import flint

from certify.trusted.core.exact import Matrix, Vector, format_rational
from certify.trusted.core.scenario import Scenario
from certify.trusted.dmpc.model import LocalData, _affine_c

__all__ = ["null_space", "k0_optimum"]


def _fq(v: Fraction) -> Any:
    return flint.fmpq(v.numerator, v.denominator)


def null_space(K: Matrix) -> list[Vector]:
    """A basis of ker K (exact, from the reduced row echelon form)."""
    r, c = len(K), len(K[0])
    R, rk = flint.fmpq_mat(r, c, [_fq(Fraction(v)) for row in K for v in row]).rref()
    pivots: list[int] = []
    for i in range(int(rk)):
        pivots.append(next(j for j in range(c) if R[i, j] != 0))
    out = []
    for f in (j for j in range(c) if j not in pivots):
        v = [Fraction(0)] * c
        v[f] = Fraction(1)
        for i, p in enumerate(pivots):
            e = R[i, f]
            v[p] = -Fraction(int(e.p), int(e.q))
        out.append(tuple(v))
    return out


def k0_optimum(
    s: Scenario, data: LocalData, u_guess: Sequence[Sequence[float]]
) -> tuple[list[Vector], dict[str, Any]] | None:
    """The exact optimum of the initialisation problem (no (3.10f)–(3.10g)), from a float guess.

    The problem is min ‖T u − q‖² s.t. G u(t) ≤ g: a strictly convex QP (T is unit lower
    block-triangular).  The rows active at the guess (for a few activity tolerances) fix
    an equality-constrained QP whose KKT system is solved exactly; a point is accepted
    only if it is exactly feasible and every multiplier is ≥ 0, which makes it the unique
    optimum.  Returns the exact c-sequence and the KKT data, or ``None``.
    """
    assert not data.full
    T, q = _affine_c(s, data)
    scale_g = max(float(v) for v in s.u_h)
    tried: set[tuple[tuple[int, int], ...]] = set()
    for tol in (1e-9, 1e-7, 1e-5, 1e-4, 1e-3):
        active = tuple(
            (t, r)
            for t in range(s.horizon)
            for r, row in enumerate(s.u_H)
            if sum(float(a) * float(b) for a, b in zip(row, u_guess[t], strict=True)) >= float(s.u_h[r]) - tol * scale_g
        )
        if active in tried:
            continue
        tried.add(active)
        got = _kkt_solve(s, T, q, active)
        if got is not None:
            return got
    return None


_HESSIANS: dict[int, tuple[list[list[Fraction]], Any, Any]] = {}


def _hessian(T: list[list[Fraction]]) -> tuple[Any, Any]:
    """T and TᵀT as FLINT matrices, once per degree class (T is shared, never mutated)."""
    hit = _HESSIANS.get(id(T))
    if hit is None or hit[0] is not T:
        nv = len(T)
        Tm = flint.fmpq_mat(nv, nv, [_fq(v) for r in T for v in r])
        if len(_HESSIANS) > 256:
            _HESSIANS.clear()
        hit = _HESSIANS[id(T)] = (T, Tm, Tm.transpose() * Tm)  # ‖Tu − q‖² has gradient 2(TᵀT u − Tᵀq)
    return hit[1], hit[2]


def _kkt_solve(
    s: Scenario, T: list[list[Fraction]], q: list[Fraction], active: Sequence[tuple[int, int]]
) -> tuple[list[Vector], dict[str, Any]] | None:
    N, m = s.horizon, s.m
    G, g = s.u_H, s.u_h
    nv, na = N * m, len(active)
    Tm, H = _hessian(T)
    qv = flint.fmpq_mat(nv, 1, [_fq(v) for v in q])
    top = (Tm.transpose() * qv).entries()
    h = H.entries()
    zero = flint.fmpq(0)
    rows = [[*h[i * nv : (i + 1) * nv], *([zero] * na)] for i in range(nv)]
    for a, (t, r) in enumerate(active):
        row = [zero] * (nv + na)
        for b in range(m):
            row[t * m + b] = _fq(G[r][b])
            rows[t * m + b][nv + a] = _fq(G[r][b]) / 2  # TᵀT u + ½ Σ λ G_rᵀ = Tᵀq
        rows.append(row)
    rhs = flint.fmpq_mat(nv + na, 1, [*top, *(_fq(g[r]) for _t, r in active)])
    try:
        sol = flint.fmpq_mat(rows).solve(rhs).entries()
    except ZeroDivisionError:
        return None
    u, lam = sol[:nv], sol[nv:]
    if any(v < 0 for v in lam):
        return None
    Gq = [[_fq(v) for v in row] for row in G]
    gq = [_fq(v) for v in g]
    for t in range(N):
        for r, row in enumerate(Gq):
            if sum((row[b] * u[t * m + b] for b in range(m)), zero) > gq[r]:
                return None
    c = [Fraction(int(v.p), int(v.q)) for v in (Tm * flint.fmpq_mat(nv, 1, u) - qv).entries()]
    cs = [tuple(c[t * m : (t + 1) * m]) for t in range(N)]
    lamf = [Fraction(int(v.p), int(v.q)) for v in lam]
    return cs, {"active_set": [[t, r] for t, r in active], "multipliers": [format_rational(v) for v in lamf]}
