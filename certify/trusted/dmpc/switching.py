"""The corrected scheme under arbitrary switching (docs/theory.md §13.5, Theorem R′), exactly.

The common level set Ω_c = {x : xᵀ((I − 11ᵀ/M)⊗S2)x ≤ β_c²} replaces Theorem R's
Laplacian-weighted Ω.  Its largest admissible level and the reference start's value of
V_c are computed here for both the producer and the checker.
"""

from __future__ import annotations

from fractions import Fraction

from certify.trusted.core.network import MODES, common_level_sq
from certify.trusted.core.proofs import disagreement_cost
from certify.trusted.core.scenario import Scenario
from certify.trusted.core.spread import SWITCHED_PAIR_FACTOR, resistance_bound

__all__ = ["common_level", "common_start", "switched", "spread_premise", "deviation_premise"]


def switched(s: Scenario) -> bool:
    """Whether a run may meet several members (``switching = "arbitrary"``): then the state
    bounds rest on V_c (Theorems R′ₛ and R′ₐ), not on the graph's own V."""
    return s.network is not None and not MODES[s.network.switching].members_certify


def spread_premise(s: Scenario, V0: Fraction) -> tuple[Fraction, Fraction | None]:
    """(V0, R̄) of the relative bounds' condition: V(r(0)) and the resistance bound of the
    graph (Theorem Rₛ), or under switching V_c(r(0)) and ‖e_i − e_j‖² = 2 (Theorem R′ₛ)."""
    if switched(s):
        return common_start(s), SWITCHED_PAIR_FACTOR
    return V0, resistance_bound(s.graph, s.relative.pairs if s.relative is not None else "edges")


def deviation_premise(s: Scenario, V0: Fraction, lam_lo: Fraction) -> tuple[Fraction, Fraction]:
    """(V0, λ) of the absolute bounds' deviation term V0·(1 − 1/M)·aS2⁻¹aᵀ/λ: V(r(0)) and the
    proved λ_lo (Theorem Rₐ), or under switching V_c(r(0)) and 1 (Theorem R′ₐ)."""
    return (common_start(s), Fraction(1)) if switched(s) else (V0, lam_lo)


def common_level(s: Scenario) -> Fraction | None:
    """β_c² = min over the input rows with q_r > 0 of g_r²/(ℓ²·q_r), ℓ² the largest ‖l_i‖² over
    the members' Laplacian rows (d_i² + d_i for an unweighted member); None when every
    q_r = 0 (any level)."""
    assert s.S2 is not None and s.K is not None and s.network is not None
    return common_level_sq(s.K, s.S2, s.u_H, s.u_h, s.network.family.largest_row_sq(s.graph))


def common_start(s: Scenario) -> Fraction:
    """V_c(r(0)) = θ²·Σ_i (x_i(0) − x̄)ᵀS2(x_i(0) − x̄), for the mean start and the local one
    alike (both scale x(0)'s disagreement by θ)."""
    assert s.S2 is not None and s.theta is not None
    return s.theta * s.theta * disagreement_cost(s.x0, s.S2)
