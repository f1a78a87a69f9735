"""Invariant sets: the maximal admissible set (Gilbert & Tan 1991, with a sound stop for
shrinking constraint sequences), the ε-outer approximation of the minimal RPI set
(Raković, Kerrigan, Kouramas & Mayne 2005) and reach-set support sums.

Everything here is exact: matrices are rational, every "this constraint is implied" is an
LP-duality witness verified over Q, and float LPs only decide where to look.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import flint

from sets._errors import SetError, UnboundedError, VerificationError
from sets._exact import qmat, to_q
from sets.base import ConvexSet
from sets.hpolytope import HPolytope
from sets.witness import DualWitness, verify_dual

__all__ = [
    "AdmissibleSet",
    "ImpliedRow",
    "maximal_admissible_set",
    "RPIOuterBound",
    "mrpi_outer_bound",
    "reach_support_sum",
    "matrix_powers",
]

Mat = tuple[tuple[Fraction, ...], ...]


def _fmpq(a: Sequence[Sequence[Fraction]]) -> Any:
    return flint.fmpq_mat(len(a), len(a[0]), [flint.fmpq(v.numerator, v.denominator) for r in a for v in r])


def _from_fmpq(m: Any) -> Mat:
    return tuple(tuple(Fraction(int(m[i, j].p), int(m[i, j].q)) for j in range(m.ncols())) for i in range(m.nrows()))


def _matmul(a: Mat, b: Mat) -> Mat:
    """Exact product (FLINT)."""
    return _from_fmpq(_fmpq(a) * _fmpq(b))


def _transpose_vec(M: Mat, d: Sequence[Fraction]) -> list[Fraction]:
    """Mᵀd."""
    return [sum((M[i][j] * d[i] for i in range(len(M))), Fraction(0)) for j in range(len(M[0]))]


def matrix_powers(Phi: Mat, count: int) -> list[Mat]:
    """[I, Φ, Φ², …, Φ^{count−1}] exactly."""
    n = len(Phi)
    eye: Mat = tuple(tuple(Fraction(int(i == j)) for j in range(n)) for i in range(n))
    out = [eye]
    for _ in range(count - 1):
        out.append(_matmul(out[-1], Phi))
    return out


@dataclass(frozen=True, slots=True)
class ImpliedRow:
    """The constraint vᵀx ≤ bound of step ``step`` holds on the set: ``witness`` is a dual
    witness over the set's rows with witness.bound ≤ bound."""

    step: int
    row: int
    vector: tuple[Fraction, ...]
    bound: Fraction
    witness: DualWitness


def _record(step: int, rows: list[list[Fraction]], rhs: list[Fraction], ws: list[DualWitness]) -> list[ImpliedRow]:
    return [ImpliedRow(step, k, tuple(r), b, w) for k, (r, b, w) in enumerate(zip(rows, rhs, ws, strict=True))]


@dataclass(frozen=True, slots=True)
class AdmissibleSet:
    """O = {x : CΦᵗx ∈ Y_t, t = 0..index}, with the proof that every later constraint is
    implied.

    Attributes
    ----------
    polytope : HPolytope
        All rows for t = 0..index (no redundancy removal).
    index : int
        The determination index t*: the smallest t for which the rows up to t imply all
        later ones (smallest among the indices tried, and proved minimal by
        ``minimality`` when that is not None).
    implied : list of ImpliedRow
        Exact dual witnesses over ``polytope``'s rows proving that each listed constraint
        (its vector and bound are stored) holds on the set.  For a constant Y these are the rows
        of step index + 1; for a shrinking sequence they are the rows of the limit set's
        admissible set mapped by Φ^{index+1} (see ``method``).
    minimality : tuple or None
        An exact point of the rows up to index − 1 that violates a row of step index.
    method : str
    limit_set : AdmissibleSet or None
        The constant-Y admissible set used by the limit-set argument.
    """

    polytope: HPolytope
    index: int
    implied: list[ImpliedRow] = field(repr=False)
    minimality: tuple[Fraction, ...] | None
    method: str
    limit_set: AdmissibleSet | None = field(default=None, repr=False)

    def verify(self) -> bool:
        """Re-check every recorded proof exactly: each implied row's dual witness, and the
        minimality point (it satisfies the rows before the last step and violates one of
        the last step's rows)."""
        P = self.polytope
        if not all(verify_dual(P.H, P.h, r.vector, r.witness, r.bound) for r in self.implied):
            return False
        if self.minimality is not None:
            k = self.rows_per_step if self.limit_set is None else None
            if k is not None:
                cut = P.rows - k
                before = HPolytope(list(P.H[:cut]), list(P.h[:cut]), dim=P.dim) if cut else None
                if before is not None and not before.contains(self.minimality):
                    return False
                if P.contains(self.minimality):
                    return False
        return self.limit_set.verify() if self.limit_set is not None else True

    @property
    def rows_per_step(self) -> int:
        """Rows added per step (constant Y)."""
        return self.polytope.rows // (self.index + 1)


def _step_rows(CPt: Any, Y: HPolytope) -> tuple[list[list[Fraction]], list[Fraction]]:
    """Rows of {x : C Φᵗ x ∈ Y} = {x : G C Φᵗ x ≤ g} (CPt an fmpq_mat)."""
    return [list(r) for r in _from_fmpq(_fmpq(Y.H) * CPt)], list(Y.h)


def _session(P: HPolytope) -> Any:
    """A warm-started LP session over P's rows, scaled as P scales them for its LPs."""
    from sets.session import LPSession

    sess = LPSession(P.dim)
    sc = P._scale
    sess.add_rows(P._Hf / sc[:, None], P._hf / sc)
    return sess


def _basis_dual(P: HPolytope, r: list[Fraction], active: tuple[int, ...]) -> DualWitness | None:
    """The exact multipliers of an optimal basis (n tight rows): y with H_Bᵀy = r, kept
    when y ≥ 0 (then yᵀh_B bounds max rᵀx on P, whatever the basis' vertex).  One n×n
    solve, where rebuilding from scratch checks the vertex against every row first."""
    from sets._exact import _fmpq_mat

    n = P.dim
    if len(active) != n:
        return None
    B = list(active)
    Hrows = P._Hq_rows
    try:
        HB = flint.fmpq_mat(n, n, [v for i in B for v in Hrows[i]])
        y = HB.transpose().solve(_fmpq_mat([[v] for v in r]))
    except ZeroDivisionError:
        return None
    ys = {B[k]: Fraction(int(y[k, 0].p), int(y[k, 0].q)) for k in range(n)}
    if any(v < 0 for v in ys.values()):
        return None
    ys = {i: v for i, v in ys.items() if v != 0}
    w = DualWitness(ys, sum((v * P.h[i] for i, v in ys.items()), Fraction(0)))
    return w if verify_dual(P.H, P.h, r, w, rows_q=Hrows) else None


def _dot(r: Sequence[Fraction], x: Sequence[Fraction]) -> Fraction:
    return sum((a * v for a, v in zip(r, x, strict=True)), Fraction(0))


def _pulled_inside(P: HPolytope, xf: Any) -> tuple[Fraction, ...] | None:
    """A float point made an exact point of P by scaling it towards 0: x = μ·x̃ with x̃ the
    float point read exactly and μ = min(1, min_i h_i/(H x̃)_i over (H x̃)_i > 0), the
    largest factor with H(μx̃) ≤ h.  Needs h > 0 (0 inside P), else None.  One exact
    product with H, where an exact vertex costs a basis solve and a rank search."""
    import flint

    if any(v <= 0 for v in P.h):
        return None
    xr = [Fraction(float(v)) for v in xf]
    Hx = P._Hq * flint.fmpq_mat(len(xr), 1, [flint.fmpq(v.numerator, v.denominator) for v in xr])
    mu = Fraction(1)
    for i, b in enumerate(P.h):
        hx = Hx[i, 0]
        if hx > 0:
            ratio = Fraction(b) / Fraction(int(hx.p), int(hx.q))
            if ratio < mu:
                mu = ratio
    return tuple(mu * v for v in xr)


def _as_lp(res: Any) -> Any:
    from sets._lp import LPResult

    return LPResult(res.status, res.x, res.value, res.duals, res.active, "")


WARM_ROWS = 256
"""From this many rows on, the rows proved implied share one warm-started LP session (at
3200 rows: 64 LPs in 4 s instead of 12 s) and the minimality point is the float search's
own cutting point pulled exactly inside (no LP per row of the last step); below, each LP
starts afresh and the minimality point comes from LPs, as the exact loop without the
search finds them (cheap there, and the witnesses and the point are then exactly that
loop's)."""


def _implied(P: HPolytope, rows: list[list[Fraction]], rhs: list[Fraction]) -> list[DualWitness] | None:
    """Exact witnesses that every row holds on P, or None at the first row that cannot be
    proved (float LP first; exact rebuild only where floats say it holds).

    On a polytope of WARM_ROWS rows or more the LPs share one warm-started session
    (:class:`sets.session.LPSession`: the dual form, one basis of size dim however many
    rows P has, each new objective a change of its right-hand side); smaller ones are
    solved afresh, each from its own start.  The multipliers of the LP's optimal basis are tried first
    (:func:`_basis_dual`): when they are nonnegative they are exactly the witness
    :func:`sets.witness.rebuild_dual` returns (its exact pivots start from them, and its
    first candidate is that basis), so the check of the basis' vertex against every row of
    P is saved."""
    import numpy as np

    from sets._lp import LPStatus, maximize
    from sets.witness import rebuild_dual

    sess = None
    s = P._scale
    out = []
    for r, b in zip(rows, rhs, strict=True):
        if all(v == 0 for v in r):
            if b < 0:
                return None
            out.append(DualWitness({}, Fraction(0)))
            continue
        rf = np.array([float(v) for v in r])
        if P.rows >= WARM_ROWS:
            sess = sess or _session(P)
            lp: Any = sess.maximize(rf)
        else:
            lp = maximize(rf, P._Hf / s[:, None], P._hf / s)
        if lp.status is not LPStatus.OPTIMAL or lp.value is None:
            return None
        if lp.value > float(b) + 1e-7 * (1 + abs(float(b))):
            return None
        w = _basis_dual(P, r, lp.active)
        if w is None:
            w = rebuild_dual(P.H, P.h, r, lp if P.rows < WARM_ROWS else _as_lp(lp), row_scale=s, Hq=P._Hq)
        if w is None or w.bound > b:
            return None
        out.append(w)
    return out


def _violator(P: HPolytope, rows: list[list[Fraction]], rhs: list[Fraction]) -> tuple[Fraction, ...] | None:
    """An exact point of P violating one of the rows, if the LPs find one.  Float LPs rank
    the rows by violation; only the most violated few are certified exactly: first the
    float maximiser pulled exactly inside P (:func:`_pulled_inside`), then the exact vertex
    of the float optimal basis, then an exact maximiser over P capped by the row."""
    import numpy as np

    from sets._lp import LPStatus, maximize
    from sets.witness import primal_vertex

    s = P._scale
    Hs, hs = P._Hf / s[:, None], P._hf / s
    sess = _session(P) if rows else None
    scored = []
    bases: dict[int, tuple[int, ...]] = {}
    points: dict[int, Any] = {}
    for k, (r, b) in enumerate(zip(rows, rhs, strict=True)):
        rf = np.array([float(v) for v in r])
        assert sess is not None
        res = sess.maximize(rf)
        if res.status is LPStatus.OPTIMAL and res.value is not None:
            scored.append((res.value - float(b), k))
            bases[k] = res.active
            if res.x is not None:
                points[k] = res.x
            continue
        # cap the row at b + 1 so the LP is bounded even when P is unbounded along r
        lp = maximize(rf, np.vstack([Hs, rf]), np.r_[hs, float(b) + 1])
        if lp.status is LPStatus.OPTIMAL and lp.value is not None:
            scored.append((lp.value - float(b), k))
    for _gap, k in sorted(scored, reverse=True)[:3]:
        r, b = rows[k], rhs[k]
        if k in points:
            x = _pulled_inside(P, points[k])
            if x is not None and _dot(r, x) > b and P.contains(x):
                return x
        if len(bases.get(k, ())) == P.dim:
            x = primal_vertex(P.H, P.h, bases[k])
            if x is not None and _dot(r, x) > b and P.contains(x):
                return x
        capped = HPolytope(list(P.H) + [list(r)], list(P.h) + [b + 1], dim=P.dim)
        try:
            cert = capped.support_certificate(r)
        except (VerificationError, UnboundedError):
            continue
        if cert.value > b and P.contains(cert.x):
            return cert.x
    return None


def maximal_admissible_set(
    Phi: Sequence[Sequence[Any]],
    C: Sequence[Sequence[Any]],
    Y: ConvexSet | Callable[[int], HPolytope],
    *,
    limit: HPolytope | None = None,
    max_steps: int = 500,
    progress: Callable[[int, int], None] | None = None,
    search: bool = True,
) -> AdmissibleSet:
    """The maximal admissible set O∞ = {x : CΦᵗx ∈ Y_t for all t ≥ 0} of x⁺ = Φx.

    Parameters
    ----------
    Phi : n×n rational matrix
    C : p×n rational matrix
    Y : ConvexSet or callable
        One set in R^p with a concrete polytope form (an HPolytope, a Box, a lazy sum; constant
        constraints, Gilbert & Tan 1991), or t ↦ Y_t, a
        nested shrinking sequence Y_0 ⊇ Y_1 ⊇ …
    limit : HPolytope, required with a sequence
        A polytope with limit ⊆ Y_t for every t (e.g. U ⊖ (L⊗K)R̄∞ with R̄∞ ⊇ R∞).
        It is the caller's claim; mascert's tube certificates prove it separately.
    max_steps : int
        Give up (VerificationError) beyond this index.
    search : bool
        For a constant Y, find the determination index first by the float Gilbert–Tan
        search (:func:`sets.admissible_search`: warm-started float LPs, a pool of known
        points so that a cutting step costs no LP), then prove it exactly: the exact
        stopping test below runs from that index on, not at every step before it.  The
        search proves nothing; if its index does not pass the exact test the loop goes
        on exactly from there, and if it is not minimal the index is lowered exactly.

    Stopping rules (both sound):

    * constant Y — stop at the first t whose step-(t+1) rows are all implied by the rows up
      to t (exact dual witnesses); then O_t = O_{t+1} and by induction O_t = O∞.
    * sequence — let O'∞ be the admissible set of the constant ``limit``.  If
      Φ^{t+1} O_t ⊆ O'∞ (exact witnesses, row by row), every x ∈ O_t has
      CΦ^{t+1+s}x ∈ limit ⊆ Y_{t+1+s} for all s ≥ 0, so O_t = O∞.  The index is then
      lowered while the step-t rows are implied by the rows before them.

    The next-step-redundancy test alone is *not* sound for shrinking sequences (a later,
    tighter Y_t can still cut the set), and tolerance-based set comparisons are never used.
    """
    Phi_q = qmat([list(r) for r in Phi])
    C_q = qmat([list(r) for r in C])
    n = len(Phi_q)
    if any(len(r) != n for r in Phi_q) or any(len(r) != n for r in C_q):
        raise SetError(f"Phi must be square and C must have {n} columns")
    # a Box, a lazy sum, …: constant constraints, as their concrete polytope
    Yc: HPolytope | Callable[[int], HPolytope] = Y.concretize() if isinstance(Y, ConvexSet) else Y
    constant = isinstance(Yc, HPolytope)
    if not constant and limit is None:
        raise SetError("a shrinking constraint sequence needs limit= (a polytope inside every Y_t)")

    def Yt(t: int) -> HPolytope:
        y = Yc if isinstance(Yc, HPolytope) else Yc(t)
        if not y.exact or y.dim != len(C_q):
            raise SetError(f"Y_{t} must be an exact polytope in R^{len(C_q)}")
        return y

    limit_set: AdmissibleSet | None = None
    if not constant:
        assert limit is not None
        limit_set = maximal_admissible_set(Phi_q, C_q, limit, max_steps=max_steps)
    start, hint = _searched_index(Phi_q, C_q, Yt(0), max_steps) if constant and search else (0, None)
    rows: list[list[Fraction]] = []
    rhs: list[Fraction] = []
    step_slices: list[tuple[int, int]] = []
    CPt = _fmpq(C_q)
    Phi_f = _fmpq(Phi_q)
    Phi_pow = _fmpq(matrix_powers(Phi_q, 1)[0])  # Φ^t, advanced in the sequence branch
    F_limit = _fmpq(limit_set.polytope.H) if limit_set is not None else None
    for t in range(max_steps + 1):
        r, b = _step_rows(CPt, Yt(t))
        step_slices.append((len(rows), len(rows) + len(r)))
        rows += r
        rhs += b
        if progress:
            progress(t, len(rows))
        CPt = CPt * Phi_f
        if constant and t < start:
            continue  # the float search says the set is not determined before ``start``
        P = HPolytope(rows, rhs, dim=n)
        if constant:
            nr, nb = _step_rows(CPt, Yt(t + 1))
            w = _implied(P, nr, nb)
            if w is None:
                continue
            implied = _record(t + 1, nr, nb, w)
            index = t
            method = "Gilbert–Tan: every step-(t*+1) row is implied (exact dual witnesses)"
        else:
            assert limit_set is not None
            # rows of Φ^{t+1} O_t ⊆ O'∞  ⇔  F Φ^{t+1} x ≤ f on O_t
            Phi_pow = Phi_pow * Phi_f  # Φ^{t+1}
            lp_rows = [list(r) for r in _from_fmpq(F_limit * Phi_pow)]
            w = _implied(P, lp_rows, list(limit_set.polytope.h))
            if w is None:
                continue
            implied = _record(t + 1, lp_rows, list(limit_set.polytope.h), w)
            index = t
            method = "limit set: Φ^{t*+1}·O_{t*} ⊆ O∞(limit) (exact dual witnesses), then minimal index by redundancy"
            # lower the index while the step-t rows are implied by the rows before them
            while index > 0:
                lo, hi = step_slices[index]
                before = HPolytope(rows[:lo], rhs[:lo], dim=n)
                if _implied(before, rows[lo:hi], rhs[lo:hi]) is None:
                    break
                index -= 1
            if index < t:
                # re-prove the tail for the lower index with its own polytope; if a witness
                # cannot be rebuilt there, keep the (proved) higher index t instead
                cut = step_slices[index][1]
                P_low = HPolytope(rows[:cut], rhs[:cut], dim=n)
                tail: list[ImpliedRow] | None = []
                for s_ in range(index + 1, t + 1):
                    lo, hi = step_slices[s_]
                    ws = _implied(P_low, rows[lo:hi], rhs[lo:hi])
                    if ws is None:
                        tail = None
                        break
                    tail += _record(s_, rows[lo:hi], rhs[lo:hi], ws)  # type: ignore[operator]
                wl = _implied(P_low, lp_rows, list(limit_set.polytope.h)) if tail is not None else None
                if tail is None or wl is None:
                    index = t
                    method += " (the lower index could not be re-proved; the proved index is kept)"
                else:
                    implied = tail + _record(t + 1, lp_rows, list(limit_set.polytope.h), wl)
                    P = P_low
        minimality = None
        if index > 0:
            lo, hi = step_slices[index]
            fast = index == start and P.rows >= WARM_ROWS
            minimality = _cut_point(P, lo, rows[lo:hi], rhs[lo:hi], hint) if fast and hint is not None else None
            if minimality is None:
                minimality = _violator(HPolytope(rows[:lo], rhs[:lo], dim=n), rows[lo:hi], rhs[lo:hi])
        if constant and minimality is None and index > 0 and start > 0:
            # no exact point shows the searched index minimal: if the rows before it already
            # imply its step's rows, the exact loop stops earlier, so run it from the start
            # (O_t = O∞ for some t < index would make the step-index rows implied by
            # O_{index−1}; when they are not, the index is the one the exact loop finds)
            lo, hi = step_slices[index]
            if _implied(HPolytope(rows[:lo], rhs[:lo], dim=n), rows[lo:hi], rhs[lo:hi]) is not None:
                assert isinstance(Yc, HPolytope)
                return _lowered(Phi_q, C_q, Yc, index, max_steps, progress)
        cut = step_slices[index][1]
        P = HPolytope(rows[:cut], rhs[:cut], dim=n)
        return AdmissibleSet(P, index, implied, minimality, method, limit_set)
    raise VerificationError(f"no proof of finite determination within {max_steps} steps")


def _searched_index(Phi: Mat, C: Mat, Y: HPolytope, max_steps: int) -> tuple[int, tuple[Any, int] | None]:
    """The determination index the float Gilbert–Tan search finds for the constant Y, or
    0 (start the exact loop at the beginning) when the search does not end by redundancy;
    with the search's float point showing that the index's step cuts (the point and the
    row's position within its step), when it has one."""
    import numpy as np

    from sets.admissible_search import admissible_search

    G = np.array([[float(v) for v in r] for r in Y.H])
    g = np.array([float(v) for v in Y.h])
    out = G @ np.array([[float(v) for v in r] for r in C])
    found = admissible_search(np.array([[float(v) for v in r] for r in Phi]), out, lambda _j: g, max_steps=max_steps)
    if found.stopped != "redundant":
        return 0, None
    return found.index, ((found.cut[0], found.cut[2]) if found.cut is not None else None)


def _cut_point(
    P: HPolytope, lo: int, rows: list[list[Fraction]], rhs: list[Fraction], hint: tuple[Any, int]
) -> tuple[Fraction, ...] | None:
    """The search's float point pulled exactly inside the first ``lo`` rows of P (scaled
    towards 0, :func:`_pulled_inside`), kept when it violates the hinted row of the next
    step exactly: the minimality point without an LP.  None otherwise."""
    xf, k = hint
    if not 0 <= k < len(rows) or lo == 0 or any(v <= 0 for v in P.h[:lo]):
        return None
    xr = [Fraction(float(v)) for v in xf]
    Hx = (P._Hq * flint.fmpq_mat(len(xr), 1, [flint.fmpq(v.numerator, v.denominator) for v in xr])).entries()
    mu = Fraction(1)
    for i in range(lo):
        hx = Hx[i]
        if hx > 0:
            ratio = P.h[i] / Fraction(int(hx.p), int(hx.q))
            mu = min(mu, ratio)
    x = tuple(mu * v for v in xr)
    return x if _dot(rows[k], x) > rhs[k] else None


def _lowered(
    Phi: Mat, C: Mat, Y: HPolytope, index: int, max_steps: int, progress: Callable[[int, int], None] | None
) -> AdmissibleSet:
    """The exact loop from the start, when the searched index proved to be an upper bound
    that no exact point shows minimal (rare: a float cut of a step that is exactly
    redundant)."""
    return maximal_admissible_set(Phi, C, Y, max_steps=min(max_steps, index), progress=progress, search=False)


def reach_support_sum(maps: Sequence[Sequence[Sequence[Any]]], W: ConvexSet, d: Sequence[Any]) -> Fraction:
    """Σ_s h_W(M_sᵀ d), the support of ⊕_s M_s W along d (exact for exact W)."""
    dq = [to_q(v) for v in d]
    total = Fraction(0)
    for M in maps:
        Mq = qmat([list(r) for r in M])
        total += to_q(W.support(_transpose_vec(Mq, dq)))
    return total


@dataclass(frozen=True, slots=True)
class RPIOuterBound:
    """F(α, s) = (1 − α)⁻¹ ⊕_{i<s} Φⁱ W ⊇ F∞ (Raković et al. 2005, Theorem 1), with
    Φ^s W ⊆ α W proved by exact support values."""

    Phi: Mat = field(repr=False)
    W: ConvexSet = field(repr=False)
    s: int
    alpha: Fraction
    powers: list[Mat] = field(repr=False)

    def support(self, d: Sequence[Any]) -> Fraction:
        """An exact upper bound of h_{F∞}(d)."""
        return reach_support_sum(self.powers, self.W, d) / (1 - self.alpha)


def _alpha(Ps: Mat, W: HPolytope) -> Fraction:
    """Smallest α with Φ^s W ⊆ αW: max_j h_W((Φ^s)ᵀ f_j)/g_j (needs g > 0)."""
    return max(to_q(W.support(_transpose_vec(Ps, list(f)))) / g for f, g in zip(W.H, W.h, strict=True))


def mrpi_outer_bound(
    Phi: Sequence[Sequence[Any]], W: ConvexSet, *, epsilon: Any = Fraction(1, 100), max_s: int = 2000
) -> RPIOuterBound:
    """ε-outer approximation of the minimal robust positively invariant set of x⁺ = Φx + w,
    w ∈ W (0 in the interior of W).

    Choose the smallest s with α(s) < 1 and α/(1 − α)·max_j h_{F_s}(±e_j) ≤ ε, where
    F_s = ⊕_{i<s} Φⁱ W; then F∞ ⊆ F(α, s) ⊆ F∞ ⊕ B∞(ε) (Raković et al. 2005, Thm 3).
    """
    from sets.box import Box

    Phi_q = qmat([list(r) for r in Phi])
    n = len(Phi_q)
    WH = W.to_hpolytope() if isinstance(W, Box) else W
    if not isinstance(WH, HPolytope) or not WH.exact:
        raise SetError("W must be an exact Box or HPolytope")
    if any(g <= 0 for g in WH.h):
        raise SetError("0 must be in the interior of W (every h_i > 0)")
    eps = to_q(epsilon)
    powers = matrix_powers(Phi_q, 2)[:1]
    P = powers[0]
    for s in range(1, max_s + 1):
        P = _matmul(P, Phi_q)  # Φ^s
        alpha = _alpha(P, WH)
        if alpha < 1:
            ms = max(
                reach_support_sum(powers, W, [Fraction(sgn) if k == j else Fraction(0) for k in range(n)])
                for j in range(n)
                for sgn in (1, -1)
            )
            if alpha / (1 - alpha) * ms <= eps:
                return RPIOuterBound(Phi_q, W, s, alpha, list(powers))
        powers.append(P)
    raise VerificationError(f"α(s) < 1 with the ε test not reached within s = {max_s} (is Φ Schur?)")
