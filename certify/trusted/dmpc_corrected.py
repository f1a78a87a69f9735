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

from certify.trusted.exact import Matrix, Vector, matmul, matvec, solve, transpose
from certify.trusted.scenario import Scenario, disagreement_value

__all__ = [
    "Reference",
    "reference",
    "plan_states",
    "plan_check",
    "farkas_gap",
    "box_bounds",
    "reachability_matrix",
    "correction_map",
    "corrected_plan",
]


@dataclass(frozen=True, slots=True)
class Reference:
    """The exact reference: ``r[t][i]`` for t = 0..N and ``nu[t][i]`` for t = 0..N−1
    (agent i, time t), and V(r(0)) = θ²·V(x(0))."""

    r: list[list[Vector]]
    nu: list[list[Vector]]
    V0: Fraction


def _den_lcm(rows: Sequence[Sequence[Fraction]]) -> int:
    out = 1
    for row in rows:
        for v in row:
            out = lcm(out, v.denominator)
    return out


def reference(s: Scenario, steps: int | None = None) -> Reference:
    """The reference trajectory over t = 0..steps (default the horizon N), exactly."""
    assert s.K is not None and s.S2 is not None and s.theta is not None
    T = s.horizon if steps is None else steps
    M, n = s.agents, s.n
    xbar = [sum((x[a] for x in s.x0), Fraction(0)) / M for a in range(n)]
    r0 = [[xbar[a] + s.theta * (x[a] - xbar[a]) for a in range(n)] for x in s.x0]
    BK = matmul(s.B, s.K)
    q = lcm(_den_lcm(s.A), _den_lcm(BK))
    Aq = [[int(v * q) for v in row] for row in s.A]
    BKq = [[int(v * q) for v in row] for row in BK]
    D = _den_lcm(r0)
    X = [[int(v * D) for v in row] for row in r0]  # integer numerators over the common D
    nbrs = [s.graph.neighbours(i) for i in range(M)]
    rs: list[list[Vector]] = []
    nus: list[list[Vector]] = []
    for t in range(T + 1):
        rs.append([tuple(Fraction(v, D) for v in X[i]) for i in range(M)])
        if t == T:
            break
        Y = [[len(nbrs[i]) * X[i][a] - sum(X[j][a] for j in nbrs[i]) for a in range(n)] for i in range(M)]  # (XL)_i
        nus.append([tuple(v / D for v in matvec(s.K, tuple(Fraction(y) for y in Y[i]))) for i in range(M)])
        X = [[sum(Aq[a][b] * X[i][b] + BKq[a][b] * Y[i][b] for b in range(n)) for a in range(n)] for i in range(M)]
        D *= q
    return Reference(rs, nus, disagreement_value(s.graph, s.S2, rs[0]))


def plan_states(s: Scenario, x0: Vector, u: Sequence[Vector]) -> list[Vector]:
    """x(t), t = 0..N, of one agent under the inputs u(0..N−1): x⁺ = Ax + Bu."""
    xs = [tuple(x0)]
    for ut in u:
        xs.append(tuple(a + b for a, b in zip(matvec(s.A, xs[-1]), matvec(s.B, ut), strict=True)))
    return xs


def _sq(v: Sequence[Fraction]) -> Fraction:
    return sum((a * a for a in v), Fraction(0))


def plan_check(
    s: Scenario, ref: Reference, i: int, u: Sequence[Vector], *, start: int = 0, x0: Vector | None = None
) -> tuple[list[str], Fraction, Fraction]:
    """Decide agent i's local problem at time ``start`` (from state ``x0``, by default
    x_i(0)) for the inputs ``u`` exactly; ``ref`` must reach time start + N.

    Returns the broken constraints (empty: feasible), the smallest relative input slack
    min (g_r − G_r u)/g_r, and the cost J = Σ_t ‖x(t) − r_i(t)‖² + ‖u(t) − ν_i(t)‖².
    """
    N = s.horizon
    xs = plan_states(s, tuple(s.x0[i]) if x0 is None else x0, u)
    bad: list[str] = []
    slack = Fraction(1)
    cost = Fraction(0)
    for t in range(N):
        for r, (row, g) in enumerate(zip(s.u_H, s.u_h, strict=True)):
            val = sum((a * b for a, b in zip(row, u[t], strict=True)), Fraction(0))
            if val > g:
                bad.append(f"input row {r + 1} at t = {t}")
            slack = min(slack, (g - val) / g)
        cost += _sq([a - b for a, b in zip(xs[t], ref.r[start + t][i], strict=True)])
        cost += _sq([a - b for a, b in zip(u[t], ref.nu[start + t][i], strict=True)])
    if xs[N] != ref.r[start + N][i]:
        bad.append("terminal equality x(N) = r_i(N)")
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


def correction_map(s: Scenario) -> Matrix | None:
    """W = Cᵀ(CCᵀ)⁻¹ (N·m × n), or None when C = [A^{N−1}B … B] lacks full row rank."""
    C = reachability_matrix(s)
    G = matmul(C, transpose(C))
    eye = tuple(tuple(Fraction(int(a == b)) for b in range(s.n)) for a in range(s.n))
    try:
        Ginv = solve(G, eye)
    except ValueError:
        return None
    return matmul(transpose(C), Ginv)


def corrected_plan(s: Scenario, ref: Reference, i: int, u: Sequence[Vector], W: Matrix) -> list[Vector]:
    """The plan u + δ with δ = W·(r_i(N) − x(N)): the least-norm change that makes the
    terminal equality hold exactly (x(N) is affine in vec(u), and C·W = I)."""
    xs = plan_states(s, tuple(s.x0[i]), u)
    e = tuple(a - b for a, b in zip(ref.r[s.horizon][i], xs[-1], strict=True))
    d = matvec(W, e)
    m = s.m
    return [tuple(u[t][a] + d[t * m + a] for a in range(m)) for t in range(s.horizon)]
