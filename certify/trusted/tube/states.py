"""Relative state bounds of the tube scheme: the tightening and condition (iii).

The bound H(x_i − x_j) ≤ h on the constrained pairs tightens like the inputs
(docs/theory.md §5.6, Theorem S): X_t = {x : (E⊗H)x ≤ 1⊗h − τ_t} with

    τ_t[(i, j), r] = Σ_{s<t} h_W(((e_i − e_j)ᵀ⊗H_r)Φ^s)ᵀ),   Φ = I⊗A + L⊗BK.

Row (i, j, r) of (E⊗H)Φ^s is row (i, r) minus row (j, r) of (I⊗H)Φ^s, whose column blocks
propagate sparsely like the input rows (:func:`certify.trusted.tube.tightening.state_increments`):
exact sums up to MAX_EXACT_TIGHTENING_STATES agent states, rigorous binary64 upper bounds
beyond (which keep every PASS sound and prove no FAIL, as for the inputs).  The producers
and the checker both call :func:`state_tightening`; the checker recomputes it from the
scenario and the gain, never reading it from a bundle.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import flint

from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.exact import Matrix
from certify.trusted.core.limits import MAX_EXACT_TIGHTENING_STATES
from certify.trusted.core.polytope import is_box
from certify.trusted.core.scenario import Scenario
from certify.trusted.tube.tightening import state_increments
from certify.trusted.tube.tightening_float import MAX_FLOAT_WORK, not_applicable

__all__ = [
    "MAX_STATE_ROW_WORK",
    "state_rows",
    "state_tightening",
    "binding",
    "ellipsoid_state_margin",
    "check_state_workload",
    "exact_states",
    "state_slack",
    "first_empty_step",
    "state_alpha_cap",
    "terminal_state_margin",
    "least_bounds",
]

MAX_STATE_ROW_WORK = 600_000_000
"""Largest N·(pairs · distinct rows of H · M · n + M² · rows · n²) of the exact state
tightening (the pair differences plus the block products; a path of 16 two-state agents
with every pair and N = 10 is 0.5 million, 200 oscillators on a 3-regular graph with
N = 40 about 10⁸)."""


def _q(v: Fraction) -> Any:
    return flint.fmpq(v.numerator, v.denominator)


def _fr(v: Any) -> Fraction:
    return Fraction(int(v.p), int(v.q))


def state_rows(s: Scenario) -> list[tuple[int, int, int]]:
    """(i, j, r) of every stacked state row, in order: pair by pair, row r of H within."""
    assert s.relative is not None
    return [(i, j, r) for i, j in s.state_pairs for r in range(len(s.relative.H))]


def exact_states(s: Scenario) -> bool:
    """Whether τ is the exact support sum (the same size rule as the input tightening);
    above it, rigorous upper bounds."""
    return s.agents * s.n <= MAX_EXACT_TIGHTENING_STATES


def check_state_workload(s: Scenario) -> None:
    """Refuse a relative state bound whose tightening is beyond the documented limits.

    Raises
    ------
    ScenarioError
        naming bounds.relative_pairs (or the bound) with the size.
    """
    if s.relative is None:
        return
    M, n, N = s.agents, s.n, max(s.horizon, 1)
    p = len(s.relative.H)
    key = "bounds.relative_pairs" if s.relative.pairs == "all" else "bounds.relative_inf"
    if exact_states(s):
        work = N * (s.pair_count * p * M * n + M * M * p * n * n)
        if work > MAX_STATE_ROW_WORK:
            raise ScenarioError(
                key,
                f"the exact tightening of {s.pair_count} pairs × {p} rows over {M * n} states and "
                f"N = {s.horizon} steps is {work:.3g} operations, beyond the limit of {MAX_STATE_ROW_WORK:.3g}",
            )
        return

    assert s.w_H is not None and s.w_h is not None
    why = not_applicable(s, p, N, box=is_box(s.w_H, s.w_h) is not None)
    if why is None and N * s.pair_count * p * M * n > MAX_FLOAT_WORK:
        why = f"steps·pairs·rows·M·n = {N * s.pair_count * p * M * n:.3g} exceeds {MAX_FLOAT_WORK:.3g}"
    if why is not None:
        raise ScenarioError(
            key,
            f"{s.pair_count} pairs × {p} rows over {M * n} states: above {MAX_EXACT_TIGHTENING_STATES} agent states "
            f"the relative state bound is tightened by rigorous float bounds, which do not apply here: {why}",
        )


def state_tightening(s: Scenario, K: Matrix, t_max: int) -> list[list[Fraction]]:
    """τ_t for t = 0..t_max, per stacked state row (:func:`state_rows`): exact, or above
    MAX_EXACT_TIGHTENING_STATES agent states rigorous upper bounds (:func:`exact_states`).

    Raises
    ------
    ValueError, OverflowError
        From the float bounds (not applicable, or not finite).
    """

    rows = len(state_rows(s))
    out = [[Fraction(0)] * rows]
    if t_max > 0:
        for inc in state_increments(s, K, t_max, floats=not exact_states(s)):
            out.append([a + b for a, b in zip(out[-1], inc, strict=True)])
    return out


def binding(s: Scenario, tau: Sequence[Fraction]) -> tuple[int, Fraction]:
    """(stacked row, relative room (h_r − τ)/h_r) of the row with the least room."""
    assert s.relative is not None
    rows = state_rows(s)
    rooms = [(s.relative.h[r] - t) / s.relative.h[r] for (_i, _j, r), t in zip(rows, tau, strict=True)]
    k = min(range(len(rooms)), key=lambda q: (rooms[q], q))
    return k, rooms[k]


def ellipsoid_state_margin(
    s: Scenario, tau_N: Sequence[Fraction], P: Matrix, alpha: Fraction
) -> list[tuple[int, Fraction, Fraction]]:
    """Condition (iii) for X_f = {x : Σ_i (Πx)_iᵀP(Πx)_i ≤ α} (docs/theory.md §5.6): for each
    row r of H, its binding pair's stacked row k (largest τ_N), the room s_r = h_r − τ_N[k]
    and the squared support q_r = 2α·H_rP⁻¹H_rᵀ; (iii) holds iff s_r ≥ 0 and s_r² ≥ q_r."""
    assert s.relative is not None
    rows = state_rows(s)
    n = s.n
    Pq = flint.fmpq_mat(n, n, [_q(v) for row in P for v in row])
    out = []
    for r, Hr in enumerate(s.relative.H):
        ks = [k for k, (_i, _j, rr) in enumerate(rows) if rr == r]
        k = max(ks, key=lambda q: (tau_N[q], -q))
        y = Pq.solve(flint.fmpq_mat(n, 1, [_q(v) for v in Hr]))
        q = 2 * alpha * sum((Hr[c] * _fr(y[c, 0]) for c in range(n)), Fraction(0))
        out.append((k, s.relative.h[r] - tau_N[k], q))
    return out


def state_slack(s: Scenario, xs: Sequence[Sequence[Sequence[Fraction]]], tau: Sequence[Sequence[Fraction]]) -> Fraction:
    """min over t = 0..N−1 and the stacked state rows of (h_r − τ_t) − H_r(x_i(t) − x_j(t)),
    exactly (negative: a state row of Problem 2 is broken)."""
    assert s.relative is not None
    rows = state_rows(s)
    worst: Fraction | None = None
    for t in range(s.horizon):
        x = xs[t]
        for k, (i, j, r) in enumerate(rows):
            v = (
                s.relative.h[r]
                - tau[t][k]
                - sum((a * (p - q) for a, p, q in zip(s.relative.H[r], x[i], x[j], strict=True)), Fraction(0))
            )
            worst = v if worst is None else min(worst, v)
    return worst if worst is not None else Fraction(0)


def first_empty_step(s: Scenario, tau: Sequence[Sequence[Fraction]], k: int) -> int | None:
    """The first t at which the tightened bound of stacked row k is ≤ 0 (None if none)."""
    assert s.relative is not None
    r = state_rows(s)[k][2]
    return next((t for t, row in enumerate(tau) if s.relative.h[r] - row[k] <= 0), None)


def state_alpha_cap(s: Scenario, tau_N: Sequence[Fraction], P: Matrix) -> Fraction | None:
    """The largest α with condition (iii) for the ellipsoid {Σ_i (Πx)_iᵀP(Πx)_i ≤ α}:
    min_r s_r²/(2·H_rP⁻¹H_rᵀ) over the rows of H (None when some room s_r is ≤ 0)."""
    cap: Fraction | None = None
    for _k, room, q in ellipsoid_state_margin(s, tau_N, P, Fraction(1)):
        if room <= 0:
            return None
        v = room * room / q
        cap = v if cap is None else min(cap, v)
    return cap


def terminal_state_margin(rows: Sequence[tuple[int, Fraction, Fraction]]) -> Fraction | None:
    """Condition (iii)'s margin from :func:`ellipsoid_state_margin`: min_r 1 − q_r/s_r² (the
    share of the room the ellipsoid leaves), or None when (iii) fails."""
    if not all(room >= 0 and room * room >= q for _k, room, q in rows):
        return None
    return min((1 - q / (room * room)) if room > 0 else Fraction(0) for _k, room, q in rows)


def least_bounds(s: Scenario, tau: Sequence[Sequence[Fraction]]) -> list[list[Fraction]]:
    """For t = 0..N and each row r of H, the least tightened bound h_r − τ_t over the pairs."""
    assert s.relative is not None
    rows = state_rows(s)
    out = []
    for step in tau:
        least: list[Fraction | None] = [None] * len(s.relative.H)
        for (_i, _j, r), t in zip(rows, step, strict=True):
            v = s.relative.h[r] - t
            if least[r] is None or v < least[r]:  # type: ignore[operator]
                least[r] = v
        out.append([v if v is not None else s.relative.h[r] for r, v in enumerate(least)])
    return out
