"""Exact model of the distributed scheme (thesis Chapter 3; docs/theory.md §6).

Everything here is exact rational arithmetic; ``certify run`` uses it to decide the
dmpc.* certificates and ``certify check`` uses it again to re-verify their witnesses.
Agents are identical, so every local check depends on an agent only through its degree
d_i and the sum Ω_i = Σ_{j∈N_i} Δ_j of its neighbours' deviation bounds; the functions
take those numbers, and callers compute each distinct case once.

Norms: the deviation bound (3.10f) uses the Euclidean norm (the thesis' ‖·‖); square
roots are never taken exactly, only bounded above by :func:`certify.trusted.core.exact.sqrt_upper`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from math import lcm
from typing import Any

import flint

from certify.trusted.core.exact import (
    Matrix,
    Vector,
    add,
    identity,
    inertia,
    kron,
    matmul,
    matvec,
    scale,
    sqrt_lower,
    sqrt_upper,
    sub,
    transpose,
)
from certify.trusted.core.network import input_quadratics
from certify.trusted.core.proofs import is_negative_definite, is_positive_definite
from certify.trusted.core.scenario import Scenario

__all__ = [
    "DmpcCase",
    "cases",
    "lyapunov_defect",
    "mode_matrix",
    "mode_slack_holds",
    "decrease_matrix_on_d",
    "admissibility_quantities",
    "beta_max_sq",
    "admissibility_margin",
    "tightening_margins",
    "LocalData",
    "plan",
    "local_violations",
    "k0_data",
    "k0_local",
    "k1_local",
    "k1_data",
]


@dataclass(frozen=True, slots=True)
class DmpcCase:
    """A distinct local case: degree d and neighbour deviation sum Ω; ``agents`` lists
    the (0-based) agents it covers."""

    degree: int
    omega: Fraction
    agents: tuple[int, ...]


def cases(s: Scenario) -> list[DmpcCase]:
    """The distinct (d_i, Ω_i) of a scenario, each once."""
    assert s.delta is not None
    groups: dict[tuple[int, Fraction], list[int]] = {}
    for i in range(s.agents):
        nb = s.graph.neighbours(i)
        key = (len(nb), sum((s.delta[j] for j in nb), Fraction(0)))
        groups.setdefault(key, []).append(i)
    return [DmpcCase(d, om, tuple(ag)) for (d, om), ag in sorted(groups.items())]


# ----------------------------------------------------------------- S2 and the modes


def lyapunov_defect(A: Matrix, S2: Matrix) -> Matrix:
    """S2 − AᵀS2A."""
    return sub(S2, matmul(matmul(transpose(A), S2), A))


def mode_matrix(A: Matrix, B: Matrix, K: Matrix, S2: Matrix, lam: Fraction) -> Matrix:
    """F(λ) = (A + λBK)ᵀS2(A + λBK) − S2, matrix-convex in λ when S2 ⪰ 0."""
    F = add(A, scale(lam, matmul(B, K)))
    return sub(matmul(matmul(transpose(F), S2), F), S2)


def decrease_matrix_on_d(A: Matrix, B: Matrix, K: Matrix, S2: Matrix, L: Matrix) -> Matrix:
    """(V⊗I)ᵀ(Φᵀ(L⊗S2)Φ − L⊗S2)(V⊗I) with V = [I_{M−1}; −1ᵀ]: the change of
    V(x) = xᵀ(L⊗S2)x along the linear protocol, on the disagreement subspace D."""
    m, n = len(L), len(A)
    Vb = tuple(tuple(Fraction(1 if i == j else 0) for j in range(m - 1)) for i in range(m - 1)) + (
        tuple(Fraction(-1) for _ in range(m - 1)),
    )
    T = kron(Vb, identity(n))
    phi = add(kron(identity(m), A), kron(L, matmul(B, K)))
    LS = kron(L, S2)
    PT = matmul(phi, T)
    return sub(matmul(matmul(transpose(PT), LS), PT), matmul(matmul(transpose(T), LS), T))


def mode_slack_holds(A: Matrix, B: Matrix, K: Matrix, S2: Matrix, lo: Fraction, hi: Fraction, m: Fraction) -> bool:
    """dmpc.mode_decrease with slack m: S2 − mI ≻ 0, F(λ_lo) + mI ≺ 0 and F(λ_hi) + mI ≺ 0."""
    mI = scale(m, identity(len(A)))
    return (
        is_positive_definite(sub(S2, mI))
        and is_negative_definite(add(mode_matrix(A, B, K, S2, lo), mI))
        and is_negative_definite(add(mode_matrix(A, B, K, S2, hi), mI))
    )


# ----------------------------------------------------------------- admissibility


def admissibility_quantities(K: Matrix, S2: Matrix, G: Matrix) -> list[Fraction]:
    """q_r = (G_rK) S2⁻¹ (G_rK)ᵀ per input row r: the linear input row r of agent i over
    Ω = {x : xᵀ(L⊗S2)x ≤ β²} has maximum β·√(L_ii·q_r)."""

    return input_quadratics(K, S2, G)


def beta_max_sq(s: Scenario) -> tuple[list[Fraction], int, Fraction | None]:
    """(q_r per input row, the largest degree d, β_max²): β_s is admissible iff
    β_s² ≤ β_max² = min over rows with q_r > 0 of g_r²/(d·q_r) (None when every q_r = 0,
    i.e. K = 0 on the rows: any β_s).  S2 must be positive definite."""
    assert s.S2 is not None and s.K is not None
    q = admissibility_quantities(s.K, s.S2, s.u_H)
    dmax = int(max(s.graph.degrees))
    ratios = [s.u_h[r] ** 2 / (dmax * qr) for r, qr in enumerate(q) if qr > 0]
    return q, dmax, min(ratios) if ratios else None


def admissibility_margin(bmax2: Fraction | None, beta: Fraction) -> float | None:
    """The margin of dmpc.terminal_admissible: β_max − β_s, with β_max rounded down to
    a rational (2⁻⁶⁴) before it is converted."""
    return None if bmax2 is None else float(sqrt_lower(bmax2)) - float(beta)


# ----------------------------------------------------------------- tightening


def tightening_margins(
    A: Matrix,
    B: Matrix,
    K: Matrix,
    G: Matrix,
    g: Sequence[Fraction],
    degree: int,
    omega: Fraction,
    N: int,
    *,
    upper: bool = False,
) -> list[list[Fraction]]:
    """Exact lower bounds of the tightened input bounds, per t = 0..N−2 and row r.

    The candidate of the recursive-feasibility argument at k+1 (tail of the plan, a zero
    appended) differs from the plan of k by e_{t+1} = (A + dBK)e_t − BKω_t, e_0 = 0, and
    its input by d·K e_t − K ω_t, where ω_t = Σ_{j∈N_i}(x_j*(k+1+t|k) − x̂_j(k+1+t|k))
    has ‖ω_t‖₂ ≤ Ω (by (3.10f) of the neighbours, t = 0..N−2).  Row r of the input moves
    by at most σ_{t,r} = Ω(‖G_rK‖₂ + d·Σ_{s<t}‖G_rK(A + dBK)^{t−1−s}BK‖₂); the returned
    value g_r − σ̄_{t,r} uses rational upper bounds σ̄ ≥ σ, so it is a lower bound
    (``upper=True``: lower bounds of the norms, so an upper bound of the margin).
    """
    root = sqrt_lower if upper else sqrt_upper
    m = len(K)
    BK = matmul(B, K)
    Acl = add(A, scale(Fraction(degree), BK))
    rows_k = [tuple(sum((row[a] * K[a][b] for a in range(m)), Fraction(0)) for b in range(len(A))) for row in G]

    def norm_up(v: Sequence[Fraction]) -> Fraction:
        return root(sum((x * x for x in v), Fraction(0)))

    base = [norm_up(rk) for rk in rows_k]
    # powers: P_s = (A + dBK)^s BK; term_{r,s} = ‖G_rK P_s‖₂
    terms: list[list[Fraction]] = [[] for _ in G]
    P = BK
    for _s in range(max(N - 2, 0)):
        for r, rk in enumerate(rows_k):
            terms[r].append(norm_up(matvec(transpose(P), rk)))
        P = matmul(Acl, P)
    out = []
    for t in range(max(N - 1, 1)):
        out.append([g[r] - omega * (base[r] + degree * sum(terms[r][:t], Fraction(0))) for r in range(len(G))])
    return out


# ----------------------------------------------------------------- local problems


@dataclass(frozen=True, slots=True)
class LocalData:
    """Exact data of one local problem P_i at one time (3.10).

    ``s_hat[t]`` = Σ_{j∈N_i} x̂_j(k+t|k), t = 0..N; ``x_hat[t]`` = x̂_i(k+t|k), t = 0..N−1
    (unused when ``full`` is False: the initialisation drops (3.10f)–(3.10g)).
    """

    x0: Vector
    s_hat: tuple[Vector, ...]
    x_hat: tuple[Vector, ...] | None
    degree: int
    delta: Fraction
    full: bool


_PLAN_MAPS: dict[tuple[int, int], tuple[Scenario, Any]] = {}


def _plan_map(s: Scenario, degree: int) -> Any:
    """P_d with [x(0); …; x(N); u(0); …; u(N−1)] = P_d·[x(0); ŝ(0..N−1); c(0..N−1)], exact
    (FLINT): x⁺ = (A + dBK)x − BKŝ + Bc and u = dKx − Kŝ + c are affine (3.10b–e).  Built
    once per degree class while the scenario object lives."""
    hit = _PLAN_MAPS.get((id(s), degree))
    if hit is not None and hit[0] is s:
        return hit[1]
    assert s.K is not None
    N, n, m = s.horizon, s.n, s.m
    d = Fraction(degree)
    BK = matmul(s.B, s.K)
    Phi = add(s.A, scale(d, BK))
    cols = n + N * n + N * m
    # rows of x(t) as coefficient matrices on the three blocks, advanced one step at a time
    X = [[[Fraction(int(a == b)) for b in range(n)] + [Fraction(0)] * (cols - n) for a in range(n)]]
    U = []
    for t in range(N):
        cur = X[-1]
        u_rows = [[d * sum((s.K[r][a] * cur[a][j] for a in range(n)), Fraction(0)) for j in range(cols)] for r in range(m)]
        for r in range(m):
            for a in range(n):
                u_rows[r][n + t * n + a] -= s.K[r][a]
            u_rows[r][n + N * n + t * m + r] += 1
        U.append(u_rows)
        nxt = [[sum((Phi[a][b] * cur[b][j] for b in range(n)), Fraction(0)) for j in range(cols)] for a in range(n)]
        for a in range(n):
            for b in range(n):
                nxt[a][n + t * n + b] -= BK[a][b]
            for r in range(m):
                nxt[a][n + N * n + t * m + r] += s.B[a][r]
        X.append(nxt)
    rows = [row for blk in X for row in blk] + [row for blk in U for row in blk]
    P = flint.fmpq_mat([[_fq(v) for v in row] for row in rows])
    if len(_PLAN_MAPS) > 64:
        _PLAN_MAPS.clear()
    _PLAN_MAPS[(id(s), degree)] = (s, P)
    return P


def _plan_entries(s: Scenario, data: LocalData, c: Sequence[Sequence[Fraction]]) -> list[Any]:
    """[x(0); …; x(N); u(0); …; u(N−1)] exactly, as FLINT rationals: P_d times the data
    column, computed as one integer product over the common denominators."""
    N = s.horizon
    vals = [*data.x0, *(v for t in range(N) for v in data.s_hat[t]), *(v for t in range(N) for v in c[t])]
    P = _plan_map(s, data.degree)
    hit = _PLAN_INTS.get(id(P))
    if hit is None or hit[0] is not P:
        den = lcm(*(int(v.q) for v in P.entries()))
        Pz = flint.fmpz_mat(P.nrows(), P.ncols(), [int(v.p) * (den // int(v.q)) for v in P.entries()])
        if len(_PLAN_INTS) > 64:
            _PLAN_INTS.clear()
        hit = _PLAN_INTS[id(P)] = (P, Pz, den)
    _P, Pz, den = hit
    dv = lcm(*(v.denominator for v in vals))
    col = flint.fmpz_mat(len(vals), 1, [v.numerator * (dv // v.denominator) for v in vals])
    q = den * dv
    return [flint.fmpq(v, q) for v in (Pz * col).entries()]


_PLAN_INTS: dict[int, tuple[Any, Any, int]] = {}


def plan(s: Scenario, data: LocalData, c: Sequence[Sequence[Fraction]]) -> tuple[list[Vector], list[Vector]]:
    """Predicted states x(t), t = 0..N, and inputs u(t), t = 0..N−1, for a c-sequence:
    u = K(d·x − ŝ) + c, x⁺ = Ax + Bu (3.10b–e), exactly."""
    N, n, m = s.horizon, s.n, s.m
    fr = [Fraction(int(v.p), int(v.q)) for v in _plan_entries(s, data, c)]
    xs = [tuple(fr[t * n : (t + 1) * n]) for t in range(N + 1)]
    off = n * (N + 1)
    us = [tuple(fr[off + t * m : off + (t + 1) * m]) for t in range(N)]
    return xs, us


def _constraints(s: Scenario, data: LocalData, c: Sequence[Sequence[Fraction]]) -> list[tuple[str, Any, Any]]:
    """Every constraint of P_i at a c-sequence as (name, value, bound), exactly (FLINT).

    Inputs: G u(t) ≤ g; deviation (3.10f): ‖x(t) − x̂_i(t)‖₂² ≤ Δ², t = 0..N−1; terminal
    (3.10g): d·x(N)ᵀS2x(N) − x(N)ᵀS2ŝ(N) ≤ β_s²/M.
    """
    assert s.S2 is not None and s.beta_s is not None
    N, n, m = s.horizon, s.n, s.m
    e = _plan_entries(s, data, c)
    off = n * (N + 1)
    G = [[_fq(v) for v in row] for row in s.u_H]
    g = [_fq(v) for v in s.u_h]
    out: list[tuple[str, Any, Any]] = []
    zero = flint.fmpq(0)
    for t in range(N):
        u = e[off + t * m : off + (t + 1) * m]
        for r, (row, bound) in enumerate(zip(G, g, strict=True)):
            out.append((f"input row {r + 1} at t = {t}", sum((a * b for a, b in zip(row, u, strict=True)), zero), bound))
    if data.full:
        assert data.x_hat is not None
        d2 = _fq(data.delta * data.delta)
        for t in range(N):
            dv = [a - _fq(b) for a, b in zip(e[t * n : (t + 1) * n], data.x_hat[t], strict=True)]
            out.append((f"deviation at t = {t}", sum((v * v for v in dv), zero), d2))
        xN = flint.fmpq_mat(n, 1, e[N * n : off])
        S2x = flint.fmpq_mat([[_fq(v) for v in row] for row in s.S2]) * xN
        sN = flint.fmpq_mat(n, 1, [_fq(v) for v in data.s_hat[N]])
        lhs = (xN.transpose() * S2x)[0, 0] * data.degree - (S2x.transpose() * sN)[0, 0]
        out.append(("terminal set", lhs, _fq(s.beta_s * s.beta_s / s.agents)))
    return out


def local_violations(s: Scenario, data: LocalData, c: Sequence[Sequence[Fraction]]) -> list[str]:
    """The constraints of P_i that the c-sequence breaks, decided exactly (empty = feasible);
    the constraints are those of :func:`_constraints`."""
    return [name for name, value, bound in _constraints(s, data, c) if value > bound]


def local_slack(s: Scenario, data: LocalData, c: Sequence[Sequence[Fraction]]) -> tuple[list[str], Fraction]:
    """:func:`local_violations` and the smallest relative slack (bound − value)/bound over
    the constraints (squared norms for the deviation), exactly."""
    cons = _constraints(s, data, c)
    low = min((bound - value) / bound for _name, value, bound in cons)
    return [name for name, value, bound in cons if value > bound], Fraction(int(low.p), int(low.q))


def _fq(v: Fraction) -> Any:
    return flint.fmpq(v.numerator, v.denominator)


_INPUT_MAPS: dict[tuple[int, int], tuple[Scenario, list[list[Fraction]]]] = {}


def _input_map(s: Scenario, degree: int) -> list[list[Fraction]]:
    """T of :func:`_affine_c`: it depends on the agent's degree only, so it is built once
    per degree class (cached while the scenario object lives; never mutated)."""
    hit = _INPUT_MAPS.get((id(s), degree))
    if hit is not None and hit[0] is s:
        return hit[1]
    assert s.K is not None
    N, m = s.horizon, s.m
    dK = scale(Fraction(degree), s.K)
    apb = [s.B]  # A^p B for p = 0..N−1
    for _ in range(N):
        apb.append(matmul(s.A, apb[-1]))
    T = [[Fraction(0)] * (N * m) for _ in range(N * m)]
    for t in range(N):
        for a in range(m):
            T[t * m + a][t * m + a] = Fraction(1)
        for s_ in range(t):
            blk = matmul(dK, apb[t - 1 - s_])  # m × m
            for a in range(m):
                for b in range(m):
                    T[t * m + a][s_ * m + b] -= blk[a][b]
    if len(_INPUT_MAPS) > 256:
        _INPUT_MAPS.clear()
    _INPUT_MAPS[(id(s), degree)] = (s, T)
    return T


_C_MAPS: dict[tuple[int, int], tuple[Scenario, Any, Any, Any, Any]] = {}


def _c_maps(s: Scenario, degree: int) -> tuple[Any, Any, Any, Any]:
    """FLINT forms, per degree class: Qx (N·m × n) with rows d·K·A^t, Qs = −blockdiag(K)
    (N·m × N·n), so that q = Qx·x0 + Qs·ŝ; and T⁻¹ and Tᵀ of :func:`_input_map`."""
    hit = _C_MAPS.get((id(s), degree))
    if hit is not None and hit[0] is s:
        return hit[1], hit[2], hit[3], hit[4]
    assert s.K is not None
    N, n, m = s.horizon, s.n, s.m
    d = Fraction(degree)
    power = identity(n)
    Qx = flint.fmpq_mat(N * m, n)
    Qs = flint.fmpq_mat(N * m, N * n)
    for t in range(N):
        dKA = scale(d, matmul(s.K, power))
        for r in range(m):
            for a in range(n):
                Qx[t * m + r, a] = _fq(dKA[r][a])
                Qs[t * m + r, t * n + a] = _fq(-s.K[r][a])
        power = matmul(s.A, power)
    T = _input_map(s, degree)
    Tm = flint.fmpq_mat([[_fq(v) for v in row] for row in T])
    out = (Qx, Qs, Tm.inv(), Tm.transpose())
    if len(_C_MAPS) > 64:
        _C_MAPS.clear()
    _C_MAPS[(id(s), degree)] = (s, *out)
    return out


def _col(values: Sequence[Fraction]) -> Any:
    return flint.fmpq_mat(len(values), 1, [_fq(v) for v in values])


def _fracs(m: Any) -> list[Fraction]:
    return [Fraction(int(v.p), int(v.q)) for v in m.entries()]


def _affine_c(s: Scenario, data: LocalData) -> tuple[list[list[Fraction]], list[Fraction]]:
    """c = T·u − q as exact matrices over the stacked inputs u = (u(0), …, u(N−1)):
    x(t) = A^t x0 + Σ_{s<t} A^{t−1−s}B u(s), c(t) = u(t) − K(d·x(t) − ŝ(t))."""
    N = s.horizon
    Qx, Qs, _Ti, _Tt = _c_maps(s, int(data.degree))
    q = Qx * _col(data.x0) + Qs * _col([v for t in range(N) for v in data.s_hat[t]])
    return _input_map(s, int(data.degree)), _fracs(q)


def k0_kkt_holds(
    s: Scenario, data: LocalData, c: Sequence[Sequence[Fraction]], lam: Sequence[Fraction], active: Sequence[tuple[int, int]]
) -> bool:
    """Exact KKT check of the initialisation problem at a c-sequence (for the checker):
    the inputs u = T⁻¹(c + q) satisfy G u(t) ≤ g, the listed rows hold with equality, the
    multipliers are ≥ 0, and 2Tᵀc + Σ λ_a G_rᵀ = 0 (FLINT rationals throughout)."""
    N, m = s.horizon, s.m
    Qx, Qs, Tinv, Tt = _c_maps(s, int(data.degree))
    nv = N * m
    cq = [v for blk in c for v in blk]
    if len(cq) != nv or any(x < 0 for x in lam) or len(lam) != len(active):
        return False
    q = Qx * _col(data.x0) + Qs * _col([v for t in range(N) for v in data.s_hat[t]])
    cv = _col(cq)
    u = (Tinv * (cv + q)).entries()  # T u = c + q
    G = [[_fq(v) for v in row] for row in s.u_H]
    g = [_fq(v) for v in s.u_h]
    zero = flint.fmpq(0)
    value = {(t, r): sum((G[r][b] * u[t * m + b] for b in range(m)), zero) for t in range(N) for r in range(len(G))}
    if any(v > g[r] for (_t, r), v in value.items()):
        return False
    if any(value.get((t, r)) != g[r] for t, r in active):
        return False
    grad = [2 * v for v in (Tt * cv).entries()]  # stationarity: 2Tᵀc + Σ λ_a G_rᵀ = 0
    for (t, r), x in zip(active, lam, strict=True):
        for b in range(m):
            grad[t * m + b] += _fq(x) * G[r][b]
    return all(v == 0 for v in grad)


# ----------------------------------------------------------------- exact infeasibility (weak duality)


def affine_plan(s: Scenario, data: LocalData) -> tuple[list[list[Vector]], list[Vector], list[list[Vector]], list[Vector]]:
    """The plan as affine maps of the flattened c: x(t) = a_t + X_t c, u(t) = b_t + U_t c.

    Returned as (X, a, U, b) with X[t] an n × Nm matrix (rows), exactly; built from
    :func:`plan` at c = 0 and at the unit vectors, so it cannot disagree with it.
    """
    N, m = s.horizon, s.m
    nv = N * m
    zero = [tuple(Fraction(0) for _ in range(m)) for _ in range(N)]
    x0s, u0s = plan(s, data, zero)
    cols_x: list[list[Vector]] = []
    cols_u: list[list[Vector]] = []
    for j in range(nv):
        c = [list(r) for r in zero]
        c[j // m][j % m] = Fraction(1)
        xs, us = plan(s, data, [tuple(r) for r in c])
        cols_x.append([tuple(a - b for a, b in zip(x, x0, strict=True)) for x, x0 in zip(xs, x0s, strict=True)])
        cols_u.append([tuple(a - b for a, b in zip(u, u0, strict=True)) for u, u0 in zip(us, u0s, strict=True)])
    X = [[tuple(cols_x[j][t][i] for j in range(nv)) for i in range(s.n)] for t in range(N + 1)]
    U = [[tuple(cols_u[j][t][i] for j in range(nv)) for i in range(m)] for t in range(N)]
    return X, list(x0s), U, list(u0s)


def lagrangian_minimum(
    s: Scenario,
    data: LocalData,
    lam: Sequence[Sequence[Fraction]],
    mu: Sequence[Fraction],
    nu: Fraction,
) -> Fraction | None:
    """min over c of ℓ(c) = Σ λ_{t,r}(G_r u(t) − g_r) + Σ_t μ_t(‖x(t) − x̂_i(t)‖² − Δ²)
    + ν(d·x(N)ᵀS2x(N) − x(N)ᵀS2ŝ(N) − β_s²/M), exactly; ``None`` if ℓ is unbounded below
    or a multiplier is negative.

    With every multiplier ≥ 0 and S2 ⪰ 0, ℓ is a convex quadratic that is ≤ 0 at every
    feasible c; a positive minimum therefore proves P_i infeasible (weak duality).
    """
    assert s.S2 is not None and s.beta_s is not None and data.full and data.x_hat is not None
    if nu < 0 or any(v < 0 for v in mu) or any(v < 0 for row in lam for v in row):
        return None
    if len(mu) != s.horizon or len(lam) != s.horizon or any(len(row) != len(s.u_H) for row in lam):
        return None

    if inertia(s.S2)[1] != 0:  # ℓ must be convex: S2 ⪰ 0
        return None
    N, m, n = s.horizon, s.m, s.n
    nv = N * m
    X, a, U, b = affine_plan(s, data)
    Q = [[Fraction(0)] * nv for _ in range(nv)]
    p = [Fraction(0)] * nv
    r = Fraction(0)

    def add_square(rows: Sequence[Vector], off: Sequence[Fraction], w: Fraction, S: Matrix | None = None) -> None:
        """ℓ += w·(off + R c)ᵀ S (off + R c) with S = I when None."""
        nonlocal r
        k = len(rows)
        Sm = S if S is not None else tuple(tuple(Fraction(int(i == j)) for j in range(k)) for i in range(k))
        SR = [[sum((Sm[i][l] * rows[l][j] for l in range(k)), Fraction(0)) for j in range(nv)] for i in range(k)]
        So = [sum((Sm[i][l] * off[l] for l in range(k)), Fraction(0)) for i in range(k)]
        for i in range(nv):
            for j in range(nv):
                Q[i][j] += w * sum((rows[l][i] * SR[l][j] for l in range(k)), Fraction(0))
            p[i] += 2 * w * sum((rows[l][i] * So[l] for l in range(k)), Fraction(0))
        r += w * sum((off[l] * So[l] for l in range(k)), Fraction(0))

    for t in range(N):
        for rr, (row, g) in enumerate(zip(s.u_H, s.u_h, strict=True)):
            w = lam[t][rr]
            if w:
                for j in range(nv):
                    p[j] += w * sum((row[i] * U[t][i][j] for i in range(m)), Fraction(0))
                r += w * (sum((row[i] * b[t][i] for i in range(m)), Fraction(0)) - g)
        if mu[t]:
            add_square(X[t], [a[t][i] - data.x_hat[t][i] for i in range(n)], mu[t])
            r -= mu[t] * data.delta * data.delta
    if nu:
        d = Fraction(data.degree)
        add_square(X[N], a[N], nu * d, s.S2)
        S2s = matvec(s.S2, data.s_hat[N])
        for j in range(nv):
            p[j] -= nu * sum((X[N][i][j] * S2s[i] for i in range(n)), Fraction(0))
        r -= nu * sum((a[N][i] * S2s[i] for i in range(n)), Fraction(0))
        r -= nu * s.beta_s * s.beta_s / s.agents
    # stationary point: 2Q y = −p (Q ⪰ 0, so a solution is the global minimum)
    try:
        sol = flint.fmpq_mat(nv, nv, [_fq(2 * v) for row in Q for v in row]).solve(
            flint.fmpq_mat(nv, 1, [_fq(-v) for v in p])
        )
    except ZeroDivisionError:
        return None
    y = [Fraction(int(sol[i, 0].p), int(sol[i, 0].q)) for i in range(nv)]
    quad = sum((y[i] * Q[i][j] * y[j] for i in range(nv) for j in range(nv) if Q[i][j]), Fraction(0))
    return quad + sum((p[i] * y[i] for i in range(nv)), Fraction(0)) + r


# ----------------------------------------------------------------- the local problems at k = 0 and k = 1


_POWERS: dict[int, tuple[Scenario, Any, Any]] = {}


def _powers(s: Scenario) -> tuple[Any, Any]:
    """[A^0; …; A^N] and A as FLINT matrices, once per scenario object."""
    hit = _POWERS.get(id(s))
    if hit is None or hit[0] is not s:
        powers = [identity(s.n)]
        for _ in range(s.horizon):
            powers.append(matmul(s.A, powers[-1]))
        stack = flint.fmpq_mat([[_fq(v) for v in row] for p in powers for row in p])
        if len(_POWERS) > 16:
            _POWERS.clear()
        hit = _POWERS[id(s)] = (s, stack, flint.fmpq_mat([[_fq(v) for v in row] for row in s.A]))
    return hit[1], hit[2]


def _blocks(values: Sequence[Any], n: int) -> tuple[Vector, ...]:
    fr = [Fraction(int(v.p), int(v.q)) for v in values]
    return tuple(tuple(fr[k : k + n]) for k in range(0, len(fr), n))


def k0_local(s: Scenario, i: int) -> LocalData:
    """Agent i's initialisation problem: x̂_j(t|0) = A^t x_j0, so ŝ(t) = A^t Σ_{j∈N_i} x_j0;
    no (3.10f)–(3.10g)."""
    assert s.delta is not None
    nb = s.graph.neighbours(i)
    stack, _A = _powers(s)
    total = [sum((s.x0[j][a] for j in nb), Fraction(0)) for a in range(s.n)]
    s_hat = _blocks((stack * _col(total)).entries(), s.n)
    return LocalData(tuple(s.x0[i]), s_hat, None, len(nb), s.delta[i], False)


def k1_local(s: Scenario, plans: Sequence[Sequence[Vector]], i: int) -> LocalData:
    """Agent i's problem at k = 1 from the k = 0 plans x_j*(t|0), t = 0..N, by (3.11):
    x̂_j(1+t|1) = x_j*(1+t|0) for t < N and A·x_j*(N|0) for t = N."""
    assert s.delta is not None
    N, n = s.horizon, s.n
    nb = s.graph.neighbours(i)
    _stack, A = _powers(s)

    def shifted(col: Any) -> list[Any]:
        e = col.entries()
        return [*e[n:], *(A * flint.fmpq_mat(n, 1, e[N * n :])).entries()]

    def column(j: int) -> Any:
        return _col([v for x in plans[j] for v in x])

    total = column(nb[0]) if nb else flint.fmpq_mat((N + 1) * n, 1)
    for j in nb[1:]:
        total += column(j)
    own = _blocks(shifted(column(i))[: N * n], n)
    return LocalData(tuple(plans[i][1]), _blocks(shifted(total), n), own, len(nb), s.delta[i], True)


def k0_data(s: Scenario) -> list[LocalData]:
    """Every agent's :func:`k0_local`."""
    return [k0_local(s, i) for i in range(s.agents)]


def k1_data(s: Scenario, plans: list[list[tuple[Fraction, ...]]]) -> list[LocalData]:
    """Every agent's :func:`k1_local`."""
    return [k1_local(s, plans, i) for i in range(s.agents)]
