"""``certify check`` rules for the centralised tube-based robust MPC (thesis Chapter 2).

All on the exact model :class:`certify.trusted.tube_model.TubeModel`, rebuilt from the
scenario and the verified gain; the checker derives every parameter it can (the
contraction power k, the number of exact tail terms) from the scenario itself, so a
witness cannot steer it into an unbounded computation.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from certify.trusted.exact import format_rational
from certify.trusted.lp import dual_from_json, verify_dual
from certify.trusted.scenario import Scenario
from certify.trusted.tube_model import TAIL_TERMS, TubeModel, abs_row_sum, fmat, initial_lp, mat_to_rows
from certify.trusted.verify_base import Context, Refused, Rule, Verified, integer, matrix, rational, rational_list, require
from certify.trusted.verify_common import gain_data

__all__ = ["RULES", "MAX_TERMINAL_ROWS", "MAX_NOMINAL_INDEX"]

MAX_TERMINAL_ROWS = 200_000
"""Most rows of a terminal set X_f = {Fz ≤ f} the checker reads."""

MAX_NOMINAL_INDEX = 300
"""Largest admissible index of the thesis' nominal terminal set the checker rebuilds."""


def _model(s: Scenario, ctx: Context) -> TubeModel:
    if "tube_model" not in ctx.cache:
        K, _P = gain_data(s, ctx.passed("gain.riccati"))
        ctx.cache["tube_model"] = TubeModel(s, K)
    tm: TubeModel = ctx.cache["tube_model"]
    return tm


def _bounds(s: Scenario, ctx: Context) -> list[list[Fraction]]:
    tm = _model(s, ctx)
    return [tm.tightened_bounds(t) for t in range(s.horizon + 1)]


def _stored_bounds(c: dict[str, Any], bounds: list[list[Fraction]]) -> None:
    stored = c["witness"].get("bounds")
    require(
        stored == [[format_rational(v) for v in row] for row in bounds],
        "the stored tightened bounds differ from the exact support sums",
    )


def _v_tightened(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    bounds = _bounds(s, ctx)
    _stored_bounds(c, bounds)
    low = min(v for row in bounds for v in row)
    require(low > 0, "some U_t does not contain 0 in its interior")
    return Verified(f"U_0..U_{s.horizon} recomputed exactly, smallest bound {float(low):.6g} > 0", low)


def _f_tightened(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    bounds = _bounds(s, ctx)
    _stored_bounds(c, bounds)
    low = min(v for row in bounds for v in row)
    require(low <= 0, "every tightened bound is positive")
    return Verified(f"a tightened bound is {float(low):.6g} ≤ 0: some U_t loses 0 from its interior", low)


def _terminal(s: Scenario, c: dict[str, Any], ctx: Context) -> tuple[list[list[Fraction]], list[Fraction]]:
    """X_f of a witness; it must be the set of tube.terminal_constraints (itself checked)."""
    w = c["witness"]
    dim = (s.agents - 1) * s.n
    F = [list(r) for r in matrix(w.get("F"), "witness F", cols=dim, max_rows=MAX_TERMINAL_ROWS)]
    f = rational_list(w.get("f"), "witness f", length=len(F))
    if c["id"] != "tube.terminal_constraints":
        ref = ctx.certificates.get("tube.terminal_constraints", {}).get("witness", {})
        require(
            ref.get("F") == w.get("F") and ref.get("f") == w.get("f"),
            "the terminal set differs from tube.terminal_constraints'",
        )
    return F, f


def _duals(w: dict[str, Any], count: int, rows: int) -> list[Any]:
    duals = w.get("duals")
    require(isinstance(duals, list) and len(duals) == count, f"{count} dual witnesses are needed")
    assert isinstance(duals, list)
    try:
        return [dual_from_json(d, rows) for d in duals]
    except ValueError as exc:
        raise Refused(f"a dual witness is malformed ({exc})") from None


def _v_terminal_constraints(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    tm = _model(s, ctx)
    F, f = _terminal(s, c, ctx)
    rows = mat_to_rows(tm.G * tm.C_D)
    UN = tm.tightened_bounds(s.horizon)
    for r, (row, beta, d) in enumerate(zip(rows, UN, _duals(c["witness"], len(rows), len(F)), strict=True)):
        require(verify_dual(F, f, row, d, beta), f"the dual witness of input row {r} does not verify")
    return Verified(f"{len(rows)} exact LP-duality witnesses: max over X_f of every input row ≤ its bound in U_N")


def _invariance_rows(
    s: Scenario, ctx: Context, F: list[list[Fraction]], f: list[Fraction]
) -> tuple[list[Any], list[Fraction]]:
    tm = _model(s, ctx)
    FPhi = mat_to_rows(fmat(F) * tm.Phi_D)
    FPN = mat_to_rows(fmat(F) * tm.phi_d_power(s.horizon) * tm.T)
    return FPhi, [fi - tm.support_w(r) for fi, r in zip(f, FPN, strict=True)]


def _v_terminal_invariance(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    F, f = _terminal(s, c, ctx)
    FPhi, beta = _invariance_rows(s, ctx, F, f)
    for i, d in enumerate(_duals(c["witness"], len(F), len(F))):
        require(verify_dual(F, f, FPhi[i], d, beta[i]), f"the dual witness of facet {i} does not verify")
    return Verified(f"{len(F)} facets: max F_iΦ_D z over X_f ≤ f_i − h_W((F_iΦ_D^N T)ᵀ), exact witnesses")


def _f_terminal_invariance(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    F, f = _terminal(s, c, ctx)
    ce = c["witness"].get("counterexample")
    require(isinstance(ce, dict), "the counterexample is missing")
    assert isinstance(ce, dict)
    i = integer(ce, "row", minimum=0, maximum=len(F) - 1)
    z = rational_list(ce.get("z"), "counterexample z", length=(s.agents - 1) * s.n)
    require(all(_dot(r, z) <= b for r, b in zip(F, f, strict=True)), "z ∉ X_f")
    FPhi, beta = _invariance_rows(s, ctx, [F[i]], [f[i]])
    require(_dot(FPhi[0], z) > beta[0], "the counterexample does not leave X_f")
    return Verified(f"z ∈ X_f with F_{i}Φ_D z + h_W(…) > f_{i}: condition (ii) fails")


def _v_terminal_nonempty(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    F, f = _terminal(s, c, ctx)
    margin = _model(s, ctx).interior_radius(F, f)
    require(margin > 0 and rational(c["witness"], "margin") == margin, "the interior radius min_i f_i/‖F_i T‖₁ is not > 0")
    return Verified(f"0 ∈ int X_f: the ∞-ball of radius {float(margin):.6g} lies inside", margin)


def _f_terminal_nonempty(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    F, f = _terminal(s, c, ctx)
    margin = _model(s, ctx).interior_radius(F, f)
    require(margin <= 0 and rational(c["witness"], "margin") == margin, "the interior radius is positive")
    return Verified("0 is not an interior point of X_f", margin)


def _dot(a: list[Fraction], b: list[Fraction]) -> Fraction:
    return sum((x * y for x, y in zip(a, b, strict=True)), Fraction(0))


def _problem2(s: Scenario, ctx: Context) -> tuple[list[list[Fraction]], list[Fraction]]:
    w = ctx.passed("tube.terminal_constraints")
    dim = (s.agents - 1) * s.n
    F = [list(r) for r in matrix(w.get("F"), "terminal F", cols=dim, max_rows=MAX_TERMINAL_ROWS)]
    f = rational_list(w.get("f"), "terminal f", length=len(F))
    return initial_lp(_model(s, ctx), F, f)


def _v_initial(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    ctx.passed("tube.tightened_inputs")
    A, b = _problem2(s, ctx)
    cseq = rational_list(c["witness"].get("c"), "witness c", length=len(A[0]))
    slack = min(bb - _dot(row, cseq) for row, bb in zip(A, b, strict=True))
    require(slack >= 0, "a constraint of Problem 2 fails at x0")
    return Verified(f"a rational c-sequence satisfies all {len(A)} constraints of Problem 2 exactly", slack)


def _f_initial(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    A, b = _problem2(s, ctx)
    try:
        far = dual_from_json(c["witness"].get("farkas"), len(A))
    except ValueError as exc:
        raise Refused(f"the Farkas certificate is malformed ({exc})") from None
    require(verify_dual(A, b, [Fraction(0)] * len(A[0]), far) and far.bound < 0, "the Farkas certificate does not verify")
    return Verified("y ≥ 0, Aᵀy = 0, bᵀy < 0: Problem 2 is infeasible at x0")


_PREMISES = ("tube.tightened_inputs", "tube.terminal_constraints", "tube.terminal_invariance")


def _decide_recursive(s: Scenario, ctx: Context) -> str:
    st = [ctx.status(i) for i in _PREMISES]
    if all(v == "PASS" for v in st):
        return "PASS"
    return "FAIL" if "FAIL" in st else "INCONCLUSIVE"


def _v_recursive(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    return Verified("(i), (ii) and the tightening are PASS: the shifted sequence with 0 appended stays admissible")


def _f_recursive(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    return Verified("a premise of the argument is refuted (FAIL, re-verified on its own line)")


def _decide_disagreement(s: Scenario, ctx: Context) -> str | None:
    ok = all(ctx.status(i) == "PASS" for i in ("tube.recursive_feasibility", "tube.initial_feasibility"))
    return None if ok else "INCONCLUSIVE"


def _v_disagreement(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    ctx.passed("tube.recursive_feasibility")
    ctx.passed("tube.initial_feasibility")
    w = c["witness"]
    tm = _model(s, ctx)
    require(integer(w, "terms", minimum=0, maximum=10**9) == TAIL_TERMS, f"the tail bound uses {TAIL_TERMS} exact terms")
    try:
        k, gamma = tm.contraction()
    except ArithmeticError as exc:
        raise Refused(str(exc)) from None
    require(
        integer(w, "k", minimum=1, maximum=10**9) == k and rational(w, "gamma") == gamma, f"the contraction is ‖ΠΦ^{k}‖∞"
    )
    require(gamma < 1 and abs_row_sum(tm.Pi * tm.phi_power(k)) == gamma, "γ is not ‖ΠΦ^k‖∞ < 1")
    per = [tm.infinite_support_bound(e, TAIL_TERMS, k, gamma) for _, _, _, e in tm.disagreement_directions()]
    beta = max(per)
    require(rational(w, "beta") == beta, "β differs from the exact bound")
    return Verified(f"β = {float(beta):.6g} recomputed exactly (tail with γ = ‖ΠΦ^{k}‖∞)")


def _f_terminal_as_published(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    tm = _model(s, ctx)
    w = c["witness"]
    idx = integer(w, "nominal_index", minimum=0, maximum=MAX_NOMINAL_INDEX)
    # the thesis' rows G C_D Φ_D^j ≤ g for j = 0..index (constant U), proved to be the
    # maximal admissible set by the implied rows of step index + 1 (Gilbert–Tan)
    GCD = tm.G * tm.C_D
    F: list[list[Fraction]] = []
    f: list[Fraction] = []
    for j in range(idx + 1):
        F += mat_to_rows(GCD * tm.phi_d_power(j))
        f += list(tm.g)
    nxt = mat_to_rows(GCD * tm.phi_d_power(idx + 1))
    implied = w.get("implied")
    require(isinstance(implied, list) and len(implied) == len(nxt), "one implied-row witness per row of the next step")
    assert isinstance(implied, list)
    for r, (row, d) in enumerate(zip(nxt, implied, strict=True)):
        try:
            dw = dual_from_json(d, len(F))
        except ValueError as exc:
            raise Refused(f"implied row {r}: {exc}") from None
        require(verify_dual(F, f, row, dw, tm.g[r]), f"row {r} of step {idx + 1} is not implied: the index is not final")
    Fm = fmat(F)
    for s_ in range(s.horizon):
        f = [v - tm.support_w(r) for v, r in zip(f, mat_to_rows(Fm * tm.phi_d_power(s_) * tm.T), strict=True)]
    i = integer(w, "row", minimum=0, maximum=len(F) - 1)
    z = rational_list(w.get("z"), "witness z", length=(s.agents - 1) * s.n)
    require(all(_dot(r, z) <= b for r, b in zip(F, f, strict=True)), "z ∉ X^f ⊖ R_N")
    FPhi, beta = _invariance_rows(s, ctx, [F[i]], [f[i]])
    require(_dot(FPhi[0], z) > beta[0], "z does not violate condition (ii)")
    return Verified("z ∈ X^f ⊖ R_N leaves it under the worst disturbance: Lemma 6's set is not invariant")


RULES: dict[str, Rule] = {
    "tube.tightened_inputs": Rule(_v_tightened, _f_tightened),
    "tube.terminal_constraints": Rule(_v_terminal_constraints),
    "tube.terminal_invariance": Rule(_v_terminal_invariance, _f_terminal_invariance),
    "tube.terminal_nonempty": Rule(_v_terminal_nonempty, _f_terminal_nonempty),
    "tube.initial_feasibility": Rule(_v_initial, _f_initial),
    "tube.recursive_feasibility": Rule(_v_recursive, _f_recursive, _decide_recursive),
    "tube.disagreement_bound": Rule(_v_disagreement, None, _decide_disagreement),
    "tube.terminal.as_published": Rule(None, _f_terminal_as_published),
}
