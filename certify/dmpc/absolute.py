"""dmpc.absolute_states: absolute state bounds of the corrected scheme (docs/theory.md §6.7).

The search is in floats — which orbit case bounds the agreed trajectory Aᵏm₀ (a period,
a contraction after its fixed part, or an invariant ellipsoid whose P is found from an
eigendecomposition and rounded inside the exact solutions of AᵀPA = P), and the first
step at which the trajectory leaves a bound by more than the tracking error — and every
PASS and FAIL rests on :mod:`certify.trusted.dmpc.absolute` and
:mod:`certify.trusted.core.orbit`, which the checker calls again.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from fractions import Fraction
from typing import Any

import numpy as np

from certify.analysis.graph import SpectralEnclosure
from certify.certificate import Certificate, Status, issue, start_fail
from certify.dmpc.certificates import run_reference
from certify.producers import Producer, Run
from certify.trusted.catalogue import catalogue
from certify.trusted.core import ids
from certify.trusted.core.claims import Entry
from certify.trusted.core.exact import Matrix, format_rational, rationalise
from certify.trusted.core.orbit import ORBIT_CASES, invariant_form, orbit_sup
from certify.trusted.core.scenario import Scenario
from certify.trusted.dmpc.absolute import (
    MAX_CROSSING_STEPS,
    Support,
    absolute_margin,
    absolute_rows,
    mean_start,
    refutes,
)
from certify.trusted.dmpc.corrected import Reference
from certify.trusted.dmpc.switching import deviation_premise, switched

__all__ = ["certify_absolute_corrected", "invariant_form_search"]


def _symmetric_basis(n: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(n) for j in range(i, n)]


def _stein(A: Matrix, E: list[list[Fraction]], r: int, c: int) -> Fraction:
    """Entry (r, c) of AᵀEA − E."""
    n = len(A)
    return sum((A[a][r] * E[a][b] * A[b][c] for a in range(n) for b in range(n)), Fraction(0)) - E[r][c]


def invariant_form_search(A: Matrix) -> Matrix | None:
    """A rational P ≻ 0 with AᵀPA = P exactly, or None: P = V⁻ᴴV⁻¹ from A = VΛV⁻¹ in floats
    (every |λ| = 1), written in an exact basis of the solutions of the linear equation
    AᵀPA = P over symmetric P, with rounded coefficients, then proved."""
    import flint

    n = len(A)
    Af = np.array([[float(v) for v in r] for r in A])
    lam, V = np.linalg.eig(Af)
    if not np.allclose(np.abs(lam), 1.0, atol=1e-9):
        return None
    try:
        Vi = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        return None
    Pf = np.real(Vi.conj().T @ Vi)
    basis = _symmetric_basis(n)
    # the linear map P ↦ AᵀPA − P on the coordinates p_ij (i ≤ j), exactly
    cols = []
    for i, j in basis:
        E = [[Fraction(0)] * n for _ in range(n)]
        E[i][j] = E[j][i] = Fraction(1)
        cols.append([_stein(A, E, r, c) for r, c in basis])
    rows = len(basis)
    den = 1
    for col in cols:
        for v in col:
            den = den * v.denominator // math.gcd(den, v.denominator)
    Mz = flint.fmpz_mat(rows, rows, [int(cols[c][r] * den) for r in range(rows) for c in range(rows)])
    X, nullity = Mz.nullspace()
    if nullity == 0:
        return None
    null = [[Fraction(int(X[r, k])) for r in range(rows)] for k in range(nullity)]
    target = np.array([Pf[i, j] for i, j in basis])
    Bf = np.array([[float(v) for v in vec] for vec in null]).T
    coef, *_ = np.linalg.lstsq(Bf, target, rcond=None)
    for digits in (6, 10, 14):
        c = [rationalise(float(v), digits=digits) for v in coef]
        p = [sum((ck * vec[r] for ck, vec in zip(c, null, strict=True)), Fraction(0)) for r in range(rows)]
        P = [[Fraction(0)] * n for _ in range(n)]
        for (i, j), v in zip(basis, p, strict=True):
            P[i][j] = P[j][i] = v
        Pm = tuple(tuple(r) for r in P)
        if invariant_form(A, Pm):
            return Pm
    return None


def _orbit(s: Scenario, m0: Sequence[Fraction]) -> tuple[str, list[Fraction], Matrix | None] | None:
    """The first orbit case that bounds every row, with the bounds and P."""
    assert s.absolute is not None
    for case in ORBIT_CASES:
        P = invariant_form_search(s.A) if case == "quadratic" else None
        if case == "quadratic" and P is None:
            continue
        sups = [orbit_sup(s.A, m0, a, case, P) for a in s.absolute.H]
        if all(v is not None for v in sups):
            return case, [v for v in sups if v is not None], P
    return None


def _crossing(s: Scenario, m0: Sequence[Fraction], J_max: Fraction, tube: Support | None = None) -> tuple[int, int] | None:
    """The first (step, row) found in floats at which a·Aᵏm₀ − h_a exceeds the tracking
    error, proved exactly (a few candidates are tried; None if none proves)."""
    assert s.absolute is not None
    A = np.array([[float(v) for v in r] for r in s.A])
    H = np.array([[float(v) for v in r] for r in s.absolute.H])
    h = np.array([float(v) for v in s.absolute.h])
    track = np.sqrt((H * H).sum(axis=1) * float(J_max))
    if tube is not None:  # the disturbed agents' tube pulls the mean by up to h_Z(−aᵀ)
        track = track + np.array([float(tube(tuple(-v for v in a))) for a in s.absolute.H])
    if s.rho is not None:
        track = np.minimum(track, np.abs(H) @ np.array([float(v) for v in s.rho]))
    x = np.array([float(v) for v in m0])
    tried = 0
    for k in range(MAX_CROSSING_STEPS + 1):
        gap = H @ x - h - track
        if not np.all(np.isfinite(gap)):
            return None
        for r in np.flatnonzero(gap > 1e-9 * (1 + np.abs(h))):
            tried += 1
            if refutes(s, k, int(r), J_max, tube):
                return k, int(r)
            if tried >= 3:
                return None
        x = A @ x
    return None


def certify_absolute_corrected(
    s: Scenario,
    enc: SpectralEnclosure,
    ref: Reference,
    certs: Mapping[str, Certificate],
    tube: Support | None = None,
) -> Certificate:
    """Theorem Rₐ's condition, an exact refutation, or INCONCLUSIVE with the reason; with
    disturbed agents (``tube`` = h_Z of their local tube) Theorem R_w,a's."""
    t0 = time.perf_counter()
    ident = ids.DMPC_ABSOLUTE_STATES
    refuted = start_fail(ident, s, "absolute", t0)  # by x(0) itself, whatever the premises
    if refuted is not None:
        return refuted

    premises = next(e.depends_on for e in catalogue(s) if e.id == ident)
    missing = [d for d in premises if d in certs and certs[d].status is not Status.PASS]
    if missing:
        return issue(ident, Status.INCONCLUSIVE, t0, reason=f"Theorem Rₐ needs {', '.join(missing)} PASS")
    if enc.lower is None or enc.upper is None:
        return issue(ident, Status.INCONCLUSIVE, t0, reason="no proved spectral enclosure (λ_lo bounds the deviation)")
    J_max = max(Fraction(v) for v in certs[ids.DMPC_INITIAL_FEASIBILITY].witness["J"])
    m0 = mean_start(s)
    info: dict[str, Any] = {"J_max": float(J_max), "mean_start": [float(v) for v in m0]}
    got = _orbit(s, m0)
    if got is not None:
        case, sups, P = got
        info.update(orbit=case, mean_bound=[float(v) for v in sups])

        V0, lam = deviation_premise(s, ref.V0, enc.lower)
        rows = absolute_rows(s, sups, V0, lam, J_max, tube)
        margin = absolute_margin(rows)
        if margin is not None:
            witness: dict[str, Any] = {**enc.witness(), "orbit": case}
            if P is not None:
                witness["P"] = [[format_rational(v) for v in r] for r in P]
            info["worst_row"] = margin[1] + 1
            return issue(
                ident,
                Status.PASS,
                t0,
                margin=float(margin[0]),
                method=(
                    f"Theorem R′ₐ (docs/theory.md §13.5): the agreed trajectory A^k m₀ bounded exactly ({case} orbit) "
                    "for every switching sequence, the reference's deviation by V_c(r(0)), the tracking error by J̄ (or "
                    "the local tube)"
                    if switched(s)
                    else f"Theorem Rₐ: the agreed trajectory A^k m₀ bounded exactly ({case} orbit), the reference's "
                    "deviation by V(r(0)) and λ_lo, the tracking error by J̄ (or the local tube)"
                ),
                witness=witness,
                info=info,
            )
    crossing = _crossing(s, m0, J_max, tube)
    if crossing is not None:
        k, r = crossing
        assert s.absolute is not None
        return issue(
            ident,
            Status.FAIL,
            t0,
            method="the agreed trajectory A^k m₀ simulated in floats, the crossing proved exactly",
            witness={"step": k, "row": r + 1},
            info=info,
            reason=(
                f"the agreed trajectory A^k m₀ leaves row {r + 1} of the absolute bound at step {k} by more than the "
                f"tracking error √J̄ = {float(J_max) ** 0.5:.4g} allows: some agent is outside the bound then"
            ),
        )
    why = (
        f"the proved bound ({got[0]} orbit) plus the deviation and tracking terms exceeds a row's limit (it need not "
        "be attained)"
        if got is not None
        else (
            "the agreed trajectory A^k m₀ is not proved bounded (no period ≤ 12, the eigenvalue 1 defective or the rest "
            "not contracting, no invariant ellipsoid) and does not cross the bound within "
            f"{MAX_CROSSING_STEPS} steps"
        )
    )
    return issue(ident, Status.INCONCLUSIVE, t0, info=info, reason=why)


def _produce(run: Run, e: Entry) -> Certificate:
    run.say("dmpc: absolute state bounds (the agreed trajectory)")
    return certify_absolute_corrected(run.scenario, run.gain_enclosure, run_reference(run), run.certificates)


PRODUCERS: dict[str, Producer] = {ids.DMPC_ABSOLUTE_STATES: _produce}
"""The absolute bound's producer for the corrected variant (its extension's,
:mod:`certify.extensions`)."""
