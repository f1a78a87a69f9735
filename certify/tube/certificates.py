"""Certificates of the centralised tube-based robust MPC (thesis Chapter 2, SPEC §5).

Float LPs search (the terminal set, an initial c-sequence); every PASS rests on exact
rational arithmetic: tightened input bounds from exact support sums, conditions (i) and
(ii) row by row with exact LP-duality witnesses, an exactly feasible rational c-sequence,
and an exact geometric tail bound for the disagreement.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from certify.analysis.gain import GainResult
from certify.certificate import Certificate, Status
from certify.input.scenario import Scenario
from certify.trusted.exact import format_rational
from certify.trusted.roots import spectral_class
from certify.trusted.tube_model import TAIL_TERMS, TubeModel, fmat, initial_lp, mat_to_rows
from sets import HPolytope, SetError, VerificationError, maximal_admissible_set, verify_dual
from sets.witness import DualWitness, rebuild_dual

__all__ = ["TubeResult", "certify_tube", "TAIL_TERMS"]


def _fmt(q: Fraction) -> str:
    return format_rational(q)


def _witness_json(w: DualWitness) -> dict[str, Any]:
    return w.to_json()


@dataclass(frozen=True, slots=True)
class TubeResult:
    """The tube certificates and the exact artefacts the simulator and reports use."""

    certificates: tuple[Certificate, ...]
    model: TubeModel | None
    terminal: HPolytope | None
    disagreement_bound: Fraction | None


def _cert(ident: str, title: str, statement: str, status: Status, t0: float, **kw: Any) -> Certificate:
    return Certificate(id=ident, title=title, statement=statement, status=status, elapsed=time.perf_counter() - t0, **kw)


def _float_limit_margin(tm: TubeModel, *, max_terms: int = 5000) -> float:
    """min_r (g_r − Σ_{s≥0} h_W((G_r(L⊗K)Φ^s)ᵀ)) in floats (steers the exact retries only)."""
    GLK = np.array(mat_to_rows(tm.G * tm.LK), dtype=float)
    Phi = np.array(mat_to_rows(tm.Phi), dtype=float)
    box = tm._w_box
    g = np.array([float(v) for v in tm.g])
    # a general W: its ∞-radius bound is enough to steer
    wv = np.full(Phi.shape[0], float(tm.w_radius)) if box is None else np.array([float(v) for v in box])
    M, n = tm.M, tm.n
    Pi = np.kron(np.eye(M) - np.ones((M, M)) / M, np.eye(n))  # rows stay in D (unstable A: no drift along C)
    step = Phi @ Pi
    total = np.zeros(len(g))
    row = GLK @ Pi
    for _ in range(max_terms):
        term = np.abs(row) @ wv
        total += term
        if term.max() < 1e-15 * max(total.max(), 1e-300):
            break
        row = row @ step
    return float((g - total).min())


def _rational_point(x: np.ndarray, A: list[list[Fraction]], b: list[Fraction]) -> list[Fraction] | None:
    """Round a float point to short rationals and keep it only if A·c ≤ b holds exactly."""
    for den in (10**6, 10**9, 10**12):
        c = [Fraction(float(v)).limit_denominator(den) for v in x]
        if all(sum((a * v for a, v in zip(row, c, strict=True)), Fraction(0)) <= bb for row, bb in zip(A, b, strict=True)):
            return c
    c = [Fraction(float(v)) for v in x]
    if all(sum((a * v for a, v in zip(row, c, strict=True)), Fraction(0)) <= bb for row, bb in zip(A, b, strict=True)):
        return c
    return None


def _farkas(A: list[list[Fraction]], b: list[Fraction]) -> DualWitness | None:
    """y ≥ 0 with Aᵀy = 0 and bᵀy < 0 (verified), from max δ s.t. Ac + δ·1 ≤ b, δ ≤ 1."""
    from sets._lp import LPStatus, maximize

    cols = len(A[0])
    Aug = [list(r) + [Fraction(1)] for r in A] + [[Fraction(0)] * cols + [Fraction(1)]]
    bb = list(b) + [Fraction(1)]
    obj = [Fraction(0)] * cols + [Fraction(1)]
    lp = maximize(
        np.array([float(v) for v in obj]), np.array([[float(v) for v in r] for r in Aug]), np.array([float(v) for v in bb])
    )
    if lp.status is not LPStatus.OPTIMAL:
        return None
    w = rebuild_dual(Aug, bb, obj, lp)
    if w is None or w.bound >= 0:
        return None
    y = {i: v for i, v in w.y.items() if i < len(A)}
    far = DualWitness(y, sum((v * b[i] for i, v in y.items()), Fraction(0)))
    return far if verify_dual(A, b, [Fraction(0)] * cols, far) and far.bound < 0 else None


def certify_tube(s: Scenario, gain: GainResult, *, progress: Callable[[str], None] | None = None) -> TubeResult:
    """All SPEC §5 certificates of a tube scenario."""
    say = progress or (lambda _m: None)
    certs: list[Certificate] = []
    N = s.horizon
    if gain.certificate.status is not Status.PASS or gain.K is None:
        reason = "gain.riccati is not PASS: the tube construction needs a certified gain with Schur disagreement modes"
        certs.extend(_undecided(ident, reason, ("gain.riccati",)) for ident, _ in _PENDING)
        certs.append(_consensus_mode(s))
        if s.audit:
            certs.append(
                Certificate(
                    id="tube.terminal.as_published",
                    title="Thesis terminal set X^f ⊖ R_N (Lemma 6)",
                    statement="Φ X^f_N ⊕ Φ^N W ⊆ X^f_N for X^f_N = X^f ⊖ R_N, X^f the nominal maximal admissible set",
                    status=Status.INCONCLUSIVE,
                    exact=False,
                    reason="needs a certified gain (gain.riccati is not PASS): the nominal set is built from its modes",
                )
            )
        return TubeResult(tuple(certs), None, None, None)
    tm = TubeModel(s, gain.K)

    # ---------------------------------------------------------------- tube.tightened_inputs
    t0 = time.perf_counter()
    say("tightened input sets")
    sigma = tm.tightening(N)
    bounds = [tm.tightened_bounds(t) for t in range(N + 1)]
    low = min((bb, t, r) for t, row in enumerate(bounds) for r, bb in enumerate(row))
    tight_ok = low[0] > 0
    certs.append(
        _cert(
            "tube.tightened_inputs",
            "Tightened input sets",
            "U_t = U ⊖ (L⊗K)R_t has 0 in its interior for t = 0..N",
            Status.PASS if tight_ok else Status.FAIL,
            t0,
            margin=float(low[0]),
            method="exact support sums Σ_{s<t} h_W(((L⊗K)Φ^s)ᵀG_rᵀ) (weighted 1-norms for a box W)",
            witness={"bounds": [[_fmt(v) for v in row] for row in bounds]},
            depends_on=("gain.riccati",),
            reason=""
            if tight_ok
            else (
                f"U_{low[1]} is empty or has 0 on its boundary: row {low[2]} of the input constraints keeps "
                f"{float(low[0]):.4g} after tightening; the disturbance bound is too large for this gain and horizon"
            ),
            info={"sigma_N": [float(v) for v in sigma[N]]},
        )
    )

    # ---------------------------------------------------------------- terminal set
    t0 = time.perf_counter()
    say("terminal set (maximal admissible set of the disagreement dynamics)")
    Z: HPolytope | None = None
    term_reason = ""
    term_info: dict[str, Any] = {}
    try:
        k, gamma = tm.contraction()
        term_info.update(contraction_k=k, contraction_gamma=float(gamma))
        GLK = mat_to_rows(tm.G * tm.LK)  # rows in D: (L⊗K) vanishes on C
        # more exact terms before the geometric tail when the bound is too loose — but only
        # when a float estimate of the limit says there is room (a float only steers the
        # search: the retries are exact, and skipping them leaves the result INCONCLUSIVE)
        float_margin = _float_limit_margin(tm)
        term_info["limit_margin_float"] = float_margin
        retry = tight_ok and float_margin > 0
        for terms in (TAIL_TERMS, 5 * TAIL_TERMS, 25 * TAIL_TERMS) if retry else (TAIL_TERMS,):
            sig_inf = [tm.infinite_support_bound(fmat([row]), N + terms, k, gamma) for row in GLK]
            limit_rhs = [g - si for g, si in zip(tm.g, sig_inf, strict=True)]
            term_info["limit_terms"] = N + terms
            if min(limit_rhs) > 0:
                break
        term_info["limit_margin"] = float(min(limit_rhs))
        if min(limit_rhs) <= 0:
            term_reason = (
                "the limit tightened set U ⊖ (L⊗K)R̄∞ has no interior: the disturbance uses up the input "
                "bound, so no terminal set is found by this construction"
                + (f" (float estimate of the limit margin: {float_margin:.3g})" if float_margin <= 0 else "")
            )
        else:
            Gr = mat_to_rows(tm.G)
            PhiD = mat_to_rows(tm.Phi_D)
            CD = mat_to_rows(tm.C_D)
            limit = HPolytope(Gr, limit_rhs)

            def Y(j: int) -> HPolytope:
                return HPolytope(Gr, tm.tightened_bounds(N + j))

            O = maximal_admissible_set(PhiD, CD, Y, limit=limit, max_steps=300)
            Z = O.polytope
            term_info.update(index=O.index, rows=Z.rows, method=O.method, minimal=O.minimality is not None)
    except (ArithmeticError, SetError, VerificationError) as exc:
        term_reason = f"terminal set not found: {exc}"
    t_terminal = time.perf_counter() - t0

    if Z is None:
        for j, (ident, _) in enumerate(_PENDING[1:4]):
            # the search is charged once
            certs.append(
                _undecided(
                    ident, term_reason, ("tube.tightened_inputs",), info=term_info, elapsed=t_terminal if j == 0 else 0.0
                )
            )
    else:
        F = [list(r) for r in Z.H]
        f = list(Z.h)
        Fj = [[_fmt(v) for v in r] for r in F]
        fj = [_fmt(v) for v in f]
        # (i) (L⊗K)X_f ⊆ U_N, row by row
        t0 = time.perf_counter()
        UN = tm.tightened_bounds(N)
        GCD = mat_to_rows(tm.G * tm.C_D)
        wit_i: list[Any] = []
        fail_i = None
        for r, (row, beta) in enumerate(zip(GCD, UN, strict=True)):
            try:
                w = Z.support_bound(row)
            except (ArithmeticError, VerificationError) as exc:
                fail_i = (r, f"row {r}: {exc}")
                break
            if w.bound > beta:
                fail_i = (r, f"row {r}: max over X_f is {float(w.bound):.6g} > {float(beta):.6g}")
                break
            wit_i.append(_witness_json(w))
        ok_i = fail_i is None
        certs.append(
            _cert(
                "tube.terminal_constraints",
                "Terminal set respects the tightened inputs",
                "(L⊗K) X_f ⊆ U_N",
                Status.PASS if ok_i else Status.INCONCLUSIVE,
                t0 - t_terminal,
                exact=ok_i,
                method="one LP per input row over X_f = {Fz ≤ f} with an exact LP-duality witness",
                witness={"F": Fj, "f": fj, "duals": wit_i} if ok_i else {"F": Fj, "f": fj},
                depends_on=("tube.tightened_inputs",),
                reason="" if ok_i else f"not proved: {fail_i[1] if fail_i else ''}",
                info=term_info,
            )
        )
        # (ii) Φ X_f ⊕ Φ^N W ⊆ X_f, row by row
        t0 = time.perf_counter()
        say("terminal invariance, row by row")
        FPhi = mat_to_rows(fmat(F) * tm.Phi_D)
        FPN = mat_to_rows(fmat(F) * tm.phi_d_power(N) * tm.T)
        wit_ii: list[Any] = []
        fail_ii = None
        counter = None
        for i in range(len(F)):
            beta = f[i] - tm.support_w(FPN[i])
            try:
                w = Z.support_bound(FPhi[i])
            except (ArithmeticError, VerificationError) as exc:
                fail_ii = f"row {i}: {exc}"
                break
            if w.bound > beta:
                try:
                    cert = Z.support_certificate(FPhi[i])
                    if cert.value > beta:
                        counter = {"row": i, "z": [_fmt(v) for v in cert.x]}
                except (ArithmeticError, VerificationError):
                    pass
                fail_ii = f"row {i}: max of F_iΦ_D z over X_f is {float(w.bound):.6g} > {float(beta):.6g}"
                break
            wit_ii.append(_witness_json(w))
        ok_ii = fail_ii is None
        st_ii = Status.PASS if ok_ii else (Status.FAIL if counter is not None else Status.INCONCLUSIVE)
        certs.append(
            _cert(
                "tube.terminal_invariance",
                "Robust invariance of the terminal set",
                "Φ X_f ⊕ Φ^N W ⊆ X_f",
                st_ii,
                t0,
                exact=ok_ii or counter is not None,
                method="one LP per facet: max F_iΦ_D z over X_f ≤ f_i − h_W((F_iΦ_D^N T)ᵀ), exact dual witnesses",
                witness={"F": Fj, "f": fj, "duals": wit_ii}
                if ok_ii
                else ({"F": Fj, "f": fj, "counterexample": counter} if counter else {}),
                depends_on=("tube.terminal_constraints",),
                reason="" if ok_ii else fail_ii or "",
                info=term_info,
            )
        )
        # nonempty
        t0 = time.perf_counter()
        margin = tm.interior_radius([list(r) for r in Z.H], list(Z.h))
        ok_n = margin > 0
        certs.append(
            _cert(
                "tube.terminal_nonempty",
                "Terminal set has 0 in its interior",
                "0 ∈ int X_f",
                Status.PASS if ok_n else Status.FAIL,
                t0,
                margin=float(margin),
                method="exact: margin = min_i f_i/‖F_i T‖₁ > 0, the radius of the ∞-ball around 0 inside X_f",
                witness={"F": Fj, "f": fj, "margin": _fmt(margin)},
                depends_on=("tube.terminal_constraints",),
                reason="" if ok_n else "0 is not in the interior of X_f",
            )
        )

    # ---------------------------------------------------------------- initial feasibility
    t0 = time.perf_counter()
    say("initial feasibility")
    if Z is None or not tight_ok:
        certs.append(
            _undecided(
                "tube.initial_feasibility",
                "needs the tightened sets and the terminal set",
                ("tube.tightened_inputs", "tube.terminal_constraints"),
                title="Initial feasibility",
            )
        )
    else:
        certs.append(_initial(tm, [list(r) for r in Z.H], list(Z.h), t0))

    # ---------------------------------------------------------------- recursive feasibility
    byid = {c.id: c for c in certs}
    needed = ("tube.tightened_inputs", "tube.terminal_constraints", "tube.terminal_invariance")
    rec_ok = all(byid[i].status is Status.PASS for i in needed if i in byid) and all(i in byid for i in needed)
    bad = [i for i in needed if i not in byid or byid[i].status is not Status.PASS]
    certs.append(
        Certificate(
            id="tube.recursive_feasibility",
            title="Recursive feasibility",
            statement=_STATEMENTS["tube.recursive_feasibility"],
            status=Status.PASS
            if rec_ok
            else (
                Status.FAIL if any(byid.get(i) and byid[i].status is Status.FAIL for i in needed) else Status.INCONCLUSIVE
            ),
            exact=True if rec_ok else any(byid.get(i) and byid[i].status is Status.FAIL for i in needed),
            method=(
                "the shifted sequence with a 0 appended is admissible at k+1 "
                "(SPEC §5; thesis Lemma 6 with the corrected terminal conditions)"
            ),
            depends_on=needed,
            reason="" if rec_ok else f"{', '.join(bad)} not PASS",
        )
    )

    # ---------------------------------------------------------------- disagreement bound
    t0 = time.perf_counter()
    say("disagreement bound")
    dis_bound = None
    byid = {c.id: c for c in certs}
    pre = ("tube.recursive_feasibility", "tube.initial_feasibility")
    if all(byid[i].status is Status.PASS for i in pre):
        try:
            k, gamma = tm.contraction()
            per = []
            for a, b, i, e in tm.disagreement_directions():
                per.append((tm.infinite_support_bound(e, TAIL_TERMS, k, gamma), a, b, i))
            dis_bound = max(p[0] for p in per)
            worst = max(per)
            certs.append(
                _cert(
                    "tube.disagreement_bound",
                    "Asymptotic disagreement bound",
                    "limsup_k max_{a,b} ‖x_a(k) − x_b(k)‖∞ ≤ β",
                    Status.PASS,
                    t0,
                    method=(
                        f"c(k) → 0 (Theorem 2's cost decrease), so the disagreement tends to R∞ = ⊕ Φ_D^s T W; "
                        f"β = max over pairs of Σ_{{s<{TAIL_TERMS}}} h_W exactly + a geometric tail with ‖ΠΦ^{k}‖∞ = γ < 1"
                    ),
                    witness={
                        "beta": _fmt(dis_bound),
                        "terms": TAIL_TERMS,
                        "k": k,
                        "gamma": _fmt(gamma),
                        "per_pair": [[a + 1, b + 1, i + 1, _fmt(v)] for v, a, b, i in per],
                    },
                    depends_on=pre,
                    info={"beta": float(dis_bound), "worst_pair": [worst[1] + 1, worst[2] + 1, worst[3] + 1]},
                )
            )
        except ArithmeticError as exc:
            certs.append(_undecided("tube.disagreement_bound", str(exc), pre, title="Asymptotic disagreement bound"))
    else:
        certs.append(
            _undecided(
                "tube.disagreement_bound",
                "needs recursive and initial feasibility (c(k) → 0)",
                pre,
                title="Asymptotic disagreement bound",
            )
        )
    certs.append(_consensus_mode(s))
    if s.audit:
        certs.append(_terminal_as_published(tm))
    return TubeResult(tuple(certs), tm, Z, dis_bound)


def _terminal_as_published(tm: TubeModel) -> Certificate:
    """tube.terminal.as_published: the thesis' construction — the nominal maximal admissible
    set X^f (constant U, no tightening), then X^f_N = X^f ⊖ R_N (Lemma 6) — tested against
    condition (ii).  SPEC §9 items 3 and 4."""
    t0 = time.perf_counter()
    N = tm.N
    base: dict[str, Any] = dict(
        id="tube.terminal.as_published",
        title="Thesis terminal set X^f ⊖ R_N (Lemma 6)",
        statement="Φ X^f_N ⊕ Φ^N W ⊆ X^f_N for X^f_N = X^f ⊖ R_N, X^f the nominal maximal admissible set",
        required=False,
        depends_on=("gain.riccati",),
    )
    cylinder = (
        "in the full state space X^f is a cylinder along the consensus subspace and is not bounded "
        "(SPEC §9 item 3); it is computed here in disagreement coordinates"
    )
    try:
        Gr = mat_to_rows(tm.G)
        O = maximal_admissible_set(mat_to_rows(tm.Phi_D), mat_to_rows(tm.C_D), HPolytope(Gr, list(tm.g)), max_steps=300)
    except (ArithmeticError, SetError, VerificationError) as exc:
        return Certificate(
            status=Status.INCONCLUSIVE,
            exact=False,
            reason=f"nominal X^f not found: {exc}; {cylinder}",
            elapsed=time.perf_counter() - t0,
            **base,
        )
    F = [list(r) for r in O.polytope.H]
    f = list(O.polytope.h)
    Fm = fmat(F)
    # X^f ⊖ R_N: f_i − Σ_{s<N} h_W((F_i Φ_D^s T)ᵀ)
    fN = list(f)
    for s_ in range(N):
        rows = mat_to_rows(Fm * tm.phi_d_power(s_) * tm.T)
        fN = [v - tm.support_w(r) for v, r in zip(fN, rows, strict=True)]
    XN = HPolytope(F, fN)
    FPhi = mat_to_rows(Fm * tm.Phi_D)
    FPN = mat_to_rows(Fm * tm.phi_d_power(N) * tm.T)
    worst = None
    for i in range(len(F)):
        beta = fN[i] - tm.support_w(FPN[i])
        try:
            cert = XN.support_certificate(FPhi[i])
        except (ArithmeticError, VerificationError):
            continue
        if cert.value > beta and (worst is None or cert.value - beta > worst[0]):
            worst = (cert.value - beta, i, cert.x)
    info = {"spec_items": "SPEC §9 items 3, 4", "nominal_index": O.index, "rows": len(F)}
    if worst is None:
        return Certificate(
            status=Status.INCONCLUSIVE,
            exact=False,
            elapsed=time.perf_counter() - t0,
            info=info,
            reason=f"no violation of condition (ii) was found for this example; {cylinder}",
            **base,
        )
    gap, i, z = worst
    return Certificate(
        status=Status.FAIL,
        elapsed=time.perf_counter() - t0,
        method="nominal maximal admissible set (exact witnesses), Pontryagin difference by exact support sums, "
        "then one exact LP per facet of X^f_N",
        witness={
            "nominal_index": O.index,
            "implied": [r.witness.to_json() for r in O.implied],
            "row": i,
            "z": [_fmt(v) for v in z],
        },
        reason=(
            f"condition (ii) fails for the thesis' terminal set: a point z ∈ X^f_N and the worst disturbance "
            f"leave facet {i} "
            f"by {float(gap):.3g}, so Lemma 6's argument does not give recursive feasibility (SPEC §9 item 4); {cylinder}"
        ),
        info=info,
        **base,
    )


def _undecided(ident: str, reason: str, depends_on: tuple[str, ...], *, title: str | None = None, **kw: Any) -> Certificate:
    """An INCONCLUSIVE tube certificate with its SPEC statement."""
    return Certificate(
        id=ident,
        title=title or ident,
        statement=_STATEMENTS[ident],
        status=Status.INCONCLUSIVE,
        exact=False,
        reason=reason,
        depends_on=depends_on,
        **kw,
    )


def _initial(tm: TubeModel, F: list[list[Fraction]], f: list[Fraction], t0: float) -> Certificate:
    from sets._lp import LPStatus, maximize

    A, b = initial_lp(tm, F, f)
    Af = np.array([[float(v) for v in r] for r in A])
    bf = np.array([float(v) for v in b])
    norms = np.abs(Af).sum(axis=1)
    norms = np.where(norms > 0, norms, 1.0)
    cols = Af.shape[1]
    # max δ s.t. A c + δ‖A_r‖₁ ≤ b, δ ≤ 1: an interior point, so rounding keeps feasibility
    lp = maximize(
        np.r_[np.zeros(cols), 1.0], np.vstack([np.hstack([Af, norms[:, None]]), np.r_[np.zeros(cols), 1.0]]), np.r_[bf, 1.0]
    )
    base: dict[str, Any] = dict(
        id="tube.initial_feasibility",
        title="Initial feasibility",
        statement=_STATEMENTS["tube.initial_feasibility"],
        depends_on=("tube.tightened_inputs", "tube.terminal_constraints"),
    )
    if lp.status is LPStatus.OPTIMAL and lp.x is not None and lp.value is not None and lp.value > 0:
        c = _rational_point(lp.x[:cols], A, b)
        if c is not None:
            slack = min(
                bb - sum((a * v for a, v in zip(row, c, strict=True)), Fraction(0)) for row, bb in zip(A, b, strict=True)
            )
            return Certificate(
                status=Status.PASS,
                margin=float(slack),
                elapsed=time.perf_counter() - t0,
                method="LP with an interior margin (HiGHS), rational c-sequence checked exactly against every constraint",
                witness={"c": [_fmt(v) for v in c]},
                info={"exact_min_slack": float(slack), "lp_interior_margin": float(lp.value)},
                **base,
            )
    far = _farkas(A, b)
    if far is not None:
        return Certificate(
            status=Status.FAIL,
            elapsed=time.perf_counter() - t0,
            method="Farkas certificate y ≥ 0, Aᵀy = 0, bᵀy < 0 for Problem 2 at x0, verified exactly",
            witness={"farkas": far.to_json()},
            reason="Problem 2 is infeasible at x0: x0 is too far from consensus for this horizon and these bounds",
            **base,
        )
    return Certificate(
        status=Status.INCONCLUSIVE,
        exact=False,
        elapsed=time.perf_counter() - t0,
        reason=f"neither an exactly feasible c-sequence nor a Farkas certificate was found (LP: {lp.message}, "
        f"margin {lp.value})",
        **base,
    )


def _consensus_mode(s: Scenario) -> Certificate:
    t0 = time.perf_counter()
    cls = spectral_class(s.A)
    kind = cls["class"]
    text = {
        "stable": "the agreed trajectory x⁺ = Ax decays to 0",
        "marginal": "the agreed trajectory x⁺ = Ax stays on a bounded orbit when the unit-circle eigenvalues are semisimple",
        "unstable": (
            "the agents agree but diverge together: x⁺ = Ax is unstable, so the state is not confined "
            "to a bounded set (SPEC §9 item 5); only the disagreement is"
        ),
    }.get(kind, "the class of A could not be decided")
    return _cert(
        "tube.consensus_mode",
        "Consensus mode",
        "the agreed trajectory follows x⁺ = A x (Φ(1⊗c) = 1⊗Ac since L1 = 0)",
        Status.PASS,
        t0,
        required=False,
        method=f"spectral class of A ({cls['method']})",
        witness={"class": kind},
        info={"class": kind, "spectral_radius": cls["spectral_radius"], "meaning": text},
    )


_STATEMENTS = {
    "tube.tightened_inputs": "U_t = U ⊖ (L⊗K)R_t has 0 in its interior for t = 0..N",
    "tube.terminal_constraints": "(L⊗K) X_f ⊆ U_N",
    "tube.terminal_invariance": "Φ X_f ⊕ Φ^N W ⊆ X_f",
    "tube.terminal_nonempty": "0 ∈ int X_f",
    "tube.initial_feasibility": "Problem 2 has an admissible c-sequence at x0",
    "tube.recursive_feasibility": "feasible at k ⇒ feasible at k+1 for every disturbance in W",
    "tube.disagreement_bound": "limsup_k max_{a,b} ‖x_a(k) − x_b(k)‖∞ ≤ β",
}
_PENDING = tuple(_STATEMENTS.items())
