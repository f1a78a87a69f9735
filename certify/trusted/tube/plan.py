"""Exact evaluation of a plan of the tube scheme's Problem 2 at the initial state.

A plan is a rational sequence c(0), …, c(N−1) ∈ R^{Mm}.  It is simulated exactly with
the sparse form of the closed loop, agent by agent:

    u_i(t) = K Σ_k L_ik x_k(t) + c_i(t),     x_i(t+1) = A x_i(t) + B u_i(t),

and it is admissible when every input satisfies its tightened bound, G u_i(t) ≤ ū_t, and
the predicted disagreement ends in the terminal set.  Cost O(N·(|E| + M)·n²) exact
operations, with no Mn × Mn matrix.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from fractions import Fraction

from certify.trusted.core.exact import Matrix, Vector
from certify.trusted.core.scenario import Scenario

__all__ = ["simulate_plan", "input_slack", "disagreement_part"]


def _mv(A: Matrix, x: Sequence[Fraction]) -> list[Fraction]:
    return [sum((a * v for a, v in zip(row, x, strict=True)), Fraction(0)) for row in A]


def simulate_plan(s: Scenario, K: Matrix, c: Sequence[Sequence[Vector]]) -> tuple[list[list[Vector]], list[list[Vector]]]:
    """States x(0..N) and inputs u(0..N−1), per agent, for c[t][i] = c_i(t)."""
    g = s.graph
    x = [tuple(row) for row in s.x0]
    xs: list[list[Vector]] = [list(x)]
    us: list[list[Vector]] = []
    for t in range(s.horizon):
        u: list[Vector] = []
        for i in range(g.agents):
            lx = [s.graph.degree(i) * v for v in x[i]]
            for k, w in g.adjacency[i]:
                lx = [a - w * b for a, b in zip(lx, x[k], strict=True)]
            u.append(tuple(a + b for a, b in zip(_mv(K, lx), c[t][i], strict=True)))
        us.append(u)
        x = [tuple(a + b for a, b in zip(_mv(s.A, x[i]), _mv(s.B, u[i]), strict=True)) for i in range(g.agents)]
        xs.append(list(x))
    return xs, us


def input_slack(s: Scenario, us: Sequence[Sequence[Vector]], bound: Callable[[int], Sequence[Fraction]]) -> Fraction:
    """min over t, agents and rows of ū_t − G u_i(t) (negative: a constraint is broken)."""
    p = len(s.u_H)
    worst: Fraction | None = None
    for t, u in enumerate(us):
        ub = bound(t)
        for i, ui in enumerate(u):
            for r in range(p):
                v = ub[i * p + r] - sum((a * b for a, b in zip(s.u_H[r], ui, strict=True)), Fraction(0))
                worst = v if worst is None else min(worst, v)
    return worst if worst is not None else Fraction(0)


def disagreement_part(x: Sequence[Vector]) -> list[list[Fraction]]:
    """Πx: each agent's deviation from the average state."""
    M = len(x)
    n = len(x[0])
    mean = [sum((x[i][c] for i in range(M)), Fraction(0)) / M for c in range(n)]
    return [[x[i][c] - mean[c] for c in range(n)] for i in range(M)]
