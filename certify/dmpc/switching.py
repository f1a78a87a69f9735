"""dmpc.switching: the corrected scheme under arbitrary switching (docs/theory.md §13.5,
Theorem R′), decided exactly by :mod:`certify.trusted.dmpc.switching`."""

from __future__ import annotations

import time
from collections.abc import Sequence
from fractions import Fraction

from certify.certificate import Certificate, Status, issue
from certify.trusted.core import ids
from certify.trusted.core.exact import format_rational
from certify.trusted.core.scenario import Scenario
from certify.trusted.dmpc.switching import common_level, common_start

__all__ = ["certify_switching_corrected"]


def certify_switching_corrected(s: Scenario, certs: Sequence[Certificate]) -> Certificate:
    """PASS when Theorem R′'s premises hold: dmpc.mode_decrease on an interval containing
    network.spectrum's, dmpc.initial_feasibility, and V_c(r(0)) ≤ the largest admissible β_c²."""
    t0 = time.perf_counter()
    ident = ids.DMPC_SWITCHING
    by = {c.id: c for c in certs}
    need = (ids.DMPC_MODE_DECREASE, ids.NETWORK_SPECTRUM, ids.DMPC_INITIAL_FEASIBILITY)
    missing = [i for i in need if i not in by or by[i].status is not Status.PASS]
    if missing:
        return issue(ident, Status.INCONCLUSIVE, t0, reason=f"Theorem R′ needs {', '.join(missing)} PASS")
    wm, wn = by[ids.DMPC_MODE_DECREASE].witness, by[ids.NETWORK_SPECTRUM].witness
    if not (
        Fraction(wm["lambda_lo"]) <= Fraction(wn["lambda_lo"]) and Fraction(wn["lambda_hi"]) <= Fraction(wm["lambda_hi"])
    ):
        return issue(ident, Status.INCONCLUSIVE, t0, reason="dmpc.mode_decrease is not proved on the family's interval")
    level, start = common_level(s), common_start(s)
    info = {"beta_c": None if level is None else float(level) ** 0.5, "V_c0": float(start)}
    if level is not None and start > level:
        return issue(
            ident,
            Status.INCONCLUSIVE,
            t0,
            info=info,
            reason=(
                f"V_c(r(0)) = {float(start):.4g} exceeds the largest admissible β_c² = {float(level):.4g} of the common "
                "level set (a smaller theta, a start nearer agreement, or a gain with smaller inputs)"
            ),
        )
    return issue(
        ident,
        Status.PASS,
        t0,
        margin=1.0 if level is None or level == 0 else float(1 - start / level),
        method=(
            "Theorem R′ (docs/theory.md §13.5): V_c = xᵀ((I − 11ᵀ/M)⊗S2)x decreases for every member, the reference "
            "inputs stay in U on {V_c ≤ β_c²} (degrees bounded by the base graph's), and V_c(r(0)) ≤ β_c², exactly"
        ),
        witness={"beta_c_sq": None if level is None else format_rational(level), "V_c0": format_rational(start)},
        info=info,
    )
