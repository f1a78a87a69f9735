"""The tube scheme under arbitrary switching (docs/theory.md §13.6, Theorem T′), exactly.

From a start inside the common ellipsoid {V(Πx) ≤ α_s} (V(z) = zᵀ(I⊗P)z, the terminal
set's modal Lyapunov matrix), Problem 2's optimum is c = 0 at every step and the switched
closed loop is the linear protocol, which every member keeps in U.  The level α_s, the
start's V and the disturbance's σ_W² are computed here for the producer and the checker.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from certify.trusted.core.exact import Matrix, sqrt_upper
from certify.trusted.core.network import common_level_sq
from certify.trusted.core.proofs import disagreement_cost
from certify.trusted.core.scenario import Scenario
from certify.trusted.tube.terminal import disagreement_bound_sq, w_energy

__all__ = ["SwitchingPremises", "switching_premises"]


@dataclass(frozen=True, slots=True)
class SwitchingPremises:
    """Theorem T′'s numbers: α_s, V(Πx(0)), σ_W² and ρ, and whether (a) and (b) hold."""

    alpha_s: Fraction
    start: Fraction
    sigma_sq: Fraction
    rho: Fraction
    beta: Fraction
    """β′ ≥ max_i √(2(P⁻¹)_ii)·σ_W/(1 − ρ), rounded up: the ultimate disagreement bound
    under every switching sequence."""

    @property
    def disturbance_ok(self) -> bool:
        """(a) σ_W² ≤ (1 − ρ)²α_s."""
        return self.sigma_sq <= (1 - self.rho) ** 2 * self.alpha_s

    @property
    def start_ok(self) -> bool:
        """(b) V(Πx(0)) ≤ α_s."""
        return self.start <= self.alpha_s


def switching_premises(s: Scenario, K: Matrix, P: Matrix, alpha: Fraction, rho: Fraction) -> SwitchingPremises:
    """α_s = min(α, min_r g_r²/(ℓ²·k_rP⁻¹k_rᵀ)) with ℓ² the largest squared Laplacian row
    over the members, V(Πx(0)) = Σ_i (x_i − x̄)ᵀP(x_i − x̄), σ_W² = M·max_{v ∈ W₁} vᵀPv, and
    Theorem T′'s ultimate bound β′ (rounded up to 32 bits, as tube.disagreement_bound's β)."""
    assert s.network is not None
    level = common_level_sq(K, P, s.u_H, s.u_h, s.network.family.largest_row_sq(s.graph))
    alpha_s = alpha if level is None else min(alpha, level)
    beta = sqrt_upper(disagreement_bound_sq(s, P, rho), bits=32)
    return SwitchingPremises(alpha_s, disagreement_cost(s.x0, P), s.agents * w_energy(s, P), rho, beta)
