"""H-polytopes {x : Hx ≤ h} with exact LP-duality witnesses.

Data may be exact (int / Fraction: every reported number is proved over the rationals)
or float (answers are float LP results, flagged inexact).  Float LPs search; exact
arithmetic proves: a support value of an exact polytope is returned only after a primal
vertex and a dual witness have both been verified over Q.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property
from typing import Any

import numpy as np

from sets._errors import EmptySetError, SetError, UnboundedError, VerificationError
from sets._exact import dot, is_exact_number, qvec, to_q
from sets._lp import LPStatus, maximize
from sets.base import Containment, ConvexSet, Number
from sets.witness import DualWitness, primal_vertex, rebuild_dual, verify_dual

__all__ = ["HPolytope", "SupportCertificate", "Containment", "InteriorPoint", "Redundancy"]


@dataclass(frozen=True, slots=True)
class SupportCertificate:
    """h_P(a) = value, proved: ``x`` ∈ P attains it and ``dual`` bounds it."""

    value: Fraction
    x: tuple[Fraction, ...]
    dual: DualWitness


@dataclass(frozen=True, slots=True)
class InteriorPoint:
    """A point x and the exact radius r of an ∞-norm ball around x inside P
    (r = min_i (h_i − H_i x)/‖H_i‖₁); r > 0 proves a nonempty interior."""

    x: tuple[Number, ...]
    margin: Number


@dataclass(frozen=True, slots=True)
class Redundancy:
    """What :meth:`HPolytope.remove_redundancy` dropped, with the proofs in drop order."""

    kept: tuple[int, ...]
    dropped: tuple[int, ...]
    witnesses: dict[int, DualWitness] = field(default_factory=dict)


class HPolytope(ConvexSet):
    """{x ∈ R^n : Hx ≤ h}.

    Parameters
    ----------
    H : m×n matrix (list of rows or numpy array); m = 0 is the whole space
    h : length-m vector
    dim : int, required when m = 0

    Examples
    --------
    >>> P = HPolytope([[1, 0], [0, 1], [-1, -1]], [1, 1, 0])   # a triangle
    >>> P.support([1, 1])
    Fraction(2, 1)
    >>> P.contains([Fraction(1, 2), Fraction(1, 2)])
    True
    """

    redundancy: Redundancy | None = None
    """Set on the result of :meth:`remove_redundancy`: which rows went and why."""

    def __init__(
        self, H: Sequence[Sequence[Any]] | np.ndarray, h: Sequence[Any] | np.ndarray, *, dim: int | None = None
    ) -> None:
        rows = [list(r) for r in H]
        hv = list(h)
        if len(rows) != len(hv):
            raise SetError(f"H has {len(rows)} rows but h has {len(hv)} entries")
        n = len(rows[0]) if rows else dim
        if n is None or n < 1:
            raise SetError("the dimension must be at least 1 (give dim= for an empty H)")
        if any(len(r) != n for r in rows):
            raise SetError("rows of H have different lengths")
        self._exact = all(is_exact_number(v) for r in rows for v in r) and all(is_exact_number(v) for v in hv)
        if self._exact:
            self.H: Any = tuple(qvec(r) for r in rows)
            self.h: Any = qvec(hv)
        else:
            Hf = np.array(rows, dtype=float).reshape(len(rows), n)
            hf = np.array(hv, dtype=float)
            if not (np.all(np.isfinite(Hf)) and np.all(np.isfinite(hf))):
                raise SetError("H and h must be finite (no NaN or inf)")
            self.H, self.h = Hf, hf
        self._n = n

    # ----------------------------------------------------------------- basics
    @property
    def dim(self) -> int:
        return self._n

    @property
    def exact(self) -> bool:
        return self._exact

    @property
    def rows(self) -> int:
        """Number of inequalities."""
        return len(self.h)

    @cached_property
    def _Hf(self) -> np.ndarray:
        return np.array([[float(v) for v in r] for r in self.H], dtype=float).reshape(self.rows, self._n)

    @cached_property
    def _hf(self) -> np.ndarray:
        return np.array([float(v) for v in self.h], dtype=float)

    @cached_property
    def _scale(self) -> np.ndarray:
        """Row norms ‖H_i‖∞ (1 for zero rows), to scale LPs without changing the set."""
        s = np.abs(self._Hf).max(axis=1) if self.rows else np.zeros(0)
        return np.where(s > 0, s, 1.0)

    def __repr__(self) -> str:
        kind = "exact" if self._exact else "float"
        return f"HPolytope({self.rows} rows in R^{self._n}, {kind})"

    def _solve(self, d: Sequence[Any]) -> Any:
        s = self._scale
        return maximize(np.array([float(v) for v in d]), self._Hf / s[:, None], self._hf / s)

    # ----------------------------------------------------------------- support
    def support_bound(self, d: Sequence[Any]) -> DualWitness:
        """An exact upper bound of h_P(d): a verified dual witness (exact data only).

        Raises
        ------
        UnboundedError, EmptySetError, VerificationError
        """
        return self._bound_and_lp(d)[0]

    def _bound_and_lp(self, d: Sequence[Any]) -> tuple[DualWitness, Any]:
        if not self._exact:
            raise SetError("support_bound needs exact data")
        self._check_direction(d)
        a = qvec(d)
        if all(v == 0 for v in a):
            return DualWitness({}, Fraction(0)), None
        lp = self._solve(d)
        self._raise_for(lp, d)
        w = rebuild_dual(self.H, self.h, a, lp, row_scale=self._scale, Hq=self._Hq)
        if w is None:
            raise VerificationError("no exact dual witness could be rebuilt from the LP basis")
        return w, lp

    def support_certificate(self, d: Sequence[Any]) -> SupportCertificate:
        """The exact support value with its primal point and dual witness.

        The maximiser is the vertex where n independent rows are tight, chosen first from
        the dual witness's support (complementary slackness: every maximiser makes those
        rows tight), then from the basis' active rows, then by the float slack."""
        from sets._exact import independent_rows

        w, lp = self._bound_and_lp(d)
        if lp is None:  # d = 0: any point of P attains 0
            if self.is_empty():
                raise EmptySetError("the polytope is empty")
            return SupportCertificate(Fraction(0), self.interior_point().x, w)  # type: ignore[arg-type]
        a = qvec(d)
        first = sorted(w.y)
        slack = self._hf - self._Hf @ lp.x
        by_slack = [int(i) for i in np.argsort(slack)]
        orders = [first + [r for r in lp.active if r not in w.y], first + [r for r in by_slack if r not in w.y]]
        for order in orders:
            sel = independent_rows(self.H, order)
            if len(sel) < self._n:
                continue
            x = primal_vertex(self.H, self.h, sel)
            if x is not None and dot(a, x) == w.bound and self._feasible(x):
                return SupportCertificate(w.bound, x, w)
        raise VerificationError("the support bound is proved but no exact maximiser was found")

    def support(self, d: Sequence[Any]) -> Number:
        """h_P(d): exact (proved) for exact data, float otherwise.

        Raises
        ------
        UnboundedError
            If P is unbounded in direction d.
        EmptySetError
            If P is empty.
        """
        if self._exact:
            return self.support_certificate(d).value
        self._check_direction(d)
        lp = self._solve(d)
        self._raise_for(lp, d)
        return float(np.dot(np.array(d, dtype=float), lp.x))

    def _raise_for(self, lp: Any, d: Sequence[Any]) -> None:
        if lp.status is LPStatus.UNBOUNDED:
            raise UnboundedError(f"the polytope is unbounded in direction {list(d)}")
        if lp.status is LPStatus.INFEASIBLE:
            raise EmptySetError("the polytope is empty")
        if lp.status is not LPStatus.OPTIMAL:
            raise VerificationError(f"LP failed: {lp.message}")

    # ----------------------------------------------------------------- membership
    @cached_property
    def _Hq(self) -> Any:
        from sets._exact import _fmpq_mat

        return _fmpq_mat(self.H)

    @cached_property
    def _Hq_rows(self) -> list[list[Any]]:
        """H's rows as lists of FLINT rationals (to assemble sub-matrices without
        converting Python rationals again)."""
        flat, n = self._Hq.entries(), self.dim
        return [flat[i * n : (i + 1) * n] for i in range(self.rows)]

    def _feasible(self, x: Sequence[Fraction]) -> bool:
        """Hx ≤ h exactly (FLINT)."""
        if self.rows == 0:
            return True
        import flint

        from sets._exact import _fmpq_mat

        Hx = self._Hq * _fmpq_mat([[v] for v in x])
        return all(Hx[i, 0] <= flint.fmpq(b.numerator, b.denominator) for i, b in enumerate(self.h))

    def contains(self, x: Sequence[Any]) -> bool:
        self._check_direction(x)
        if self._exact and all(is_exact_number(v) for v in x):
            return self._feasible(qvec(x))
        xf = np.array([float(v) for v in x])
        tol = 1e-9 * (1 + np.abs(self._hf))
        return bool(np.all(self._Hf @ xf <= self._hf + tol))

    # ----------------------------------------------------------------- emptiness, interior
    def interior_point(self) -> InteriorPoint:
        """A Chebyshev-type centre for the ∞-norm: max r s.t. H_i x + r‖H_i‖₁ ≤ h_i.

        The float optimum is re-evaluated exactly (rational x); the returned margin is the
        exact radius at that x (it may be ≤ 0 when P has no interior).

        Raises
        ------
        EmptySetError
            with ``.farkas`` set to a verified certificate y ≥ 0, Hᵀy = 0, hᵀy < 0.
        """
        n = self._n
        if self.rows == 0:
            return InteriorPoint(tuple(Fraction(0) for _ in range(n)) if self._exact else (0.0,) * n, float("inf"))
        norms = np.abs(self._Hf).sum(axis=1)
        s = self._scale
        A = np.hstack([self._Hf / s[:, None], (norms / s)[:, None]])
        b = self._hf / s
        cap = 1.0 + float(np.abs(self._hf).max())
        A = np.vstack([A, np.r_[np.zeros(n), 1.0]])
        b = np.r_[b, cap]
        lp = maximize(np.r_[np.zeros(n), 1.0], A, b)
        if lp.status is LPStatus.INFEASIBLE:  # only a zero row with a negative bound does this
            err = EmptySetError("the polytope is empty")
            err.farkas = self._farkas() if self._exact else None  # type: ignore[attr-defined]
            raise err
        if lp.status is not LPStatus.OPTIMAL or lp.x is None:
            raise VerificationError(f"interior-point LP failed: {lp.message}")
        x = lp.x[:n]
        if not self._exact:
            with np.errstate(divide="ignore", invalid="ignore"):
                radii = np.where(norms > 0, (self._hf - self._Hf @ x) / np.where(norms > 0, norms, 1), np.inf)
            return InteriorPoint(tuple(float(v) for v in x), float(radii.min()))
        xq = tuple(to_q(v) for v in x)
        short = tuple(Fraction(v).limit_denominator(10**6) for v in xq)
        margin, m_short = self.margin_at(xq), self.margin_at(short)
        if m_short >= margin or (m_short > 0 and m_short >= margin / 2):
            xq, margin = short, m_short  # a readable point, nearly as deep
        if margin < 0:
            w = self._farkas()
            if w is not None:
                err = EmptySetError("the polytope is empty")
                err.farkas = w  # type: ignore[attr-defined]
                raise err
        return InteriorPoint(xq, margin)

    def margin_at(self, x: Sequence[Fraction]) -> Fraction:
        """Exact radius min_i (h_i − H_i x)/‖H_i‖₁ of an ∞-ball around x inside P
        (zero rows count only through their sign)."""
        best: Fraction | None = None
        for r, b in zip(self.H, self.h, strict=True):
            norm = sum((abs(v) for v in r), Fraction(0))
            if norm == 0:
                if b < 0:
                    return Fraction(-1)
                continue
            val = (b - dot(r, x)) / norm
            best = val if best is None or val < best else best
        return best if best is not None else Fraction(10**9)

    def _farkas(self) -> DualWitness | None:
        """A verified Farkas certificate of emptiness: y ≥ 0, Hᵀy = 0, hᵀy < 0."""
        n = self._n
        # max t s.t. Hx + t·1 ≤ h, t ≤ 1: optimum t* < 0 iff P is empty, and its dual is Farkas
        A = [list(r) + [Fraction(1)] for r in self.H] + [[Fraction(0)] * n + [Fraction(1)]]
        b = list(self.h) + [Fraction(1)]
        a = [Fraction(0)] * n + [Fraction(1)]
        Af = np.array([[float(v) for v in r] for r in A])
        lp = maximize(np.array([float(v) for v in a]), Af, np.array([float(v) for v in b]))
        if lp.status is not LPStatus.OPTIMAL:
            return None
        w = rebuild_dual(A, b, a, lp)
        if w is None or w.bound >= 0:
            return None
        y = {i: v for i, v in w.y.items() if i < self.rows}
        farkas = DualWitness(y, sum((v * self.h[i] for i, v in y.items()), Fraction(0)))
        zero = [Fraction(0)] * n
        return farkas if verify_dual(self.H, self.h, zero, farkas) and farkas.bound < 0 else None

    def is_empty(self) -> bool:
        """Emptiness; for exact data either an interior/boundary point or a Farkas
        certificate is verified (otherwise VerificationError)."""
        if self.rows == 0:
            return False
        if not self._exact:
            lp = maximize(np.zeros(self._n), self._Hf, self._hf)
            if lp.status is LPStatus.INFEASIBLE:
                return True
            if lp.status is LPStatus.OPTIMAL:
                return False
            raise VerificationError(f"feasibility LP failed: {lp.message}")
        try:
            ip = self.interior_point()
        except EmptySetError:
            return True
        if ip.margin >= 0:
            return False
        if self._farkas() is not None:
            return True
        # no interior; try a point of P directly from a feasibility LP's vertex
        lp = maximize(np.zeros(self._n), self._Hf, self._hf)
        if lp.status is LPStatus.OPTIMAL and lp.x is not None and self._feasible(tuple(to_q(v) for v in lp.x)):
            return False
        raise VerificationError("emptiness could not be decided exactly")

    def is_bounded(self) -> bool:
        """Bounded iff every ±e_k support is finite (exact dual witnesses for exact data)."""
        if self.rows == 0:
            return False
        for k in range(self._n):
            for sgn in (1, -1):
                d = [0] * self._n
                d[k] = sgn
                try:
                    if self._exact:
                        self.support_bound(d)
                    else:
                        self.support(d)
                except UnboundedError:
                    return False
        return True

    # ----------------------------------------------------------------- set operations
    def intersection(self, other: HPolytope) -> HPolytope:
        """P ∩ Q (rows stacked)."""
        self._same_dim(other)
        if self._exact and other._exact:
            return HPolytope(list(self.H) + list(other.H), list(self.h) + list(other.h))
        return HPolytope(np.vstack([self._Hf, other._Hf]), np.r_[self._hf, other._hf])

    def cartesian_product(self, other: HPolytope) -> HPolytope:
        """P × Q ⊂ R^{n+m}."""
        n, m = self._n, other._n
        if self._exact and other._exact:
            z = Fraction(0)
            H = [list(r) + [z] * m for r in self.H] + [[z] * n + list(r) for r in other.H]
            return HPolytope(H, list(self.h) + list(other.h))
        Hf = np.block([[self._Hf, np.zeros((self.rows, m))], [np.zeros((other.rows, n)), other._Hf]])
        return HPolytope(Hf, np.r_[self._hf, other._hf])

    def affine_preimage(self, M: Sequence[Sequence[Any]] | np.ndarray) -> HPolytope:
        """{x : Mx ∈ P} = {x : (HM)x ≤ h} (exact for exact M)."""
        Mrows = [list(r) for r in M]
        if len(Mrows) != self._n:
            raise SetError(f"M has {len(Mrows)} rows; P lives in R^{self._n}")
        if self._exact and all(is_exact_number(v) for r in Mrows for v in r):
            Mq = [qvec(r) for r in Mrows]
            cols = len(Mq[0])
            H = [[sum((r[i] * Mq[i][j] for i in range(self._n)), Fraction(0)) for j in range(cols)] for r in self.H]
            return HPolytope(H, list(self.h), dim=cols)
        return HPolytope(self._Hf @ np.array(Mrows, dtype=float), self._hf, dim=len(Mrows[0]))

    def pontryagin_difference(self, other: ConvexSet) -> HPolytope:
        """P ⊖ Q = {x : x + Q ⊆ P} = {x : H_i x ≤ h_i − h_Q(H_i)} (support-function rule;
        exact when Q's support values are)."""
        self._same_dim(other)
        if self._exact and other.exact:
            return HPolytope(list(self.H), [b - to_q(other.support(r)) for r, b in zip(self.H, self.h, strict=True)])
        return HPolytope(
            self._Hf, np.array([b - float(other.support(list(r))) for r, b in zip(self._Hf, self._hf, strict=True)])
        )

    def concretize(self) -> HPolytope:
        """Already concrete: the polytope itself."""
        return self

    def minkowski_sum_concrete(self, other: HPolytope) -> HPolytope:
        """P ⊕ Q through vertices (low dimension only; both bounded)."""
        self._same_dim(other)
        V = [tuple(a + b for a, b in zip(u, v, strict=True)) for u in self.vertices() for v in other.vertices()]
        return HPolytope.from_vertices(V).remove_redundancy_fast()

    def is_subset(self, other: HPolytope) -> Containment:
        """P ⊆ Y, with dual witnesses for every row of Y when it holds and a point of P
        outside Y when it does not (exact data: both verified exactly)."""
        self._same_dim(other)
        witnesses: list[Any] = []
        for j in range(other.rows):
            g, b = other.H[j], other.h[j]
            if self._exact and other._exact:
                cert = self.support_certificate(list(g))
                if cert.value > b:
                    return Containment(False, (), cert.x, j)
                witnesses.append(cert.dual)
            else:
                val = self.support(list(g))
                if val > float(b) + 1e-9 * (1 + abs(float(b))):
                    lp = self._solve(list(g))
                    return Containment(False, (), tuple(float(v) for v in lp.x), j)
                witnesses.append(val)
        return Containment(True, tuple(witnesses))

    def _same_dim(self, other: ConvexSet) -> None:
        if other.dim != self._n:
            raise SetError(f"dimensions differ: R^{self._n} and R^{other.dim}")

    # ----------------------------------------------------------------- redundancy
    def remove_redundancy(self) -> HPolytope:
        """The same set with redundant rows dropped; a row is dropped only with an exact
        dual witness over the rows kept at that moment (float data: LP tolerance 1e-9).
        The proof is in :attr:`redundancy`."""
        return self._remove(exact=self._exact)

    def remove_redundancy_fast(self) -> HPolytope:
        """Float-LP redundancy removal (no proofs) — for plotting and vertex output."""
        return self._remove(exact=False)

    def _remove(self, *, exact: bool) -> HPolytope:
        if self.rows == 0:
            return self
        if self.is_empty():
            raise EmptySetError("redundancy removal of an empty polytope")
        keep = list(range(self.rows))
        witnesses: dict[int, DualWitness] = {}
        dropped: list[int] = []
        s = self._scale
        Hs, hs = self._Hf / s[:, None], self._hf / s
        for i in range(self.rows):
            others = [k for k in keep if k != i]
            row = self.H[i]
            if all(float(v) == 0 for v in row) and not any(v != 0 for v in row):
                keep.remove(i)
                dropped.append(i)
                if exact:
                    witnesses[i] = DualWitness({}, Fraction(0))
                continue
            if not others:
                continue
            lp = maximize(Hs[i], Hs[others], hs[others])
            if lp.status is not LPStatus.OPTIMAL or lp.value is None:
                continue
            if exact:
                subH = [self.H[k] for k in others]
                subh = [self.h[k] for k in others]
                from sets._lp import LPResult

                mapped = LPResult(lp.status, lp.x, lp.value, lp.duals, lp.active, lp.message)
                w = rebuild_dual(subH, subh, list(row), mapped, row_scale=s[others])
                if w is None or w.bound > self.h[i]:
                    continue
                witnesses[i] = DualWitness({others[k]: v for k, v in w.y.items()}, w.bound)
            elif lp.value > hs[i] + 1e-9 * (1 + abs(hs[i])):
                continue
            keep.remove(i)
            dropped.append(i)
        if self._exact:
            out = HPolytope([self.H[k] for k in keep], [self.h[k] for k in keep], dim=self._n)
        else:
            out = HPolytope(self._Hf[keep], self._hf[keep], dim=self._n)
        out.redundancy = Redundancy(tuple(keep), tuple(dropped), witnesses)
        return out

    # ----------------------------------------------------------------- vertices (pycddlib)
    def vertices(self) -> list[tuple[Number, ...]]:
        """Vertices by pycddlib (exact GMP arithmetic for exact data); low dimension only.

        Raises
        ------
        UnboundedError
            If the polytope has rays or lines.
        """
        import cdd

        if self.rows == 0:
            raise UnboundedError("the whole space has no vertices")
        rows = [[b] + [-v for v in r] for r, b in zip(self.H, self.h, strict=True)]
        if self._exact:
            import cdd.gmp as cg

            mat_q = cg.matrix_from_array(rows, rep_type=cdd.RepType.INEQUALITY)
            gen: Any = cg.copy_generators(cg.polyhedron_from_matrix(mat_q))
        else:
            mat_f = cdd.matrix_from_array([[float(v) for v in r] for r in rows], rep_type=cdd.RepType.INEQUALITY)
            gen = cdd.copy_generators(cdd.polyhedron_from_matrix(mat_f))
        verts = []
        for g in gen.array:
            if g[0] == 0 or gen.lin_set:
                raise UnboundedError("the polytope is unbounded (it has rays)")
            verts.append(tuple(Fraction(v) if self._exact else float(v) for v in g[1:]))
        return verts

    @classmethod
    def from_vertices(cls, V: Sequence[Sequence[Any]]) -> HPolytope:
        """The convex hull of points, by pycddlib (exact when every coordinate is exact)."""
        import cdd

        if not V:
            raise SetError("the hull of no points is empty; give at least one vertex")
        exact = all(is_exact_number(v) for p in V for v in p)
        n = len(V[0])
        rows = [[1] + list(p) for p in V]
        if exact:
            import cdd.gmp as cg

            mat_q = cg.matrix_from_array([[to_q(v) for v in r] for r in rows], rep_type=cdd.RepType.GENERATOR)
            ineq: Any = cg.copy_inequalities(cg.polyhedron_from_matrix(mat_q))
        else:
            mat_f = cdd.matrix_from_array([[float(v) for v in r] for r in rows], rep_type=cdd.RepType.GENERATOR)
            ineq = cdd.copy_inequalities(cdd.polyhedron_from_matrix(mat_f))
        H: list[list[Any]] = []
        h: list[Any] = []
        conv = Fraction if exact else float
        for k, r in enumerate(ineq.array):  # b + a·x ≥ 0  ⇔  −a·x ≤ b
            b, a = conv(r[0]), [conv(-v) for v in r[1:]]
            H.append(a)
            h.append(b)
            if k in ineq.lin_set:  # equality: add the opposite inequality
                H.append([-v for v in a])
                h.append(-b)
        return cls(H, h, dim=n)

    def project_2d(self, i: int, j: int, *, directions: int = 64) -> np.ndarray:
        """Points outlining the projection onto coordinates (i, j), from support
        maximisers (float; for plotting)."""
        pts = []
        for t in np.linspace(0, 2 * np.pi, directions, endpoint=False):
            d = np.zeros(self._n)
            d[i], d[j] = np.cos(t), np.sin(t)
            lp = self._solve(list(d))
            if lp.status is LPStatus.OPTIMAL and lp.x is not None:
                pts.append((lp.x[i], lp.x[j]))
        return np.array(pts)
