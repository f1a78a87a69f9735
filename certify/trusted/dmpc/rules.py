"""``certify check`` rules for the distributed MPC scheme (thesis Chapter 3)."""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction
from typing import Any

from certify.trusted.common.rules import enclosure
from certify.trusted.core import ids
from certify.trusted.core.exact import (
    Matrix,
    format_rational,
    inertia,
    is_symmetric,
    matmul,
    matvec,
    neg,
    quad_form,
    scale,
    solve,
    sub,
    transpose,
)
from certify.trusted.core.margins import bracket_holds
from certify.trusted.core.pool import map_agents
from certify.trusted.core.proofs import is_negative_definite, is_positive_definite, lambda_max_at_most
from certify.trusted.core.rules import (
    Context,
    Refused,
    Rule,
    Verified,
    integer,
    matrix,
    rational,
    rational_list,
    require,
    shared_denominator,
    stored_margin,
    witness_chars_limit,
)
from certify.trusted.core.scenario import Scenario
from certify.trusted.core.spread import spread_margin, spread_rows
from certify.trusted.core.start import refuted_at_start, start_witness, start_words
from certify.trusted.dmpc.corrected import (
    cached_reference,
    corrected_check,
    correction_map,
    farkas_gap,
)
from certify.trusted.dmpc.model import (
    LocalData,
    admissibility_margin,
    beta_max_sq,
    cases,
    decrease_matrix_on_d,
    k0_kkt_holds,
    k0_local,
    k1_local,
    lagrangian_minimum,
    local_slack,
    lyapunov_defect,
    mode_matrix,
    mode_slack_holds,
    plan,
    tightening_margins,
)
from certify.trusted.dmpc.switching import common_level, common_start, spread_premise, switched

__all__ = [
    "THESIS_RULES",
    "CORRECTED_RULES",
    "CORRECTED_STATE_RULES",
    "CORRECTED_SWITCHING_RULES",
    "MAX_REFUTATION_DIM",
    "theorem_rule",
    "pass_initial_corrected",
    "Start",
]

MAX_REFUTATION_DIM = 240
"""Largest (M−1)·n for which a refutation vector on D is checked."""


def _data(s: Scenario) -> tuple[Matrix, Matrix, Fraction]:
    require(s.S2 is not None and s.K is not None and s.beta_s is not None, "not a dmpc scenario")
    assert s.S2 is not None and s.K is not None and s.beta_s is not None
    return s.S2, s.K, s.beta_s


def _vec(w: dict[str, Any], key: str, length: int) -> tuple[Fraction, ...]:
    return tuple(rational_list(w.get(key), f"witness {key}", length=length))


def _s2_not_pd(s: Scenario, S2: Matrix, w: dict[str, Any]) -> Verified:
    x = _vec(w, "x", s.n)
    require(any(x) and quad_form(S2, x) <= 0, "xᵀS2x > 0")
    return Verified("xᵀS2x ≤ 0: S2 is not positive definite")


def _decide_s2_lyapunov(s: Scenario, ctx: Context) -> str:
    S2, _K, _b = _data(s)
    ok = is_positive_definite(S2) and inertia(lyapunov_defect(s.A, S2))[1] == 0
    return "PASS" if ok else "FAIL"


def _pass_s2_lyapunov(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    return Verified("S2 ≻ 0 and S2 − AᵀS2A ⪰ 0 by exact inertia")


def _fail_s2_lyapunov(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    S2, _K, _b = _data(s)
    w = c["witness"]
    if w.get("refutation") == "S2_not_pd":
        return _s2_not_pd(s, S2, w)
    if w.get("refutation") == "lyapunov_negative":
        x = _vec(w, "x", s.n)
        require(any(x) and quad_form(lyapunov_defect(s.A, S2), x) < 0, "xᵀ(S2 − AᵀS2A)x ≥ 0")
        return Verified("xᵀ(S2 − AᵀS2A)x < 0 for the witness x")
    return Verified("S2 − AᵀS2A has a negative eigenvalue (exact inertia)")


def _pass_mode_decrease(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    S2, K, _b = _data(s)
    lo, hi = enclosure(s, c["witness"], ctx)
    require(is_positive_definite(S2), "S2 is not positive definite")
    for name, lam in (("λ_lo", lo), ("λ_hi", hi)):
        require(is_negative_definite(mode_matrix(s.A, s.B, K, S2, lam)), f"F({name}) is not negative definite")
    m = stored_margin(c)
    require(m is not None, "a PASS of dmpc.mode_decrease carries its bracketed margin")
    assert m is not None
    require(
        bracket_holds(lambda x: mode_slack_holds(s.A, s.B, K, S2, lo, hi, x), m),
        "the margin is not the slack of S2 ≻ 0, F(λ_lo) ≺ 0, F(λ_hi) ≺ 0 rounded down to the grid",
    )
    return Verified("S2 ≻ 0, F(λ_lo) ≺ 0, F(λ_hi) ≺ 0 by exact LDLᵀ (margin bracketed exactly)", m)


def _fail_mode_decrease(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    S2, K, _b = _data(s)
    w = c["witness"]
    if ("lambda_lo" in w) | ("lambda_hi" in w):  # the enclosure the run tried, re-proved like any other
        enclosure(s, w, ctx)
    if w.get("refutation") == "S2_not_pd":
        return _s2_not_pd(s, S2, w)
    require(w.get("refutation") == "increase_on_D", "unknown refutation")
    dim = (s.agents - 1) * s.n
    require(dim <= MAX_REFUTATION_DIM, "D is too large for the exact refutation")
    z = _vec(w, "z", dim)
    require(any(z), "z is zero")
    require(quad_form(decrease_matrix_on_d(s.A, s.B, K, S2, s.graph.dense()), z) >= 0, "V decreases along z")
    return Verified("x = (V⊗I)z ∈ D with V(Φx) ≥ V(x): the modes do not decrease V")


def _admissible(s: Scenario) -> tuple[bool, Fraction | None, list[Fraction], int]:
    S2, _K, beta = _data(s)
    if not is_positive_definite(S2):
        return False, None, [], 0
    q, dmax, bmax2 = beta_max_sq(s)
    return bmax2 is None or beta * beta <= bmax2, bmax2, q, dmax


def _decide_terminal_admissible(s: Scenario, ctx: Context) -> str:
    return "PASS" if _admissible(s)[0] else "FAIL"


def _admissible_margin(s: Scenario, c: dict[str, Any], bmax2: Fraction | None) -> Fraction | None:
    m = admissibility_margin(bmax2, s.beta_s if s.beta_s is not None else Fraction(0))
    return None if m is None else Fraction(m)


def _admissible_fields(s: Scenario, c: dict[str, Any], q: list[Fraction], dmax: int, bmax2: Fraction | None) -> None:
    """The witness's q, degree_max and beta_max_sq are the ones recomputed here."""
    w = c["witness"]
    require(w.get("q") == [format_rational(v) for v in q], "q differs from (G_rK)S2⁻¹(G_rK)ᵀ recomputed here")
    require(w.get("degree_max") == dmax, "degree_max differs from the graph's largest degree")
    want = None if bmax2 is None else format_rational(bmax2)
    require(w.get("beta_max_sq") == want, "beta_max_sq differs from the largest admissible β_s² recomputed here")


def _pass_terminal_admissible(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    _ok, bmax2, q, dmax = _admissible(s)
    _admissible_fields(s, c, q, dmax, bmax2)
    return Verified("β_s²·d_max·(G_rK)S2⁻¹(G_rK)ᵀ ≤ g_r² for every row, exactly", _admissible_margin(s, c, bmax2))


def _fail_terminal_admissible(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    S2, K, beta = _data(s)
    w = c["witness"]
    if w.get("refutation") == "S2_not_pd":
        return _s2_not_pd(s, S2, w)
    _ok, bmax2, q, dmax = _admissible(s)
    _admissible_fields(s, c, q, dmax, bmax2)
    require(w.get("refutation") == "point_in_omega", "unknown refutation")
    i = integer(w, "agent", minimum=1, maximum=s.agents) - 1
    r = integer(w, "row", minimum=1, maximum=len(s.u_H)) - 1
    alpha = rational(w, "alpha")
    row = s.u_H[r]
    k = tuple(sum((row[a] * K[a][b] for a in range(s.m)), Fraction(0)) for b in range(s.n))
    xi = tuple(alpha * v[0] for v in solve(S2, tuple((v,) for v in k)))
    d = s.graph.degree(i)
    require(d * quad_form(S2, xi) <= beta * beta, "the point is not in Ω")  # x = e_i ⊗ x_i: xᵀ(L⊗S2)x = L_ii·x_iᵀS2x_i
    u = matvec(K, tuple(d * v for v in xi))  # u_i = K Σ_j L_ij x_j = L_ii K x_i
    require(sum((a * b for a, b in zip(row, u, strict=True)), Fraction(0)) > s.u_h[r], "the input is within the bound")
    return Verified(
        f"a point of Ω (agent {i + 1} only) whose linear input breaks row {r + 1}", _admissible_margin(s, c, bmax2)
    )


def _pass_inverse_optimality(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    S2, K, _b = _data(s)
    w = c["witness"]
    R = matrix(w.get("R"), "witness R", rows=s.m, cols=s.m)
    hi = rational(w, "lambda_hi")
    require(lambda_max_at_most(s.graph, hi), f"λ_hi = {hi} is not proved ≥ λM")
    require(is_symmetric(R), "R is not symmetric")
    BtS2 = matmul(transpose(s.B), S2)
    require(matmul(R, K) == neg(matmul(BtS2, s.A)), "RK ≠ −BᵀS2A")
    require(is_positive_definite(sub(R, scale(hi, matmul(BtS2, s.B)))), "R − λ_hi·BᵀS2B is not positive definite")
    return Verified("RK = −BᵀS2A and R ≻ λ_hi·BᵀS2B ⪰ λM·BᵀS2B exactly")


def _fail_inverse_optimality(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    S2, K, _b = _data(s)
    w = c["witness"]
    G = matmul(matmul(transpose(s.B), S2), s.A)
    if w.get("refutation") == "kernel_vector":
        y = _vec(w, "y", s.n)
        require(all(v == 0 for v in matvec(K, y)), "Ky ≠ 0")
        require(any(v != 0 for v in matvec(G, y)), "BᵀS2Ay = 0")
        return Verified("Ky = 0 but BᵀS2Ay ≠ 0, so no R has RK = −BᵀS2A")
    require(w.get("refutation") == "R_not_symmetric", "unknown refutation")
    try:  # K of full row rank: R = −BᵀS2A·Kᵀ(KKᵀ)⁻¹ is the only solution of RK = −BᵀS2A
        R = transpose(solve(matmul(K, transpose(K)), transpose(neg(matmul(G, transpose(K))))))
    except ValueError:
        raise Refused("K does not have full row rank, so R is not unique") from None
    require(matmul(R, K) == neg(G) and not is_symmetric(R), "the unique R is symmetric (or does not solve RK = −BᵀS2A)")
    return Verified("the only R with RK = −BᵀS2A is not symmetric")


def _tightening(s: Scenario, c: dict[str, Any], *, upper: bool) -> tuple[Fraction, bool]:
    """(smallest lower bound of the tightened margins over the cases, whether some
    upper bound is ≤ 0); the witness's case list must match the graph."""
    _S2, K, _b = _data(s)
    cs = cases(s)
    stored = c["witness"].get("cases")
    require(isinstance(stored, list) and len(stored) == len(cs), "the witness cases do not match the graph")
    assert isinstance(stored, list)
    worst: Fraction | None = None
    refuted = False
    for case, st in zip(cs, stored, strict=True):
        require(isinstance(st, dict), "a witness case is malformed")
        require(
            st.get("degree") == case.degree and rational(st, "omega") == case.omega, "a witness case differs from the graph"
        )
        require(st.get("agents") == len(case.agents), f"degree {case.degree}: the number of agents differs from the graph")
        low = tightening_margins(s.A, s.B, K, s.u_H, s.u_h, case.degree, case.omega, s.horizon)
        m = min(v for row in low for v in row)
        require(rational(st, "min_margin") == m, f"degree {case.degree}: the stored margin differs from the recomputed one")
        worst = m if worst is None else min(worst, m)
        if upper and m <= 0:
            up = tightening_margins(s.A, s.B, K, s.u_H, s.u_h, case.degree, case.omega, s.horizon, upper=True)
            refuted = refuted or any(v <= 0 for row in up for v in row)
    assert worst is not None
    return worst, refuted


def _pass_tightened_inputs(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    worst, _ = _tightening(s, c, upper=False)
    require(worst > 0, "a tightened bound is not positive")
    return Verified("every tightened local bound > 0 (rational upper bounds of the norms), per (d_i, Ω_i) case", worst)


def _fail_tightened_inputs(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    worst, refuted = _tightening(s, c, upper=True)
    require(refuted, "no tightened bound is proved ≤ 0")
    return Verified("a tightened bound is ≤ 0 (upper bound of the margin, exact)", worst)


def _k0_plans(s: Scenario, w: dict[str, Any]) -> list[list[tuple[Fraction, ...]]]:
    """Re-verify the k = 0 optima (exact KKT) and return the plans they give."""
    k0 = w.get("k0")
    require(isinstance(k0, list) and len(k0) == s.agents, "one k0 entry per agent is needed")
    assert isinstance(k0, list)

    def one(i: int) -> list[tuple[Fraction, ...]]:
        e = k0[i]
        ld = k0_local(s, i)
        require(isinstance(e, dict), f"agent {i + 1}: the k0 entry is malformed")
        c = [tuple(rational_list(row, "c", length=s.m)) for row in _rows(e.get("c"), s.horizon, f"agent {i + 1}: c")]
        active_raw = e.get("active")
        require(
            isinstance(active_raw, list)
            and all(isinstance(p, list) and len(p) == 2 and all(type(v) is int for v in p) for p in active_raw),
            f"agent {i + 1}: the active set is malformed",
        )
        assert isinstance(active_raw, list)
        active = [(t, r) for t, r in active_raw]
        require(
            all(0 <= t < s.horizon and 0 <= r < len(s.u_H) for t, r in active), f"agent {i + 1}: active set out of range"
        )
        lam = rational_list(e.get("multipliers"), f"agent {i + 1}: multipliers", length=len(active))
        require(k0_kkt_holds(s, ld, c, lam, active), f"agent {i + 1}: the k = 0 plan is not the exact optimum (KKT)")
        return plan(s, ld, c)[0]

    return list(map_agents(one, s.agents, what="check: k = 0 optima"))


def _rows(v: Any, count: int, what: str) -> list[Any]:
    require(isinstance(v, list) and len(v) == count, f"{what} needs {count} entries")
    assert isinstance(v, list)
    return v


def _pass_initial_feasibility_thesis(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    w = c["witness"]
    plans = _k0_plans(s, w)
    k1w = _rows(w.get("k1"), s.agents, "k1")

    def one(i: int) -> Fraction:
        ld: LocalData = k1_local(s, plans, i)
        rows = _rows(k1w[i], s.horizon, f"agent {i + 1}: c at k = 1")
        cs = [tuple(rational_list(row, "c", length=s.m)) for row in rows]
        bad, slack = local_slack(s, ld, cs)
        require(not bad, f"agent {i + 1}: P_i at k = 1 is violated ({', '.join(bad[:3])})")
        return slack

    slacks = list(map_agents(one, s.agents, what="check: k = 1 points"))
    return Verified("k = 0 plans are the exact optima (KKT); every P_i at k = 1 holds exactly at the witness", min(slacks))


def _fail_initial_feasibility_thesis(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    w = c["witness"]
    require(w.get("refutation") == "lagrangian", "unknown refutation")
    plans = _k0_plans(s, w)
    i = integer(w, "agent", minimum=1, maximum=s.agents) - 1
    lam = [rational_list(row, "lambda", length=len(s.u_H)) for row in _rows(w.get("lambda"), s.horizon, "lambda")]
    mu = rational_list(w.get("mu"), "mu", length=s.horizon)
    low = lagrangian_minimum(s, k1_local(s, plans, i), lam, mu, rational(w, "nu"))
    require(low is not None and low > 0, "the Lagrangian is not positive everywhere")
    assert low is not None
    return Verified(f"P_{i + 1} at k = 1 is infeasible: min ℓ = {float(low):.3g} > 0 with multipliers ≥ 0", -low)


def _decide_recursive_feasibility_thesis(s: Scenario, ctx: Context) -> str:
    return "INCONCLUSIVE"  # no sufficient condition is proved for the thesis' variant (theory.md §9.9)


# ----------------------------------------------------------------- the corrected variant (theory.md §6.5)

_THEOREM_R = (ids.DMPC_MODE_DECREASE, ids.DMPC_TERMINAL_ADMISSIBLE, ids.DMPC_REFERENCE)


def _decide_reference(s: Scenario, ctx: Context) -> str:
    assert s.beta_s is not None
    return "PASS" if s.beta_s * s.beta_s >= cached_reference(s, ctx).V0 else "FAIL"


def _reprove_reference(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    assert s.beta_s is not None and s.theta is not None
    ref = cached_reference(s, ctx)
    require(rational(c["witness"], "V0") == ref.V0, "V0 differs from V(r(0)) computed here")
    require(
        c["witness"] == {"V0": format_rational(ref.V0), "theta": format_rational(s.theta)},
        "the witness must hold V0 and the scenario's θ, nothing else",
    )
    b2 = s.beta_s * s.beta_s
    return Verified(f"V(r(0)) = {float(ref.V0):.6g} against β_s² = {float(b2):.6g}", 1 - ref.V0 / b2)


def _state_margin(s: Scenario, ctx: Context) -> tuple[Fraction, int] | None:
    assert s.relative is not None and s.rho is not None and s.S2 is not None
    V0, R = spread_premise(s, cached_reference(s, ctx).V0)
    rows = spread_rows(s.relative.H, s.S2, V0, R) if R is not None else None
    return None if rows is None else spread_margin(s.relative.H, s.relative.h, rows, s.rho)


def _decide_state_bounds(s: Scenario, ctx: Context) -> str:
    if start_witness(s, "relative") is not None:
        return "FAIL"
    ok = ctx.status(ids.DMPC_MODE_DECREASE) == "PASS" and _state_margin(s, ctx) is not None
    return "PASS" if ok else "INCONCLUSIVE"


def _pass_state_bounds(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    ctx.passed(ids.DMPC_MODE_DECREASE)  # S2 ≻ 0 and V(r(k)) ≤ V(r(0))
    _V0, R = spread_premise(s, Fraction(0))
    require(R is not None and c["witness"] == {"resistance_bound": format_rational(R)}, "the resistance bound differs")
    got = _state_margin(s, ctx)
    require(got is not None, "a relative state bound is not met by the reference's spread and the local tubes")
    assert got is not None
    if switched(s):
        return Verified("Theorem R′ₛ: s_r ≥ 0 and s_r² ≥ V_c(r(0))·2·H_rS2⁻¹H_rᵀ for every row, exactly", got[0])
    return Verified("Theorem Rₛ: s_r ≥ 0 and s_r² ≥ V(r(0))·R̄·H_rS2⁻¹H_rᵀ for every row, exactly", got[0])


def _fail_state_bounds(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    require(refuted_at_start(s, c, "relative"), "the witness is not the start's first violation of the relative bound")
    return Verified(start_words(c["witness"], "relative"))


Start = Callable[[int], "tuple[Fraction, ...] | None"]
"""The nominal start of agent i's initial plan when it is not x_i(0) (docs/theory.md §6.8)."""


def pass_initial_corrected(s: Scenario, c: dict[str, Any], ctx: Context, start: Start | None = None) -> Verified:
    """Every agent's plan, rounded as stored, corrected to end exactly at r_i(N) from its
    start (x_i(0), or ``start(i)``), checked exactly; the costs J_i are cached."""
    w = c["witness"]
    ref = cached_reference(s, ctx)
    W = correction_map(s)
    require(W is not None, "[A^(N−1)B … B] is rank deficient, so no plan is corrected exactly")
    assert W is not None
    raw = _rows(w.get("plans"), s.agents, "plans")
    stored_J = rational_list(w.get("J"), "J", length=s.agents)
    limit = witness_chars_limit(s)

    def one(i: int) -> tuple[Fraction, Fraction]:
        u = [tuple(rational_list(row, "u", length=s.m)) for row in _rows(raw[i], s.horizon, f"agent {i + 1}: plan")]
        shared_denominator((v for ut in u for v in ut), f"agent {i + 1}: plan", limit)
        x0 = None if start is None else start(i)
        bad, slack, cost = corrected_check(s, ref, i, u, W, x0)
        require(not bad, f"agent {i + 1}: the corrected plan breaks {', '.join(bad[:3])}")
        require(cost == stored_J[i], f"agent {i + 1}: J differs from the plan's exact cost")
        return slack, cost

    pairs = list(map_agents(one, s.agents, what="check: corrected plans"))
    slacks, costs = [p[0] for p in pairs], [p[1] for p in pairs]
    ctx.cache["J"] = costs
    return Verified("every agent's corrected plan keeps u ∈ U and ends exactly at r_i(N)", min(slacks))


def _pass_initial_feasibility_corrected(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    return pass_initial_corrected(s, c, ctx)


def _fail_initial_feasibility_corrected(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    w = c["witness"]
    require(w.get("refutation") == "farkas", "unknown refutation")
    i = integer(w, "agent", minimum=1, maximum=s.agents) - 1
    y = tuple(rational_list(w.get("y"), "y", length=s.n))
    gap = farkas_gap(s, cached_reference(s, ctx), i, y)
    require(gap is not None, "a Farkas refutation needs a box input set")
    assert gap is not None
    require(gap > 0, "yᵀ(r_i(N) − A^N x_i0) does not exceed the support of the reachable set")
    return Verified(f"agent {i + 1} cannot reach r_i(N): the Farkas gap is {float(gap):.4g} > 0", -gap)


_COUNT = {3: "three", 4: "four"}


def theorem_rule(name: str, premises: tuple[str, ...]) -> Rule:
    """The rule of a line that is PASS through Theorem ``name`` exactly when its premises
    are: decided from them, and a PASS names the theorem and its premises, nothing else."""

    def decide(s: Scenario, ctx: Context) -> str:
        return "PASS" if all(ctx.status(p) == "PASS" for p in premises) else "INCONCLUSIVE"

    def on_pass(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
        require(
            c["witness"] == {"theorem": name, "premises": list(premises)},
            f"the witness names Theorem {name} and its premises {list(premises)}, nothing else",
        )
        for p in premises:
            ctx.passed(p)
        return Verified(f"Theorem {name}: its {_COUNT.get(len(premises), len(premises))} premises are re-verified PASS")

    return Rule(on_pass, None, decide)


def _decide_convergence(s: Scenario, ctx: Context) -> str:
    deps = (ids.DMPC_RECURSIVE_FEASIBILITY, ids.DMPC_INITIAL_FEASIBILITY)
    return "PASS" if all(ctx.status(p) == "PASS" for p in deps) else "INCONCLUSIVE"


def _pass_convergence(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    ctx.passed(ids.DMPC_RECURSIVE_FEASIBILITY)
    ctx.passed(ids.DMPC_INITIAL_FEASIBILITY)
    J = rational_list(c["witness"].get("J"), "J", length=s.agents)
    require(ctx.cache.get("J") == J, "J differs from the exact costs of the initial plans")
    return Verified(f"consensus on A^k x̄ with ‖x_i(k) − r_i(k)‖² ≤ J_i ≤ {float(max(J)):.4g}")


def _pass_switching(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    wm = ctx.passed(ids.DMPC_MODE_DECREASE)  # S2 ≻ 0 and F(λ) ≺ 0 on the gain's interval
    wn = ctx.passed(ids.NETWORK_SPECTRUM)  # every member's nonzero spectrum inside [λ_lo, λ_hi]
    ctx.passed(ids.DMPC_INITIAL_FEASIBILITY)
    lo_m, hi_m = rational(wm, "lambda_lo"), rational(wm, "lambda_hi")
    lo_n, hi_n = rational(wn, "lambda_lo"), rational(wn, "lambda_hi")
    require(lo_m <= lo_n and hi_n <= hi_m, "dmpc.mode_decrease's interval does not contain the family's")
    level, start = common_level(s), common_start(s)
    want = {"beta_c_sq": None if level is None else format_rational(level), "V_c0": format_rational(start)}
    require(c["witness"] == want, "β_c² or V_c(r(0)) differs from the exact values")
    require(level is None or start <= level, "V_c(r(0)) exceeds the largest admissible β_c²")
    margin = Fraction(1) if level is None or level == 0 else 1 - start / level
    return Verified("Theorem R′: F ≺ 0 on the family's interval, V_c(r(0)) ≤ β_c², exactly", margin)


def _fail_terminal_set_as_published(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    _S2, K, _b = _data(s)
    w = c["witness"]
    i = integer(w, "agent", minimum=1, maximum=s.agents) - 1
    j = integer(w, "neighbour", minimum=1, maximum=s.agents) - 1
    r = integer(w, "row", minimum=1, maximum=len(s.u_H)) - 1
    require(j in s.graph.neighbours(i), "j is not a neighbour of i")
    xj = _vec(w, "x_hat_j", s.n)
    # x_i = 0 satisfies x_iᵀ Σ_j S2(x_i − x̂_j) = 0 ≤ β_s²/M; u_i = K Σ_j (0 − x̂_j) = −K x̂_j
    u = tuple(-v for v in matvec(K, xj))
    require(sum((a * b for a, b in zip(s.u_H[r], u, strict=True)), Fraction(0)) > s.u_h[r], "the input is within U")
    return Verified("x_i = 0 lies in X_i^f but its linear input leaves U")


_SHARED: dict[str, Rule] = {
    ids.DMPC_S2_LYAPUNOV: Rule(_pass_s2_lyapunov, _fail_s2_lyapunov, _decide_s2_lyapunov),
    ids.DMPC_MODE_DECREASE: Rule(_pass_mode_decrease, _fail_mode_decrease),
    ids.DMPC_TERMINAL_ADMISSIBLE: Rule(_pass_terminal_admissible, _fail_terminal_admissible, _decide_terminal_admissible),
    ids.DMPC_INVERSE_OPTIMALITY: Rule(_pass_inverse_optimality, _fail_inverse_optimality),
    ids.DMPC_TERMINAL_SET_AS_PUBLISHED: Rule(None, _fail_terminal_set_as_published),
}

THESIS_RULES: dict[str, Rule] = {
    **_SHARED,
    ids.DMPC_TIGHTENED_INPUTS: Rule(_pass_tightened_inputs, _fail_tightened_inputs),
    ids.DMPC_INITIAL_FEASIBILITY: Rule(_pass_initial_feasibility_thesis, _fail_initial_feasibility_thesis),
    ids.DMPC_RECURSIVE_FEASIBILITY: Rule(None, None, _decide_recursive_feasibility_thesis),
}
"""The checker's rules for the thesis' distributed variant (Algorithm 2)."""

CORRECTED_RULES: dict[str, Rule] = {
    **_SHARED,
    ids.DMPC_REFERENCE: Rule(_reprove_reference, _reprove_reference, _decide_reference),
    ids.DMPC_INITIAL_FEASIBILITY: Rule(_pass_initial_feasibility_corrected, _fail_initial_feasibility_corrected),
    ids.DMPC_RECURSIVE_FEASIBILITY: theorem_rule("R", _THEOREM_R),
    ids.DMPC_CONVERGENCE: Rule(_pass_convergence, None, _decide_convergence),
}
"""The checker's rules for the corrected variant (Theorem R, theory.md §6.5)."""

CORRECTED_STATE_RULES: dict[str, Rule] = {
    ids.DMPC_STATE_BOUNDS: Rule(_pass_state_bounds, _fail_state_bounds, _decide_state_bounds),
}
"""The rule of the relative state bound's line (Theorems Rₛ, R′ₛ; an extension's)."""


CORRECTED_SWITCHING_RULES: dict[str, Rule] = {ids.DMPC_SWITCHING: Rule(_pass_switching)}
"""The rule of Theorem R′'s line (the network extension's)."""
