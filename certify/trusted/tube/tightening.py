"""Exact tightened input bounds of the tube scheme, from sparse products.

The tightened input sets are U_t = {u : G u ≤ g − σ_t} with, for the stacked input row
(j, r) (agent j, row r of one agent's G),

    σ_t[j, r] = Σ_{s<t} h_W((G_r (L⊗K) Φ^s)_{row j}ᵀ),     Φ = I⊗A + L⊗BK.

Computing the rows G(L⊗K)Φ^s as dense Mn-vectors costs O(M²) memory and O(M³) time per
step.  Two facts make it sparse and linear in the number of edges per step:

1. *Blocks.*  Write a row as its n-blocks v = (v_1, …, v_M).  Then
   (vΦ)_i = v_i A + Σ_k L_ki v_k BK = v_i (A + d_i BK) − Σ_{k∈N_i} w_ik v_k BK.
2. *Symmetry.*  (L⊗K)Φ^s = Σ_q L^{q+1} ⊗ K C_{s,q} for n×n matrices C_{s,q} (Φ is a
   polynomial in L with matrix coefficients, and polynomials in L commute), and L is
   symmetric, so block i of row (j, r) equals block j of row (i, r).  Hence, with V_j the
   (Mp × n) matrix whose row (i, r) is block j of row (i, r), the support of row (j, r)
   is Σ_i h_{W_1}(V_j[(i, r), :]) — a reduction over one agent's own block matrix.

All V_j are exact FLINT rational matrices; one step is one small product per agent and
one sum over its neighbours.  For a box W_1 = {|w_c| ≤ w̄_c}, h_{W_1}(v) = Σ_c w̄_c|v_c|;
for a general polytope it is the largest value over its exact vertices.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from fractions import Fraction
from typing import Any, cast

import flint

from certify.trusted.core.exact import Matrix
from certify.trusted.core.polytope import is_box, vertices
from certify.trusted.core.scenario import Scenario
from certify.trusted.tube.tightening_float import float_increments, float_pair_increments

__all__ = ["state_increments", "support_increments", "tightening_sums"]


BALL_BITS = 80
"""Working precision of the ball variant of the tightening (bits)."""


def _upper(b: Any) -> Fraction:
    """A rational upper bound of a (nonnegative) Arb ball: its upper end."""
    u = b.upper()
    m, e = u.man_exp()
    return Fraction(int(m)) * (Fraction(2) ** int(e))


def _lcm_den(values: Sequence[Fraction]) -> int:
    d = 1
    for v in values:
        d = d * v.denominator // math.gcd(d, v.denominator)
    return d


def support_increments(
    s: Scenario,
    K: Matrix,
    steps: int,
    *,
    balls: bool = False,
    floats: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> list[list[Fraction]]:
    """h[s][(j, r)] = h_W((G_r(L⊗K)Φ^s)_{row j}ᵀ) for s = 0..steps−1, exactly.

    Rows are indexed j·p + r (agent-major, p = rows of one agent's G).  The block
    matrices are kept as integer matrices times one common denominator (den0·D^s), so
    every step is FLINT integer arithmetic.  With ``balls=True`` they are Arb ball
    matrices at :data:`BALL_BITS` bits instead (constant cost per step however large the
    exact denominators grow), and each returned value is a rational *upper bound* of the
    support (the upper end of its ball), which is all the tightening needs.  With
    ``floats=True`` (box W, unweighted graph) they are binary64 arrays carried with
    rigorous error bounds (:mod:`certify.trusted.tube.tightening_float`), again upper bounds;
    where that path does not apply it raises ValueError (the caller decided the size)."""
    assert s.w_H is not None and s.w_h is not None
    old_prec = flint.ctx.prec
    if balls:
        flint.ctx.prec = BALL_BITS
    try:
        return _increments(s, K, steps, balls, floats, progress)
    finally:
        flint.ctx.prec = old_prec


class _Steps:
    """One step of the column-block propagation, V'_i = V_i (A + d_i BK) − Σ_{k∈N_i} w_ik V_k BK,
    as exact integer (or Arb ball) matrices over one growing denominator D per step."""

    def __init__(self, s: Scenario, K: Matrix, balls: bool) -> None:
        g = s.graph
        n, m = s.n, s.m
        self.g = g
        self.BK = [[sum((s.B[i][a] * K[a][c] for a in range(m)), Fraction(0)) for c in range(n)] for i in range(n)]
        self.degrees = g.degrees
        own = {d: [[s.A[i][c] + d * self.BK[i][c] for c in range(n)] for i in range(n)] for d in set(self.degrees)}
        self.weights = {g.weight(k) for k in range(len(g.edges))}
        mixes = {w: [[w * self.BK[i][c] for c in range(n)] for i in range(n)] for w in self.weights}
        self.D = _lcm_den([v for mat in (*own.values(), *mixes.values()) for row in mat for v in row])
        self.Mat = flint.arb_mat if balls else flint.fmpz_mat
        self.own_z = {d: self.Mat([[int(v * self.D) for v in row] for row in mat]) for d, mat in own.items()}
        self.mix_z = {w: self.Mat([[int(v * self.D) for v in row] for row in mat]) for w, mat in mixes.items()}

    def run(self, V: list[Any], steps: int) -> Iterator[list[Any]]:
        """V, VΦ, …, VΦ^{steps−1} (block matrices, each step's scale D times the last)."""
        g = self.g
        for step in range(steps):
            yield V
            if step == steps - 1:
                break
            new = []
            for i in range(g.agents):
                acc = V[i] * self.own_z[self.degrees[i]]
                by_w: dict[Fraction, Any] = {}
                for k, w in g.adjacency[i]:
                    by_w[w] = V[k] if w not in by_w else by_w[w] + V[k]
                for w, total_k in by_w.items():
                    acc = acc - total_k * self.mix_z[w]
                new.append(acc)
            V = new


def _unique_rows(rows: Sequence[Sequence[Fraction]], symmetric: bool) -> tuple[list[list[Fraction]], list[int]]:
    """The distinct rows up to sign (when ``symmetric``: W = −W gives a row and its negative
    the same support), and for each row the index of its representative."""
    uniq: list[list[Fraction]] = []
    which: list[int] = []
    for row in rows:
        pos, neg = list(row), [-v for v in row]
        k = next((q for q, u in enumerate(uniq) if u == pos or (symmetric and u == neg)), None)
        if k is None:
            uniq.append(pos)
            k = len(uniq) - 1
        which.append(k)
    return uniq, which


def _w_shape(s: Scenario) -> tuple[list[Fraction] | None, list[Any] | None, bool]:
    """(box radii or None, vertices or None, whether W = −W)."""
    assert s.w_H is not None and s.w_h is not None
    box = is_box(s.w_H, s.w_h)
    verts = None if box is not None else vertices(s.w_H, s.w_h)
    symmetric = box is not None or (verts is not None and set(verts) == {tuple(-x for x in v) for v in verts})
    return box, verts, symmetric


def _increments(
    s: Scenario, K: Matrix, steps: int, balls: bool, floats: bool, progress: Callable[[int, int], None] | None
) -> list[list[Fraction]]:
    g = s.graph
    M, n, m, p = g.agents, s.n, s.m, len(s.u_H)
    GK = [[sum((s.u_H[r][a] * K[a][c] for a in range(m)), Fraction(0)) for c in range(n)] for r in range(p)]
    box, verts, symmetric = _w_shape(s)
    if balls and box is None:
        raise ValueError("the ball variant of the tightening handles box disturbance sets only")
    # rows that are negatives of each other have the same support when W = −W (a box,
    # or a polytope whose vertices come in pairs ±v): propagate one of each pair
    uniq, which = _unique_rows(GK, symmetric)
    if floats:
        if box is None or not symmetric:
            raise ValueError("the rigorous float tightening needs a box disturbance set")
        BK = [[sum((s.B[i][a] * K[a][c] for a in range(m)), Fraction(0)) for c in range(n)] for i in range(n)]
        h = float_increments(s, uniq, BK, box, steps)
    else:
        h = _propagate(s, K, uniq, box, verts, steps, balls, progress)
    pu = len(uniq)
    return [[step[j * pu + which[r]] for j in range(M) for r in range(p)] for step in h]


def _propagate(
    s: Scenario,
    K: Matrix,
    GK: list[list[Fraction]],
    box: list[Fraction] | None,
    verts: list[Any] | None,
    steps: int,
    balls: bool,
    progress: Callable[[int, int], None] | None,
) -> list[list[Fraction]]:
    st = _Steps(s, K, balls)
    g, Mat, degrees = st.g, st.Mat, st.degrees
    M, n, p = g.agents, s.n, len(GK)
    init = [degrees[j] * v for j in range(M) for row in GK for v in row]
    init += [w * v for w in st.weights for row in GK for v in row]
    den0 = _lcm_den(init)
    # V_j at s = 0: row (i, r) = L_ij G_r K, times den0
    V: list[Any] = []
    for j in range(M):
        lrow: dict[int, Fraction] = {j: degrees[j]}
        for i, w in g.adjacency[j]:
            lrow[i] = -w
        mat = Mat(M * p, n)
        for i, lij in lrow.items():
            for r in range(p):
                for c in range(n):
                    if GK[r][c]:
                        mat[i * p + r, c] = int(lij * GK[r][c] * den0)
        V.append(mat)
    out: list[list[Fraction]] = []
    stride = p * n
    scale = Fraction(den0)
    zero = flint.arb(0) if balls else flint.fmpz(0)
    for step, Vs in enumerate(st.run(V, steps)):
        row_h: list[Fraction] = []
        for j in range(M):
            e = Vs[j].entries()
            for r in range(p):
                if box is not None:
                    total = Fraction(0)
                    for c in range(n):
                        if box[c]:
                            col = sum(map(abs, e[r * n + c :: stride]), zero)
                            total += (_upper(col) if balls else Fraction(int(cast(Any, col)))) * box[c]
                    row_h.append(total / scale)
                else:
                    assert verts is not None
                    acc = Fraction(0)
                    for i in range(M):
                        blk = [int(x) for x in e[(i * p + r) * n : (i * p + r + 1) * n]]
                        if any(blk):
                            acc += max(sum((b * v for b, v in zip(blk, vert, strict=True)), Fraction(0)) for vert in verts)
                    row_h.append(acc / scale)
        out.append(row_h)
        if progress:
            progress(step + 1, steps)
        scale *= st.D
    return out


def state_increments(s: Scenario, K: Matrix, steps: int, *, floats: bool = False) -> list[list[Fraction]]:
    """h[s][k] = h_W((((e_i − e_j)ᵀ⊗H_r)Φ^s)ᵀ) for s = 0..steps−1 and every stacked relative
    state row k = (i, j, r) (:func:`certify.trusted.tube.states.state_rows` order).

    Row (i, j, r) of (E⊗H)Φ^s is row (i, r) minus row (j, r) of (I⊗H)Φ^s, so the column
    blocks V_k of (I⊗H)Φ^s (one Mp × n matrix per agent k, propagated like the input rows)
    give every pair's support: Σ_k h_{W_1}(V_k[(i, r), :] − V_k[(j, r), :]).  The work per
    step is one small product per agent plus (pairs · p · M · n) for the differences, against
    (pairs · p) · (Mn)² for the dense rows.  Exact, or with ``floats`` (box W, unweighted
    graph) rigorous upper bounds from :mod:`certify.trusted.tube.tightening_float`."""
    assert s.relative is not None
    box, verts, symmetric = _w_shape(s)
    uniq, which = _unique_rows(s.relative.H, symmetric)
    pairs = list(s.state_pairs)
    p = len(uniq)
    if floats:
        if box is None or not symmetric:
            raise ValueError("the rigorous float tightening needs a box disturbance set")
        st_f = _Steps(s, K, False)
        h = float_pair_increments(s, uniq, st_f.BK, box, steps, pairs)
    else:
        h = _propagate_pairs(s, K, uniq, box, verts, steps, pairs)
    return [[step[q * p + which[r]] for q in range(len(pairs)) for r in range(len(s.relative.H))] for step in h]


def _propagate_pairs(
    s: Scenario,
    K: Matrix,
    H: list[list[Fraction]],
    box: list[Fraction] | None,
    verts: list[Any] | None,
    steps: int,
    pairs: list[tuple[int, int]],
) -> list[list[Fraction]]:
    st = _Steps(s, K, False)
    M, n, p = st.g.agents, s.n, len(H)
    den0 = _lcm_den([v for row in H for v in row])
    V: list[Any] = []
    for k in range(M):  # V_k at s = 0: row (k, r) = H_r, every other row 0 (times den0)
        mat = flint.fmpz_mat(M * p, n)
        for r in range(p):
            for c in range(n):
                mat[k * p + r, c] = int(H[r][c] * den0)
        V.append(mat)
    out: list[list[Fraction]] = []
    scale = Fraction(den0)
    rows = len(pairs) * p
    for Vs in st.run(V, steps):
        cols = [[0] * rows for _ in range(n)]  # box: Σ_k |difference| per column, integers
        tot = [Fraction(0)] * rows  # polytope W: Σ_k of the largest value over its vertices
        for k in range(M):
            e = [int(x) for x in Vs[k].entries()]
            if not any(e):
                continue
            for q, (i, j) in enumerate(pairs):
                for r in range(p):
                    a, b = (i * p + r) * n, (j * p + r) * n
                    if box is not None:
                        for c in range(n):
                            cols[c][q * p + r] += abs(e[a + c] - e[b + c])
                        continue
                    diff = [e[a + c] - e[b + c] for c in range(n)]
                    if any(diff):
                        assert verts is not None
                        best = max(sum((d * v for d, v in zip(diff, vt, strict=True)), Fraction(0)) for vt in verts)
                        tot[q * p + r] += best
        if box is not None:
            tot = [sum((box[c] * cols[c][x] for c in range(n) if box[c]), Fraction(0)) for x in range(rows)]
        out.append([v / scale for v in tot])
        scale *= st.D
    return out


def tightening_sums(s: Scenario, K: Matrix, t_max: int, *, floats: bool = False) -> list[list[Fraction]]:
    """σ_t for t = 0..t_max: σ_0 = 0 and σ_{t+1} = σ_t + h[t], per stacked input row
    (exact, or with ``floats`` rigorous upper bounds: see :func:`support_increments`)."""
    h = support_increments(s, K, t_max, floats=floats) if t_max > 0 else []
    rows = s.agents * len(s.u_H)
    out = [[Fraction(0)] * rows]
    for inc in h:
        out.append([a + b for a, b in zip(out[-1], inc, strict=True)])
    return out
