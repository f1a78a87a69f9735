"""Exact model of the corrected distributed scheme (docs/theory.md §6.5).

Every agent tracks its own piece of one reference trajectory, the linear protocol run
from a start point inside Ω:

    r(0) = 1⊗x̄ + θ·(x(0) − 1⊗x̄),   r(t+1) = (I⊗A + L⊗BK)·r(t),
    ν_i(t) = K·Σ_{j∈N_i}(r_i(t) − r_j(t))            (the reference input of agent i),

and its local problem asks for inputs u_i(t) ∈ U, t = 0..N−1, that bring its state to
r_i(k+N) exactly.  The functions here compute r and ν exactly (integers over one common
denominator per time step, so the cost is O(N·M·n·(n + degree)) integer operations) and
decide a plan or a Farkas refutation of one agent's initial problem exactly.  They serve
``certify run`` and, again, ``certify check``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from math import lcm
from typing import Any

import flint

from certify.trusted.core.exact import Matrix, Vector, matmul, matvec, solve, transpose
from certify.trusted.core.limits import MAX_REFERENCE_DIGITS
from certify.trusted.core.rules import Context, require
from certify.trusted.core.scenario import Scenario, disagreement_value

__all__ = [
    "cached_reference",
    "verified_j_max",
    "Reference",
    "reference",
    "reference_digits",
    "plan_states",
    "plan_check",
    "farkas_gap",
    "plan_check_rational",
    "corrected_check",
    "box_bounds",
    "reachability_matrix",
    "correction_map",
    "corrected_plan",
]


class Series:
    """Vectors v[t][i] = num[t][i] / den[t] (integers over one denominator per time):
    ``series[t][i]`` gives the exact vector as Fractions; :meth:`column` and
    :meth:`floats` give one agent's stretch as a FLINT column or as floats."""

    __slots__ = ("num", "den")

    def __init__(self, num: list[list[tuple[int, ...]]], den: list[int]) -> None:
        self.num, self.den = num, den

    def __len__(self) -> int:
        return len(self.den)

    def __getitem__(self, t: int) -> list[Vector]:
        d = self.den[t]
        return [tuple(Fraction(v, d) for v in row) for row in self.num[t]]

    def column(self, i: int, t0: int, t1: int) -> Any:
        """[v(t0)_i; …; v(t1 − 1)_i] as an exact FLINT column."""
        vals = [flint.fmpq(v, self.den[t]) for t in range(t0, t1) for v in self.num[t][i]]
        return flint.fmpq_mat(len(vals), 1, vals)

    def floats(self, i: int, t0: int, t1: int) -> list[list[float]]:
        """v(t)_i for t0 ≤ t < t1, correctly rounded to floats."""
        return [[v / self.den[t] for v in self.num[t][i]] for t in range(t0, t1)]


@dataclass(frozen=True, slots=True)
class Reference:
    """The exact reference: ``r[t][i]`` for t = 0..N and ``nu[t][i]`` for t = 0..N−1
    (agent i, time t), and V(r(0)) = θ²·V(x(0))."""

    r: Series
    nu: Series
    V0: Fraction


def _den_lcm(rows: Sequence[Sequence[Fraction]]) -> int:
    out = 1
    for row in rows:
        for v in row:
            out = lcm(out, v.denominator)
    return out


def reference_digits(s: Scenario, steps: int | None = None) -> int:
    """An estimate of the decimal digits the exact reference holds (M·(N+1)·n integers whose
    size grows by the digits of one common denominator per step), computed before any of
    it is built."""
    assert s.K is not None and s.theta is not None
    T = s.horizon if steps is None else steps
    q = lcm(_den_lcm(s.A), _den_lcm(matmul(s.B, s.K)))
    d0 = lcm(_den_lcm(s.x0), s.theta.denominator) * s.agents
    per = len(str(d0)) + len(str(max(abs(v) for row in s.x0 for v in row).numerator)) + T * len(str(q)) + 8
    return s.agents * (T + 1) * s.n * per


def reference(s: Scenario, steps: int | None = None) -> Reference:
    """The reference trajectory over t = 0..steps (default the horizon N), exactly.

    Raises
    ------
    ValueError
        When :func:`reference_digits` exceeds MAX_REFERENCE_DIGITS (it would not fit in
        memory, or not finish).
    """
    assert s.K is not None and s.S2 is not None and s.theta is not None
    if reference_digits(s, steps) > MAX_REFERENCE_DIGITS:
        raise ValueError(
            f"the exact reference would hold about {reference_digits(s, steps):.3g} digits, beyond the limit of "
            f"{MAX_REFERENCE_DIGITS:.3g}"
        )
    T = s.horizon if steps is None else steps
    M, n = s.agents, s.n
    if s.reference_start == "local":  # every agent alone: r_i(0) = θ·x_i(0)
        r0 = [[s.theta * x[a] for a in range(n)] for x in s.x0]
    else:  # the network-wide mean x̄ is needed: r_i(0) = x̄ + θ·(x_i(0) − x̄)
        xbar = [sum((x[a] for x in s.x0), Fraction(0)) / M for a in range(n)]
        r0 = [[xbar[a] + s.theta * (x[a] - xbar[a]) for a in range(n)] for x in s.x0]
    BK = matmul(s.B, s.K)
    q = lcm(_den_lcm(s.A), _den_lcm(BK))
    qk = _den_lcm(s.K)
    Aq = [[int(v * q) for v in row] for row in s.A]
    BKq = [[int(v * q) for v in row] for row in BK]
    Kq = [[int(v * qk) for v in row] for row in s.K]
    D = _den_lcm(r0)
    X = [[int(v * D) for v in row] for row in r0]  # integer numerators over the common D
    nbrs = [s.graph.neighbours(i) for i in range(M)]
    rn: list[list[tuple[int, ...]]] = []
    rd: list[int] = []
    nun: list[list[tuple[int, ...]]] = []
    nud: list[int] = []
    for t in range(T + 1):
        rn.append([tuple(row) for row in X])
        rd.append(D)
        if t == T:
            break
        Y = [[len(nbrs[i]) * X[i][a] - sum(X[j][a] for j in nbrs[i]) for a in range(n)] for i in range(M)]  # (XL)_i
        nun.append([tuple(sum(k * y for k, y in zip(krow, Y[i], strict=True)) for krow in Kq) for i in range(M)])
        nud.append(D * qk)
        X = [[sum(Aq[a][b] * X[i][b] + BKq[a][b] * Y[i][b] for b in range(n)) for a in range(n)] for i in range(M)]
        D *= q
    r = Series(rn, rd)
    return Reference(r, Series(nun, nud), disagreement_value(s.graph, s.S2, r[0]))


def _q(v: Fraction) -> Any:
    return flint.fmpq(v.numerator, v.denominator)


def _col(values: Sequence[Fraction]) -> Any:
    return flint.fmpq_mat(len(values), 1, [_q(v) for v in values])


def _fr(v: Any) -> Fraction:
    return Fraction(int(v.p), int(v.q))


_PREDICTORS: dict[int, tuple[Scenario, Any, Any, Any, int]] = {}


def _predictor(s: Scenario) -> tuple[Any, Any]:
    """P (n(N+1) × (n + N·m)) with [x(0); …; x(N)] = P·[x(0); vec u], and G_N = I_N ⊗ G,
    as exact FLINT matrices (built once per scenario object)."""
    hit = _PREDICTORS.get(id(s))
    if hit is not None and hit[0] is s:
        return hit[1], hit[2]
    N, n, m = s.horizon, s.n, s.m
    powers = [tuple(tuple(Fraction(int(a == b)) for b in range(n)) for a in range(n))]
    for _ in range(N):
        powers.append(matmul(s.A, powers[-1]))
    apb = [matmul(p, s.B) for p in powers]  # A^p B
    P = flint.fmpq_mat(n * (N + 1), n + N * m)
    for t in range(N + 1):
        for a in range(n):
            row = t * n + a
            for b in range(n):
                P[row, b] = _q(powers[t][a][b])
            for tau in range(t):  # x(t) gets A^(t−1−τ) B u(τ)
                blk = apb[t - 1 - tau]
                for c in range(m):
                    P[row, n + tau * m + c] = _q(blk[a][c])
    p_rows = len(s.u_H)
    GN = flint.fmpq_mat(N * p_rows, N * m)
    for t in range(N):
        for r in range(p_rows):
            for c in range(m):
                GN[t * p_rows + r, t * m + c] = _q(s.u_H[r][c])
    den = lcm(*(int(v.q) for v in P.entries()))
    Pz = flint.fmpz_mat(P.nrows(), P.ncols(), [int(v.p) * (den // int(v.q)) for v in P.entries()])
    _PREDICTORS.clear()  # one scenario at a time
    _PREDICTORS[id(s)] = (s, P, GN, Pz, den)
    return P, GN


def _predict(s: Scenario, x0: Sequence[Fraction], u: Sequence[Vector]) -> Any:
    """[x(0); …; x(N)] = P·[x(0); vec u] as an exact FLINT column, by one integer product
    over the common denominators (P is the :func:`_predictor`)."""
    _predictor(s)
    _s, _P, _G, Pz, den = _PREDICTORS[id(s)]
    vals = [*x0, *(v for ut in u for v in ut)]
    dv = lcm(*(v.denominator for v in vals))
    col = flint.fmpz_mat(len(vals), 1, [v.numerator * (dv // v.denominator) for v in vals])
    q = den * dv
    out = [flint.fmpq(v, q) for v in (Pz * col).entries()]
    return flint.fmpq_mat(len(out), 1, out)


def plan_states(s: Scenario, x0: Vector, u: Sequence[Vector]) -> list[Vector]:
    """x(t), t = 0..N, of one agent under the inputs u(0..N−1): x⁺ = Ax + Bu."""
    X = [_fr(v) for v in _predict(s, x0, u).entries()]
    n = s.n
    return [tuple(X[t * n : (t + 1) * n]) for t in range(s.horizon + 1)]


def plan_check(
    s: Scenario, ref: Reference, i: int, u: Sequence[Vector], *, start: int = 0, x0: Vector | None = None
) -> tuple[list[str], Fraction, Fraction]:
    """Decide agent i's local problem at time ``start`` (from state ``x0``, by default
    x_i(0)) for the inputs ``u`` exactly; ``ref`` must reach time start + N.

    Returns the broken constraints (empty: feasible), the smallest relative input slack
    min (g_r − G_r u)/g_r, and the cost J = Σ_t ‖x(t) − r_i(t)‖² + ‖u(t) − ν_i(t)‖².

    Computed in integers over one denominator per quantity (the predicted states over the
    predictor's and the inputs' common denominator, the reference over its last time's,
    which every earlier one divides): no rational is normalised until the cost, one per
    input row for the slack, and every comparison cross-multiplied.  The rational form of
    the same decisions is :func:`plan_check_rational` (the two agree exactly; tested).
    """
    if any(v == 0 for v in s.u_h):
        return plan_check_rational(s, ref, i, u, start=start, x0=x0)
    first = tuple(s.x0[i]) if x0 is None else tuple(x0)
    uflat = [Fraction(v) for ut in u for v in ut]
    du = lcm(*(v.denominator for v in uflat)) if uflat else 1
    return _check_integers(s, ref, i, first, [v.numerator * (du // v.denominator) for v in uflat], du, start)


def corrected_check(
    s: Scenario, ref: Reference, i: int, u: Sequence[Vector], W: Any, x0: Vector | None = None
) -> tuple[list[str], Fraction, Fraction]:
    """:func:`plan_check` of :func:`corrected_plan`'s plan at time 0, without writing the
    corrected plan as rationals: u + δ = (u·D/d_u + δ·D/(wL))/D over one denominator."""
    if any(v == 0 for v in s.u_h):
        return plan_check_rational(s, ref, i, corrected_plan(s, ref, i, u, W, x0), x0=x0)
    first = tuple(s.x0[i]) if x0 is None else tuple(x0)
    uflat = [Fraction(v) for ut in u for v in ut]
    dn, den_d = _correction(s, ref, i, first, uflat, W)
    du0 = lcm(*(v.denominator for v in uflat)) if uflat else 1
    D = lcm(du0, den_d)
    un = [v.numerator * (D // v.denominator) + d * (D // den_d) for v, d in zip(uflat, dn, strict=True)]
    return _check_integers(s, ref, i, first, un, D, 0)


def _check_integers(
    s: Scenario, ref: Reference, i: int, first: tuple[Fraction, ...], un: list[int], du: int, start: int
) -> tuple[list[str], Fraction, Fraction]:
    """The decisions of :func:`plan_check` for the plan vec u = un/du (du > 0)."""
    g = s.u_h
    N, n, m, p = s.horizon, s.n, s.m, len(s.u_H)
    _predictor(s)
    _s, _P, _G, Pz, den = _PREDICTORS[id(s)]
    dv = lcm(du, *(v.denominator for v in first))
    col = flint.fmpz_mat(
        n + N * m, 1, [*(v.numerator * (dv // v.denominator) for v in first), *(v * (dv // du) for v in un)]
    )
    Xn = [int(v) for v in (Pz * col).entries()]  # x = Xn / q
    q = den * dv
    # the reference over the denominator of its last time (D_t divides D_{t+1})
    top = ref.r.den[start + N]
    L = lcm(q, top)
    fx, fr = L // q, L // top
    dxn = []
    for t in range(N + 1):
        scale = top // ref.r.den[start + t]
        row = ref.r.num[start + t][i]
        dxn += [Xn[t * n + a] * fx - row[a] * scale * fr for a in range(n)]
    cost_x = sum(v * v for v in dxn[: N * n])
    # inputs against ν over the denominator of ν's last time
    nutop = ref.nu.den[start + N - 1]
    Lu = lcm(du, nutop)
    fu, fn = Lu // du, Lu // nutop
    cost_u = 0
    for t in range(N):
        scale = nutop // ref.nu.den[start + t]
        row = ref.nu.num[start + t][i]
        for a in range(m):
            d = un[t * m + a] * fu - row[a] * scale * fn
            cost_u += d * d
    cost = Fraction(cost_x, L * L) + Fraction(cost_u, Lu * Lu)
    # input rows: v_{t,r} = G_r u(t) = S_{t,r} / (gden·du); rel = (g_r − v)/g_r
    gden = lcm(*(v.denominator for row in s.u_H for v in row))
    Gi = [[int(v * gden) for v in row] for row in s.u_H]
    Dv = gden * du
    worst: list[int | None] = [None] * p  # the S giving each row's smallest relative slack
    bad: list[str] = []
    for t in range(N):
        ut = un[t * m : (t + 1) * m]
        for r in range(p):
            S = sum(c * x for c, x in zip(Gi[r], ut, strict=True))
            gn, gd = g[r].numerator, g[r].denominator
            if (S * gd > gn * Dv) if gn > 0 else (S * gd < gn * Dv):
                bad.append(f"input row {r + 1} at t = {t}")
            w = worst[r]
            if w is None or (w < S if gn > 0 else w > S):
                worst[r] = S
    rels = [1 - Fraction(w, Dv) / g[r] for r, w in enumerate(worst) if w is not None]
    slack = min([*rels, Fraction(1)])
    Xt = Xn[N * n :]
    if any(Xt[a] * top != ref.r.num[start + N][i][a] * q for a in range(n)):
        bad.append("terminal equality x(N) = r_i(N)")
    if s.rho is not None:  # the local tube |x(t) − r_i(t)| ≤ ρ for t = 0..N (docs/theory.md §6.6)
        rho = s.rho
        out = [k for k, v in enumerate(dxn) if abs(v) * rho[k % n].denominator > rho[k % n].numerator * L]
        if out:
            bad.append(f"the local tube at t = {out[0] // n}, state {out[0] % n + 1}")
    return bad, slack, cost


def plan_check_rational(
    s: Scenario, ref: Reference, i: int, u: Sequence[Vector], *, start: int = 0, x0: Vector | None = None
) -> tuple[list[str], Fraction, Fraction]:
    """:func:`plan_check` in FLINT rationals throughout (the reference form, and the one used
    when an input bound g_r is 0): the same decisions, slack and cost.

    Returns the broken constraints (empty: feasible), the smallest relative input slack
    min (g_r − G_r u)/g_r, and the cost J = Σ_t ‖x(t) − r_i(t)‖² + ‖u(t) − ν_i(t)‖².
    """
    N, n = s.horizon, s.n
    _P, GN = _predictor(s)
    X = _predict(s, tuple(s.x0[i]) if x0 is None else x0, u)
    ucol = _col([v for ut in u for v in ut])
    Gu = (GN * ucol).entries()
    bad: list[str] = []
    p = len(s.u_H)
    g = [_q(v) for v in s.u_h]
    rel = [(g[k % p] - val) / g[k % p] for k, val in enumerate(Gu)]  # relative slack of each row
    bad = [f"input row {k % p + 1} at t = {k // p}" for k, v in enumerate(rel) if v < 0]
    slack = min([_fr(min(rel)), Fraction(1)]) if rel else Fraction(1)
    dx = flint.fmpq_mat(N * n, 1, X.entries()[: N * n]) - ref.r.column(i, start, start + N)
    du = ucol - ref.nu.column(i, start, start + N)
    cost = _fr((dx.transpose() * dx)[0, 0] + (du.transpose() * du)[0, 0])
    if flint.fmpq_mat(n, 1, X.entries()[N * n :]) != ref.r.column(i, start + N, start + N + 1):
        bad.append("terminal equality x(N) = r_i(N)")
    if s.rho is not None:  # the local tube |x(t) − r_i(t)| ≤ ρ for t = 0..N (docs/theory.md §6.6)
        rho = [_q(v) for v in s.rho]
        diff = (X - ref.r.column(i, start, start + N + 1)).entries()
        out = [k for k, v in enumerate(diff) if abs(v) > rho[k % n]]
        if out:
            bad.append(f"the local tube at t = {out[0] // n}, state {out[0] % n + 1}")
    return bad, slack, cost


def box_bounds(s: Scenario) -> tuple[list[Fraction], list[Fraction]] | None:
    """(lower, upper) with U = {lower ≤ u ≤ upper} when U was given as a box, else None."""
    if not s.u_is_box:
        return None
    m = s.m
    return [-v for v in s.u_h[m:]], list(s.u_h[:m])


def farkas_gap(s: Scenario, ref: Reference, i: int, y: Vector) -> Fraction | None:
    """yᵀ(r_i(N) − A^N x_i0) − Σ_t h_U(Bᵀ(Aᵀ)^{N−1−t} y) for a box U (None otherwise).

    Every reachable x(N) = A^N x_i0 + Σ_t A^{N−1−t} B u(t) with u(t) ∈ U has
    yᵀ(x(N) − A^N x_i0) ≤ Σ_t h_U(...), so a positive gap proves that r_i(N) is not
    reachable: agent i's initial problem is infeasible.
    """
    box = box_bounds(s)
    if box is None:
        return None
    lo, hi = box
    N = s.horizon
    At, Bt = transpose(s.A), transpose(s.B)
    free = tuple(s.x0[i])
    for _ in range(N):
        free = matvec(s.A, free)
    gap = sum((a * (b - c) for a, b, c in zip(y, ref.r[N][i], free, strict=True)), Fraction(0))
    z = tuple(y)  # (Aᵀ)^p y for p = 0..N−1
    for _ in range(N):
        v = matvec(Bt, z)
        gap -= sum((vl * (hi[l] if vl > 0 else lo[l]) for l, vl in enumerate(v)), Fraction(0))
        z = matvec(At, z)
    return gap


def reachability_matrix(s: Scenario) -> Matrix:
    """C = [A^{N−1}B, …, AB, B] (n × N·m): x(N) = A^N x(0) + C·vec(u)."""
    blocks = [s.B]
    for _ in range(s.horizon - 1):
        blocks.append(matmul(s.A, blocks[-1]))
    blocks.reverse()
    return tuple(tuple(v for blk in blocks for v in blk[a]) for a in range(s.n))


def correction_map(s: Scenario) -> Any:
    """W = Cᵀ(CCᵀ)⁻¹ (N·m × n, an exact FLINT matrix), or None when C = [A^{N−1}B … B]
    lacks full row rank."""
    C = reachability_matrix(s)
    G = matmul(C, transpose(C))
    eye = tuple(tuple(Fraction(int(a == b)) for b in range(s.n)) for a in range(s.n))
    try:
        Ginv = solve(G, eye)
    except ValueError:
        return None
    W = matmul(transpose(C), Ginv)
    return flint.fmpq_mat([[_q(v) for v in row] for row in W])


_CORRECTIONS: dict[int, tuple[Any, list[list[int]], int]] = {}


def _integer_map(W: Any) -> tuple[list[list[int]], int]:
    """W as integers over one denominator: (rows of W·w, w), kept for the last W seen."""
    hit = _CORRECTIONS.get(id(W))
    if hit is not None and hit[0] is W:
        return hit[1], hit[2]
    rows, cols = W.nrows(), W.ncols()
    flat = W.entries()
    w = lcm(*(int(v.q) for v in flat)) if flat else 1
    Wz = [[int(flat[r * cols + c].p) * (w // int(flat[r * cols + c].q)) for c in range(cols)] for r in range(rows)]
    _CORRECTIONS.clear()
    _CORRECTIONS[id(W)] = (W, Wz, w)
    return Wz, w


def corrected_plan(
    s: Scenario, ref: Reference, i: int, u: Sequence[Vector], W: Any, x0: Vector | None = None
) -> list[Vector]:
    """The plan u + δ with δ = W·(r_i(N) − x(N)): the least-norm change that makes the
    terminal equality hold exactly (x(N) is affine in vec(u), and C·W = I), from ``x0``
    (by default x_i(0)).  In integers: x(N) over the predictor's and the plan's common
    denominator, r_i(N) over its own, W over one; one rational per entry of the result."""
    N, m = s.horizon, s.m
    first = tuple(s.x0[i]) if x0 is None else tuple(x0)
    dn, dd = _correction(s, ref, i, first, [Fraction(v) for ut in u for v in ut], W)
    return [tuple(u[t][a] + Fraction(dn[t * m + a], dd) for a in range(m)) for t in range(N)]


def _correction(
    s: Scenario, ref: Reference, i: int, first: tuple[Fraction, ...], uflat: list[Fraction], W: Any
) -> tuple[list[int], int]:
    """δ = W·(r_i(N) − x(N)) as integers over one positive denominator."""
    N, n = s.horizon, s.n
    _predictor(s)
    _s, _P, _G, Pz, den = _PREDICTORS[id(s)]
    vals = [*first, *uflat]
    dv = lcm(*(v.denominator for v in vals))
    col = flint.fmpz_mat(len(vals), 1, [v.numerator * (dv // v.denominator) for v in vals])
    XN = [int(v) for v in (Pz * col).entries()[N * n :]]  # x(N) = XN / q
    q = den * dv
    top = ref.r.den[N]
    L = lcm(q, top)
    e = [ref.r.num[N][i][a] * (L // top) - XN[a] * (L // q) for a in range(n)]  # r_i(N) − x(N) = e / L
    Wz, w = _integer_map(W)
    return [sum(c * x for c, x in zip(row, e, strict=True)) for row in Wz], w * L


# ---------------------------------------------------------------- shared by the checker's rules


def cached_reference(s: Scenario, ctx: Context) -> Reference:
    """The exact reference of the scenario, computed once per check."""
    if "reference" not in ctx.cache:
        ctx.cache["reference"] = reference(s)
    ref: Reference = ctx.cache["reference"]
    return ref


def verified_j_max(ctx: Context) -> Fraction:
    """J̄ = max_i J_i, the exact costs of the initial plans verified by dmpc.initial_feasibility."""
    J = ctx.cache.get("J")
    require(J is not None, "the initial plans' costs J_i were not verified")
    assert J is not None
    return max(J)
