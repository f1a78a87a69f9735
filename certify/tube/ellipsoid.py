"""An ellipsoidal terminal set for the tube scheme from a modal Lyapunov matrix.

X_f = {x : V(Πx) ≤ α} with V(x) = xᵀ(I_M⊗P)x and a common contraction (P, ρ) of the
disagreement modes (:mod:`certify.analysis.modal`).  Conditions (i) and (ii) become two
scalar inequalities between rationals (:mod:`certify.trusted.tube.terminal`):

    (i)  α ≤ α_max = min_{j,r} ū_{N,j,r}² / (‖L_j‖² k_rP⁻¹k_rᵀ),
    (ii) α ≥ α_min = ρ^{2N} σ_W² / (1 − ρ)²,   σ_W² = M·max_{w∈W_1} wᵀPw.

α is the largest value (i) allows, so the set is as large as this construction gives.
The cost is O(M) after the n×n algebra, whatever the network size.  When α_min > α_max
the reason gives both numbers; it does not guess a horizon that would close the gap (α_max
shrinks with the horizon too, and a relative state bound's tightening grows with it, so
such a guess was wrong: "N ≥ 50 would close the gap" on a platoon NOT CERTIFIED at N = 50).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from certify.analysis.modal import ModalContraction
from certify.trusted.core.exact import Matrix
from certify.trusted.core.scenario import Scenario
from certify.trusted.tube.terminal import ellipsoid_alpha_max, ellipsoid_alpha_min, w_energy

__all__ = ["EllipsoidTerminal", "ellipsoid_terminal"]


@dataclass(frozen=True)
class EllipsoidTerminal:
    """The ellipsoid's data and what was proved."""

    P: Matrix
    rho: Fraction
    alpha: Fraction | None
    alpha_max: Fraction | None
    alpha_min: Fraction
    sigma_w2: Fraction
    reason: str

    @property
    def ok(self) -> bool:
        """(i) and (ii) hold with α = α_max."""
        return self.alpha is not None


def ellipsoid_terminal(s: Scenario, K: Matrix, mc: ModalContraction, uN: list[Fraction]) -> EllipsoidTerminal:
    """α_min and α_max of the modal ellipsoid, and α = α_max when α_min ≤ α_max."""
    P, rho = mc.P, mc.rho
    sigma2 = s.agents * w_energy(s, P)
    alpha_min = ellipsoid_alpha_min(s, P, rho)
    alpha_max = ellipsoid_alpha_max(s, K, P, uN)
    if alpha_max is None:
        return EllipsoidTerminal(P, rho, None, None, alpha_min, sigma2, "a tightened bound ū_N is ≤ 0")
    if alpha_min <= alpha_max:
        return EllipsoidTerminal(P, rho, alpha_max, alpha_max, alpha_min, sigma2, "")
    reason = (
        f"condition (ii) needs α ≥ ρ^2N·σ_W²/(1 − ρ)² = {float(alpha_min):.3g}, but (i) allows at most α = "
        f"{float(alpha_max):.3g} ({float(alpha_min / alpha_max):.3g}× too small) with ρ = {float(rho):.4g}"
    )
    return EllipsoidTerminal(P, rho, None, alpha_max, alpha_min, sigma2, reason)
