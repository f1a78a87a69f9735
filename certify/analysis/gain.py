"""The consensus gain and the modified Riccati inequality (docs/theory.md §4).

Float search, exact proof: the gain is designed (or P is found) in floating point, then
P and K are rationalised and gain.riccati is PASS only when exact LDLᵀ proves P ≻ 0,
M(λ_lo) ≺ 0 and M(λ_hi) ≺ 0 for a proved spectrum enclosure [λ_lo, λ_hi] ⊇ [λ2, λM].
Because M(λ) is matrix-convex in λ this gives M(λ) ≺ 0 on the whole interval: every
disagreement mode A + λ_iBK is Schur and the LQ disagreement cost is at most
x0ᵀ((I − 11ᵀ/M)⊗P)x0.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import flint
import numpy as np

from certify.analysis.graph import SpectralEnclosure, spectral_enclosure
from certify.certificate import Certificate, Status, Timer, maker
from certify.design.tube import design_gain, lyapunov_lmi
from certify.trusted.core import ids
from certify.trusted.core.exact import Matrix, format_rational, is_schur, rationalise_matrix, zeros
from certify.trusted.core.exact.poly import charpoly
from certify.trusted.core.margins import search_margin
from certify.trusted.core.proofs import (
    disagreement_cost,
    disagreement_matrix,
    is_negative_definite,
    is_positive_definite,
    riccati_lhs,
    riccati_slack_holds,
)
from certify.trusted.core.scenario import Scenario

__all__ = [
    "GainResult",
    "certify_gain",
    "certify_cost_bound",
    "certify_lemma5_as_published",
    "mode_spectral_radii",
]

_MIN_REL_WIDTH = 1e-13
_MAX_DISAGREEMENT_DIM = 48
"""Largest dimension (M − 1)·n of Φ|_D that the exact Schur–Cohn refutation is tried for: its
cost grows about as the fourth power (a Schur Φ|_D of dimension 58 took 5 s, of 78 over 100 s
with Fraction and 25 s with FLINT), so a complete graph of 40 agents no longer runs for minutes
to end INCONCLUSIVE."""


def _f(m: Matrix) -> np.ndarray:
    return np.array([[float(v) for v in r] for r in m], dtype=float)


def _float_or_none(q: Fraction | None) -> float | None:
    return None if q is None else float(q)


def mode_spectral_radii(A: Matrix, B: Matrix, K: Matrix, eigenvalues: tuple[float, ...]) -> list[float]:
    """ρ(A + λ_iBK) for the given nonzero Laplacian eigenvalues (floats, for reading)."""
    a, bk = _f(A), _f(B) @ _f(K)
    return [float(max(abs(np.linalg.eigvals(a + lam * bk)))) for lam in eigenvalues]


def _refute_modes(s: Scenario, K: Matrix) -> tuple[bool | None, str]:
    """Exact: is Φ restricted to D not Schur?  (True = refuted, None = too large)."""
    dim = (s.agents - 1) * s.n
    if dim > _MAX_DISAGREEMENT_DIM:
        return None, f"Φ|_D has dimension {dim}; the exact refutation is limited to {_MAX_DISAGREEMENT_DIM}"
    phi_d = disagreement_matrix(s.A, s.B, K, s.graph)
    if dim <= 12:
        p = charpoly(phi_d)
    else:
        fm = flint.fmpq_mat(dim, dim, [flint.fmpq(v.numerator, v.denominator) for r in phi_d for v in r])
        cp_ = fm.charpoly()
        p = tuple(Fraction(int(c.p), int(c.q)) for c in (cp_[i] for i in range(dim + 1)))
    return (not is_schur(p)), "Schur–Cohn test of det(zI − Φ|_D)"


@dataclass(frozen=True, slots=True)
class GainResult:
    """gain.riccati's certificate and the exact data later certificates use."""

    certificate: Certificate
    K: Matrix | None
    P: Matrix | None
    enclosure: SpectralEnclosure


def _proof(s: Scenario, K: Matrix, P: Matrix, Q: Matrix, R: Matrix, enc: SpectralEnclosure) -> str | None:
    """None if the three exact checks hold, else which failed."""
    assert enc.lower is not None and enc.upper is not None
    if not is_positive_definite(P):
        return "P is not positive definite"
    for name, lam in (("λ_lo", enc.lower), ("λ_hi", enc.upper)):
        if not is_negative_definite(riccati_lhs(s.A, s.B, K, P, Q, R, lam)):
            return f"M({name}) is not negative definite"
    return None


def _margin(s: Scenario, K: Matrix, P: Matrix, Q: Matrix, R: Matrix, enc: SpectralEnclosure) -> Fraction | None:
    """The bracketed slack of the three exact checks (:mod:`certify.trusted.core.margins`),
    searched from the float eigenvalues."""
    assert enc.lower is not None and enc.upper is not None
    lo, hi = enc.lower, enc.upper
    vals = [float(np.linalg.eigvalsh(_f(P)).min())]
    for lam in (lo, hi):
        vals.append(float(-np.linalg.eigvalsh(_f(riccati_lhs(s.A, s.B, K, P, Q, R, lam))).max()))
    return search_margin(lambda m: riccati_slack_holds(s.A, s.B, K, P, Q, R, lo, hi, m), min(vals))


def certify_gain(
    s: Scenario, enc: SpectralEnclosure, lam2: float, lam_max: float, eigenvalues: tuple[float, ...]
) -> GainResult:
    """gain.riccati (docs/theory.md §4): design or take K, find or take P, prove exactly."""
    info: dict[str, Any] = {}  # filled in below: every outcome carries it
    done = maker(ids.GAIN_RICCATI, info=info)
    if enc.lower is None or enc.upper is None:
        why = "no proved spectrum enclosure (see graph.spectrum)"
        return GainResult(done(Status.INCONCLUSIVE, reason=why, exact=False), None, None, enc)
    start = _gain_and_candidates(s, enc, lam2, lam_max, info)
    if isinstance(start, str):
        failed = done(Status.INCONCLUSIVE, exact=False, reason=start, method="modified Riccati iteration")
        return GainResult(failed, None, None, enc)
    K, P_candidates, method = start
    info["mode_spectral_radii"] = mode_spectral_radii(s.A, s.B, K, eigenvalues)
    notes: list[str] = []
    found, current = _prove_some_P(s, K, P_candidates, enc, lam2, lam_max, info, notes)
    if notes:
        info["notes"] = notes
    if found is not None:
        label, P = found
        assert current.lower is not None and current.upper is not None
        Q, R = _weights(s)
        witness = {
            "K": [[format_rational(v) for v in r] for r in K],
            "P": [[format_rational(v) for v in r] for r in P],
            **current.witness(),
            "P_source": label,
        }
        margin = _float_or_none(_margin(s, K, P, Q, R, current))
        return GainResult(done(Status.PASS, margin=margin, method=method, witness=witness), K, P, current)
    return GainResult(_not_proved(s, K, method, info, notes, eigenvalues, done), K, None, current)


def _weights(s: Scenario) -> tuple[Matrix, Matrix]:
    """Q and R of the Riccati inequality (zero when the scenario gives K without them)."""
    Q = s.Q if s.Q is not None else zeros(s.n, s.n)
    R = s.R if s.R is not None else zeros(s.m, s.m)
    return Q, R


def _gain_and_candidates(
    s: Scenario, enc: SpectralEnclosure, lam2: float, lam_max: float, info: dict[str, Any]
) -> tuple[Matrix, list[tuple[str, Matrix]], str] | str:
    """K (designed, or the scenario's), the P to try first, and the method; or why the
    design failed."""
    K: Matrix | None = s.K
    if K is not None:
        if s.P is not None:
            return K, [("given", s.P)], "given P and K, exact LDLᵀ proofs"
        return K, [], "LMI for P (cvxpy + Clarabel) for the given K, exact LDLᵀ proofs"
    assert s.epsilon is not None and s.Q is not None and s.R is not None
    # a verified (wider) enclosure: design for the proved interval itself, so that
    # M(λ) ≺ 0 holds at its ends by construction (f(λ) ≤ −γ on [λ_lo, λ_hi])
    lo_d, hi_d = lam2, lam_max
    if enc.lower is not None and enc.upper is not None and enc.lower_method != "inertia":
        lo_d, hi_d = float(enc.lower), float(enc.upper)
        info["designed_on"] = "the proved enclosure [λ_lo, λ_hi]"
    try:
        d = design_gain(_f(s.A), _f(s.B), _f(s.Q), _f(s.R), float(s.epsilon), lo_d, hi_d)
    except (ArithmeticError, np.linalg.LinAlgError) as exc:
        return f"gain design failed: {exc}"
    K = rationalise_matrix(d.K.tolist(), digits=10)
    info.update(c=d.c, gamma=d.gamma, riccati_iterations=d.iterations, riccati_residual=d.residual)
    P = rationalise_matrix(d.P.tolist(), digits=14, symmetric=True)
    return K, [("designed", P)], "modified Riccati iteration (float), rationalised P and K, exact LDLᵀ proofs"


def _prove_some_P(
    s: Scenario,
    K: Matrix,
    P_candidates: list[tuple[str, Matrix]],
    enc: SpectralEnclosure,
    lam2: float,
    lam_max: float,
    info: dict[str, Any],
    notes: list[str],
) -> tuple[tuple[str, Matrix] | None, SpectralEnclosure]:
    """The first candidate P proved for K on the enclosure, trying the LMI's P for a given
    K and then enclosures 1000 times tighter; (None, the last enclosure) when none is."""
    Q, R = _weights(s)
    rel = enc.rel_width
    current = enc
    tried_lmi = False
    while True:
        for label, P in P_candidates:
            failure = _proof(s, K, P, Q, R, current)
            if failure is None:
                return (label, P), current
            if label == "given" and not any(n.startswith("given P") for n in notes):
                notes.append(f"given P rejected: {failure}")
        if not tried_lmi and (s.K is not None):
            tried_lmi = True
            assert current.lower is not None and current.upper is not None
            a, b = _f(s.A), _f(s.B)
            P_f, status = lyapunov_lmi(a, b, _f(K), _f(Q), _f(R), (float(current.lower), float(current.upper)))
            info["lmi_status"] = status
            if P_f is not None:
                P_candidates += [("lmi", rationalise_matrix(p.tolist(), digits=14, symmetric=True)) for p in P_f]
                continue
        if rel / 1000 < _MIN_REL_WIDTH:
            return None, current
        rel /= 1000
        tighter = spectral_enclosure(s.graph, lam2, lam_max, rel_width=rel)
        if tighter.lower is None or tighter.upper is None:
            return None, current
        current = tighter
        if s.K is not None and not P_candidates:
            tried_lmi = False


def _not_proved(
    s: Scenario,
    K: Matrix,
    method: str,
    info: dict[str, Any],
    notes: list[str],
    eigenvalues: tuple[float, ...],
    done: Any,
) -> Certificate:
    """FAIL when the disagreement modes are refuted exactly (no P can certify K), else
    INCONCLUSIVE with what was tried."""
    refuted, how = _refute_modes(s, K)
    if refuted:
        radii = info["mode_spectral_radii"]
        worst = max(range(len(radii)), key=lambda i: radii[i])
        return done(
            Status.FAIL,
            method=how,
            witness={"K": [[format_rational(v) for v in r] for r in K], "refutation": "disagreement_not_schur"},
            reason=(
                "the disagreement modes are not Schur: det(zI − Φ|_D) has a root with |z| ≥ 1 "
                f"(exact Schur–Cohn), e.g. ρ(A + λ_{worst + 2}BK) ≈ {radii[worst]:.6g} "
                f"for λ_{worst + 2} ≈ {eigenvalues[worst]:.6g}; no P can certify this K"
                + (f"; {'; '.join(notes)}" if notes else "")
            ),
        )
    reason = "no P was proved: " + "; ".join(notes or ["the exact checks failed at every enclosure width tried"])
    if refuted is None:
        reason += f"; {how}"
    elif s.K is not None:
        reason += "; the modes are Schur (exact), but no common P for [λ_lo, λ_hi] was found"
    result: Certificate = done(Status.INCONCLUSIVE, exact=False, method=method, reason=reason)
    return result


def certify_cost_bound(s: Scenario, gain: GainResult) -> Certificate:
    """gain.cost_bound: ρ = x0ᵀ((I − 11ᵀ/M)⊗P)x0 bounds the disagreement LQ cost."""
    done = maker(ids.GAIN_COST_BOUND, method="exact evaluation of the quadratic form with the certified P")
    with Timer() as t:
        if gain.P is None or gain.certificate.status is not Status.PASS:
            return done(Status.INCONCLUSIVE, exact=False, reason="gain.riccati is not PASS")
        rho = disagreement_cost(s.x0, gain.P)
    return done(Status.PASS, witness={"rho": format_rational(rho)}, elapsed=t.seconds, info={"rho": float(rho)})


def certify_lemma5_as_published(s: Scenario, gain: GainResult, lam2: float, lam_max: float) -> Certificate:
    """gain.as_published: the thesis' Lemma 5 inequality as printed (docs/theory.md §9.1).

    As printed, AᵀPA − (c²λM² − 2cλM)·AᵀPB(R + BᵀPB)⁻¹BᵀPA + λM Q − P ≺ 0, and
    c²λM² − 2cλM = −γ < 0, so it reads AᵀPA − P ≺ −γ·X − λM Q ⪯ 0: A must be Schur.
    """
    done = maker(
        ids.GAIN_AS_PUBLISHED,
        method="the printed inequality implies AᵀPA − P ≺ 0 (Q ⪰ 0, X ⪰ 0), i.e. A Schur; exact Schur–Cohn test of A",
    )
    with Timer() as t:
        schur = is_schur(charpoly(s.A))
    info: dict[str, Any] = {"spec_item": "docs/theory.md §9.1"}
    extra = []
    if s.P is not None and s.Q is not None and s.R is not None:
        a, b, p, q, r = _f(s.A), _f(s.B), _f(s.P), _f(s.Q), _f(s.R)
        gamma = 4 * lam2 * lam_max / (lam2 + lam_max) ** 2
        X = a.T @ p @ b @ np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        res = a.T @ p @ a - p + lam_max * q - gamma * X
        ev = np.linalg.eigvalsh((res + res.T) / 2)
        info["given_P_mare_residual_eigenvalues"] = [float(v) for v in ev]
        extra.append(
            "the given P does not solve the modified Riccati equation: AᵀPA − P + λM·Q − γX "
            f"has eigenvalues {', '.join(f'{v:.4g}' for v in ev)}, not −ε, −ε (docs/theory.md §9.2)"
        )
    if not schur:
        return done(
            Status.FAIL,
            witness={"A_schur": False},
            reason=(
                "as printed the inequality forces AᵀPA − P ≺ 0, i.e. A Schur, and A is not Schur "
                "(exact Schur–Cohn), so no P satisfies it; the sign of the AᵀPB(R+BᵀPB)⁻¹BᵀPA term is "
                "flipped (docs/theory.md §4 has the correct form), 1/N should be 1/M, and the condition is "
                "sufficient, not necessary and sufficient (docs/theory.md §9.1)" + ("; " + "; ".join(extra) if extra else "")
            ),
            elapsed=t.seconds,
            info=info,
        )
    return done(
        Status.INCONCLUSIVE,
        exact=False,
        reason=(
            "A is Schur, so the printed (sign-flipped) inequality can be feasible; it is still not the "
            "condition that certifies the modes (docs/theory.md §9.1; docs/theory.md §4 has the correct form)"
            + ("; " + "; ".join(extra) if extra else "")
        ),
        elapsed=t.seconds,
        info=info,
    )
