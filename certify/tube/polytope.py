"""A polytopic terminal set for the tube scheme: found in floats, proved exactly.

1. *Search.*  The Gilbert–Tan iteration (:func:`sets.admissible_search`) on the
   disagreement dynamics z⁺ = Φ_D z with the input rows G C_D and the tightened bounds
   ū_{N+j}, computed in floats with the disturbance inflated by a factor 1 + κ.  The
   inflation gives every row of (ii) a real slack (κ times its disturbance term), which
   absorbs the rounding below.  The search stops at the first step none of whose rows
   cut; then the kept rows of steps 0..j* form a set that is robustly invariant (the
   rows of step j* + 1, which invariance needs, are implied).
2. *Rounding.*  Each row (unit ∞-norm) is rounded to the grid 2^-B and written with
   integers: F = round(2^B·row), f = floor(2^B·bound).  No exact power Φ^t with growing
   denominators is built on the search path.
3. *Proof.*  A box around X_f = {Fz ≤ f} is proved by exact LP-basis multipliers; then
   (i) and (ii) are proved row by row with the search's float multipliers as safe bounds
   (:mod:`certify.trusted.tube.terminal`).  A row whose safe bound fails gets an exact
   LP-basis witness instead.

If the search finds a tightened bound ≤ 0, that bound is decided exactly: an exactly
negative ū_{N+j} means no nonempty terminal set with 0 inside satisfies (i) and (ii)
(every x in such a set keeps (L⊗K)Φ^j x ∈ U_{N+j}; at x = 0 that needs ū_{N+j} ≥ 0).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np

from certify.trusted.core.exact import format_rational
from certify.trusted.core.lp import basis_dual
from certify.trusted.tube.model import TubeModel, integer_rows, mat_to_rows
from certify.trusted.tube.states import state_rows
from certify.trusted.tube.terminal import box_from_bases, round_up, row_gaps
from certify.trusted.tube.tightening import support_increments
from sets._exact import independent_rows
from sets._lp import LPStatus
from sets.admissible_search import Implied, admissible_search
from sets.session import LPSession

__all__ = ["BITS", "KAPPAS", "PolytopeTerminal", "NegativeBound", "search_polytope", "prove_polytope", "float_model"]

BITS = 32
"""Rows are rounded to the grid 2^-BITS (after scaling to unit ∞-norm)."""

KAPPAS = (1e-2, 1e-3)
"""Disturbance inflations tried by the search, largest first."""


@dataclass(frozen=True)
class FloatModel:
    """Float copies of the tube model for the search (moderate sizes: dense)."""

    Phi: np.ndarray
    Phi_D: np.ndarray
    GLK: np.ndarray
    GCD: np.ndarray
    T: np.ndarray
    g: np.ndarray
    w_box: np.ndarray | None
    w_vertices: np.ndarray | None
    n: int
    EH: np.ndarray | None = None  # relative state rows (E⊗H), full coordinates
    SD: np.ndarray | None = None  # the same in disagreement coordinates
    h_rel: np.ndarray | None = None  # their bounds h_r, one per stacked row


def _f(m: Any) -> np.ndarray:
    return np.array(mat_to_rows(m), dtype=float)


def float_model(tm: TubeModel) -> FloatModel:
    """The float matrices of a tube model (with its relative state rows, if any)."""
    box = tm._w_box
    states: dict[str, Any] = {}
    if tm.state_rows_D is not None:
        from certify.tube.initial import float_state_rows

        rows, den = tm.state_rows_D
        EH, h_rel = float_state_rows(tm.s)
        states = {"EH": EH.toarray(), "SD": np.array(rows, dtype=float) / den, "h_rel": h_rel}
    return FloatModel(
        Phi=_f(tm.Phi),
        Phi_D=_f(tm.Phi_D),
        GLK=_f(tm.G * tm.LK),
        GCD=_f(tm.G * tm.C_D),
        T=_f(tm.T),
        g=np.array([float(v) for v in tm.g]),
        w_box=None if box is None else np.array([float(v) for v in box]),
        w_vertices=None if box is not None else np.array(tm.w_vertices, dtype=float),
        n=tm.n,
        **states,
    )


def _float_supports(fm: FloatModel, R: np.ndarray) -> np.ndarray:
    """h_W of every row of R (float)."""
    if fm.w_box is not None:
        return np.abs(R) @ fm.w_box
    assert fm.w_vertices is not None
    M = R.shape[1] // fm.n
    blocks = R.reshape(R.shape[0], M, fm.n)
    return np.einsum("rmc,vc->rmv", blocks, fm.w_vertices).max(axis=2).sum(axis=1)


@dataclass
class NegativeBound:
    """A tightened bound ū_{N+j} at or below zero (exact when ``exact`` is set)."""

    j: int
    row: int
    float_value: float
    exact: Fraction | None = None


@dataclass
class PolytopeTerminal:
    """A proved (or attempted) polytopic terminal set and its witnesses."""

    F: list[list[int]]
    f: list[int]
    index: int
    kappa: float
    box_bases: list[list[int]] = field(default_factory=list)
    box: list[Fraction] | None = None
    first: list[dict[str, Any]] = field(default_factory=list)
    rows: list[dict[str, Any]] = field(default_factory=list)
    first_ok: bool = False
    rows_ok: bool = False
    states: list[dict[str, Any]] = field(default_factory=list)
    states_ok: bool = True
    states_margin: Fraction | None = None
    failures: list[str] = field(default_factory=list)
    lps: int = 0
    float_F: np.ndarray | None = None
    float_f: np.ndarray | None = None

    def witness_set(self) -> dict[str, Any]:
        """The terminal set's part of the bundle."""
        return {"kind": "polytope", "scale_bits": BITS, "F": self.F, "f": self.f, "box": {"bases": self.box_bases}}


def search_polytope(
    tm: TubeModel, fm: FloatModel, *, max_steps: int = 400, progress: Callable[[str], None] | None = None
) -> tuple[Any, float] | NegativeBound | str:
    """The float search (largest inflation first): (searched set, κ), a bound ≤ 0, or why
    it failed."""
    say = progress or (lambda _m: None)
    N = tm.N
    reason = ""
    negative: NegativeBound | None = None
    # with a relative state bound its rows join the outputs (condition (iii), docs/theory.md §5.6)
    C = fm.GCD if fm.SD is None else np.vstack([fm.GCD, fm.SD])
    full = fm.GLK if fm.EH is None else np.vstack([fm.GLK, fm.EH])
    top = fm.g if fm.h_rel is None else np.concatenate([fm.g, fm.h_rel])
    for kappa in KAPPAS:
        sig = [np.zeros(top.size)]
        R = full.copy()

        def bounds(j: int, sig: list[np.ndarray] = sig, kappa: float = kappa) -> np.ndarray:
            nonlocal R
            while len(sig) <= N + j:
                sig.append(sig[-1] + (1 + kappa) * _float_supports(fm, R))
                R = R @ fm.Phi
            return np.asarray(top - sig[N + j])

        def tick(j: int, rows: int, kappa: float = kappa) -> None:
            if j % 10 == 0:
                say(f"terminal set search (κ = {kappa:g}): step {j}, {rows} rows")

        found = admissible_search(fm.Phi_D, C, bounds, max_steps=max_steps, progress=tick)
        if found.stopped == "redundant":
            return found, kappa
        if found.stopped == "empty":
            j = found.index + 1
            b = bounds(j)
            r = int(np.argmin(b))
            if r >= fm.g.size:  # a state row: no exact refutation of (i) from it, only the reason
                i, k, row = state_rows(tm.s)[r - fm.g.size]
                reason = (
                    f"the tightened relative bound, row {row + 1} for agents {i + 1} and {k + 1}, is {float(b[r]):.3g} ≤ 0 "
                    f"at step N + {j} (κ = {kappa:g}): the disturbance's reach by then exceeds the bound, so no polytope "
                    "keeps it beyond N"
                )
                continue
            negative = NegativeBound(j, r, float(b[r]))
            reason = f"the tightened bound of input row {r} at step N + {j} is {float(b[r]):.3g} ≤ 0 (κ = {kappa:g})"
            continue
        reason = f"the search did not stop within {max_steps} steps ({len(found.f)} rows)"
    if negative is not None:
        return _decide_negative(tm, negative)
    return reason


def _decide_negative(tm: TubeModel, nb: NegativeBound) -> NegativeBound | str:
    """The exact tightened bound of the offending row (one sparse exact product)."""
    t = tm.N + nb.j
    h = support_increments(tm.s, tm.K, t)
    sigma = sum((step[nb.row] for step in h), Fraction(0))
    nb.exact = tm.g[nb.row] - sigma
    if nb.exact < 0:
        return nb
    return (
        f"the float search lost the terminal set at step N + {nb.j} (bound {nb.float_value:.3g} with the inflation), "
        f"but the exact bound is {float(nb.exact):.3g} ≥ 0"
    )


class _ExactLP:
    """Float LPs over the rounded set, with exact basis multipliers."""

    def __init__(self, F: list[list[int]], f: list[int]) -> None:
        self.F, self.f = F, f
        self.session = LPSession(len(F[0]))
        self.session.add_rows(np.array(F, dtype=float) / 2**BITS, np.array(f, dtype=float) / 2**BITS)
        self.lps = 0

    def basis_bound(self, a: list[Fraction]) -> tuple[list[int], Fraction] | None:
        res = self.session.maximize(np.array([float(v) for v in a]))
        self.lps += 1
        if res.status is not LPStatus.OPTIMAL or res.x is None:
            return None
        basis = list(res.active)
        if len(basis) < len(a):  # a degenerate basis: complete it with rows tight at x
            Ff = np.array(self.F, dtype=float) / 2**BITS
            slack = np.array(self.f, dtype=float) / 2**BITS - Ff @ res.x
            order = basis + [int(i) for i in np.argsort(slack)[: 4 * len(a)] if int(i) not in basis]
            sub = [[Fraction(v) for v in self.F[i]] for i in order]
            basis = [order[k] for k in independent_rows(sub, range(len(order)))]
        if len(basis) != len(a):
            return None
        y = basis_dual(self.F, a, basis)
        if y is None or any(v < 0 for v in y.values()):
            # dual degenerate (multipliers like −1e−20): finish the simplex exactly, then
            # complete the final support to a basis (its multipliers are the same)
            got = self._pivoted(a, basis)
            if got is None:
                return None
            basis, y = got
        return basis, sum((v * self.f[k] for k, v in y.items()), Fraction(0))

    def _pivoted(self, a: list[Fraction], basis: list[int]) -> tuple[list[int], dict[int, Fraction]] | None:
        from sets.witness import exact_pivots

        w = exact_pivots([[Fraction(v) for v in r] for r in self.F], [Fraction(v) for v in self.f], a, basis)
        if w is None:
            return None
        order = sorted(w.y) + [b for b in basis if b not in w.y] + [k for k in range(len(self.F)) if k not in w.y]
        sub = [[Fraction(v) for v in self.F[i]] for i in order[: 4 * len(a)]]
        full = [order[k] for k in independent_rows(sub, range(len(sub)))]
        if len(full) != len(a):
            return None
        y = basis_dual(self.F, a, full)
        if y is None or any(v < 0 for v in y.values()):
            return None
        return full, y


def _box_bases(F: list[list[int]], f: list[int], step: list[int], index: int, dim: int) -> list[list[int]] | None:
    """LP bases proving a box |z_c| ≤ b_c around X_f, from the rows of the first few
    steps only (a box around a superset of X_f is a box around X_f; it may be looser,
    which only adds to the safe bounds' charges, and its LPs are a small fraction of the
    cost of LPs over every row).  The prefix doubles until every side is bounded."""
    s0 = 2
    while True:
        count = sum(1 for j in step if j <= s0)
        lp = _ExactLP(F[:count], f[:count])
        bases: list[list[int]] = []
        for c in range(dim):
            for sign in (1, -1):
                got = lp.basis_bound([Fraction(sign if k == c else 0) for k in range(dim)])
                if got is None:
                    break
                bases.append(got[0])
            else:
                continue
            break
        if len(bases) == 2 * dim:
            return bases
        if s0 >= index:
            return None
        s0 = min(2 * s0, index)


def _witness(how: Implied, mu: float) -> dict[int, Fraction]:
    """μ·y as exact dyadics (a float multiplier is exactly a dyadic rational)."""
    out: dict[int, Fraction] = {}
    for k, v in how.y.items():
        val = Fraction(mu * v)
        if val > 0:
            out[k] = val
    return out


def _float_multipliers(lp: _ExactLP, a: list[float]) -> dict[int, Fraction]:
    """The float LP's row multipliers for max aᵀz over the rounded set, as exact dyadics on
    the integer rows (the safe bound charges any residual to the proved box); {} on trouble."""
    res = lp.session.maximize(np.array(a, dtype=float))
    lp.lps += 1
    if res.status is not LPStatus.OPTIMAL or res.duals is None:
        return {}
    return {int(k): Fraction(float(res.duals[k])) / 2**BITS for k in np.flatnonzero(res.duals > 0)}


def _json(w: dict[int, Fraction] | list[int]) -> dict[str, Any]:
    if isinstance(w, list):
        return {"basis": w}
    return {"y": {str(k): format_rational(v) for k, v in sorted(w.items())}}


def _prove_rows(
    lp: _ExactLP,
    F: list[list[int]],
    f: list[int],
    box: list[Fraction],
    objectives: list[list[int]],
    den: int,
    betas: list[Fraction],
    guesses: list[dict[int, Fraction]],
) -> tuple[list[dict[str, Any]], list[Fraction | None]]:
    """Safe bounds from the guesses; an exact basis where a guess does not prove the row."""
    gaps = row_gaps(F, f, box, objectives, den, betas, guesses)
    wits: list[dict[int, Fraction] | list[int]] = list(guesses)
    for i, gap in enumerate(gaps):
        if gap is not None and gap >= 0:
            continue
        got = lp.basis_bound([Fraction(v, den) for v in objectives[i]])
        if got is None:
            continue
        again = row_gaps(F, f, box, [objectives[i]], den, [betas[i]], [got[0]])[0]
        if again is not None and again >= 0:
            wits[i], gaps[i] = got[0], again
    return [_json(w) for w in wits], gaps


def prove_polytope(
    tm: TubeModel, found: Any, kappa: float, *, progress: Callable[[str], None] | None = None, box_states: bool = False
) -> PolytopeTerminal:
    """Round the searched set and prove (i), (iii) and (ii) exactly (see the module docstring).
    With ``box_states`` the state rows of (iii) are bounded by the proved box alone (no LP)
    and the proof stops before (ii) when one of them is not proved."""
    say = progress or (lambda _m: None)
    F = [[int(round(v * 2**BITS)) for v in row] for row in found.F]
    f = [int(np.floor(b * 2**BITS)) for b in found.f]
    out = PolytopeTerminal(F, f, found.index, kappa, float_F=found.F, float_f=found.f, lps=found.lps)
    dim = len(F[0])
    say(f"terminal set: proving a box around {len(F)} rows")
    bases = _box_bases(F, f, found.step, found.index, dim)
    if bases is None:
        out.failures.append("no box around X_f was proved")
        return out
    out.box_bases = bases
    exact_box = box_from_bases(F, f, out.box_bases)
    if exact_box is None:
        out.failures.append("the box around X_f did not verify")
        return out
    out.box = [round_up(b) for b in exact_box]
    lp = _ExactLP(F, f)
    # (i): each input row, from its step-0 record (a = scale·v ≈ (scale/2^B)·Σ y_k F_k)
    uN = tm.tightened_bounds(tm.N)
    gcd, den_i = integer_rows(tm.G * tm.C_D)
    guesses_i = []
    for r in range(len(gcd)):
        how, scale = found.first.get(r, (Implied({}), 0.0))
        guesses_i.append(_witness(how, scale / 2**BITS))
    out.first, gaps_i = _prove_rows(lp, F, f, out.box, gcd, den_i, uN, guesses_i)
    out.first_ok = all(g is not None and g >= 0 for g in gaps_i)
    out.failures += [f"(i) input row {r}: not proved" for r, g in enumerate(gaps_i) if g is None or g < 0][:5]
    if tm.state_rows_D is not None and tm.state_tau is not None and tm.s.relative is not None:
        # (iii): each relative state row, from its step-0 record (outputs after the input rows)

        srows, den_s = tm.state_rows_D
        hs = [tm.s.relative.h[r] for _i, _j, r in state_rows(tm.s)]
        betas_s = [h - t for h, t in zip(hs, tm.state_tau[tm.N], strict=True)]
        guesses_s = []
        for k in range(len(srows)):
            how, scale = found.first.get(len(gcd) + k, (Implied({}), 0.0))
            guesses_s.append(_witness(how, scale / 2**BITS))
        if box_states:  # float LP multipliers as safe-bound guesses, no exact basis
            wits_s = [_float_multipliers(lp, [v / den_s for v in row]) for row in srows]
            gaps_s = row_gaps(F, f, out.box, srows, den_s, betas_s, wits_s)
            out.states = [_json(w) for w in wits_s]
        else:
            out.states, gaps_s = _prove_rows(lp, F, f, out.box, srows, den_s, betas_s, guesses_s)
        out.states_ok = all(g is not None and g >= 0 for g in gaps_s)
        if out.states_ok:
            out.states_margin = min(g / h for g, h in zip(gaps_s, hs, strict=True) if g is not None)
        out.failures += [f"(iii) state row {k}: not proved" for k, g in enumerate(gaps_s) if g is None or g < 0][:5]
        if box_states and not out.states_ok:
            return out
    # (ii): each kept row, from the record of its successor (F_iΦ_D ≈ λ·F_succ ≈ λ·Σ y_k F_k)
    say(f"terminal invariance: {len(F)} rows, exact images and safe bounds")
    images, den_ii, sup = tm.invariance_rows(F)
    betas = [Fraction(f[i]) - sup[i] for i in range(len(F))]
    guesses_ii = []
    for i in range(len(F)):
        how_mu = found.successor.get(i)
        guesses_ii.append(_witness(how_mu[0], how_mu[1]) if how_mu is not None else {})
    out.rows, gaps_ii = _prove_rows(lp, F, f, out.box, images, den_ii, betas, guesses_ii)
    out.rows_ok = all(g is not None and g >= 0 for g in gaps_ii)
    out.failures += [f"(ii) row {i}: not proved" for i, g in enumerate(gaps_ii) if g is None or g < 0][:5]
    out.lps += lp.lps
    return out
