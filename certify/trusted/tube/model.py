"""The exact model of the tube-based robust MPC (docs/theory.md §5), shared by ``certify run`` and
``certify check``: no floats, no solver.

Coordinates (docs/theory.md §2): x ∈ R^{Mn} stacked; the disagreement part in the rational basis
x = (V⊗I)z, V = [I_{M−1}; −1ᵀ]; T = (W⊗I)Π maps x to z (W = [I_{M−1}, 0]) and satisfies
TΦ = Φ_D T, Φ_D = TΦ(V⊗I).  The input is u = (L⊗K)x + c; on a D-cylinder
(L⊗K)x = C_D z with C_D = (L⊗K)(V⊗I).

Disturbance supports are exact: for a box W = Π_i [−w̄, w̄] the support of W along v is the
weighted 1-norm Σ_j |v_j|·w̄_j; for a general polytope W_i it is the largest value over
its exactly enumerated vertices (:mod:`certify.trusted.core.polytope`), so no LP is solved.
Infinite sums of support values are bounded with an exact geometric tail: for a row e ∈ D
and γ = ‖ΠΦ^k‖_∞ < 1, Σ_{s≥S} ‖eΦ^s‖₁ ≤ Σ_{r<k} ‖eΦ^{S+r}‖₁ / (1 − γ).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property
from typing import Any

import flint

from certify.trusted.core.exact import Matrix, solve
from certify.trusted.core.limits import MAX_EXACT_TIGHTENING_STATES
from certify.trusted.core.polytope import is_box, support_by_vertices, vertices
from certify.trusted.core.scenario import Scenario
from certify.trusted.tube.states import state_rows, state_tightening
from certify.trusted.tube.tightening import tightening_sums

__all__ = [
    "TAIL_TERMS",
    "TubeModel",
    "integer_rows",
    "fq",
    "to_fraction",
    "fmat",
    "mat_to_rows",
    "abs_row_sum",
    "initial_lp",
]


TAIL_TERMS = 40
"""Support terms summed exactly before the geometric tail bound of the disagreement bound
takes over (fixed, so the checker does not take it from a witness)."""


def fq(v: Fraction | int) -> Any:
    """A FLINT rational."""
    q = Fraction(v)
    return flint.fmpq(q.numerator, q.denominator)


def to_fraction(v: Any) -> Fraction:
    """FLINT rational → Fraction."""
    return Fraction(int(v.p), int(v.q))


def fmat(rows: Sequence[Sequence[Any]]) -> Any:
    """Rows of rationals → a FLINT rational matrix."""
    r, c = len(rows), len(rows[0])
    return flint.fmpq_mat(r, c, [fq(v) if not isinstance(v, flint.fmpq) else v for row in rows for v in row])


def mat_to_rows(m: Any) -> list[list[Fraction]]:
    """FLINT matrix → rows of Fractions."""
    return [[to_fraction(m[i, j]) for j in range(m.ncols())] for i in range(m.nrows())]


def _kron(a: Sequence[Sequence[Any]], b: Sequence[Sequence[Any]]) -> list[list[Fraction]]:
    return [
        [Fraction(a[i][j]) * Fraction(b[k][l]) for j in range(len(a[0])) for l in range(len(b[0]))]
        for i in range(len(a))
        for k in range(len(b))
    ]


def _eye(n: int) -> list[list[Fraction]]:
    return [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]


def integer_rows(m: Any) -> tuple[list[list[int]], int]:
    """A FLINT rational matrix as integer rows over one common denominator."""
    e = m.entries()
    den = 1
    for x in e:
        q = int(x.q)
        den = den * q // math.gcd(den, q)
    c = m.ncols()
    vals = [int(x.p) * (den // int(x.q)) for x in e]
    return [vals[i * c : (i + 1) * c] for i in range(m.nrows())], den


def _int_rows(m: Any) -> list[list[int]]:
    e = m.entries()
    c = m.ncols()
    return [[int(x) for x in e[i * c : (i + 1) * c]] for i in range(m.nrows())]


def rows_hold(F: Sequence[Sequence[int]], f: Sequence[int], z: Sequence[Fraction]) -> bool:
    """Whether Fz ≤ f for integer rows F, f and a rational point z, exactly (one FLINT
    integer product over z's common denominator)."""
    den = 1
    for v in z:
        den = den * v.denominator // math.gcd(den, v.denominator)
    col = flint.fmpz_mat(len(z), 1, [int(v * den) for v in z])
    vals = (flint.fmpz_mat([list(r) for r in F]) * col).entries()
    return all(int(v) <= b * den for v, b in zip(vals, f, strict=True))


def abs_row_sum(m: Any) -> Fraction:
    """‖m‖_∞ = max_i Σ_j |m_ij| (exact)."""
    best = Fraction(0)
    for i in range(m.nrows()):
        s = sum((abs(to_fraction(m[i, j])) for j in range(m.ncols())), Fraction(0))
        best = max(best, s)
    return best


@dataclass
class TubeModel:
    """Exact matrices of one tube scenario for a given rational gain K."""

    s: Scenario
    K: Matrix
    _powers: list[Any] = field(default_factory=list, repr=False)
    _powers_d: list[Any] = field(default_factory=list, repr=False)

    # ------------------------------------------------------------ dimensions and matrices
    @property
    def M(self) -> int:
        return self.s.agents

    @property
    def n(self) -> int:
        return self.s.n

    @property
    def m(self) -> int:
        return self.s.m

    @property
    def N(self) -> int:
        return self.s.horizon

    @cached_property
    def BK(self) -> list[list[Fraction]]:
        return [
            [sum((self.s.B[i][k] * self.K[k][j] for k in range(self.m)), Fraction(0)) for j in range(self.n)]
            for i in range(self.n)
        ]

    @cached_property
    def L(self) -> Matrix:
        """The Laplacian, dense (the tube scheme is limited to small networks)."""
        return self.s.graph.dense()

    @cached_property
    def Phi(self) -> Any:
        """Φ = I⊗A + L⊗BK."""
        a = _kron(_eye(self.M), self.s.A)
        b = _kron(self.L, self.BK)
        return fmat([[x + y for x, y in zip(ra, rb, strict=True)] for ra, rb in zip(a, b, strict=True)])

    @cached_property
    def LK(self) -> Any:
        """L⊗K (Mm × Mn)."""
        return fmat(_kron(self.L, self.K))

    @cached_property
    def LV(self) -> list[list[Fraction]]:
        """L·V with V = [I_{M−1}; −1ᵀ]: (LV)_ik = L_ik − L_{i,M−1} (M × (M−1))."""
        L, M = self.L, self.M
        return [[L[i][k] - L[i][M - 1] for k in range(M - 1)] for i in range(M)]

    @cached_property
    def VI(self) -> Any:
        """V⊗I_n: z ↦ x ∈ D."""
        M = self.M
        V = [[Fraction(int(i == j)) for j in range(M - 1)] for i in range(M - 1)] + [[Fraction(-1)] * (M - 1)]
        return fmat(_kron(V, _eye(self.n)))

    @cached_property
    def T(self) -> Any:
        """T = (WΠ)⊗I_n: x ↦ z, with (WΠ)_ik = δ_ik − 1/M (the first M − 1 agents' deviation
        from the average)."""
        M = self.M
        WPi = [[Fraction(int(i == k)) - Fraction(1, M) for k in range(M)] for i in range(M - 1)]
        return fmat(_kron(WPi, _eye(self.n)))

    @cached_property
    def Phi_D(self) -> Any:
        """Φ restricted to D in z-coordinates: I_{M−1}⊗A + L_D⊗BK with L_D = W L V (the
        first M − 1 rows of LV), because ΠL = L."""
        M = self.M
        LD = self.LV[: M - 1]
        a = _kron(_eye(M - 1), self.s.A)
        b = _kron(LD, self.BK)
        return fmat([[x + y for x, y in zip(ra, rb, strict=True)] for ra, rb in zip(a, b, strict=True)])

    @cached_property
    def C_D(self) -> Any:
        """(L⊗K)(V⊗I) = (LV)⊗K: the linear input on a D-cylinder as a function of z."""
        return fmat(_kron(self.LV, self.K))

    @cached_property
    def G(self) -> Any:
        """Stacked input rows: blockdiag(u_H) (Mp × Mm)."""
        p, m = len(self.s.u_H), self.m
        rows = []
        for a in range(self.M):
            for r in range(p):
                rows.append([self.s.u_H[r][j] if a == b else Fraction(0) for b in range(self.M) for j in range(m)])
        return fmat(rows)

    @cached_property
    def g(self) -> list[Fraction]:
        return list(self.s.u_h) * self.M

    def phi_power(self, t: int) -> Any:
        """Φ^t (cached)."""
        if not self._powers:
            self._powers.append(fmat(_eye(self.M * self.n)))
        while len(self._powers) <= t:
            self._powers.append(self._powers[-1] * self.Phi)
        return self._powers[t]

    def phi_d_power(self, t: int) -> Any:
        """Φ_D^t (cached)."""
        if not self._powers_d:
            self._powers_d.append(fmat(_eye((self.M - 1) * self.n)))
        while len(self._powers_d) <= t:
            self._powers_d.append(self._powers_d[-1] * self.Phi_D)
        return self._powers_d[t]

    # ------------------------------------------------------------ disturbance supports
    @cached_property
    def _w_box(self) -> list[Fraction] | None:
        """w̄ per stacked coordinate when every W_i is a symmetric box, else None."""
        s = self.s
        assert s.w_H is not None and s.w_h is not None
        b = is_box(s.w_H, s.w_h)
        return None if b is None else list(b) * self.M

    @cached_property
    def state_EH(self) -> Any:
        """The relative state rows E⊗H in full coordinates (exact FLINT matrix); needs a bound."""
        s = self.s
        assert s.relative is not None

        M, n = self.M, self.n
        EH = [[Fraction(0)] * (M * n) for _ in state_rows(s)]
        for k, (i, j, r) in enumerate(state_rows(s)):
            for c in range(n):
                EH[k][i * n + c] = s.relative.H[r][c]
                EH[k][j * n + c] = -s.relative.H[r][c]
        return fmat(EH)

    @cached_property
    def state_h(self) -> list[Fraction]:
        """h_r of each stacked relative state row; needs a bound."""

        assert self.s.relative is not None
        return [self.s.relative.h[r] for _i, _j, r in state_rows(self.s)]

    @cached_property
    def state_rows_D(self) -> tuple[list[list[int]], int] | None:
        """The relative state rows (E⊗H)(V⊗I) in disagreement coordinates, as integer
        numerators over one denominator (None without a relative state bound)."""
        if self.s.relative is None:
            return None
        return integer_rows(self.state_EH * self.VI)

    @cached_property
    def state_tau(self) -> list[list[Fraction]] | None:
        """τ_t, t = 0..N, of the relative state bound (docs/theory.md §5.6), exactly; None
        without one."""
        if self.s.relative is None:
            return None

        return state_tightening(self.s, self.K, self.N)

    @cached_property
    def w_vertices(self) -> list[tuple[Fraction, ...]]:
        """The vertices of one agent's disturbance set W_i (exact)."""
        s = self.s
        assert s.w_H is not None and s.w_h is not None
        return vertices(s.w_H, s.w_h)

    def support_w(self, v: Sequence[Fraction]) -> Fraction:
        """h_W(v) for v ∈ R^{Mn}, exact: a weighted 1-norm for a box, else the sum over the
        agents of the largest value of their block of v over the vertices of W_i."""
        box = self._w_box
        if box is not None:
            return sum((abs(x) * b for x, b in zip(v, box, strict=True)), Fraction(0))
        n = self.n
        total = Fraction(0)
        for a in range(self.M):
            part = v[a * n : (a + 1) * n]
            if any(part):
                total += support_by_vertices(self.w_vertices, part)
        return total

    @cached_property
    def w_radius(self) -> Fraction:
        """max_{w∈W} ‖w‖_∞ (exact), for the tail bounds."""
        box = self._w_box
        if box is not None:
            return max(box)
        return max(abs(x) for v in self.w_vertices for x in v)

    # ------------------------------------------------------------ tightening
    @cached_property
    def _sigma(self) -> list[list[Fraction]]:
        return [[Fraction(0)] * len(self.g)]

    @property
    def sigma_exact(self) -> bool:
        """Whether σ is the exact support sum; above MAX_EXACT_TIGHTENING_STATES agent states
        it is a rigorous upper bound (binary64 with error bounds), which keeps every PASS
        sound (the tightened sets only shrink, and the increments still dominate the exact
        ones) but proves no FAIL."""
        return self.M * self.n <= MAX_EXACT_TIGHTENING_STATES

    def tightening(self, t_max: int) -> list[list[Fraction]]:
        """σ[t][r] = Σ_{s<t} h_W((G_r (L⊗K) Φ^s)ᵀ) for t = 0..t_max (cached; from the sparse
        block products of :mod:`certify.trusted.tube.tightening`, exact or, see
        :attr:`sigma_exact`, rigorous upper bounds)."""
        if len(self._sigma) <= t_max:  # at least the horizon: callers ask for t = 0, 1, …, N in turn
            self._sigma[:] = tightening_sums(self.s, self.K, max(t_max, self.s.horizon), floats=not self.sigma_exact)
        return self._sigma[: t_max + 1]

    def tightened_bounds(self, t: int) -> list[Fraction]:
        """Right-hand sides of U_t = {u : G u ≤ g − σ_t}."""
        return [g - s for g, s in zip(self.g, self.tightening(t)[t], strict=True)]

    @cached_property
    def Pi(self) -> Any:
        """Π = (I − 11ᵀ/M) ⊗ I_n, the projector onto D along C (symmetric)."""
        M = self.M
        return fmat(_kron([[Fraction(int(i == j)) - Fraction(1, M) for j in range(M)] for i in range(M)], _eye(self.n)))

    def contraction(self, *, max_k: int = 2000) -> tuple[int, Fraction]:
        """The smallest k with γ = ‖ΠΦ^k‖_∞ ≤ 1/2 (or the best γ < 1 up to max_k), exact.
        ΠΦ^k = Φ^kΠ is Φ^k on the disagreement subspace; its ∞-norm does not depend on how
        the agents are labelled.

        Raises
        ------
        ArithmeticError
            If no k ≤ max_k gives γ < 1.
        """
        best: tuple[int, Fraction] | None = None
        for k in range(1, max_k + 1):
            gamma = abs_row_sum(self.Pi * self.phi_power(k))
            if gamma < 1 and (best is None or gamma < best[1]):
                best = (k, gamma)
            if gamma <= Fraction(1, 2):
                return k, gamma
        if best is None:
            raise ArithmeticError(f"‖ΠΦ^k‖_∞ ≥ 1 for every k ≤ {max_k}")
        return best

    def infinite_support_bound(self, e: Any, S: int, k: int, gamma: Fraction) -> Fraction:
        """An exact upper bound of Σ_{s≥0} h_W((e Φ^s)ᵀ) for a row vector e ∈ D (a 1×Mn
        FLINT matrix with eΠ = e): the first S terms exactly plus the geometric tail
        h_W(v) ≤ ‖v‖₁·r_W and ‖eΦ^{s+k}‖₁ = ‖eΦ^sΠΦ^k‖₁ ≤ γ‖eΦ^s‖₁."""
        total = Fraction(0)
        for s_ in range(S):
            total += self.support_w(mat_to_rows(e * self.phi_power(s_))[0])
        head = Fraction(0)
        for r in range(k):
            head += sum((abs(x) for x in mat_to_rows(e * self.phi_power(S + r))[0]), Fraction(0))
        return total + head * self.w_radius / (1 - gamma)

    def invariance_rows(self, F: Sequence[Sequence[int]]) -> tuple[list[list[int]], int, list[Fraction]]:
        """For integer rows F of a terminal set {Fz ≤ f}: the integer numerators of F_iΦ_D
        over their common denominator, and h_W((F_iΦ_D^N T)ᵀ) for each row, exactly (two
        FLINT integer products; condition (ii) for row i reads
        max F_iΦ_D z ≤ f_i − h_W((F_iΦ_D^N T)ᵀ))."""
        Fz = flint.fmpz_mat([list(r) for r in F])
        phi, d1 = integer_rows(self.Phi_D)
        A = Fz * flint.fmpz_mat(phi)
        q, d2 = integer_rows(self.phi_d_power(self.N) * self.T)
        Bm = Fz * flint.fmpz_mat(q)
        rows_a = _int_rows(A)
        rows_b = _int_rows(Bm)
        box = self._w_box
        if box is not None:
            wden = 1
            for b in box:
                wden = wden * b.denominator // math.gcd(wden, b.denominator)
            wnum = [int(b * wden) for b in box]
            sup = [Fraction(sum(abs(v) * w for v, w in zip(r, wnum, strict=True)), d2 * wden) for r in rows_b]
        else:
            sup = [self.support_w([Fraction(v, d2) for v in r]) for r in rows_b]
        return rows_a, d1, sup

    def interior_radius(self, F: Sequence[Sequence[Fraction | int]], f: Sequence[Fraction | int]) -> Fraction:
        """The largest r with {x : ‖x‖∞ ≤ r} ⊆ X_f = {x : F T x ≤ f}: min_i f_i/‖F_i T‖₁
        (independent of the agents' labels, unlike a radius in z-coordinates)."""
        fnum, fden = integer_rows(fmat(F))
        t, tden = integer_rows(self.T)
        rows = _int_rows(flint.fmpz_mat(fnum) * flint.fmpz_mat(t))  # F T = rows/(fden·tden)
        best: Fraction | None = None
        for r, b in zip(rows, f, strict=True):
            norm = sum(abs(v) for v in r)
            if norm == 0:
                if b < 0:
                    return Fraction(-1)
                continue
            val = Fraction(b) * fden * tden / norm
            if best is None or val < best:
                best = val
        return Fraction(10**9) if best is None else best

    def disagreement_directions(self) -> list[tuple[int, int, int, Any]]:
        """(a, b, i, d): d = ((e_a − e_b) ⊗ e_i)ᵀ, the row vector of x ↦ (x_a − x_b)_i (it lies in D)."""
        out = []
        M, n = self.M, self.n
        for a in range(M):
            for b in range(a + 1, M):
                for i in range(n):
                    d = [Fraction(0)] * (M * n)
                    d[a * n + i] += 1
                    d[b * n + i] -= 1
                    out.append((a, b, i, fmat([d])))
        return out


def initial_lp(
    tm: TubeModel, F: Sequence[Sequence[Fraction]], f: Sequence[Fraction]
) -> tuple[list[list[Fraction]], list[Fraction]]:
    """Problem 2 at x0 as A·c ≤ b over c = (c(0), …, c(N−1)) ∈ R^{N·Mm}, exact.

    Rows: G[(L⊗K)x(t) + c(t)] ≤ g − σ_t for t < N, and F·T·x(N) ≤ f, with
    x(t) = Φᵗx0 + Σ_{s<t} Φ^{t−1−s}(I⊗B)c(s)."""
    s = tm.s
    M, n, m, N = tm.M, tm.n, tm.m, tm.N
    Bbig = fmat(
        [[s.B[i][j] if a == b else Fraction(0) for b in range(M) for j in range(m)] for a in range(M) for i in range(n)]
    )
    x0 = fmat([[v] for row in s.x0 for v in row])
    GLK = tm.G * tm.LK
    FT = fmat(F) * tm.T
    cols = N * M * m
    A: list[list[Fraction]] = []
    b: list[Fraction] = []
    # the response of the input at t to c(s): G·LK·Φ^{t−1−s}·B for s < t, G for s = t
    for t in range(N):
        blocks: list[list[list[Fraction]] | None] = []
        for s_ in range(N):
            if s_ < t:
                blocks.append(mat_to_rows(GLK * tm.phi_power(t - 1 - s_) * Bbig))
            elif s_ == t:
                blocks.append(mat_to_rows(tm.G))
            else:
                blocks.append(None)
        const = mat_to_rows(GLK * tm.phi_power(t) * x0)
        rhs = tm.tightened_bounds(t)
        for r in range(len(tm.g)):
            row: list[Fraction] = []
            for blk in blocks:
                row += blk[r] if blk is not None else [Fraction(0)] * (M * m)
            A.append(row)
            b.append(rhs[r] - const[r][0])
    term_blocks = [mat_to_rows(FT * tm.phi_power(N - 1 - s_) * Bbig) for s_ in range(N)]
    term_const = mat_to_rows(FT * tm.phi_power(N) * x0)
    for r in range(len(F)):
        row = []
        for blk in term_blocks:
            row += blk[r]
        A.append(row)
        b.append(f[r] - term_const[r][0])
    if tm.state_tau is not None:  # the relative state rows (E⊗H)x(t) ≤ h − τ_t, t < N (Theorem S)
        EH = tm.state_EH
        h = tm.state_h
        for t in range(N):
            sblocks = [mat_to_rows(EH * tm.phi_power(t - 1 - s_) * Bbig) if s_ < t else None for s_ in range(N)]
            sconst = mat_to_rows(EH * tm.phi_power(t) * x0)
            for k in range(len(h)):
                row = []
                for sblk in sblocks:
                    row += sblk[k] if sblk is not None else [Fraction(0)] * (M * m)
                A.append(row)
                b.append(h[k] - tm.state_tau[t][k] - sconst[k][0])
    assert all(len(r) == cols for r in A)
    return A, b


def ellipsoid_support_sq(M: int, P: Matrix, alpha: Fraction, w: Sequence[Fraction]) -> Fraction:
    """α·Σ_i w_iᵀP⁻¹w_i, the square of the bound √(·) ≥ max {wᵀd : Σ_i d_iᵀPd_i ≤ α}, exactly."""

    n = len(P)
    Pinv = solve(P, tuple(tuple(Fraction(int(i == j)) for j in range(n)) for i in range(n)))
    blocks = [w[i * n : (i + 1) * n] for i in range(M)]
    return alpha * sum((blk[a] * Pinv[a][b] * blk[b] for blk in blocks for a in range(n) for b in range(n)), Fraction(0))


def ellipsoid_outer_rows(
    M: int,
    P: Matrix,
    alpha: Fraction,
    directions: Sequence[Sequence[Fraction]],
    bounds: Sequence[Fraction],
) -> tuple[list[list[Fraction]], list[Fraction]] | str:
    """Rows F z ≤ f of a polytope that contains the terminal ellipsoid
    X_f = {d ∈ D : Σ_i d_iᵀPd_i ≤ α}, in the first M − 1 agents' coordinates z (d_M = −Σ z_i).

    For a direction w ∈ R^{Mn}, max {wᵀd : d ∈ X_f} ≤ √(α·Σ_i w_iᵀP⁻¹w_i) (Cauchy–Schwarz
    in the P-norm, D dropped); a bound h with h ≥ 0 and h² ≥ α·Σ_i w_iᵀP⁻¹w_i is checked
    exactly, and wᵀd = Σ_{i<M} (w_i − w_M)ᵀz_i gives the row.  Returns why when a bound
    does not hold."""
    n = len(P)
    F: list[list[Fraction]] = []
    for k, (w, h) in enumerate(zip(directions, bounds, strict=True)):
        if len(w) != M * n:
            return f"direction {k} has {len(w)} entries; {M * n} are needed"
        blocks = [w[i * n : (i + 1) * n] for i in range(M)]
        if h < 0 or h * h < ellipsoid_support_sq(M, P, alpha, w):
            return f"bound {k} is below the ellipsoid's support √(α·wᵀ(I⊗P⁻¹)w) in its direction"
        F.append([blocks[i][a] - blocks[M - 1][a] for i in range(M - 1) for a in range(n)])
    return F, list(bounds)
