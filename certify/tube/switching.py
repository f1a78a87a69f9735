"""tube.switching: the tube scheme under arbitrary switching (docs/theory.md §13.6,
Theorem T′), decided exactly by :mod:`certify.trusted.tube.switching`."""

from __future__ import annotations

import time
from collections.abc import Sequence
from fractions import Fraction

from certify.certificate import Certificate, Status, issue
from certify.trusted.core import ids
from certify.trusted.core.exact import format_rational
from certify.trusted.core.scenario import Scenario
from certify.trusted.tube.switching import switching_premises
from certify.trusted.tube.terminals import TERMINALS

__all__ = ["certify_switching_tube"]


def certify_switching_tube(s: Scenario, certs: Sequence[Certificate]) -> Certificate:
    """PASS when Theorem T′'s premises hold: the modal ellipsoid terminal set, its
    contraction on an interval containing network.spectrum's, σ_W² ≤ (1 − ρ)²α_s and
    V(Πx(0)) ≤ α_s; INCONCLUSIVE with the reason otherwise (the conditions are sufficient)."""
    t0 = time.perf_counter()
    ident = ids.TUBE_SWITCHING

    def undecided(why: str, **info: float) -> Certificate:
        return issue(ident, Status.INCONCLUSIVE, t0, reason=why, info=dict(info))

    if s.relative is not None or s.absolute is not None:
        return undecided("Theorem T′ does not carry state bounds to switching for the tube scheme (docs/theory.md §13.6)")
    by = {c.id: c for c in certs}
    need = (ids.GAIN_RICCATI, ids.TUBE_TERMINAL_CONSTRAINTS, ids.TUBE_TERMINAL_INVARIANCE, ids.NETWORK_SPECTRUM)
    missing = [i for i in need if i not in by or by[i].status is not Status.PASS]
    if missing:
        return undecided(f"Theorem T′ needs {', '.join(missing)} PASS")
    w_con, w_inv = by[ids.TUBE_TERMINAL_CONSTRAINTS].witness, by[ids.TUBE_TERMINAL_INVARIANCE].witness
    rules = TERMINALS[w_con["kind"]]
    got = rules.common_ellipsoid(s, rules.read(s, w_con), w_inv)
    if got is None:
        return undecided(
            "Theorem T′ (docs/theory.md §13.6) rests on the modal ellipsoid terminal set, whose contraction holds for "
            "every member; this X_f is a polytope proved for the scenario's graph only "
            '(choose [mpc] terminal = "ellipsoid")'
        )
    P, alpha, rho, lo, hi = got
    wn = by[ids.NETWORK_SPECTRUM].witness
    if not (lo <= Fraction(wn["lambda_lo"]) and Fraction(wn["lambda_hi"]) <= hi):
        return undecided("the terminal ellipsoid's contraction is not proved on the family's interval")
    K = [[Fraction(v) for v in row] for row in by[ids.GAIN_RICCATI].witness["K"]]
    pre = switching_premises(s, tuple(tuple(r) for r in K), P, alpha, rho)
    info = {"alpha_s": float(pre.alpha_s), "V0": float(pre.start), "sigma_W": float(pre.sigma_sq) ** 0.5, "rho": float(rho)}
    if not pre.disturbance_ok:
        return undecided(
            f"the disturbance's one-step reach σ_W = {info['sigma_W']:.4g} exceeds (1 − ρ)√α_s = "
            f"{(1 - float(rho)) * float(pre.alpha_s) ** 0.5:.4g}: the common ellipsoid is not robustly invariant",
            **info,
        )
    if not pre.start_ok:
        return undecided(
            f"the start's disagreement V(Πx(0)) = {info['V0']:.4g} exceeds α_s = {info['alpha_s']:.4g}: Theorem T′ "
            "covers a start inside the common ellipsoid only (a start nearer agreement)",
            **info,
        )
    return issue(
        ident,
        Status.PASS,
        t0,
        margin=float(1 - pre.start / pre.alpha_s) if pre.alpha_s else 1.0,
        method=(
            "Theorem T′ (docs/theory.md §13.6): the terminal ellipsoid {V(Πx) ≤ α} contracts by ρ for every member, "
            "α_s = min(α, min_r g_r²/(ℓ²·k_rP⁻¹k_rᵀ)) keeps every member's inputs in U, σ_W² ≤ (1 − ρ)²α_s and "
            "V(Πx(0)) ≤ α_s, exactly: Problem 2's optimum is c = 0 at every step under any switching, and "
            f"limsup max ‖x_a − x_b‖∞ ≤ β′ = {float(pre.beta):.6g} (rounded up)"
        ),
        witness={
            "alpha_s": format_rational(pre.alpha_s),
            "V0": format_rational(pre.start),
            "beta": format_rational(pre.beta),
        },
        info={**info, "beta": float(pre.beta)},
    )
