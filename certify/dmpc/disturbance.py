"""Certificates of the corrected distributed scheme with disturbed agents (Theorem R_w,
docs/theory.md §6.8).

The local tube is designed here in floats and proved in :mod:`certify.trusted.dmpc.disturbance`:
the ancillary gain K_e (``[dmpc] K_local``, or the discrete Riccati gain of ``design.Q``,
``design.R`` — identities when omitted — rounded to four significant digits), the number s
of Minkowski terms of Z = F(α, s) (the first with α(s) ≤ 1/20, searched in floats), the
exact α rounded up, the exact tightened input bounds rounded down and the exact widest axis
of Z ⊕ (−Z) rounded up.  Theorem R_w's other premises are Theorem R's on the nominal
scenario (input bounds ḡ): the corrected variant's producers run on it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from fractions import Fraction
from functools import partial

import numpy as np
import scipy.linalg

from certify.certificate import Certificate, Status, issue
from certify.dmpc.absolute import certify_absolute_corrected
from certify.dmpc.certificates import certify_terminal_admissible, run_reference
from certify.dmpc.corrected import PLAN_MARGIN, LocalPlan, certify_initial_corrected, certify_state_bounds
from certify.dmpc.switching import certify_switching_corrected
from certify.producers import Producer, Run
from certify.trusted.core import ids
from certify.trusted.core.claims import Entry
from certify.trusted.core.exact import Matrix, charpoly, format_rational, is_schur, matvec, rationalise, transpose
from certify.trusted.core.polytope import is_box, vertices
from certify.trusted.core.scenario import Scenario
from certify.trusted.dmpc.corrected import Reference, corrected_plan, correction_map, plan_check
from certify.trusted.dmpc.disturbance import (
    MAX_TUBE_STEPS,
    LocalTube,
    alpha_needed,
    closed_loop,
    in_w,
    nominal,
    tightened_bounds,
    tube_farkas_gap,
    tube_point,
    tube_reach,
    tube_width,
)
from protocols.dmpc_corrected import CorrectedData, TubeData, TubeTracking

__all__ = ["ALPHA_TARGET", "TubeDesign", "design_local_tube", "PRODUCERS", "nominal_scenario"]

ALPHA_TARGET = 0.05
"""The float search takes the first s with α(s) ≤ this (Z overestimates F∞ by (1 − α)⁻¹)."""

GAIN_DIGITS = 4
"""Significant digits K_e is rounded to (small exact powers Φ_eⁱ)."""

THEOREM = "Theorem R_w (docs/theory.md §6.8)"


@dataclass(frozen=True, slots=True)
class TubeDesign:
    """The local tube as designed: ``tube`` (None when no s ≤ MAX_TUBE_STEPS contracts W),
    the exact tightened bounds ``g_exact``, their rounded-down ``g_bar`` (None when some
    exact bound is not positive) and ``zeta`` (ζ rounded up), and ``why`` when it failed."""

    K: Matrix
    tube: LocalTube | None
    g_exact: list[Fraction] | None = None
    g_bar: list[Fraction] | None = None
    zeta: Fraction | None = None
    reach: list[Fraction] | None = None
    why: str = ""


def _floats(m: Matrix) -> np.ndarray:
    return np.array([[float(v) for v in r] for r in m], dtype=float)


def _gain(s: Scenario) -> Matrix:
    """K_e: the scenario's, or the Riccati gain of (A, B, Q, R) rounded."""
    if s.K_local is not None:
        return s.K_local
    A, B = _floats(s.A), _floats(s.B)
    Q = _floats(s.Q) if s.Q is not None else np.eye(s.n)
    R = _floats(s.R) if s.R is not None else np.eye(s.m)
    try:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
        K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    except (np.linalg.LinAlgError, ValueError):
        K = np.zeros((s.m, s.n))
    if not np.all(np.isfinite(K)):
        K = np.zeros((s.m, s.n))
    return tuple(tuple(rationalise(float(v), digits=GAIN_DIGITS) for v in row) for row in K)


def _w_support_float(s: Scenario) -> tuple[np.ndarray, np.ndarray, Callable[[np.ndarray], float]]:
    """Float rows of W and its support function (vertices, or the box formula)."""
    assert s.w_H is not None and s.w_h is not None
    F, f = _floats(s.w_H), np.array([float(v) for v in s.w_h])
    box = is_box(s.w_H, s.w_h)
    if box is not None:
        b = np.array([float(v) for v in box])
        return F, f, lambda d: float(np.abs(d) @ b)
    V = np.array([[float(v) for v in p] for p in vertices(s.w_H, s.w_h)])
    return F, f, lambda d: float((V @ d).max())


def _search_steps(s: Scenario, K: Matrix) -> int | None:
    """The first s with α(s) ≤ ALPHA_TARGET in floats (else the best s with α < 1)."""
    Phi = _floats(s.A) + _floats(s.B) @ _floats(K)
    if not np.all(np.isfinite(Phi)) or max(abs(np.linalg.eigvals(Phi))) >= 1:
        return None
    F, f, h = _w_support_float(s)
    P = np.eye(s.n)
    best: tuple[float, int] | None = None
    for k in range(1, MAX_TUBE_STEPS + 1):
        P = Phi @ P
        a = max(h(P.T @ F[j]) / f[j] for j in range(len(f)))
        if a <= ALPHA_TARGET:
            return k
        if a < 1 and (best is None or a < best[0]):
            best = (a, k)
    return None if best is None else best[1]


def _round_up(q: Fraction, digits: int = 6) -> Fraction:
    if q <= 0:
        return q
    e = math.floor(math.log10(float(q)))
    scale = Fraction(10) ** (digits - 1 - e)
    return Fraction(math.ceil(q * scale)) / scale


def _round_down(q: Fraction, digits: int = 9) -> Fraction:
    return -_round_up(-q, digits) if q < 0 else (Fraction(math.floor(q * _scale(q, digits))) / _scale(q, digits))


def _scale(q: Fraction, digits: int) -> Fraction:
    e = math.floor(math.log10(float(q))) if q > 0 else 0
    return Fraction(10) ** (digits - 1 - e)


_DESIGNS: dict[int, tuple[Scenario, TubeDesign]] = {}


def design_local_tube(s: Scenario) -> TubeDesign:
    """K_e, s and α, then ḡ and ζ exactly (one design per scenario object; the designer
    and the producers ask for the same one)."""
    hit = _DESIGNS.get(id(s))
    if hit is not None and hit[0] is s:
        return hit[1]
    K = _gain(s)
    steps = _search_steps(s, K)
    if steps is None:
        got = TubeDesign(
            K,
            None,
            why=(
                f"Φ_e = A + BK_e does not contract W within s = {MAX_TUBE_STEPS} steps (Φ_eˢW ⊆ αW with α < 1 not "
                "found): K_e does not stabilise the agent, or too slowly; give another dmpc.K_local or other Q, R"
            ),
        )
    else:
        probe = LocalTube.of(s, K, steps, Fraction(0))
        alpha = _round_up(alpha_needed(s, probe))
        if alpha >= 1:
            got = TubeDesign(K, None, why=f"the exact α(s = {steps}) is {float(alpha):.6g} ≥ 1: Z is not proved invariant")
        else:
            tube = LocalTube(K, steps, alpha, probe.powers)
            exact = tightened_bounds(s, tube)
            ok = all(g > 0 for g in exact)
            got = TubeDesign(
                K,
                tube,
                exact,
                [_round_down(g) for g in exact] if ok else None,
                _round_up(tube_width(s, tube)),
                [_round_up(z) for z in tube_reach(s, tube)],
            )
    _DESIGNS.clear()
    _DESIGNS[id(s)] = (s, got)
    return got


def _fmat(m: Matrix) -> list[list[str]]:
    return [[format_rational(v) for v in r] for r in m]


def certify_local_tube(s: Scenario) -> Certificate:
    """dmpc.local_tube: Φ_eˢW ⊆ αW with α < 1 and 0 < ḡ ≤ g − h_Z(K_eᵀGᵀ), or the input
    row that every invariant set of Φ_e uses up."""
    t0 = time.perf_counter()
    method = (
        "exact: h_W((Φ_eˢ)ᵀf_j) ≤ α·g_j for every row of W, and h_Z(d) = (1 − α)⁻¹Σ_(i<s) h_W((Φ_eⁱ)ᵀd) for the "
        "tightening ḡ_r ≤ g_r − h_Z(K_eᵀG_rᵀ) and the width ζ"
    )
    done = partial(issue, ids.DMPC_LOCAL_TUBE, started=t0, method=method)
    d = design_local_tube(s)
    if d.tube is None:
        return done(Status.INCONCLUSIVE, reason=d.why, info={"K_e": [[float(v) for v in r] for r in d.K]})
    tube = d.tube
    assert d.g_exact is not None and d.zeta is not None
    info = {
        "K_e": [[float(v) for v in r] for r in d.K],
        "s": tube.steps,
        "alpha": float(tube.alpha),
        "zeta": float(d.zeta),
        "tightening": [float(g - ge) for g, ge in zip(s.u_h, d.g_exact, strict=True)],
    }
    if d.g_bar is None:
        r = next(k for k, g in enumerate(d.g_exact) if g <= 0)
        sums = tube.partial_sums(s, matvec(transpose(tube.K), tuple(s.u_H[r])))  # ⊕_(i<k) Φ_eⁱW's use of row r
        count = next((k + 1 for k, v in enumerate(sums) if v >= s.u_h[r]), None)
        if count is None or not is_schur(charpoly(closed_loop(s, d.K))):
            return done(
                Status.INCONCLUSIVE,
                info=info,
                reason=(
                    f"this Z uses all of input row {r + 1} (g − h_Z(K_eᵀGᵀ) = {float(d.g_exact[r]):.4g} ≤ 0), but "
                    f"⊕_(i<{tube.steps}) Φ_eⁱW does not: a tighter Z (smaller α) or another K_e may leave room"
                ),
            )
        used = sums[count - 1]
        return done(
            Status.FAIL,
            margin=float(s.u_h[r] - used),
            info=info,
            witness={"refutation": "input_row", "K_e": _fmat(d.K), "terms": count, "row": r + 1},
            reason=(
                f"the disturbance is too large for K_e: every invariant set of Φ_e = A + BK_e contains "
                f"⊕_(i<{count}) Φ_eⁱW, on which the tube's feedback K_e e alone reaches {float(used):.4g} ≥ "
                f"g_{r + 1} = {float(s.u_h[r]):g} on input row {r + 1}, so no input is left for the nominal plan. What "
                "helps: a smaller W, a larger U, or a gain K_e that uses less input (dmpc.K_local, or a larger design.R)"
            ),
        )
    assert d.g_bar is not None
    margin = min(gb / g for gb, g in zip(d.g_bar, s.u_h, strict=True))
    return done(
        Status.PASS,
        margin=float(margin),
        witness={
            "K_e": _fmat(d.K),
            "s": tube.steps,
            "alpha": format_rational(tube.alpha),
            "g_bar": [format_rational(v) for v in d.g_bar],
            "zeta": format_rational(d.zeta),
            "z_hat": [format_rational(v) for v in d.reach or []],
        },
        info=info,
    )


def nominal_scenario(run: Run) -> Scenario | None:
    """The nominal scenario (input bounds ḡ), or None when dmpc.local_tube is not PASS."""
    if not run.passed(ids.DMPC_LOCAL_TUBE):
        return None
    d = design_local_tube(run.scenario)
    assert d.g_bar is not None
    return run.memo("dmpc.nominal", lambda: nominal(run.scenario, d.g_bar or [], d.reach))


def _needs_tube(ident: str) -> Certificate:
    return issue(ident, Status.INCONCLUSIVE, reason=f"{THEOREM} needs dmpc.local_tube PASS (the tightened bounds ḡ)")


def _local_tube(run: Run, e: Entry) -> Certificate:
    run.say("dmpc: the local tubes (K_e, Z, the tightened inputs)")
    return certify_local_tube(run.scenario)


def _admissible(run: Run, e: Entry) -> Certificate:
    nom = nominal_scenario(run)
    if nom is None:
        return _needs_tube(e.id)
    # memoised under the scheme's key: the artefacts (β_max²) are the nominal scenario's
    cert, _b = run.memo("dmpc.admissible", lambda: certify_terminal_admissible(nom))
    return cert


def _initial(run: Run, e: Entry) -> Certificate:
    nom = nominal_scenario(run)
    if nom is None:
        return _needs_tube(e.id)
    short = _reach_beyond_rho(run.scenario)
    if short:
        return issue(e.id, Status.INCONCLUSIVE, reason=short)
    ref = run_reference(run)

    def make() -> tuple[Certificate, list[list[tuple[Fraction, ...]]] | None]:
        run.say("dmpc: local problems at k = 0 (reach the reference inside the tube)")
        cert, plans = certify_initial_corrected(nom, ref, run.say, _rescue(run.scenario, nom, ref))
        if cert.status is not Status.FAIL:
            return cert, plans
        return _refute_with_tube(run.scenario, ref, cert), None

    cert, _plans = run.memo("dmpc.initial", make)
    return cert


def _rescue(s: Scenario, nom: Scenario, ref: Reference) -> Callable[[int], LocalPlan]:
    """Another try for an agent whose plan from z_i(0) = x_i(0) fails: Pʷ_i(0) with its
    nominal start free in x_i(0) ⊕ (−Z), searched in floats with every bound shrunk by
    PLAN_MARGIN, ω rounded and checked in W exactly, z_i(0) = x_i(0) − Eω formed exactly and
    the inputs corrected to end at r_i(N) from it (docs/theory.md §6.8)."""
    d = design_local_tube(s)
    assert d.tube is not None
    tube = d.tube
    assert s.w_H is not None and s.w_h is not None
    data = CorrectedData.from_scenario(nom)
    F, f = _floats(s.w_H), np.array([float(v) for v in s.w_h])
    data = replace(data, tube=TubeData.of(data.A, data.B, _floats(tube.K), tube.steps, float(tube.alpha), F, f, data.g))
    W = correction_map(nom)
    box = is_box(s.w_H, s.w_h)
    problem: list[TubeTracking] = []  # compiled on first need, in the process that needs it

    def rescue(i: int) -> LocalPlan:
        if not problem:
            problem.append(TubeTracking(data, PLAN_MARGIN))
        prob = problem[0]
        N = s.horizon
        _st, v, _z0, _J, _dt = prob.solve(
            np.array([float(x) for x in s.x0[i]]), np.array(ref.r.floats(i, 0, N + 1)), np.array(ref.nu.floats(i, 0, N))
        )
        if v is None or prob.last_omega is None or W is None:
            return LocalPlan(solved=False)
        omega = [tuple(rationalise(float(x), digits=12) for x in row) for row in prob.last_omega]
        if box is not None:  # clamp into the box, exactly
            omega = [tuple(min(max(x, -b), b) for x, b in zip(row, box, strict=True)) for row in omega]
        if not all(in_w(s, row) for row in omega):
            return LocalPlan(solved=True, broken="a row of ω outside W after rounding")
        e = tube_point(tube, omega)
        z0 = tuple(x - ev for x, ev in zip(s.x0[i], e, strict=True))
        u_rat = [tuple(rationalise(float(x), digits=12) for x in row) for row in v]
        u = corrected_plan(nom, ref, i, u_rat, W, z0)
        bad, slack, cost = plan_check(nom, ref, i, u, x0=z0)
        if bad:
            return LocalPlan(solved=True, broken=", ".join(bad[:3]) + " (from a moved nominal start)")
        rounded = [[format_rational(x) for x in row] for row in u_rat]
        start = [[format_rational(x) for x in row] for row in omega]
        return LocalPlan(True, "", rounded, u, slack, cost, start)

    return rescue


def _refute_with_tube(s: Scenario, ref: Reference, cert: Certificate) -> Certificate:
    """The undisturbed Farkas gap less h_Z(−(Aᵀ)ᴺy): the nominal start may move in
    x_i(0) ⊕ (−Z) (docs/theory.md §6.8)."""
    d = design_local_tube(s)
    assert d.tube is not None and d.g_bar is not None
    y = tuple(Fraction(v) for v in cert.witness["y"])
    left = tube_farkas_gap(s, d.tube, nominal(s, d.g_bar, d.reach), ref, int(cert.witness["agent"]) - 1, y)
    assert left is not None
    if left <= 0:
        return issue(
            ids.DMPC_INITIAL_FEASIBILITY,
            Status.INCONCLUSIVE,
            method=cert.method,
            reason=(
                f"agent {cert.witness['agent']}: no plan was found, from z_i(0) = x_i(0) or from a start moved inside "
                "the tube, that reaches r_i(N) with inputs in ḡ, and the Farkas vector does not refute every start in "
                "x_i(0) ⊕ (−Z)"
            ),
        )
    return issue(
        ids.DMPC_INITIAL_FEASIBILITY,
        Status.FAIL,
        margin=float(-left),
        method=cert.method + "; less h_Z(−(Aᵀ)ᴺy) for the nominal start's freedom",
        witness=cert.witness,
        reason=(
            f"agent {cert.witness['agent']} cannot reach r_i(N) from any nominal start in x_i(0) ⊕ (−Z) with inputs in "
            f"the tightened set: along y the reachable set ends {float(left):.4g} short (exact). What helps: a longer "
            "horizon, a smaller disturbance, a larger θ (with a larger β_s)"
        ),
    )


_PREMISES = (ids.DMPC_MODE_DECREASE, ids.DMPC_TERMINAL_ADMISSIBLE, ids.DMPC_REFERENCE, ids.DMPC_LOCAL_TUBE)


def _recursive(run: Run, e: Entry) -> Certificate:
    t0 = time.perf_counter()
    missing = [p for p in _PREMISES if not run.passed(p)]
    if missing:
        return issue(e.id, Status.INCONCLUSIVE, t0, method=THEOREM, reason=f"{THEOREM} needs {', '.join(missing)} PASS")
    return issue(
        e.id,
        Status.PASS,
        t0,
        method=f"{THEOREM}: the shifted nominal plan with the reference input appended, from the tube's next start",
        witness={"theorem": "R_w", "premises": list(_PREMISES)},
    )


def _convergence(run: Run, e: Entry) -> Certificate:
    t0 = time.perf_counter()
    deps = (ids.DMPC_RECURSIVE_FEASIBILITY, ids.DMPC_INITIAL_FEASIBILITY, ids.DMPC_LOCAL_TUBE)
    missing = [p for p in deps if not run.passed(p)]
    if missing:
        return issue(e.id, Status.INCONCLUSIVE, t0, reason=f"{THEOREM} needs {', '.join(missing)} PASS")
    J = run.certificates[ids.DMPC_INITIAL_FEASIBILITY].witness["J"]
    d = design_local_tube(run.scenario)
    assert d.zeta is not None
    jmax = max(float(Fraction(v)) for v in J)
    return issue(
        e.id,
        Status.PASS,
        t0,
        method=(
            f"{THEOREM}: x_i − z_i* ∈ Z at every step, the nominal cost J_i*(k) decreases by at least "
            "‖z_i*(k|k) − r_i(k)‖², and Z ⊕ (−Z) has ∞-radius ζ"
        ),
        witness={"J": J, "zeta": format_rational(d.zeta)},
        info={"J_max": jmax, "sqrt_J_max": jmax**0.5, "zeta": float(d.zeta)},
    )


def _reach_beyond_rho(s: Scenario) -> str:
    """Why Theorem R_w,s cannot hold its tube (ρ < ẑ on a state), or empty."""
    d = design_local_tube(s)
    if s.rho is None or d.reach is None:
        return ""
    bad = [c for c, (r, z) in enumerate(zip(s.rho, d.reach, strict=True)) if r < z]
    if not bad:
        return ""
    c = bad[0]
    return (
        f"the local tube radius ρ_{c + 1} = {float(s.rho[c]):.4g} is below Z's reach ẑ_{c + 1} = {float(d.reach[c]):.4g}"
        " along that state: no nominal tube ρ − ẑ is left (Theorem R_w,s). What helps: a larger rho (a looser state "
        "bound, a start nearer agreement), or a smaller disturbance"
    )


def _state_bounds(run: Run, e: Entry) -> Certificate:
    if not run.passed(ids.DMPC_LOCAL_TUBE):
        return _needs_tube(e.id)
    got = certify_state_bounds(run.scenario, run_reference(run), run.passed(ids.DMPC_MODE_DECREASE))
    short = _reach_beyond_rho(run.scenario)
    if got.status is Status.PASS and short:
        return issue(e.id, Status.INCONCLUSIVE, method=got.method, info=got.info, reason=short)
    return got


def _absolute(run: Run, e: Entry) -> Certificate:
    d = design_local_tube(run.scenario)
    if not run.passed(ids.DMPC_LOCAL_TUBE) or d.tube is None:
        return _needs_tube(e.id)
    run.say("dmpc: absolute state bounds (the agreed trajectory, the tubes)")
    support = partial(d.tube.support, run.scenario)
    return certify_absolute_corrected(run.scenario, run.gain_enclosure, run_reference(run), run.certificates, support)


def _switching(run: Run, e: Entry) -> Certificate:
    nom = nominal_scenario(run)
    if nom is None:
        return _needs_tube(e.id)
    got = certify_switching_corrected(nom, list(run.certificates.values()))
    if got.status is Status.PASS:
        return replace(got, method="Theorem R′_w (docs/theory.md §6.8): " + got.method + " (b′) with the tightened ḡ")
    return got


PRODUCERS: dict[str, Producer] = {
    ids.DMPC_LOCAL_TUBE: _local_tube,
    ids.DMPC_TERMINAL_ADMISSIBLE: _admissible,
    ids.DMPC_INITIAL_FEASIBILITY: _initial,
    ids.DMPC_RECURSIVE_FEASIBILITY: _recursive,
    ids.DMPC_CONVERGENCE: _convergence,
    ids.DMPC_SWITCHING: _switching,
    ids.DMPC_STATE_BOUNDS: _state_bounds,
    ids.DMPC_ABSOLUTE_STATES: _absolute,
}
"""The disturbance's producers for the corrected variant: its own line and the lines
Theorem R_w restates (they take the scheme's place)."""
