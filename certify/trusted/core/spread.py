"""The reference's relative spread (docs/theory.md §6.6, Theorem Rₛ), exactly.

For V(r) = rᵀ(L⊗S2)r ≤ V0 and S2 ≻ 0, H_r(r_i − r_j) ≤ √(V0·R_ij·H_rS2⁻¹H_rᵀ) with R_ij the
effective resistance, which is at most 1/w on an edge of weight w and at most the
resistance Σ 1/w of any path in general (so at most twice the eccentricity of any agent
in that metric).  With a
local tube |x_i − r_i| ≤ ρ (componentwise), the relative bound H_r(x_i − x_j) ≤ h_r holds
when s_r = h_r − 2|H_r|·ρ ≥ 0 and s_r² ≥ V0·R̄·H_rS2⁻¹H_rᵀ.  The reader chooses the default
ρ with these functions and the checker re-derives the certificate with them.
"""

from __future__ import annotations

import heapq
from collections import deque
from collections.abc import Sequence
from fractions import Fraction

from certify.trusted.core.exact import Matrix, solve, sqrt_upper
from certify.trusted.core.graph import Graph

__all__ = ["Pairs", "RHO_DIGITS", "SWITCHED_PAIR_FACTOR", "resistance_bound", "spread_rows", "default_rho", "spread_margin"]

RHO_DIGITS = 6
"""The default local tube radius is rounded down to this many decimals."""

SWITCHED_PAIR_FACTOR = Fraction(2)
"""‖e_i − e_j‖², the factor in place of R̄ when V_c = rᵀ((I − 11ᵀ/M)⊗S2)r bounds the spread
under arbitrary switching (docs/theory.md §13.5, Theorem R′ₛ)."""


Pairs = str | tuple[tuple[int, int], ...]
"""The pairs a relative state bound constrains: "edges" (the edges of the scenario's graph),
"all" (every pair), or an explicit tuple of 0-based pairs (i, j), i < j, sorted."""

MAX_DISTANCE_WORK = 2 * 10**7
"""Sources × edges of the shortest-path searches for a listed pair set; past it, the bound
for every pair (twice the eccentricity) is used instead, which also holds."""


def _distances(graph: Graph, start: int) -> list[Fraction | None]:
    """The path resistance Σ 1/w of the lightest path from ``start`` to each agent (None
    where unreachable): hops on an unweighted graph, Dijkstra in exact arithmetic otherwise."""
    dist: list[Fraction | None] = [None] * graph.agents
    dist[start] = Fraction(0)
    if graph.is_unweighted:
        queue = deque([start])
        while queue:
            a = queue.popleft()
            here = dist[a]
            assert here is not None
            for b, _w in graph.adjacency[a]:
                if dist[b] is None:
                    dist[b] = here + 1
                    queue.append(b)
        return dist
    heap: list[tuple[Fraction, int]] = [(Fraction(0), start)]
    done = [False] * graph.agents
    while heap:
        d, a = heapq.heappop(heap)
        if done[a]:
            continue
        done[a] = True
        for b, w in graph.adjacency[a]:
            nd = d + 1 / w
            old = dist[b]
            if old is None or nd < old:
                dist[b] = nd
                heapq.heappush(heap, (nd, b))
    return dist


def _eccentricity(graph: Graph, start: int) -> Fraction | None:
    """The largest path resistance from ``start`` (None when some agent is unreachable)."""
    dist = _distances(graph, start)
    return None if any(d is None for d in dist) else max(d for d in dist if d is not None)


def resistance_bound(graph: Graph, pairs: Pairs) -> Fraction | None:
    """R̄ ≥ R_ij for every constrained pair of a connected graph (None when it is not).

    The effective resistance is at most that of any one path (Rayleigh's monotonicity: the
    other links only lower it), Σ 1/w over its links, and it is a metric.  So R̄ is the
    largest 1/w over the edges for ``"edges"`` (1 on an unweighted graph), the largest
    lightest-path resistance over the listed pairs, and twice the eccentricity of agent 1
    in that metric for every pair (``"all"``, or a long list)."""
    if pairs == "edges":
        return max((1 / graph.weight(k) for k in range(len(graph.edges))), default=Fraction(0))
    ecc = _eccentricity(graph, 0)
    if ecc is None:
        return None
    if isinstance(pairs, tuple):
        sources = sorted({i for i, _j in pairs})
        if len(sources) * max(len(graph.edges), 1) <= MAX_DISTANCE_WORK:
            by: dict[int, list[int]] = {}
            for i, j in pairs:
                by.setdefault(i, []).append(j)
            worst = Fraction(0)
            for i in sources:
                dist = _distances(graph, i)
                for j in by[i]:
                    d = dist[j]
                    assert d is not None  # connected
                    worst = max(worst, d)
            return worst
    return 2 * ecc


def spread_rows(H: Matrix, S2: Matrix, V0: Fraction, R: Fraction) -> list[tuple[Fraction, Fraction]] | None:
    """For each row H_r: (‖H_r‖₁, V0·R̄·H_rS2⁻¹H_rᵀ), the squared bound of the reference's
    spread along it; None when S2 is singular or H_rS2⁻¹H_rᵀ ≤ 0 for a row, or V0 < 0
    (then S2 is not positive definite and the Lemma says nothing)."""
    if V0 < 0:
        return None
    out = []
    for row in H:
        try:
            y = solve(S2, tuple((v,) for v in row))
        except ValueError:  # S2 singular
            return None
        q = sum((a * b[0] for a, b in zip(row, y, strict=True)), Fraction(0))
        if q <= 0:
            return None
        out.append((sum((abs(v) for v in row), Fraction(0)), V0 * R * q))
    return out


def spread_margin(
    H: Matrix, h: Sequence[Fraction], rows: Sequence[tuple[Fraction, Fraction]], rho: Sequence[Fraction]
) -> tuple[Fraction, int] | None:
    """(margin, worst row) of the exact condition s_r ≥ 0, s_r² ≥ need_r with
    s_r = h_r − 2|H_r|·ρ; margin min_r 1 − need_r/s_r² (None when a row fails)."""
    worst: tuple[Fraction, int] | None = None
    for r, (row, b, (_norm, need)) in enumerate(zip(H, h, rows, strict=True)):
        room = b - 2 * sum((abs(a) * p for a, p in zip(row, rho, strict=True)), Fraction(0))
        if room < 0 or room * room < need:
            return None
        m = Fraction(1) if room == 0 and need == 0 else (1 - need / (room * room) if room > 0 else Fraction(0))
        if worst is None or m < worst[0]:
            worst = (m, r)
    return worst


def default_rho(H: Matrix, h: Sequence[Fraction], rows: Sequence[tuple[Fraction, Fraction]]) -> tuple[Fraction, ...]:
    """The largest common radius per state (rounded down to RHO_DIGITS decimals, at least
    0) that meets the condition: ρ_c = min over the rows using state c of
    (h_r − √need_r)/(2‖H_r‖₁), with √ rounded up."""
    n = len(H[0])
    scale = 10**RHO_DIGITS
    out = []
    for c in range(n):
        best: Fraction | None = None
        for row, b, (norm, need) in zip(H, h, rows, strict=True):
            if row[c] == 0 or norm == 0:
                continue
            v = (b - sqrt_upper(need, bits=64)) / (2 * norm)
            best = v if best is None else min(best, v)
        if best is None or best <= 0:
            out.append(Fraction(0))
        else:
            out.append(Fraction((best * scale).numerator // (best * scale).denominator, scale))
    return tuple(out)
