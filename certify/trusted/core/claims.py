"""What each certificate is called and claims, and the shape of a catalogue line.

The one table of titles and claims (:data:`_CLAIMS`, with the variants' own claims):
producers take a certificate's title and claim from it (:func:`claim`), the pipeline
writes the scenario's own claim into the bundle, ``certify check`` requires exactly that
text and the report shows it.
"""

from __future__ import annotations

from dataclasses import dataclass

from certify.trusted.core import ids
from certify.trusted.core.scenario import Scenario

__all__ = ["Claim", "Entry", "claim"]


@dataclass(frozen=True, slots=True)
class Entry:
    """One catalogue line: an id, whether the verdict needs it PASS, its premises and
    (filled in by :func:`catalogue`) what it claims."""

    id: str
    required: bool
    depends_on: tuple[str, ...] = ()
    statement: str = ""
    title: str = ""
    scope: str = ""
    """Under ``[network]``: what the claim is proved for (``"agents"``, ``"graph"``,
    ``"graph-only"``, ``"members"``, ``"switching"``; docs/theory.md §13.7); empty without."""


@dataclass(frozen=True, slots=True)
class Claim:
    """What a certificate is called and what it claims (the report shows both)."""

    title: str
    statement: str


_CLAIMS: dict[str, Claim] = {
    ids.GRAPH_UNDIRECTED: Claim("Undirected simple graph", "L = Lᵀ, L·1 = 0, L_ij ≤ 0 for i ≠ j"),
    ids.GRAPH_CONNECTED: Claim("Connected graph", "λ2(L) > 0"),
    ids.GRAPH_SPECTRUM: Claim("Laplacian spectrum enclosure", "0 < λ_lo < λ2 and λM ≤ λ_hi"),
    ids.SYSTEM_CONTROLLABLE: Claim("Controllable agent", "rank [B, AB, …, A^{n−1}B] = n"),
    ids.SYSTEM_SEMISTABLE: Claim("Semi-stable agent", "every eigenvalue of A has |λ| < 1 except a simple λ = 1"),
    ids.SYSTEM_CONSENSUSABLE: Claim("Consensusable by a common gain (m = 1)", "Π|λ_u(A)| < (λM + λ2)/(λM − λ2)"),
    ids.GAIN_RICCATI: Claim(
        "Consensus gain (modified Riccati inequality)",
        "P ≻ 0, M(λ_lo) ≺ 0, M(λ_hi) ≺ 0 with [λ2, λM] ⊆ [λ_lo, λ_hi], so every A + λ_iBK is Schur",
    ),
    ids.GAIN_COST_BOUND: Claim(
        "Disagreement cost bound", "J = Σ_k ‖x(k)‖²_{L⊗Q} + ‖u(k)‖²_{I⊗R} ≤ ρ = x0ᵀ((I − 11ᵀ/M)⊗P)x0"
    ),
    ids.DMPC_S2_LYAPUNOV: Claim("Lyapunov weight S2", "S2 ≻ 0 and S2 − AᵀS2A ⪰ 0"),
    ids.DMPC_MODE_DECREASE: Claim(
        "Decrease of V = xᵀ(L⊗S2)x",
        (
            "S2 ≻ 0 and (A + λBK)ᵀS2(A + λBK) − S2 ≺ 0 for λ ∈ [λ_lo, λ_hi] ⊇ [λ2, λM]: V strictly decreases on"
            " D under the linear protocol, so Ω = {x : xᵀ(L⊗S2)x ≤ β_s²} is invariant"
        ),
    ),
    ids.DMPC_TERMINAL_ADMISSIBLE: Claim(
        "Inputs of the linear protocol inside Ω",
        "β_s²·L_ii·(G_rK)S2⁻¹(G_rK)ᵀ ≤ g_r² for every agent i and input row r: u = (L⊗K)x ∈ U for every x ∈ Ω",
    ),
    ids.DMPC_INVERSE_OPTIMALITY: Claim("Inverse optimality of K", "K = −R⁻¹BᵀS2A for some symmetric R ≻ λM·BᵀS2B"),
    ids.DMPC_TIGHTENED_INPUTS: Claim(
        "Tightened local input sets",
        (
            "g_r − Ω_i(‖G_rK‖₂ + d_i·Σ_{s<t}‖G_rK(A + d_iBK)^{t−1−s}BK‖₂) > 0 for every agent, row r and t ="
            " 0..N−2, Ω_i = Σ_{j∈N_i} Δ_j"
        ),
    ),
    ids.DMPC_TERMINAL_SET_AS_PUBLISHED: Claim(
        "Local terminal set (as published)",
        (
            "the local terminal set X_i^f = {x_i : x_iᵀΣ_j S2(x_i − x̂_j(k+N|k)) ≤ β_s²/M} bounds the linear"
            " input (thesis §3.3)"
        ),
    ),
    ids.DMPC_REFERENCE: Claim(
        "The reference starts inside Ω",
        "V(r(0)) = θ²·V(x(0)) ≤ β_s² for r(0) = 1⊗x̄ + θ(x(0) − 1⊗x̄), so the reference r(k+1) = Φr(k) stays in Ω",
    ),
    ids.DMPC_CONVERGENCE: Claim(
        "Convergence to consensus",
        (
            "‖x_i(k) − r_i(k)‖² ≤ J_i for every k and agent, x(k) − r(k) → 0 and r(k) − 1⊗A^k x̄ → 0: the agents"
            " reach consensus on the trajectory A^k x̄ of their initial average"
        ),
    ),
    ids.TUBE_TIGHTENED_INPUTS: Claim("Tightened input sets", "U_t = U ⊖ (L⊗K)R_t has 0 in its interior for t = 0..N"),
    ids.TUBE_TERMINAL_CONSTRAINTS: Claim("Terminal set respects the tightened inputs", "(L⊗K) X_f ⊆ U_N"),
    ids.TUBE_TERMINAL_INVARIANCE: Claim("Robust invariance of the terminal set", "Φ X_f ⊕ Φ^N W ⊆ X_f"),
    ids.TUBE_TERMINAL_NONEMPTY: Claim("Terminal set has 0 in its interior", "0 ∈ int X_f"),
    ids.TUBE_INITIAL_FEASIBILITY: Claim("Initial feasibility", "Problem 2 has an admissible c-sequence at x0"),
    ids.TUBE_RECURSIVE_FEASIBILITY: Claim(
        "Recursive feasibility", "feasible at k ⇒ feasible at k+1 for every disturbance in W"
    ),
    ids.TUBE_DISAGREEMENT_BOUND: Claim("Asymptotic disagreement bound", "limsup_k max_{a,b} ‖x_a(k) − x_b(k)‖∞ ≤ β"),
    ids.TUBE_CONSENSUS_MODE: Claim("Consensus mode", "the agreed trajectory follows x⁺ = A x (Φ(1⊗c) = 1⊗Ac since L1 = 0)"),
    ids.GAIN_AS_PUBLISHED: Claim(
        "Thesis Lemma 5 as printed", "AᵀPA + γ·AᵀPB(R+BᵀPB)⁻¹BᵀPA + λM·Q − P ≺ 0 (the printed sign) has a solution P ≻ 0"
    ),
    ids.TUBE_TERMINAL_AS_PUBLISHED: Claim(
        "Thesis terminal set X^f ⊖ R_N (Lemma 6)",
        "Φ X^f_N ⊕ Φ^N W ⊆ X^f_N for X^f_N = X^f ⊖ R_N, X^f the nominal maximal admissible set",
    ),
}
"""The one table of titles and claims, one per id: producers take their title and
statement from it, the bundle must carry exactly this statement (``certify check``
compares), and the report shows it as the claim."""

_VARIANT_CLAIMS: dict[tuple[str, str], Claim] = {
    (ids.DMPC_INITIAL_FEASIBILITY, "thesis"): Claim(
        "Initial feasibility (k = 0 and k = 1)",
        (
            "at k = 0 every initialisation problem has the exact optimum recorded (KKT verified), and with the"
            " plans it broadcasts every P_i at k = 1 has an exactly feasible c-sequence"
        ),
    ),
    (ids.DMPC_RECURSIVE_FEASIBILITY, "thesis"): Claim(
        "Recursive feasibility of Algorithm 2", "if every P_i is feasible at k, every P_i is feasible at k + 1"
    ),
    (ids.DMPC_INITIAL_FEASIBILITY, "corrected"): Claim(
        "Initial feasibility (the reference is reachable)",
        "for every agent i there are u_i(0..N−1) ∈ U with x_i(N) = r_i(N) exactly",
    ),
    (ids.DMPC_RECURSIVE_FEASIBILITY, "corrected"): Claim(
        "Recursive feasibility of the corrected scheme",
        "if every local problem is feasible at k, every local problem is feasible at k + 1",
    ),
}
"""Claims that differ between the distributed variants."""


_LOCAL_START_STATEMENTS = {
    ids.DMPC_REFERENCE: (
        "V(r(0)) = θ²·V(x(0)) ≤ β_s² for r(0) = θ·x(0) (each agent scales its own state), so the reference "
        "r(k+1) = Φr(k) stays in Ω"
    ),
    ids.DMPC_CONVERGENCE: (
        "‖x_i(k) − r_i(k)‖² ≤ J_i for every k and agent, x(k) − r(k) → 0 and r(k) − 1⊗A^k θx̄ → 0: the agents "
        "reach consensus on the trajectory A^k θx̄"
    ),
}
"""The corrected variant's claims when its reference starts at θ·x(0) (``reference_start = "local"``)."""


def claim(s: Scenario | None, ident: str) -> Claim:
    """The title and claim of certificate ``ident`` for scenario ``s`` (``None``: what any
    scenario claims, before its variant and sizes are known)."""
    base = _CLAIMS.get(ident, Claim("", ""))
    if s is None:
        return base
    if ident == ids.SYSTEM_CONTROLLABLE:
        return Claim(base.title, f"rank [B, AB, …, A^{s.n - 1}B] = {s.n}")
    if s.reference_start == "local" and ident in _LOCAL_START_STATEMENTS:
        return Claim(base.title, _LOCAL_START_STATEMENTS[ident])
    return _VARIANT_CLAIMS.get((ident, s.variant or ""), base)
