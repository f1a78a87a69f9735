"""tube.absolute_states: each agent's state inside an absolute bound (docs/theory.md §5.7).

PASS for Schur A from the mean's reach bound plus the certified relative bound (exact);
FAIL for A with an eigenvalue on or outside the unit circle and a start in agreement,
with an identical disturbance sequence (a vertex of W_1, constant or alternating in sign)
that the checker re-simulates exactly to the first step outside the bound; otherwise
INCONCLUSIVE with the reason.
"""

from __future__ import annotations

import time
from fractions import Fraction

import numpy as np

from certify.certificate import Certificate, Status, issue, start_fail
from certify.producers import Producer, Run
from certify.trusted.core import ids
from certify.trusted.core.claims import Entry
from certify.trusted.core.exact import format_rational
from certify.trusted.core.polytope import is_box, vertices
from certify.trusted.core.scenario import Scenario
from certify.trusted.tube.absolute import (
    MAX_CYCLE,
    MAX_DRIFT_STEPS,
    a_is_schur,
    absolute_rows,
    agreement_start,
    drift_crossing,
    in_disturbance_set,
)
from certify.trusted.tube.model import TubeModel
from certify.tube.certificates import with_model

__all__ = ["certify_absolute_states"]

_ID = ids.TUBE_ABSOLUTE_STATES


def _fmt(q: Fraction) -> str:
    return format_rational(q)


def _candidates(s: Scenario) -> list[list[tuple[Fraction, ...]]]:
    """Disturbance cycles to try: for the dominant eigenvalue's left eigenvector l (float),
    the vertex w of W_1 that maximises Re(lᵀw), held constant, the cycle (w, −w) (for a
    negative eigenvalue) and the orbit w, Aw, A²w, … when it closes (resonant with
    eigenvalues on the unit circle: x̄(k) = A^k x̄(0) + k·A^(k−1)w grows); the checker
    keeps only cycles inside W_1."""
    assert s.w_H is not None and s.w_h is not None
    A = np.array([[float(v) for v in r] for r in s.A])
    box = is_box(s.w_H, s.w_h)
    if box is not None:

        def best(d: np.ndarray) -> tuple[Fraction, ...]:
            return tuple(b if x >= 0 else -b for x, b in zip(d, box, strict=True))
    else:
        verts = vertices(s.w_H, s.w_h)

        def best(d: np.ndarray) -> tuple[Fraction, ...]:
            return max(verts, key=lambda v: float(np.dot(d, [float(x) for x in v])))

    vals, vecs = np.linalg.eig(A.T)
    out: list[list[tuple[Fraction, ...]]] = []
    for k in np.argsort(-np.abs(vals))[:2]:
        d = np.real(vecs[:, k])
        if np.linalg.norm(d) == 0:
            d = np.imag(vecs[:, k])
        for sign in (1.0, -1.0):
            w = best(sign * d)
            out.append([w])
            neg = tuple(-x for x in w)
            out.append([w, neg])
            orbit = _orbit(s.A, w)  # w(k) = A^k w: resonant with eigenvalues on the circle
            if orbit is not None and len(orbit) > 2:
                out.append(orbit)
    return out


def _orbit(A: tuple[tuple[Fraction, ...], ...], w: tuple[Fraction, ...]) -> list[tuple[Fraction, ...]] | None:
    """w, Aw, A²w, … while they are new, if the orbit closes within MAX_CYCLE points."""
    pts = [w]
    n = len(w)
    for _ in range(MAX_CYCLE):
        nxt = tuple(sum((A[i][j] * pts[-1][j] for j in range(n)), Fraction(0)) for i in range(n))
        if nxt == pts[0]:
            return pts
        pts.append(nxt)
    return None


def _float_crossing(s: Scenario, cycle: list[tuple[Fraction, ...]]) -> int | None:
    """The first step at which the float agreed trajectory leaves the bound (None within
    MAX_DRIFT_STEPS, or when it overflows): where the exact simulation has to look."""
    assert s.absolute is not None
    A = np.array([[float(v) for v in r] for r in s.A])
    H = np.array([[float(v) for v in r] for r in s.absolute.H])
    h = np.array([float(v) for v in s.absolute.h])
    W = [np.array([float(v) for v in w]) for w in cycle]
    x = np.array([float(v) for v in s.x0[0]])
    with np.errstate(all="ignore"):
        for k in range(MAX_DRIFT_STEPS + 1):
            if not np.all(np.isfinite(x)):
                return None
            if np.any(H @ x > h * (1 - 1e-12) - 1e-300):
                return k
            x = A @ x + W[k % len(W)]
    return None


def certify_absolute_states(s: Scenario, certs: dict[str, Certificate]) -> Certificate:
    """Decide H_a x_i(k) ≤ h_a for every agent and time (the catalogue's premises first)."""

    t0 = time.perf_counter()
    assert s.absolute is not None
    refuted = start_fail(_ID, s, "absolute", t0)  # by x(0) itself, whatever the premises
    if refuted is not None:
        return refuted
    if a_is_schur(s):
        need = (ids.TUBE_RECURSIVE_FEASIBILITY, ids.TUBE_INITIAL_FEASIBILITY)
        if not all(certs[i].status is Status.PASS for i in need):
            return issue(_ID, Status.INCONCLUSIVE, t0, reason="needs recursive and initial feasibility PASS")
        if (
            s.relative is None
            or ids.TUBE_TIGHTENED_STATES not in certs
            or certs[ids.TUBE_TIGHTENED_STATES].status is not Status.PASS
        ):
            return issue(
                _ID,
                Status.INCONCLUSIVE,
                t0,
                reason="a certified relative state bound is needed to bound each agent's deviation from the mean "
                "(add relative_inf)",
            )
        rows = absolute_rows(s)
        if rows is None:
            return issue(_ID, Status.INCONCLUSIVE, t0, reason="no contraction ‖A^k‖_∞ < 1 was found within 2000 powers")
        ok = all(v <= b for v, b in rows)
        worst = min(range(len(rows)), key=lambda r: (rows[r][1] - rows[r][0]) / rows[r][1])
        margin = min((b - v) / b for v, b in rows)
        method = (
            "exact: sup_k H_a x̄(k) ≤ sup_k H_aA^k x̄(0) + Σ_s [h_U(BᵀA^sᵀH_aᵀ) + h_W(A^sᵀH_aᵀ)] (60 exact terms and a "
            "geometric tail, ‖A^k‖_∞ < 1), plus the deviation from the mean that the relative bound allows"
        )
        if not ok:
            return issue(
                _ID,
                Status.INCONCLUSIVE,
                t0,
                method=method,
                info={"row": worst + 1, "bound": float(rows[worst][0])},
                reason=f"the proved bound {float(rows[worst][0]):.4g} of row {worst + 1} exceeds its limit "
                f"{float(rows[worst][1]):.4g} (the bound is not attained in general: it claims nothing false)",
            )
        return issue(
            _ID,
            Status.PASS,
            t0,
            margin=float(margin),
            method=method,
            info={"row": worst + 1, "bounds": [float(v) for v, _b in rows]},
        )
    if not agreement_start(s):
        return issue(
            _ID,
            Status.INCONCLUSIVE,
            t0,
            reason="A is not Schur, so the agreed trajectory is not bounded by the inputs; the refutation by identical "
            "disturbances needs a start in agreement, and this x0 is not (docs/theory.md §5.7)",
        )
    zero = (
        ids.TUBE_TIGHTENED_INPUTS,
        ids.TUBE_TERMINAL_NONEMPTY,
        *((ids.TUBE_TIGHTENED_STATES,) if s.relative is not None else ()),
    )
    if not all(certs[i].status is Status.PASS for i in zero):
        return issue(_ID, Status.INCONCLUSIVE, t0, reason=f"the refutation needs {', '.join(zero)} PASS (c = 0 optimal)")
    for cycle in _candidates(s):
        if not all(in_disturbance_set(s, w) for w in cycle):
            continue
        guess = _float_crossing(s, cycle)  # floats find the step; the exact run goes only that far
        if guess is None:
            continue
        got = drift_crossing(s, cycle, min(MAX_DRIFT_STEPS, guess + 2))
        if got is None:
            continue
        step, row = got
        return issue(
            _ID,
            Status.FAIL,
            t0,
            method="exact simulation of the agreed trajectory x̄⁺ = Ax̄ + w(k) under the identical disturbance "
            "cycle of the witness (c = 0 is Problem 2's optimum in agreement)",
            witness={"w": [[_fmt(v) for v in w] for w in cycle], "step": step, "row": row + 1},
            reason=(
                f"A is not Schur: the same disturbance on every agent moves them together out of the absolute bound "
                f"(row {row + 1}) at step {step}, though they stay in agreement"
            ),
        )
    return issue(
        _ID,
        Status.INCONCLUSIVE,
        t0,
        reason=f"A is not Schur, but no disturbance cycle tried left the bound within {MAX_DRIFT_STEPS} steps",
    )


def _produce(run: Run, e: Entry, tm: TubeModel) -> Certificate:
    run.say("absolute state bounds")
    return certify_absolute_states(run.scenario, run.certificates)


PRODUCERS: dict[str, Producer] = {ids.TUBE_ABSOLUTE_STATES: with_model(_produce)}
"""The absolute bound's producer for the tube scheme (its extension's, :mod:`certify.extensions`)."""
