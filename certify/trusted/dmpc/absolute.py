"""Absolute state bounds of the corrected scheme (docs/theory.md §6.7, Theorem Rₐ), exactly.

x_i = r̄ + (r_i − r̄) + (x_i − r_i): the reference's mean r̄(k) = Aᵏm₀ (bounded by an orbit
case of :mod:`certify.trusted.core.orbit`), its deviation (the Lemma of §6.7 with V(r(0))
and a proved λ_lo ≤ λ2) and the tracking error (‖x_i − r_i‖² ≤ J_i by Theorem R, or the
local tube |x_i − r_i| ≤ ρ).  The producer and the checker both call these functions.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from fractions import Fraction
from typing import Any

from certify.trusted.common.rules import enclosure
from certify.trusted.core import ids
from certify.trusted.core.exact import solve, sqrt_upper
from certify.trusted.core.orbit import ORBIT_CASES, orbit_point, orbit_sup
from certify.trusted.core.rules import Context, Rule, Verified, integer, matrix, require
from certify.trusted.core.scenario import Scenario
from certify.trusted.core.start import refuted_at_start, start_words
from certify.trusted.dmpc.corrected import cached_reference, verified_j_max
from certify.trusted.dmpc.switching import deviation_premise

__all__ = [
    "MAX_CROSSING_STEPS",
    "mean_start",
    "tracking_bound",
    "absolute_rows",
    "absolute_margin",
    "refutes",
    "CORRECTED_ABSOLUTE_RULES",
    "Support",
    "pass_absolute",
    "fail_absolute",
]

MAX_CROSSING_STEPS = 5000
"""Latest step at which a refutation is looked for and checked."""


def mean_start(s: Scenario) -> list[Fraction]:
    """m₀, the mean of r(0): x̄, or θx̄ for the local start."""
    assert s.theta is not None
    M, n = s.agents, s.n
    xbar = [sum((x[c] for x in s.x0), Fraction(0)) / M for c in range(n)]
    return [s.theta * v for v in xbar] if s.reference_start == "local" else xbar


def _abs_dot(a: Sequence[Fraction], b: Sequence[Fraction]) -> Fraction:
    return sum((abs(x) * y for x, y in zip(a, b, strict=True)), Fraction(0))


Support = Callable[[Sequence[Fraction]], Fraction]
"""h_Z, the support function of the disturbed agents' local tube (docs/theory.md §6.8)."""


def tracking_bound(s: Scenario, a: Sequence[Fraction], J_max: Fraction, tube: Support | None = None) -> Fraction:
    """An upper bound of a·(x_i(k) − r_i(k)) for every agent and k: min(√(‖a‖²·J̄) rounded
    up, |a|·ρ with the local tube when there is one); with disturbed agents (``tube`` = h_Z)
    min(h_Z(aᵀ) + √(‖a‖²·J̄), |a|·ρ) (Theorem R_w,a)."""
    t = sqrt_upper(sum((v * v for v in a), Fraction(0)) * J_max)
    if tube is not None:
        t += tube(a)
    return t if s.rho is None else min(t, _abs_dot(a, s.rho))


def absolute_rows(
    s: Scenario,
    sups: Sequence[Fraction],
    V0: Fraction,
    lam_lo: Fraction,
    J_max: Fraction,
    tube: Support | None = None,
) -> list[tuple[Fraction, Fraction]]:
    """For each row a of H_a, with μ_a = ``sups[r]``: (s_a, need_a) with s_a = h_a − μ_a −
    tracking bound and need_a = V(r(0))·(1 − 1/M)·aS2⁻¹aᵀ/λ_lo; the row holds when s_a ≥ 0
    and s_a² ≥ need_a (Theorem Rₐ)."""
    assert s.absolute is not None and s.S2 is not None
    out = []
    for a, h, mu in zip(s.absolute.H, s.absolute.h, sups, strict=True):
        y = solve(s.S2, tuple((v,) for v in a))
        q = sum((x * r[0] for x, r in zip(a, y, strict=True)), Fraction(0))
        need = V0 * (1 - Fraction(1, s.agents)) * q / lam_lo
        out.append((h - mu - tracking_bound(s, a, J_max, tube), need))
    return out


def absolute_margin(rows: Sequence[tuple[Fraction, Fraction]]) -> tuple[Fraction, int] | None:
    """(min_a 1 − need_a/s_a², the worst row) when every row holds, else None."""
    worst: tuple[Fraction, int] | None = None
    for r, (room, need) in enumerate(rows):
        if room < 0 or room * room < need:
            return None
        m = Fraction(1) if need == 0 else (1 - need / (room * room))
        if worst is None or m < worst[0]:
            worst = (m, r)
    return worst


def refutes(s: Scenario, k: int, r: int, J_max: Fraction, tube: Support | None = None) -> bool:
    """Whether row r is broken at step k by some agent: with v = a·Aᵏm₀ − h_a > 0, v² > ‖a‖²·J̄
    or v > |a|·ρ (the refutation of §6.7, exact).  With disturbed agents the mean of the
    tracking errors may pull a·x̄ down by h_Z(−aᵀ) more, so v − h_Z(−aᵀ) must exceed √(‖a‖²J̄)."""
    assert s.absolute is not None
    a, h = s.absolute.H[r], s.absolute.h[r]
    x = orbit_point(s.A, mean_start(s), k)
    v = sum((p * q for p, q in zip(a, x, strict=True)), Fraction(0)) - h
    if v <= 0:
        return False
    if s.rho is not None and v > _abs_dot(a, s.rho):
        return True
    if tube is not None:
        v -= tube(tuple(-c for c in a))
    return v > 0 and v * v > sum((c * c for c in a), Fraction(0)) * J_max


# ---------------------------------------------------------------- the checker's rule


def pass_absolute(s: Scenario, c: dict[str, Any], ctx: Context, tube: Support | None = None) -> Verified:
    """Theorem Rₐ's condition re-proved (R_w,a with the disturbed agents' h_Z, ``tube``)."""
    # Theorem R (R′ under switching): V(r(k)) ≤ V(r(0)) (V_c), ‖x_i − r_i‖² ≤ J_i; the
    # catalogue's premises are checked before any rule
    ctx.passed(ids.DMPC_INITIAL_FEASIBILITY)
    assert s.absolute is not None
    w = c["witness"]
    lo, _hi = enclosure(s, w, ctx)
    case = w.get("orbit")
    require(case in ORBIT_CASES, f"witness 'orbit' must be one of {list(ORBIT_CASES)}")
    P = matrix(w.get("P"), "witness P", rows=s.n, cols=s.n) if case == "quadratic" else None
    m0 = mean_start(s)
    sups = [orbit_sup(s.A, m0, a, case, P) for a in s.absolute.H]
    require(all(v is not None for v in sups), f"the {case} bound of the agreed trajectory does not apply")
    V0, lam = deviation_premise(s, cached_reference(s, ctx).V0, lo)
    rows = absolute_rows(s, [v for v in sups if v is not None], V0, lam, verified_j_max(ctx), tube)
    got = absolute_margin(rows)
    require(got is not None, "a row's mean, deviation and tracking bounds exceed its limit")
    assert got is not None
    return Verified(f"Theorem Rₐ ({case} orbit): s_a ≥ 0 and s_a² ≥ V(r(0))(1 − 1/M)·aS2⁻¹aᵀ/λ_lo, exactly", got[0])


def fail_absolute(s: Scenario, c: dict[str, Any], ctx: Context, tube: Support | None = None) -> Verified:
    """The start's violation, or the agreed trajectory's crossing re-proved (with h_Z)."""
    if (c.get("witness") or {}).get("step") == 0 and "agents" in (c.get("witness") or {}):
        require(refuted_at_start(s, c, "absolute"), "the witness is not the start's first violation of the absolute bound")
        return Verified(start_words(c["witness"], "absolute"))
    ctx.passed(ids.DMPC_RECURSIVE_FEASIBILITY)  # the tracking error ‖x_i − r_i‖² ≤ J_i holds
    ctx.passed(ids.DMPC_INITIAL_FEASIBILITY)  # J_i: the tracking error the crossing must exceed
    assert s.absolute is not None
    w = c["witness"]
    k = integer(w, "step", minimum=0, maximum=MAX_CROSSING_STEPS)
    r = integer(w, "row", minimum=1, maximum=len(s.absolute.H)) - 1
    require(
        refutes(s, k, r, verified_j_max(ctx), tube),
        "the agreed trajectory does not leave the bound there by more than the tracking error",
    )
    return Verified(f"a·A^k m₀ − h_a exceeds the tracking error at step {k}, row {r + 1}: some agent leaves the bound")


def _pass_absolute_states(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    return pass_absolute(s, c, ctx)


def _fail_absolute_states(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    return fail_absolute(s, c, ctx)


CORRECTED_ABSOLUTE_RULES: dict[str, Rule] = {ids.DMPC_ABSOLUTE_STATES: Rule(_pass_absolute_states, _fail_absolute_states)}
"""The rule of the absolute state bound's line (Theorems Rₐ, R′ₐ; an extension's)."""
