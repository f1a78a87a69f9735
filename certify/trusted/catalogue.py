"""The certificate catalogue: which certificates a scenario must carry.

The list of certificate ids, their order, which are required for the verdict and what
each depends on follow from the scenario alone (its protocol and ``audit``), never from
a bundle.  ``certify run`` emits exactly this list; ``certify check`` derives it again and
fails a bundle with a missing, unknown, duplicated, reordered or re-flagged certificate,
and recomputes the verdict with these flags.

Verdict rule: CERTIFIED iff every required certificate is PASS; NOT CERTIFIED if some
required certificate is FAIL; otherwise INCONCLUSIVE.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace

from certify.trusted.scenario import Scenario

__all__ = ["Entry", "catalogue", "statement", "verdict_from"]


@dataclass(frozen=True, slots=True)
class Entry:
    """One catalogue line: an id, whether the verdict needs it PASS, its premises and
    (filled in by :func:`catalogue`) what it claims."""

    id: str
    required: bool
    depends_on: tuple[str, ...] = ()
    statement: str = ""


_STATEMENTS: dict[str, str] = {
    "graph.undirected": "L = Lᵀ, L·1 = 0, L_ij ≤ 0 for i ≠ j",
    "graph.connected": "λ2(L) > 0",
    "graph.spectrum": "0 < λ_lo < λ2 and λM ≤ λ_hi",
    "system.semistable": "every eigenvalue of A has |λ| < 1 except a simple λ = 1",
    "system.consensusable": "Π|λ_u(A)| < (λM + λ2)/(λM − λ2)",
    "gain.riccati": "P ≻ 0, M(λ_lo) ≺ 0, M(λ_hi) ≺ 0 with [λ2, λM] ⊆ [λ_lo, λ_hi], so every A + λ_iBK is Schur",
    "gain.cost_bound": "J = Σ_k ‖x(k)‖²_{L⊗Q} + ‖u(k)‖²_{I⊗R} ≤ ρ = x0ᵀ((I − 11ᵀ/M)⊗P)x0",
    "dmpc.s2_lyapunov": "S2 ≻ 0 and S2 − AᵀS2A ⪰ 0",
    "dmpc.mode_decrease": (
        "S2 ≻ 0 and (A + λBK)ᵀS2(A + λBK) − S2 ≺ 0 for λ ∈ [λ_lo, λ_hi] ⊇ [λ2, λM]: V strictly decreases on D"
        " under the linear protocol, so Ω = {x : xᵀ(L⊗S2)x ≤ β_s²} is invariant"
    ),
    "dmpc.terminal_admissible": (
        "β_s²·L_ii·(G_rK)S2⁻¹(G_rK)ᵀ ≤ g_r² for every agent i and input row r: u = (L⊗K)x ∈ U for every x ∈ Ω"
    ),
    "dmpc.inverse_optimality": "K = −R⁻¹BᵀS2A for some symmetric R ≻ λM·BᵀS2B",
    "dmpc.tightened_inputs": (
        "g_r − Ω_i(‖G_rK‖₂ + d_i·Σ_{s<t}‖G_rK(A + d_iBK)^{t−1−s}BK‖₂) > 0 for every agent, row r and t = "
        "0..N−2, Ω_i = Σ_{j∈N_i} Δ_j"
    ),
    "dmpc.terminal_set.as_published": (
        "the local terminal set X_i^f = {x_i : x_iᵀΣ_j S2(x_i − x̂_j(k+N|k)) ≤ β_s²/M} bounds the linear input (thesis §3.3)"
    ),
    "dmpc.reference": (
        "V(r(0)) = θ²·V(x(0)) ≤ β_s² for r(0) = 1⊗x̄ + θ(x(0) − 1⊗x̄), so the reference r(k+1) = Φr(k) stays in Ω"
    ),
    "dmpc.convergence": (
        "‖x_i(k) − r_i(k)‖² ≤ J_i for every k and agent, x(k) − r(k) → 0 and r(k) − 1⊗A^k x̄ → 0: the agents "
        "reach consensus on the trajectory A^k x̄ of their initial average"
    ),
    "tube.tightened_inputs": "U_t = U ⊖ (L⊗K)R_t has 0 in its interior for t = 0..N",
    "tube.terminal_constraints": "(L⊗K) X_f ⊆ U_N",
    "tube.terminal_invariance": "Φ X_f ⊕ Φ^N W ⊆ X_f",
    "tube.terminal_nonempty": "0 ∈ int X_f",
    "tube.initial_feasibility": "Problem 2 has an admissible c-sequence at x0",
    "tube.recursive_feasibility": "feasible at k ⇒ feasible at k+1 for every disturbance in W",
    "tube.disagreement_bound": "limsup_k max_{a,b} ‖x_a(k) − x_b(k)‖∞ ≤ β",
    "tube.consensus_mode": "the agreed trajectory follows x⁺ = A x (Φ(1⊗c) = 1⊗Ac since L1 = 0)",
    "gain.as_published": "AᵀPA + γ·AᵀPB(R+BᵀPB)⁻¹BᵀPA + λM·Q − P ≺ 0 (the printed sign) has a solution P ≻ 0",
    "tube.terminal.as_published": "Φ X^f_N ⊕ Φ^N W ⊆ X^f_N for X^f_N = X^f ⊖ R_N, X^f the nominal maximal admissible set",
}
"""What each certificate claims (its statement), one text per id; the bundle must carry
exactly this text, and the report shows it as the claim."""

_VARIANT_STATEMENTS: dict[tuple[str, str], str] = {
    ("dmpc.initial_feasibility", "thesis"): (
        "at k = 0 every initialisation problem has the exact optimum recorded (KKT verified), and with the "
        "plans it broadcasts every P_i at k = 1 has an exactly feasible c-sequence"
    ),
    ("dmpc.recursive_feasibility", "thesis"): "if every P_i is feasible at k, every P_i is feasible at k + 1",
    ("dmpc.initial_feasibility", "corrected"): "for every agent i there are u_i(0..N−1) ∈ U with x_i(N) = r_i(N) exactly",
    ("dmpc.recursive_feasibility", "corrected"): (
        "if every local problem is feasible at k, every local problem is feasible at k + 1"
    ),
}


_LOCAL_START_STATEMENTS = {
    "dmpc.reference": (
        "V(r(0)) = θ²·V(x(0)) ≤ β_s² for r(0) = θ·x(0) (each agent scales its own state), so the reference "
        "r(k+1) = Φr(k) stays in Ω"
    ),
    "dmpc.convergence": (
        "‖x_i(k) − r_i(k)‖² ≤ J_i for every k and agent, x(k) − r(k) → 0 and r(k) − 1⊗A^k θx̄ → 0: the agents "
        "reach consensus on the trajectory A^k θx̄"
    ),
}
"""The corrected variant's claims when its reference starts at θ·x(0) (``reference_start = "local"``)."""


def statement(s: Scenario, ident: str) -> str:
    """The claim of certificate ``ident`` for scenario ``s``."""
    if ident == "system.controllable":
        return f"rank [B, AB, …, A^{s.n - 1}B] = {s.n}"
    if s.reference_start == "local" and ident in _LOCAL_START_STATEMENTS:
        return _LOCAL_START_STATEMENTS[ident]
    return _VARIANT_STATEMENTS.get((ident, s.variant or ""), _STATEMENTS.get(ident, ""))


_GAIN = (
    Entry("graph.undirected", True),
    Entry("graph.connected", True, ("graph.undirected",)),
    Entry("graph.spectrum", True, ("graph.connected",)),
    Entry("system.controllable", True),
)
_TUBE = (
    Entry("tube.tightened_inputs", True, ("gain.riccati",)),
    Entry("tube.terminal_constraints", True, ("tube.tightened_inputs",)),
    Entry("tube.terminal_invariance", True, ("tube.terminal_constraints",)),
    Entry("tube.terminal_nonempty", True, ("tube.terminal_constraints",)),
    Entry("tube.initial_feasibility", True, ("tube.tightened_inputs", "tube.terminal_constraints")),
    Entry(
        "tube.recursive_feasibility",
        True,
        ("tube.tightened_inputs", "tube.terminal_constraints", "tube.terminal_invariance"),
    ),
    Entry("tube.disagreement_bound", True, ("tube.recursive_feasibility", "tube.initial_feasibility")),
    Entry("tube.consensus_mode", False),
)
_DMPC = (
    Entry("dmpc.s2_lyapunov", False),
    Entry("dmpc.mode_decrease", True, ("graph.spectrum",)),
    Entry("dmpc.terminal_admissible", True),
    Entry("dmpc.inverse_optimality", False, ("graph.spectrum",)),
    Entry("dmpc.tightened_inputs", True),
    Entry("dmpc.initial_feasibility", True, ("system.semistable",)),
    Entry("dmpc.recursive_feasibility", True, ("dmpc.tightened_inputs", "dmpc.initial_feasibility")),
)
_DMPC_CORRECTED = (
    Entry("dmpc.s2_lyapunov", False),
    Entry("dmpc.mode_decrease", True, ("graph.spectrum",)),
    Entry("dmpc.terminal_admissible", True),
    Entry("dmpc.inverse_optimality", False, ("graph.spectrum",)),
    Entry("dmpc.reference", True),
    Entry("dmpc.initial_feasibility", True),
    Entry(
        "dmpc.recursive_feasibility",
        True,
        ("dmpc.mode_decrease", "dmpc.terminal_admissible", "dmpc.reference"),
    ),
    Entry("dmpc.convergence", True, ("dmpc.recursive_feasibility", "dmpc.initial_feasibility")),
)


def catalogue(s: Scenario) -> tuple[Entry, ...]:
    """The ordered catalogue of a scenario.

    The required flags are exactly the premises of the scheme's theorem.  The corrected
    distributed variant rests on Theorem R (docs/theory.md §6.5), which needs the graph
    facts, dmpc.mode_decrease, dmpc.terminal_admissible, dmpc.reference and
    dmpc.initial_feasibility, and neither controllability, nor semi-stability of A, nor
    the tube's Riccati gain and cost bound: those are information there.
    """
    theorem_r = s.protocol == "dmpc" and s.variant == "corrected"
    out: list[Entry] = [e if e.id != "system.controllable" else Entry(e.id, not theorem_r) for e in _GAIN]
    if s.protocol == "dmpc":
        out.append(Entry("system.semistable", not theorem_r))
    out += [
        Entry("system.consensusable", False, ("graph.spectrum",)),
        Entry("gain.riccati", not theorem_r, ("graph.spectrum", "system.controllable")),
        Entry("gain.cost_bound", not theorem_r, ("gain.riccati",)),
    ]
    if s.protocol == "tube":
        if s.audit:
            out.append(Entry("gain.as_published", False))
        out += _TUBE
        if s.audit:
            out.append(Entry("tube.terminal.as_published", False, ("gain.riccati",)))
    else:
        out += _DMPC_CORRECTED if theorem_r else _DMPC
        if s.audit:
            out.append(Entry("dmpc.terminal_set.as_published", False))
    return tuple(replace(e, statement=statement(s, e.id)) for e in out)


def verdict_from(entries: Iterable[Entry], statuses: Mapping[str, str]) -> str:
    """The verdict from the catalogue's required flags and the certificates' statuses."""
    req = [statuses.get(e.id, "INCONCLUSIVE") for e in entries if e.required]
    if not req:
        return "INCONCLUSIVE"
    if "FAIL" in req:
        return "NOT CERTIFIED"
    if all(v == "PASS" for v in req):
        return "CERTIFIED"
    return "INCONCLUSIVE"
