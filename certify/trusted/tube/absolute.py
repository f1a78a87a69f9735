"""Absolute state bounds of the tube scheme (docs/theory.md §5.7), exactly.

Each agent's state is the agents' mean plus its deviation, x_i = x̄ + (x_i − x̄).  The mean
evolves by x̄⁺ = Ax̄ + Bū + w̄ with ū ∈ U_1 and w̄ ∈ W_1 (1ᵀL = 0, U_1 and W_1 convex).

* Schur A: for a row v of H_a, sup_k v·x̄(k) ≤ sup_k vAᵏx̄(0) + Σ_s [h_{U_1}(Bᵀ(vAˢ)ᵀ) +
  h_{W_1}((vAˢ)ᵀ)], bounded by S exact terms plus a geometric tail with an exact
  contraction ‖A^k‖_∞ = γ < 1 (‖xM‖₁ ≤ ‖x‖₁‖M‖_∞ for a row x).  The deviation is bounded
  by the certified relative bound: |x_ic − x_jc| ≤ d_c on the constrained pairs, so
  |x_ic − x̄_c| ≤ (1/M)Σ_j dist(i, j)·d_c (each pair a path of constrained pairs).
* A not Schur and a start in agreement: identical disturbances w(k) ∈ W_1 keep the
  agents in agreement, Problem 2's optimum is c = 0, and x̄⁺ = Ax̄ + w(k) exactly; a
  disturbance cycle in W_1 (a vertex held constant or alternating in sign, or its orbit
  under A, resonant with eigenvalues on the unit circle) drives x̄ out of the bound, at a
  step the checker re-simulates exactly.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

from certify.trusted.core import ids
from certify.trusted.core.exact import Matrix, charpoly, is_schur
from certify.trusted.core.orbit import contraction, inf_norm, row_times
from certify.trusted.core.polytope import is_box, vertices
from certify.trusted.core.rules import Context, Rule, Verified, integer, rational_list, require
from certify.trusted.core.scenario import Scenario
from certify.trusted.core.start import refuted_at_start, start_words

__all__ = [
    "MEAN_TERMS",
    "MAX_DRIFT_STEPS",
    "MAX_CYCLE",
    "a_is_schur",
    "agreement_start",
    "mean_bound",
    "deviation_bound",
    "absolute_rows",
    "drift_crossing",
    "in_disturbance_set",
    "ABSOLUTE_RULES",
]

MEAN_TERMS = 60
"""Exact terms of the mean's reach sums before the geometric tail."""

MAX_DRIFT_STEPS = 5000
"""Longest exact simulation of the agreed trajectory in a refutation."""

MAX_CYCLE = 12
"""Most points of the identical disturbance cycle of a refutation."""


def a_is_schur(s: Scenario) -> bool:
    """Whether every eigenvalue of A lies inside the unit disc (exact Schur–Cohn)."""
    return bool(is_schur(charpoly(s.A)))


def agreement_start(s: Scenario) -> bool:
    """Whether every agent starts at the same state."""
    return all(tuple(row) == tuple(s.x0[0]) for row in s.x0)


def _support(H: Matrix, h: Sequence[Fraction], y: Sequence[Fraction]) -> Fraction:
    box = is_box(H, h)
    if box is not None:
        return sum((abs(a) * b for a, b in zip(y, box, strict=True)), Fraction(0))
    return max(sum((a * b for a, b in zip(y, v, strict=True)), Fraction(0)) for v in vertices(H, h))


def _radius(H: Matrix, h: Sequence[Fraction]) -> Fraction:
    """max over the vertices of the largest |coordinate|: h_P(z) ≤ ‖z‖₁·radius."""
    box = is_box(H, h)
    if box is not None:
        return max(box)
    return max(max(abs(c) for c in v) for v in vertices(H, h))


def mean_bound(s: Scenario, v: Sequence[Fraction]) -> Fraction | None:
    """An exact upper bound of sup_k v·x̄(k) for Schur A (None when no contraction of A is
    found within 2000 powers)."""
    assert s.w_H is not None and s.w_h is not None
    got = contraction(s.A)
    if got is None:
        return None
    k, gamma = got
    M, n, m = s.agents, s.n, s.m
    mean0 = [sum((s.x0[i][c] for i in range(M)), Fraction(0)) / M for c in range(n)]
    x_inf = max((abs(c) for c in mean0), default=Fraction(0))
    B = s.B
    b_inf = inf_norm(B)
    rate = b_inf * _radius(s.u_H, s.u_h) + _radius(s.w_H, s.w_h)
    row = list(v)
    start = Fraction(0)
    total = Fraction(0)
    for _s in range(MEAN_TERMS):
        start = max(start, sum((a * b for a, b in zip(row, mean0, strict=True)), Fraction(0)))
        vb = [sum((row[i] * B[i][j] for i in range(n)), Fraction(0)) for j in range(m)]
        total += _support(s.u_H, s.u_h, vb) + _support(s.w_H, s.w_h, row)
        row = row_times(row, s.A)
    head = Fraction(0)
    for _r in range(k):
        norm = sum((abs(a) for a in row), Fraction(0))
        head += norm
        start = max(start, norm * x_inf)
        row = row_times(row, s.A)
    return start + total + head * rate / (1 - gamma)


def _distance_sums(s: Scenario) -> list[int]:
    """For each agent, Σ_j dist(i, j) in the graph of the constrained pairs."""
    M = s.agents
    adj: list[list[int]] = [[] for _ in range(M)]
    for i, j in s.state_pairs:
        adj[i].append(j)
        adj[j].append(i)
    out = []
    for a in range(M):
        dist = [-1] * M
        dist[a] = 0
        q = deque([a])
        while q:
            x = q.popleft()
            for y in adj[x]:
                if dist[y] < 0:
                    dist[y] = dist[x] + 1
                    q.append(y)
        out.append(sum(dist) if min(dist) >= 0 else -1)
    return out


def deviation_bound(s: Scenario) -> list[Fraction] | None:
    """D_c ≥ |x_ic − x̄_c| for every agent and time, from the relative bound (None without
    one): d_c the box around the relative polytope, times max_i (1/M)Σ_j dist(i, j)."""
    if s.relative is None:
        return None
    sums = _distance_sums(s)
    if min(sums) < 0:
        return None
    box = is_box(s.relative.H, s.relative.h)
    d = list(box) if box is not None else [max(abs(v[c]) for v in vertices(s.relative.H, s.relative.h)) for c in range(s.n)]
    factor = Fraction(max(sums), s.agents)
    return [factor * dc for dc in d]


def absolute_rows(s: Scenario) -> list[tuple[Fraction, Fraction]] | None:
    """For each row r of H_a: (mean bound + deviation bound, h_r); None when a bound is not
    available (no relative bound, no contraction of A)."""
    assert s.absolute is not None
    dev = deviation_bound(s)
    if dev is None:
        return None
    out = []
    for row, b in zip(s.absolute.H, s.absolute.h, strict=True):
        mb = mean_bound(s, row)
        if mb is None:
            return None
        out.append((mb + sum((abs(a) * d for a, d in zip(row, dev, strict=True)), Fraction(0)), b))
    return out


def in_disturbance_set(s: Scenario, w: Sequence[Fraction]) -> bool:
    """w ∈ W_1, exactly."""
    assert s.w_H is not None and s.w_h is not None
    return all(
        sum((a * v for a, v in zip(row, w, strict=True)), Fraction(0)) <= b for row, b in zip(s.w_H, s.w_h, strict=True)
    )


def drift_crossing(s: Scenario, cycle: Sequence[Sequence[Fraction]], steps: int) -> tuple[int, int] | None:
    """Simulate x̄(k+1) = Ax̄(k) + w_{k mod p} exactly from the agreed start, the identical
    disturbance of every agent cycling through ``cycle`` (points of W_1), for at most
    ``steps`` steps: (first step k with H_a x̄(k) ≤ h_a broken, the row), or None."""
    assert s.absolute is not None
    x = list(s.x0[0])
    n = s.n
    for k in range(steps + 1):
        for r, (row, b) in enumerate(zip(s.absolute.H, s.absolute.h, strict=True)):
            if sum((a * v for a, v in zip(row, x, strict=True)), Fraction(0)) > b:
                return k, r
        w = cycle[k % len(cycle)]
        x = [sum((s.A[i][j] * x[j] for j in range(n)), Fraction(0)) + w[i] for i in range(n)]
    return None


# ---------------------------------------------------------------- the checker's rule


def _absolute_pass(s: Scenario) -> tuple[Fraction, int] | None:
    rows = absolute_rows(s)
    if rows is None or not all(v <= b for v, b in rows):
        return None
    worst = min(range(len(rows)), key=lambda r: (rows[r][1] - rows[r][0]) / rows[r][1])
    return min((b - v) / b for v, b in rows), worst


def _pass_absolute_states(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    ctx.passed(ids.TUBE_RECURSIVE_FEASIBILITY)
    ctx.passed(ids.TUBE_INITIAL_FEASIBILITY)
    ctx.passed(ids.TUBE_TIGHTENED_STATES)
    require(a_is_schur(s), "A is not Schur: the mean's reach is not bounded by the inputs")
    require(c["witness"] == {}, "the claim is re-derived from the scenario alone; the witness is empty")
    got = _absolute_pass(s)
    require(got is not None, "a row's mean-plus-deviation bound exceeds its limit")
    assert got is not None
    return Verified("sup_k H_a x̄(k) + the deviation the relative bound allows ≤ h_a, every row, exactly", got[0])


def _fail_absolute_states(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    if (c.get("witness") or {}).get("step") == 0 and "agents" in (c.get("witness") or {}):
        require(refuted_at_start(s, c, "absolute"), "the witness is not the start's first violation of the absolute bound")
        return Verified(start_words(c["witness"], "absolute"))
    ctx.passed(ids.TUBE_TIGHTENED_INPUTS)
    ctx.passed(ids.TUBE_TERMINAL_NONEMPTY)
    if s.relative is not None:
        ctx.passed(ids.TUBE_TIGHTENED_STATES)
    require(not a_is_schur(s) and agreement_start(s), "the refutation needs A not Schur and a start in agreement")
    w = c["witness"]
    raw = w.get("w")
    require(isinstance(raw, list) and 1 <= len(raw) <= MAX_CYCLE, f"the disturbance cycle has 1 to {MAX_CYCLE} points")
    assert isinstance(raw, list)
    cycle = [tuple(rational_list(v, "w", length=s.n)) for v in raw]
    require(all(in_disturbance_set(s, v) for v in cycle), "a disturbance of the cycle is not in W_i")
    step = integer(w, "step", minimum=0, maximum=MAX_DRIFT_STEPS)
    got = drift_crossing(s, cycle, step)
    require(got is not None and got[0] == step and got[1] + 1 == w.get("row"), "the bound is not first left there")
    return Verified(f"identical disturbances move the agreed state out of row {w.get('row')} at step {step}, exactly")


ABSOLUTE_RULES: dict[str, Rule] = {ids.TUBE_ABSOLUTE_STATES: Rule(_pass_absolute_states, _fail_absolute_states)}
"""The rule of the absolute state bound's line (docs/theory.md §5.7; an extension's)."""
