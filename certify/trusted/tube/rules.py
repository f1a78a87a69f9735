"""``certify check`` rules for the centralised tube-based robust MPC (thesis Chapter 2).

All on the exact model :class:`certify.trusted.tube.model.TubeModel`, rebuilt from the
scenario and the verified gain.  The checker derives every parameter it can (the
tightened bounds, the contraction power and the number of tail terms, the images of the
terminal rows) from the scenario itself, so a witness cannot steer it into an unbounded
computation; a terminal set is read once, from ``tube.terminal_constraints``.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from certify.trusted.common.rules import enclosure, gain_data
from certify.trusted.core import ids
from certify.trusted.core.exact import format_rational, sqrt_upper
from certify.trusted.core.lp import dual_from_json, verify_dual
from certify.trusted.core.roots import spectral_class
from certify.trusted.core.rules import Context, Refused, Rule, Verified, integer, matrix, rational, rational_list, require
from certify.trusted.core.scenario import Scenario
from certify.trusted.tube.model import (
    TAIL_TERMS,
    TubeModel,
    abs_row_sum,
    fmat,
    initial_lp,
    mat_to_rows,
)
from certify.trusted.tube.plan import disagreement_part, input_slack, simulate_plan
from certify.trusted.tube.states import (
    binding,
    exact_states,
    first_empty_step,
    least_bounds,
    state_rows,
    state_slack,
)
from certify.trusted.tube.switching import SwitchingPremises, switching_premises
from certify.trusted.tube.terminal import (
    disagreement_bound_sq,
    modal_contraction_holds,
)
from certify.trusted.tube.terminals import MAX_TERMINAL_ROWS, TerminalRules, terminal_rules
from certify.trusted.tube.tightening import support_increments

__all__ = ["RULES", "STATE_RULES", "SWITCHING_RULES", "MAX_TERMINAL_ROWS", "MAX_NOMINAL_INDEX"]

MAX_NOMINAL_INDEX = 300
"""Largest admissible index of the thesis' nominal terminal set the checker rebuilds."""


def _model(s: Scenario, ctx: Context) -> TubeModel:
    if "tube_model" not in ctx.cache:
        K, _P = gain_data(s, ctx.passed(ids.GAIN_RICCATI))
        ctx.cache["tube_model"] = TubeModel(s, K)
    tm: TubeModel = ctx.cache["tube_model"]
    return tm


def _dot(a: Any, b: Any) -> Fraction:
    return sum((x * y for x, y in zip(a, b, strict=True)), Fraction(0))


# ---------------------------------------------------------------- tightened inputs


def _bounds(s: Scenario, ctx: Context, c: dict[str, Any]) -> tuple[list[list[Fraction]], Fraction]:
    tm = _model(s, ctx)
    bounds = [tm.tightened_bounds(t) for t in range(s.horizon + 1)]
    w = c["witness"]
    require(
        w.get("min_bounds") == [format_rational(min(row)) for row in bounds],
        "the stored smallest tightened bounds differ from the support sums recomputed here",
    )
    if "bounds" in w:
        require(
            w["bounds"] == [[format_rational(v) for v in row] for row in bounds],
            "the stored tightened bounds differ from the exact support sums",
        )
    return bounds, min(v for row in bounds for v in row)


def _pass_tightened_inputs(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    _b, low = _bounds(s, ctx, c)
    require(low > 0, "some U_t does not contain 0 in its interior")
    return Verified(f"U_0..U_{s.horizon} recomputed exactly, smallest bound {float(low):.6g} > 0", low)


def _fail_tightened_inputs(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    require(_model(s, ctx).sigma_exact, "the tightened bounds at this size are upper bounds, which prove no FAIL")
    _b, low = _bounds(s, ctx, c)
    require(low <= 0, "every tightened bound is positive")
    return Verified(f"a tightened bound is {float(low):.6g} ≤ 0: some U_t loses 0 from its interior", low)


# ---------------------------------------------------------------- the terminal set


def _terminal(s: Scenario, ctx: Context) -> tuple[TerminalRules, dict[str, Any]]:
    """The terminal set of tube.terminal_constraints' witness, read and checked once:
    its kind's rules (:mod:`certify.trusted.tube.terminals`) and its exact data."""
    if "terminal" not in ctx.cache:
        w = ctx.certificates[ids.TUBE_TERMINAL_CONSTRAINTS]["witness"]
        rules = terminal_rules(s, w.get("kind"))
        ctx.cache["terminal"] = (rules, rules.read(s, w))
    got: tuple[TerminalRules, dict[str, Any]] = ctx.cache["terminal"]
    return got


def _pass_terminal_constraints(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    rules, term = _terminal(s, ctx)
    return rules.constraints(s, _model(s, ctx), term, c)


def _same_kind(w: dict[str, Any], term: dict[str, Any]) -> None:
    require(w.get("kind") == term["kind"], "the kind differs from tube.terminal_constraints'")


def _pass_terminal_invariance(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    rules, term = _terminal(s, ctx)
    _same_kind(c["witness"], term)
    return rules.invariance(s, _model(s, ctx), term, c["witness"], ctx)


def _nonempty_margin(s: Scenario, c: dict[str, Any], ctx: Context) -> Fraction:
    rules, term = _terminal(s, ctx)
    _same_kind(c["witness"], term)
    return rules.interior_radius(s, _model(s, ctx), term, c["witness"])


def _pass_terminal_nonempty(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    if c["witness"].get("refutation") == "negative_bound":
        raise Refused("a refutation is stored under a PASS")
    margin = _nonempty_margin(s, c, ctx)
    require(margin > 0, "the ∞-ball radius around 0 inside X_f is not positive")
    return Verified(f"0 ∈ int X_f: the ∞-ball of radius {float(margin):.6g} lies inside", margin)


def _fail_terminal_nonempty(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    w = c["witness"]
    if w.get("refutation") == "negative_bound":
        tm = _model(s, ctx)
        j = integer(w, "j", minimum=1, maximum=2 * MAX_NOMINAL_INDEX)
        r = integer(w, "row", minimum=0, maximum=len(tm.g) - 1)
        h = support_increments(s, tm.K, s.horizon + j)
        bound = tm.g[r] - sum((step[r] for step in h), Fraction(0))
        require(rational(w, "bound") == bound and bound < 0, "the tightened bound ū_{N+j} is not the stored negative value")
        return Verified(f"ū_(N+{j}) of row {r} is exactly {float(bound):.4g} < 0: no X_f with (i), (ii) contains 0")
    margin = _nonempty_margin(s, c, ctx)
    require(margin <= 0, "the radius is positive")
    return Verified("0 is not an interior point of X_f", margin)


# ---------------------------------------------------------------- initial feasibility

PLAN_CHARS = 120
"""Most characters of one entry of the tube's initial plan c (see :func:`_pass_initial_feasibility`)."""


def _pass_initial_feasibility(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    ctx.passed(ids.TUBE_TIGHTENED_INPUTS)
    ctx.passed(ids.TUBE_TERMINAL_CONSTRAINTS)
    tm = _model(s, ctx)
    rules, term = _terminal(s, ctx)
    N, M, m = s.horizon, s.agents, s.m
    # the plan is rounded from floats to ≤ 15 significant digits over a power of ten, so no
    # entry needs more than PLAN_CHARS characters; longer ones could only make the exact
    # simulation below slow (distinct long denominators compound along the horizon)
    flat = rational_list(c["witness"].get("c"), "witness c", length=N * M * m, max_chars=PLAN_CHARS)
    plan = [[tuple(flat[(t * M + i) * m : (t * M + i + 1) * m]) for i in range(M)] for t in range(N)]
    xs, us = simulate_plan(s, tm.K, plan)
    slack = input_slack(s, us, tm.tightened_bounds)
    require(slack >= 0, "an input bound of Problem 2 fails along the plan")
    require(rules.holds_at(s, term, disagreement_part(xs[N])), "x(N) leaves X_f")
    if s.relative is not None:
        ctx.passed(ids.TUBE_TIGHTENED_STATES)
        ctx.passed(ids.TUBE_TERMINAL_STATES)
        assert tm.state_tau is not None
        require(state_slack(s, xs, tm.state_tau) >= 0, "a tightened relative state bound fails along the plan")
    return Verified("the rational plan, simulated exactly from x0, keeps every input bound and ends in X_f", slack)


def _fail_initial_feasibility(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    tm = _model(s, ctx)
    rules, term = _terminal(s, ctx)
    require(s.horizon * s.agents * s.m <= 400, "the exact LP of this size is not rebuilt")
    F, f = rules.outer_rows(s, term, c["witness"])
    A, b = initial_lp(tm, F, f)
    try:
        far = dual_from_json(c["witness"].get("farkas"), len(A))
    except ValueError as exc:
        raise Refused(f"the Farkas certificate is malformed ({exc})") from None
    require(verify_dual(A, b, [Fraction(0)] * len(A[0]), far) and far.bound < 0, "the Farkas certificate does not verify")
    return Verified(f"y ≥ 0, Aᵀy = 0, bᵀy < 0: Problem 2 is infeasible at x0{rules.enlarged}")


# ---------------------------------------------------------------- relative state bounds (Theorem S)


def _state_binding(s: Scenario, c: dict[str, Any], ctx: Context) -> tuple[int, Fraction, list[list[Fraction]]]:
    """The binding row recomputed here, checked against the witness's pair, row and τ_N."""
    tm = _model(s, ctx)
    tau = tm.state_tau
    assert tau is not None and s.relative is not None
    k, room = binding(s, tau[s.horizon])
    i, j, r = state_rows(s)[k]
    w = c["witness"]
    require(
        w.get("pair") == [i + 1, j + 1] and w.get("row") == r + 1, "the binding pair or row differs from the one recomputed"
    )
    require(w.get("tau_N") == format_rational(tau[s.horizon][k]), "τ_N differs from the exact support sums")
    want = [[format_rational(v) for v in row] for row in least_bounds(s, tau)]
    require(w.get("least_bounds") == want, "the stored least tightened state bounds differ from the exact ones")
    return k, room, tau


def _pass_tightened_states(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    _k, room, _tau = _state_binding(s, c, ctx)
    require(room > 0, "some X_t does not contain 0 in its interior")
    return Verified(f"X_0..X_{s.horizon} recomputed exactly, least relative room {float(room):.6g} > 0", room)


def _fail_tightened_states(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    require(exact_states(s), "the tightened state bounds at this size are upper bounds, which prove no FAIL")
    k, room, tau = _state_binding(s, c, ctx)
    require(room <= 0, "every tightened relative state bound is positive")
    step = first_empty_step(s, tau, k)
    require(c["witness"].get("step") == step, "the step at which the bound is reached differs")
    return Verified(f"the tightened relative bound of the binding pair is ≤ 0 from step {step}", room)


def _pass_terminal_states(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    ctx.passed(ids.TUBE_TIGHTENED_STATES)
    rules, term = _terminal(s, ctx)
    _same_kind(c["witness"], term)
    return rules.states(s, _model(s, ctx), term, c["witness"])


# ---------------------------------------------------------------- recursive feasibility, disagreement

_PREMISES = (ids.TUBE_TIGHTENED_INPUTS, ids.TUBE_TERMINAL_CONSTRAINTS, ids.TUBE_TERMINAL_INVARIANCE)
_STATE_PREMISES = (ids.TUBE_TIGHTENED_STATES, ids.TUBE_TERMINAL_STATES)


def _decide_recursive_feasibility(s: Scenario, ctx: Context) -> str:
    st = [ctx.status(i) for i in (*_PREMISES, *(_STATE_PREMISES if s.relative is not None else ()))]
    if all(v == "PASS" for v in st):
        return "PASS"
    return "FAIL" if "FAIL" in st else "INCONCLUSIVE"


def _pass_recursive_feasibility(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    return Verified("(i), (ii) and the tightening are PASS: the shifted sequence with 0 appended stays admissible")


def _fail_recursive_feasibility(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    return Verified("a premise of the argument is refuted (FAIL, re-verified on its own line)")


def _decide_disagreement_bound(s: Scenario, ctx: Context) -> str | None:
    ok = all(ctx.status(i) == "PASS" for i in (ids.TUBE_RECURSIVE_FEASIBILITY, ids.TUBE_INITIAL_FEASIBILITY))
    return None if ok else "INCONCLUSIVE"


def _pass_disagreement_bound(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    ctx.passed(ids.TUBE_RECURSIVE_FEASIBILITY)
    ctx.passed(ids.TUBE_INITIAL_FEASIBILITY)
    w = c["witness"]
    tm = _model(s, ctx)
    if w.get("method") == "modal":
        P = matrix(w.get("P"), "witness P", rows=s.n, cols=s.n)
        rho = rational(w, "rho")
        lo, hi = enclosure(s, w, ctx)
        require(modal_contraction_holds(s.A, s.B, tm.K, P, rho, lo, hi), "(P, ρ) is not a common contraction of the modes")
        beta = rational(w, "beta")
        require(beta == sqrt_upper(disagreement_bound_sq(s, P, rho), bits=32), "β is not the rounded-up √β²")
        return Verified(f"β = {float(beta):.6g}: limsup √V(Πx) ≤ σ_W/(1 − ρ) and |x_a − x_b|_i ≤ √(2(P⁻¹)_ii)·√V(Πx)")
    require(w.get("method") == "tail", "the method must be 'tail' or 'modal'")
    require(s.agents * s.n <= 16, "the exact tail bound is used for M·n ≤ 16 only")
    require(integer(w, "terms", minimum=0, maximum=10**9) == TAIL_TERMS, f"the tail bound uses {TAIL_TERMS} exact terms")
    try:
        k, gamma = tm.contraction()
    except ArithmeticError as exc:
        raise Refused(str(exc)) from None
    same = integer(w, "k", minimum=1, maximum=10**9) == k and rational(w, "gamma") == gamma
    require(same, f"the contraction is ‖ΠΦ^{k}‖∞ (the first k with γ ≤ 1/2, else the best up to the limit)")
    require(gamma < 1 and abs_row_sum(tm.Pi * tm.phi_power(k)) == gamma, "γ is not ‖ΠΦ^k‖∞ < 1")
    dirs = tm.disagreement_directions()
    per = [tm.infinite_support_bound(e, TAIL_TERMS, k, gamma) for _, _, _, e in dirs]
    beta = max(per)
    require(rational(w, "beta") == beta, "β differs from the exact bound")
    want = [[a + 1, b + 1, i + 1, format_rational(v)] for v, (a, b, i, _e) in zip(per, dirs, strict=True)]
    require(w.get("per_pair") == want, "per_pair differs from the bounds recomputed for each pair")
    return Verified(f"β = {float(beta):.6g} recomputed exactly (tail with γ = ‖ΠΦ^{k}‖∞)")


# ---------------------------------------------------------------- the published-design audit


def _fail_terminal_as_published(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    tm = _model(s, ctx)
    w = c["witness"]
    idx = integer(w, "nominal_index", minimum=0, maximum=MAX_NOMINAL_INDEX)
    require((s.agents - 1) * s.n <= 16, "the audit's nominal set is rebuilt for (M − 1)·n ≤ 16 only")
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
    row_phi = mat_to_rows(fmat([F[i]]) * tm.Phi_D)[0]
    beta = f[i] - tm.support_w(mat_to_rows(fmat([F[i]]) * tm.phi_d_power(s.horizon) * tm.T)[0])
    require(_dot(row_phi, z) > beta, "z does not violate condition (ii)")
    return Verified("z ∈ X^f ⊖ R_N leaves it under the worst disturbance: Lemma 6's set is not invariant")


# ---------------------------------------------------------------- the consensus mode


def _decide_consensus_mode(s: Scenario, ctx: Context) -> str:
    return "PASS"


def _pass_consensus_mode(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    kind = spectral_class(s.A)["class"]
    require(c["witness"].get("class") == kind, f"the spectral class of A is {kind}")
    return Verified(f"A is {kind}")


def _switching(s: Scenario, ctx: Context) -> tuple[SwitchingPremises | None, str]:
    """Theorem T′'s premises from the verified terminal set, gain and family (or None with
    the reason they do not apply)."""
    if s.relative is not None or s.absolute is not None:
        return None, "state bounds are not carried to switching for the tube scheme"
    if any(
        ctx.status(i) != "PASS" for i in (ids.TUBE_TERMINAL_CONSTRAINTS, ids.TUBE_TERMINAL_INVARIANCE, ids.NETWORK_SPECTRUM)
    ):
        return None, "needs tube.terminal_constraints, tube.terminal_invariance and network.spectrum PASS"
    rules, term = _terminal(s, ctx)
    got = rules.common_ellipsoid(s, term, ctx.certificates[ids.TUBE_TERMINAL_INVARIANCE]["witness"])
    if got is None:
        return None, "Theorem T′ rests on the modal ellipsoid terminal set"
    P, alpha, rho, lo, hi = got
    wn = ctx.certificates[ids.NETWORK_SPECTRUM]["witness"]
    if not (lo <= rational(wn, "lambda_lo") and rational(wn, "lambda_hi") <= hi):
        return None, "the terminal set's contraction is not proved on the family's interval"
    return switching_premises(s, _model(s, ctx).K, P, alpha, rho), ""


def _decide_switching(s: Scenario, ctx: Context) -> str:
    got, _why = _switching(s, ctx)
    return "PASS" if got is not None and got.disturbance_ok and got.start_ok else "INCONCLUSIVE"


def _pass_switching(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    got, why = _switching(s, ctx)
    require(got is not None, why)
    assert got is not None
    want = {"alpha_s": format_rational(got.alpha_s), "V0": format_rational(got.start), "beta": format_rational(got.beta)}
    require(c["witness"] == want, "α_s, V(Πx(0)) or β′ differs from the exact values")
    require(got.disturbance_ok and got.start_ok, "σ_W² > (1 − ρ)²α_s or V(Πx(0)) > α_s")
    return Verified(
        "Theorem T′: σ_W² ≤ (1 − ρ)²α_s and V(Πx(0)) ≤ α_s, exactly, with the terminal ellipsoid's contraction "
        f"on the family's interval; β′ = {float(got.beta):.6g} recomputed",
        1 - got.start / got.alpha_s if got.alpha_s else Fraction(1),
    )


RULES: dict[str, Rule] = {
    ids.TUBE_TIGHTENED_INPUTS: Rule(_pass_tightened_inputs, _fail_tightened_inputs),
    ids.TUBE_TERMINAL_CONSTRAINTS: Rule(_pass_terminal_constraints),
    ids.TUBE_TERMINAL_INVARIANCE: Rule(_pass_terminal_invariance),
    ids.TUBE_TERMINAL_NONEMPTY: Rule(_pass_terminal_nonempty, _fail_terminal_nonempty),
    ids.TUBE_INITIAL_FEASIBILITY: Rule(_pass_initial_feasibility, _fail_initial_feasibility),
    ids.TUBE_RECURSIVE_FEASIBILITY: Rule(
        _pass_recursive_feasibility, _fail_recursive_feasibility, _decide_recursive_feasibility
    ),
    ids.TUBE_DISAGREEMENT_BOUND: Rule(_pass_disagreement_bound, None, _decide_disagreement_bound),
    ids.TUBE_CONSENSUS_MODE: Rule(_pass_consensus_mode, None, _decide_consensus_mode),
    ids.TUBE_TERMINAL_AS_PUBLISHED: Rule(None, _fail_terminal_as_published),
}
"""The checker's rules for the tube scheme's own lines (Theorem 2)."""

STATE_RULES: dict[str, Rule] = {
    ids.TUBE_TIGHTENED_STATES: Rule(_pass_tightened_states, _fail_tightened_states),
    ids.TUBE_TERMINAL_STATES: Rule(_pass_terminal_states),
}
"""The rules of the relative state bound's lines (Theorem S; an extension's)."""


SWITCHING_RULES: dict[str, Rule] = {ids.TUBE_SWITCHING: Rule(_pass_switching, None, _decide_switching)}
"""The rule of Theorem T′'s line (the network extension's)."""
