"""``certify check`` rules for the graph, the agents and the consensus gain."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from certify.trusted.common import rump
from certify.trusted.core import ids
from certify.trusted.core.exact import Matrix, charpoly, format_rational, is_schur, zeros
from certify.trusted.core.graph import Graph
from certify.trusted.core.limits import MAX_EXACT_SPECTRUM_AGENTS
from certify.trusted.core.margins import bracket_holds
from certify.trusted.core.proofs import (
    disagreement_cost,
    disagreement_matrix,
    graph_is_simple,
    is_controllable,
    is_negative_definite,
    is_positive_definite,
    lambda2_exceeds,
    lambda_max_at_most,
    riccati_lhs,
    riccati_slack_holds,
    semistability,
)
from certify.trusted.core.roots import below, unstable_product
from certify.trusted.core.rules import (
    Context,
    Refused,
    Rule,
    Verified,
    integer,
    matrix,
    rational,
    require,
    stored_margin,
)
from certify.trusted.core.scenario import Scenario

__all__ = ["RULES", "UPPER_METHODS", "enclosure", "gain_data", "prove_upper", "MAX_REFUTATION_DIM"]

MAX_REFUTATION_DIM = 120
"""Largest (M−1)·n for which the checker recomputes det(zI − Φ|_D) exactly."""


def _decide_undirected(s: Scenario, ctx: Context) -> str:
    return "PASS" if graph_is_simple(s.graph) else "FAIL"


def _reprove_undirected(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    return Verified("every edge once, i < j, positive weights: L symmetric, zero row sums, L_ij ≤ 0")


def _decide_connected(s: Scenario, ctx: Context) -> str:
    return "PASS" if s.graph.is_connected else "FAIL"


def _pass_connected(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    return Verified("breadth-first search reaches every agent, so λ2 > 0 (positive weights)")


def _fail_connected(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    comp = c["witness"].get("component")
    require(isinstance(comp, list) and 0 < len(comp) < s.agents, "witness 'component' is missing or malformed")
    require(all(isinstance(i, int) and not isinstance(i, bool) for i in comp), "witness 'component' is not a list of agents")
    require(s.graph.separates([i - 1 for i in comp]), "the component is linked to the other agents")
    return Verified(f"agents {comp[:10]}{'…' if len(comp) > 10 else ''} have no link to the rest: λ2 = 0")


LOWER_METHODS = ("inertia", "tree", "grounded")
_TOO_BIG_FOR_INERTIA = (
    f"an exact-inertia enclosure is re-checked only up to {MAX_EXACT_SPECTRUM_AGENTS} agents "
    "(exact LDLᵀ fills in); above, it must be proved by Rump's criterion (lower_method tree or grounded)"
)
UPPER_METHODS = ("inertia", "gershgorin", "shifted")


def _methods(w: dict[str, Any], ctx: Context) -> dict[str, Any]:
    """How λ_lo and λ_hi were proved: the witness's own keys, else those of the
    graph.spectrum witness with the same pair, else exact inertia.  Any method is a
    complete proof of the same claim, so the choice is never trusted, only re-run."""
    if ("lower_method" in w) | ("upper_method" in w):  # both looked at: a stored method is never ignored
        return w
    spec = ctx.certificates.get(ids.GRAPH_SPECTRUM, {}).get("witness")
    same = isinstance(spec, dict) and all(spec.get(k) == w.get(k) for k in ("lambda_lo", "lambda_hi"))
    if same and ctx.status(ids.GRAPH_SPECTRUM) == "PASS":
        return spec  # type: ignore[return-value]
    return {}


def _prove_lower(s: Scenario, lo: Fraction, w: dict[str, Any]) -> str:
    method = w.get("lower_method", "inertia")
    require(method in LOWER_METHODS, f"witness 'lower_method' must be one of {list(LOWER_METHODS)}")
    if method == "inertia":
        require(s.agents <= MAX_EXACT_SPECTRUM_AGENTS, _TOO_BIG_FOR_INERTIA)
        require(lambda2_exceeds(s.graph, lo), f"λ_lo = {lo} is not proved below λ2")
        return "exact inertia"

    root = integer(w, "root", minimum=1, maximum=s.agents) - 1 if method == "grounded" else 0
    ok, why = rump.lambda2_above(s.graph, lo, method, root)
    require(ok, f"λ_lo = {lo} is not proved below λ2 by Rump's criterion ({method}): {why}")
    return f"Rump's criterion on the {method} matrix"


def prove_upper(s: Scenario, hi: Fraction, w: dict[str, Any], graph: Graph | None = None) -> str:
    """Prove λ_hi ≥ λM of ``graph`` (default: the scenario's) by the witness' method."""
    g = s.graph if graph is None else graph
    method = w.get("upper_method", "inertia")
    require(method in UPPER_METHODS, f"witness 'upper_method' must be one of {list(UPPER_METHODS)}")
    if method == "gershgorin":
        require(bool(g.degrees) and hi >= 2 * max(g.degrees), f"λ_hi = {hi} is below 2·max degree")
        return "Gershgorin"
    if method == "inertia":
        require(g.agents <= MAX_EXACT_SPECTRUM_AGENTS, _TOO_BIG_FOR_INERTIA)
        require(lambda_max_at_most(g, hi), f"λ_hi = {hi} is not proved ≥ λM")
        return "exact inertia"

    ok, why = rump.lambda_max_below(g, hi)
    require(ok, f"λ_hi = {hi} is not proved above λM by Rump's criterion: {why}")
    return "Rump's criterion on λ_hi·I − L"


def enclosure(s: Scenario, w: dict[str, Any], ctx: Context) -> tuple[Fraction, Fraction]:
    """λ_lo and λ_hi from a witness, re-proved once per pair (cached in the context)."""
    lo, hi = rational(w, "lambda_lo"), rational(w, "lambda_hi")
    how = _methods(w, ctx)
    methods = (how.get("lower_method"), how.get("upper_method"))  # read, and part of what is proved
    key = f"enclosure:{lo}:{hi}:{methods}"
    if key not in ctx.cache:
        require(lo > 0, f"λ_lo = {lo} is not positive")
        ctx.cache[key] = (_prove_lower(s, lo, how), prove_upper(s, hi, how))
    ctx.cache[f"enclosure:{lo}:{hi}"] = ctx.cache[key]
    return lo, hi


def _pass_spectrum(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    lo, hi = enclosure(s, c["witness"], ctx)
    how_lo, how_hi = ctx.cache[f"enclosure:{lo}:{hi}"]
    return Verified(f"{float(lo):.6g} < λ2 ({how_lo}) and λM ≤ {float(hi):.6g} ({how_hi})")


def _decide_spectrum(s: Scenario, ctx: Context) -> str | None:
    return "FAIL" if ctx.status(ids.GRAPH_CONNECTED) == "FAIL" else None


def _fail_spectrum(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    require(ctx.status(ids.GRAPH_CONNECTED) == "FAIL", "FAIL needs graph.connected FAIL (λ2 = 0)")
    return Verified("λ2 = 0 (graph.connected FAIL), so no λ_lo > 0 lies below it")


def _decide_controllable(s: Scenario, ctx: Context) -> str:
    return "PASS" if is_controllable(s.A, s.B) else "FAIL"


def _controllability_witness(s: Scenario, c: dict[str, Any]) -> None:
    same = c["witness"] == {"controllability_matrix_columns": s.n * s.m}
    require(same, f"the witness must be {{'controllability_matrix_columns': {s.n * s.m}}} ([B, AB, …, A^(n−1)B] is n×nm)")


def _pass_controllable(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    _controllability_witness(s, c)
    return Verified("rank [B, AB, …, A^{n−1}B] = n over Q")


def _fail_controllable(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    _controllability_witness(s, c)
    return Verified("rank [B, AB, …, A^{n−1}B] < n over Q")


def _decide_semistable(s: Scenario, ctx: Context) -> str:
    return "PASS" if semistability(s.A)[0] else "FAIL"


def _reprove_semistable(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    want = [format_rational(v) for v in charpoly(s.A)]
    require(c["witness"] == {"charpoly": want}, "the witness charpoly differs from det(zI − A) computed here")
    return Verified(semistability(s.A)[1])


def _pass_consensusable(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    require(s.m == 1, "the criterion is stated for m = 1")
    lo, hi = enclosure(s, ctx.passed(ids.GRAPH_SPECTRUM), ctx)
    w = c["witness"]
    if w.get("bound") == "inf":
        require(lo == hi, "bound 'inf' needs λ_lo = λ_hi")
        return Verified("λ_lo = λ_hi: any Π|λ_u| satisfies the condition")
    bound = rational(w, "bound")
    require(hi > lo and bound == (hi + lo) / (hi - lo), "the bound is not (λ_hi + λ_lo)/(λ_hi − λ_lo)")
    try:
        prod = unstable_product(s.A)
    except ValueError as exc:
        raise Refused(str(exc)) from None
    require(below(prod, bound), "Π|λ_u(A)| is not proved below the bound")
    return Verified("Π|λ_u(A)| < (λ_hi + λ_lo)/(λ_hi − λ_lo), rigorous Arb balls")


def gain_data(s: Scenario, w: dict[str, Any]) -> tuple[Matrix, Matrix]:
    """K and P of a gain.riccati witness (shapes checked; K must be the scenario's when
    given, and P too when marked as given)."""
    K = matrix(w.get("K"), "witness K", rows=s.m, cols=s.n)
    P = matrix(w.get("P"), "witness P", rows=s.n, cols=s.n)
    if s.K is not None:
        require(K == s.K, "witness K differs from the scenario's K")
    if w.get("P_source") == "given":
        require(s.P is not None and P == s.P, "witness P is marked 'given' but differs from the scenario's P")
    return K, P


def _QR(s: Scenario) -> tuple[Matrix, Matrix]:
    Q = s.Q if s.Q is not None else zeros(s.n, s.n)
    R = s.R if s.R is not None else zeros(s.m, s.m)
    return Q, R


def _pass_riccati(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    w = c["witness"]
    K, P = gain_data(s, w)
    lo, hi = enclosure(s, w, ctx)
    Q, R = _QR(s)
    require(is_positive_definite(P), "P is not positive definite")
    require(is_negative_definite(riccati_lhs(s.A, s.B, K, P, Q, R, lo)), "M(λ_lo) is not negative definite")
    require(is_negative_definite(riccati_lhs(s.A, s.B, K, P, Q, R, hi)), "M(λ_hi) is not negative definite")
    m = stored_margin(c)
    require(m is not None, "a PASS of gain.riccati carries its bracketed margin")
    assert m is not None
    require(
        bracket_holds(lambda x: riccati_slack_holds(s.A, s.B, K, P, Q, R, lo, hi, x), m),
        "the margin is not the slack of P ≻ 0, M(λ_lo) ≺ 0, M(λ_hi) ≺ 0 rounded down to the grid",
    )
    return Verified("P ≻ 0, M(λ_lo) ≺ 0, M(λ_hi) ≺ 0 by exact LDLᵀ (margin bracketed exactly)", m)


def _fail_riccati(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    w = c["witness"]
    require(w.get("refutation") == "disagreement_not_schur", "no exact refutation recorded")
    K = matrix(w.get("K"), "witness K", rows=s.m, cols=s.n)
    if s.K is not None:
        require(K == s.K, "witness K differs from the scenario's K")
    require((s.agents - 1) * s.n <= MAX_REFUTATION_DIM, "Φ|_D is too large for the exact refutation")
    require(not is_schur(charpoly(disagreement_matrix(s.A, s.B, K, s.graph))), "Φ|_D is Schur")
    return Verified("Φ|_D is not Schur (exact Schur–Cohn test of its characteristic polynomial)")


def _decide_cost_bound(s: Scenario, ctx: Context) -> str:
    return "PASS" if ctx.status(ids.GAIN_RICCATI) == "PASS" else "INCONCLUSIVE"


def _pass_cost_bound(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    P = matrix(ctx.passed(ids.GAIN_RICCATI).get("P"), "gain.riccati's P", rows=s.n, cols=s.n)
    require(rational(c["witness"], "rho") == disagreement_cost(s.x0, P), "ρ ≠ x0ᵀ((I − 11ᵀ/M)⊗P)x0")
    return Verified("ρ = x0ᵀ((I − 11ᵀ/M)⊗P)x0 recomputed exactly")


def _decide_as_published(s: Scenario, ctx: Context) -> str:
    return "INCONCLUSIVE" if is_schur(charpoly(s.A)) else "FAIL"


def _fail_as_published(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    require(c["witness"] == {"A_schur": False}, "the witness of this refutation is {'A_schur': False}")
    return Verified("A is not Schur, so the printed Lemma 5 inequality has no solution")


RULES: dict[str, Rule] = {
    ids.GRAPH_UNDIRECTED: Rule(_reprove_undirected, _reprove_undirected, _decide_undirected),
    ids.GRAPH_CONNECTED: Rule(_pass_connected, _fail_connected, _decide_connected),
    ids.GRAPH_SPECTRUM: Rule(_pass_spectrum, _fail_spectrum, _decide_spectrum),
    ids.SYSTEM_CONTROLLABLE: Rule(_pass_controllable, _fail_controllable, _decide_controllable),
    ids.SYSTEM_SEMISTABLE: Rule(_reprove_semistable, _reprove_semistable, _decide_semistable),
    ids.SYSTEM_CONSENSUSABLE: Rule(_pass_consensusable),
    ids.GAIN_RICCATI: Rule(_pass_riccati, _fail_riccati),
    ids.GAIN_COST_BOUND: Rule(_pass_cost_bound, None, _decide_cost_bound),
    ids.GAIN_AS_PUBLISHED: Rule(None, _fail_as_published, _decide_as_published),
}
