"""A member of a failure family proved from the scenario's graph (docs/theory.md §13.2,
Proposition 13.2a): the members' λ2 proofs of network.spectrum without one factorisation
per member.

A member that lost the links F is the scenario's graph G downdated: L_F = L_G − B D Bᵀ,
with B the incidence columns b_e = e_a − e_b of the links of F and D their weights.  Take
σ > 0 and μ > 0 with λ2(L_G) > σ + μ (proved once, by the member method's own proof), and
A = L_G − σI + α11ᵀ with αM ≥ σ + μ; then A ⪰ μI.  By the Schur complement of
[[A, B], [Bᵀ, D⁻¹]] taken both ways, A − B D Bᵀ ≻ 0, that is λ2(L_F) > σ, if and only if
S = D⁻¹ − BᵀA⁻¹B ≻ 0.  For any X̃ with 1ᵀX̃ = 0 and R = B − AX̃ = B − (L_G − σI)X̃,

    BᵀA⁻¹B = BᵀX̃ + X̃ᵀR + RᵀA⁻¹R ⪯ BᵀX̃ + X̃ᵀR + RᵀR/μ,

so S ⪰ S̲ = D⁻¹ − BᵀX̃ − X̃ᵀR − RᵀR/μ, and S̲ ≻ 0 proves the member.  X̃ ≈ A⁻¹B is
a floating-point guess (the float elimination of exact/ldl.py on graphs the exact
inertia proves, SuperLU through common/rump.py on larger ones), rounded to integers over 2^p with its sum
made exactly zero; everything after the guess is exact integer and rational arithmetic,
and S̲ falls short of S by at most ‖R‖²/μ, so a good guess loses nothing a test can see.
A member the test does not prove is proved on its own by the caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from operator import mul
from typing import Any

from certify.trusted.common import rump
from certify.trusted.core.exact import inertia
from certify.trusted.core.exact.ldl import float_solver
from certify.trusted.core.graph import Graph
from certify.trusted.core.proofs import lambda2_exceeds

__all__ = ["Downdate", "prepare", "GUESS_BITS"]

GUESS_BITS = 52
"""Bits of each rounded guess X̃ (its largest entry is about 2^GUESS_BITS over 2^p)."""

_MIN_AGENTS = 3
"""Below this a member is proved on its own (nothing to gain)."""


def _lcm(values: Any) -> int:
    out = 1
    for v in values:
        out = out * v // math.gcd(out, v)
    return out


@dataclass
class Downdate:
    """The scenario's graph, factored once, for the members' downdate test.

    Attributes
    ----------
    g : Graph
        The scenario's graph.
    sigma, mu : Fraction
        λ2(L_G) > σ + μ is proved; a member passes when λ2(L_F) > σ is proved.
    kappa : int
        The common denominator: Â = κ(L_G − σI) has integer entries.
    diag, nbrs : list
        Â's diagonal, and each row's off-diagonal entries as (column, value).
    solve : Any
        b ↦ a float guess of (L_G − σI)⁻¹b, as a list.
    """

    g: Graph
    sigma: Fraction
    mu: Fraction
    kappa: int
    diag: list[int]
    nbrs: list[list[tuple[int, int]]]
    solve: Any
    keep: bool = False
    _links: dict[int, tuple[list[int], list[int], int]] = field(default_factory=dict, repr=False)

    def _guess(self, e: int) -> tuple[list[int], list[int], int]:
        """(X, P, p) for link e: X ≈ 2^p·A⁻¹b_e as integers summing to 0, and
        P = κ2^p·b_e − ÂX, so that x̃ = X/2^p and r = b_e − Ax̃ = P/(κ2^p)."""
        if e in self._links:
            return self._links[e]
        a, b = self.g.edges[e]
        rhs = [0.0] * self.g.agents
        rhs[a], rhs[b] = 1.0, -1.0
        y = self.solve(rhs)
        top = max(map(abs, y), default=0.0)
        if not math.isfinite(top) or top == 0.0:
            X, p = [0] * self.g.agents, 0
        else:
            p = max(0, GUESS_BITS - math.frexp(top)[1])
            X = [round(math.ldexp(v, p)) for v in y]
            X[max(range(len(y)), key=lambda i: abs(y[i]))] -= sum(X)
        P = [-(d * x + sum(v * X[j] for j, v in row)) for d, x, row in zip(self.diag, X, self.nbrs, strict=True)]
        P[a] += self.kappa << p
        P[b] -= self.kappa << p
        out = (X, P, p)
        if self.keep:
            self._links[e] = out
        return out

    def proves(self, links: tuple[int, ...]) -> bool:
        """True when S̲ ≻ 0 is proved exactly for the member without ``links`` (so its
        λ2 exceeds σ); False says nothing about the member."""
        if not links:
            return True  # λ2(L_G) > σ + μ > σ
        data = [self._guess(e) for e in links]
        k = len(links)
        S = [[Fraction(0)] * k for _ in range(k)]
        for i, e in enumerate(links):
            a, b = self.g.edges[e]
            for j in range(k):
                Xf, Pf, pf = data[j]
                Xe, Pe, pe = data[i]
                # b_eᵀx̃_f + x̃_eᵀr_f + r_eᵀr_f/μ, with x̃ = X/2^p and r = P/(κ2^p)
                bx = Fraction(Xf[a] - Xf[b], 1 << pf)
                xr = Fraction(sum(map(mul, Xe, Pf)), self.kappa << (pe + pf))
                rr = Fraction(sum(map(mul, Pe, Pf)), self.kappa**2 << (pe + pf)) / self.mu
                S[i][j] = (1 / self.g.weight(e) if i == j else Fraction(0)) - bx - xr - rr
        if k == 1:
            return S[0][0] > 0
        # S̲ is symmetric exactly (it equals D⁻¹ − BᵀX̃ − X̃ᵀB + X̃ᵀAX̃ − RᵀR/μ)
        if any(S[i][j] != S[j][i] for i in range(k) for j in range(i)):  # pragma: no cover - algebra
            return False
        return inertia(tuple(tuple(r) for r in S)) == (k, 0, 0)


def _gap_estimate(solve: Any, agents: int) -> float:
    """A float estimate of λ2(L_G) − σ: the inverse of A⁻¹'s top eigenvalue on 1⊥ by a
    short inverse iteration from a fixed start (it only places μ, which is then proved)."""
    v = [math.sin(1.0 + 7.0 * i) for i in range(agents)]
    top = 0.0
    for _ in range(40):
        mean = math.fsum(v) / agents
        v = [x - mean for x in v]
        n = math.sqrt(math.fsum(x * x for x in v))
        if n == 0.0 or not math.isfinite(n):
            return 0.0
        v = [x / n for x in v]
        w = solve(v)
        top = math.fsum(x * y for x, y in zip(v, w, strict=True))
        v = w
    return 1.0 / top if top > 0 else 0.0


def prepare(g: Graph, sigma: Fraction, method: str, keep: bool = False) -> Downdate | None:
    """The graph factored for the downdate test at σ, or None when it cannot be set up
    (tiny graph, a float factorisation that fails, or λ2(L_G) > σ + μ unproved).

    ``method`` is the members' own proof ("inertia": exact, "tree": Rump's), used once for
    λ2(L_G) > σ + μ; ``keep`` caches each link's guess (for members with several links).
    """
    if g.agents < _MIN_AGENTS or sigma <= 0:
        return None
    try:  # a σ or a weight beyond binary64 has no float guess: the members are proved on their own
        solve = float_solver(g.laplacian_rows(sigma)) if method == "inertia" else rump.float_solver(g, sigma)
    except OverflowError:
        return None
    if solve is None:
        return None
    gap = _gap_estimate(solve, g.agents)
    if not math.isfinite(gap) or gap <= 0:
        return None
    for part in (2, 16):  # the estimate is high when the iteration has not settled
        mu = Fraction(gap / part).limit_denominator(1 << 20)
        if mu <= 0:
            return None
        if lambda2_exceeds(g, sigma + mu) if method == "inertia" else rump.lambda2_above(g, sigma + mu, "tree", 0)[0]:
            break
    else:
        return None
    kappa = _lcm([sigma.denominator, *(g.weight(k).denominator for k in range(len(g.edges)))])
    diag = [int(kappa * (d - sigma)) for d in g.degrees]
    nbrs = [[(j, int(-kappa * w)) for j, w in adj] for adj in g.adjacency]
    return Downdate(g, sigma, mu, kappa, diag, nbrs, solve, keep)
