"""A designer for the distributed scheme: S2 and K from Q and R, and β_s and Δ when
they are omitted (docs/theory.md §6.4).

A scenario with ``protocol = "dmpc"`` whose ``[design]`` gives Q and R but no K is read
as a :class:`certify.input.scenario.Draft` (validated with a placeholder gain, no solver
run) and completed here, in the pipeline's design stage: the designed K, S2, β_s and Δ
are written into the scenario document (its canonical form, stored in the bundle, holds
them, and ``design.generated_from`` says how they were found), so the certificates and
``certify check`` treat them exactly as numbers a user typed.  Nothing here is a proof:
the certificates prove (or refute) what the designer proposes.

The construction.  With Y = S2⁻¹ and Z = KY, the modified Riccati inequality of
docs/theory.md §4.1 with S2 in place of P,

    (A + λBK)ᵀS2(A + λBK) − S2 + λQ + λ²KᵀRK ≺ 0,

is, by a Schur complement, the linear matrix inequality

    [[Y, (AY + λBZ)ᵀ, √λ·(Q½Y)ᵀ, λ·(R½Z)ᵀ],
     [AY + λBZ, Y, 0, 0], [√λ·Q½Y, 0, I, 0], [λ·R½Z, 0, 0, I]] ≻ 0,

imposed at λ_lo and λ_hi of the proved spectral enclosure (matrix convexity in λ covers
the interval).  It implies dmpc.mode_decrease (F(λ) ≺ −λQ ⪯ 0) and makes S2 a Lyapunov
matrix with the LQ weights of §4.  Among the solutions the largest trace of Y is taken
(a small S2, so the terminal region Ω admits a large β_s).  β_s, when omitted, is
9/10 of the largest admissible value of dmpc.terminal_admissible; Δ, when omitted, is
half the largest value for which dmpc.tightened_inputs holds (found by bisection on the
exact certificate).
"""

from __future__ import annotations

import math
from dataclasses import replace
from fractions import Fraction
from typing import TYPE_CHECKING, Any

import numpy as np

from certify.analysis.conic import solve_conic
from certify.input.scenario import Draft, unit_delta
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.exact import format_rational, rationalise, rationalise_matrix
from certify.trusted.core.forms import form_of
from certify.trusted.core.network import MODES, common_level_sq
from certify.trusted.core.proofs import disagreement_cost
from certify.trusted.core.scenario import Scenario, auto_theta, auto_theta_sq, disagreement_value
from certify.trusted.core.scenario import scenario_from_dict as validate_document
from certify.trusted.dmpc.disturbance import disturbed, nominal

if TYPE_CHECKING:
    from certify.analysis.graph import SpectralEnclosure

__all__ = ["design_dmpc", "BETA_SAFETY", "DELTA_FRACTION"]

BETA_SAFETY = Fraction(9, 10)
"""β_s = BETA_SAFETY · β_max when β_s is omitted."""

DELTA_FRACTION = Fraction(1, 2)
"""Δ = DELTA_FRACTION · Δ_max when Δ is omitted."""

CONSTRUCTION = "lmi_modified_riccati"


def _half(M: np.ndarray) -> np.ndarray | None:
    """A square root H with HᵀH = M of a positive semidefinite M (exactly PSD as read),
    by its eigenvalues: a Cholesky factor fails on a singular or badly scaled M."""
    if not np.all(np.isfinite(M)):
        return None
    try:
        w, V = np.linalg.eigh((M + M.T) / 2)
    except np.linalg.LinAlgError:
        return None
    return np.sqrt(np.clip(w, 0.0, None))[:, None] * V.T


def _badly_scaled(s: Scenario) -> bool:
    """Q or R with entries more than 10⁸ apart, or beyond 10⁸ (the LMI's floats lose it)."""
    vals = [abs(float(v)) for M in (s.Q or (), s.R or ()) for r in M for v in r if v != 0]
    return bool(vals) and (max(vals) > 1e8 or max(vals) / min(vals) > 1e8)


def _lmi(s: Scenario, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray] | str:
    """(S2, K) from the LMI, or the solver's status when it found none."""
    import cvxpy as cp

    assert s.Q is not None and s.R is not None
    A = np.array([[float(v) for v in r] for r in s.A])
    B = np.array([[float(v) for v in r] for r in s.B])
    Q = np.array([[float(v) for v in r] for r in s.Q])
    R = np.array([[float(v) for v in r] for r in s.R])
    n, m = B.shape
    Qh, Rh = _half(Q), _half(R)
    if Qh is None or Rh is None:
        return "Q or R has no float square root (entries beyond binary64)"
    Y = cp.Variable((n, n), symmetric=True)
    Z = cp.Variable((m, n))
    cons = [Y >> 1e-6 * np.eye(n)]
    for lam in (lo, hi):
        F = A @ Y + lam * B @ Z
        big = cp.bmat(
            [
                [Y, F.T, math.sqrt(lam) * (Qh @ Y).T, lam * (Rh @ Z).T],
                [F, Y, np.zeros((n, n)), np.zeros((n, m))],
                [math.sqrt(lam) * Qh @ Y, np.zeros((n, n)), np.eye(n), np.zeros((n, m))],
                [lam * Rh @ Z, np.zeros((m, n)), np.zeros((m, n)), np.eye(m)],
            ]
        )
        k = 3 * n + m
        cons.append((big + big.T) / 2 >> 1e-7 * np.eye(k))
    prob = cp.Problem(cp.Maximize(cp.trace(Y)), cons)
    status = solve_conic(prob)
    if status != cp.OPTIMAL or Y.value is None or Z.value is None:
        return status
    Yv = (Y.value + Y.value.T) / 2
    return np.linalg.inv(Yv), Z.value @ np.linalg.inv(Yv)


def _switched_theta(s: Scenario, dm: dict[str, Any]) -> Fraction | None:
    """θ under arbitrary switching with disturbed agents, when the scenario leaves it out:
    the reader's default fits the common level set of U, Theorem R′_w needs that of the
    tightened Ū (docs/theory.md §6.8), so the largest 6-decimal θ meeting both."""
    from certify.dmpc.disturbance import design_local_tube

    if "theta" in dm or not disturbed(s) or s.network is None or MODES[s.network.switching].members_certify:
        return None
    tube = design_local_tube(s)
    assert s.S2 is not None and s.K is not None
    if tube.g_bar is None:
        return None
    beta = Fraction(str(dm["beta_s"])) if "beta_s" in dm else s.beta_s
    assert beta is not None
    theta = auto_theta(disagreement_value(s.graph, s.S2, s.x0), beta)
    level = common_level_sq(s.K, s.S2, s.u_H, tube.g_bar, s.network.family.largest_row_sq(s.graph))
    if level is not None:
        theta = min(theta, auto_theta_sq(disagreement_cost(s.x0, s.S2), level))
    return theta


def _largest_delta(s: Scenario) -> Fraction | None:
    """The largest Δ (to 1 %) for which dmpc.tightened_inputs holds, by bisection on the
    exact certificate (the tightening grows with Δ)."""
    from certify.certificate import Status
    from certify.dmpc.certificates import certify_tightened_inputs

    def ok(d: Fraction) -> bool:
        return certify_tightened_inputs(replace(s, delta=(d,) * s.graph.agents)).status is Status.PASS

    hi = max(Fraction(v) for v in s.u_h)
    lo = Fraction(0)
    if ok(hi):
        return hi
    for _ in range(40):
        mid = (lo + hi) / 2
        if ok(mid):
            lo = mid
        else:
            hi = mid
        if lo > 0 and (hi - lo) < lo / 100:
            break
    return lo if lo > 0 else None


def design_dmpc(draft: Draft, enc: SpectralEnclosure | None = None) -> dict[str, Any]:
    """The scenario document with K, S2 (and β_s, Δ if omitted) designed.

    Parameters
    ----------
    draft : Draft
        The scenario as read (its placeholder is validated: A, B, graph, bounds, Q, R).
    enc : SpectralEnclosure, optional
        The proved spectral enclosure of the Laplacian, when the pipeline has it already
        (else it is proved here).

    Raises
    ------
    ScenarioError
        When no design is found, naming the section and the reason.
    """
    from certify.analysis.graph import analyse_graph, spectral_enclosure
    from certify.dmpc.certificates import certify_terminal_admissible
    from certify.dmpc.disturbance import design_local_tube

    doc, s0 = draft.document, draft.placeholder
    given = doc["design"]
    if not s0.graph.is_connected:
        raise ScenarioError("design", "the graph is not connected, so no consensus gain exists")
    if enc is None:
        an = analyse_graph(s0.graph)
        enc = spectral_enclosure(s0.graph, an.algebraic_connectivity, an.lambda_max)
    if enc.lower is None or enc.upper is None:
        raise ScenarioError("design", "no spectral enclosure of the Laplacian could be proved, so nothing can be designed")
    found = _lmi(s0, float(enc.lower), float(enc.upper))
    if isinstance(found, str):
        said = "reports the LMI infeasible" if found.startswith("infeasible") else f"found no solution ({found})"
        raise ScenarioError(
            "design",
            f"the distributed designer's LMI (docs/theory.md §6.4) for these Q, R on the proved spectrum "
            f"[{float(enc.lower):.4g}, {float(enc.upper):.4g}]: the solver {said}"
            + ("; Q and R are far apart in scale: try weights of similar size" if _badly_scaled(s0) else ""),
        )
    S2f, Kf = found
    design = dict(given)
    design["K"] = [[format_rational(rationalise(float(v), digits=8)) for v in r] for r in Kf]
    S2 = rationalise_matrix(S2f.tolist(), digits=8, symmetric=True)
    dm = dict(doc.get("dmpc") or {})
    dm["S2"] = [[format_rational(v) for v in r] for r in S2]
    provenance: dict[str, Any] = {"construction": CONSTRUCTION, "S2_K": "designed"}
    s1 = validate_document({**doc, "design": design, "dmpc": {"beta_s": 1, **unit_delta(doc), **dm}})
    if "beta_s" not in dm:
        # with disturbed agents the reference's inputs must fit the tightened set Ū (Theorem
        # R_w's (b_w)); when the local tube leaves no room, dmpc.local_tube says why
        tube = design_local_tube(s1) if disturbed(s1) else None
        _cert, bmax2 = certify_terminal_admissible(
            nominal(s1, tube.g_bar) if tube is not None and tube.g_bar is not None else s1
        )
        if bmax2 is None or bmax2 <= 0:
            raise ScenarioError("dmpc.beta_s", "omitted, and the designed gain admits no positive β_s")
        beta = rationalise(math.sqrt(float(bmax2 * BETA_SAFETY**2)) * (1 - 1e-9), digits=6)
        while beta * beta > bmax2 * BETA_SAFETY**2:
            beta = beta * Fraction(999, 1000)
        dm["beta_s"] = format_rational(beta)
        provenance["beta_s"] = "9/10 of the largest admissible"
    theta = _switched_theta(s1, dm)
    if theta is not None:
        dm["theta"] = format_rational(theta)
        provenance["theta"] = "the largest 6-decimal θ for Ω and for the common level set of the tightened inputs"
    if "delta" not in dm and not form_of(doc).reference:
        s2 = replace(s1, beta_s=Fraction(str(dm["beta_s"])) if isinstance(dm["beta_s"], str) else s1.beta_s)
        dmax = _largest_delta(s2)
        if dmax is None:
            raise ScenarioError("dmpc.delta", "omitted, and no Δ > 0 keeps the tightened local input sets nonempty")
        dm["delta"] = format_rational(rationalise(float(dmax * DELTA_FRACTION), digits=4))
        provenance["delta"] = "1/2 of the largest with nonempty tightened inputs"
    design["generated_from"] = provenance
    return {**doc, "design": design, "dmpc": dm}
