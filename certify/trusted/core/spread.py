"""The reference's relative spread (docs/theory.md §6.6, Theorem Rₛ), exactly.

For V(r) = rᵀ(L⊗S2)r ≤ V0 and S2 ≻ 0, H_r(r_i − r_j) ≤ √(V0·R_ij·H_rS2⁻¹H_rᵀ) with R_ij the
effective resistance, which is at most 1 on an edge of an unweighted graph and at most
the graph distance in general (so at most twice the eccentricity of any agent).  With a
local tube |x_i − r_i| ≤ ρ (componentwise), the relative bound H_r(x_i − x_j) ≤ h_r holds
when s_r = h_r − 2|H_r|·ρ ≥ 0 and s_r² ≥ V0·R̄·H_rS2⁻¹H_rᵀ.  The reader chooses the default
ρ with these functions and the checker re-derives the certificate with them.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from fractions import Fraction

from certify.trusted.core.exact import Matrix, solve, sqrt_upper
from certify.trusted.core.graph import Graph

__all__ = ["RHO_DIGITS", "SWITCHED_PAIR_FACTOR", "resistance_bound", "spread_rows", "default_rho", "spread_margin"]

RHO_DIGITS = 6
"""The default local tube radius is rounded down to this many decimals."""

SWITCHED_PAIR_FACTOR = Fraction(2)
"""‖e_i − e_j‖², the factor in place of R̄ when V_c = rᵀ((I − 11ᵀ/M)⊗S2)r bounds the spread
under arbitrary switching (docs/theory.md §13.5, Theorem R′ₛ)."""


def _eccentricity(graph: Graph, start: int) -> int | None:
    """Hops from ``start`` to the farthest agent (None when some agent is unreachable)."""
    dist = [-1] * graph.agents
    dist[start] = 0
    queue = deque([start])
    while queue:
        a = queue.popleft()
        for b, _w in graph.adjacency[a]:
            if dist[b] < 0:
                dist[b] = dist[a] + 1
                queue.append(b)
    return None if min(dist) < 0 else max(dist)


def resistance_bound(graph: Graph, pairs: str) -> Fraction | None:
    """R̄ ≥ R_ij for every constrained pair of an unweighted connected graph: 1 for the
    edges, twice the eccentricity of agent 1 for every pair (R_ij ≤ dist(i, j) ≤ 2·ecc)."""
    if pairs == "edges":
        return Fraction(1)
    ecc = _eccentricity(graph, 0)
    return None if ecc is None else Fraction(2 * ecc)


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
