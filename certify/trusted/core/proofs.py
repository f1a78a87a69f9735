"""Exact statements that certificates rest on, shared by the producer and the checker.

Each function takes exact data (rationals) and decides one mathematical claim with the
exact core only: no floats, no solver.  ``certify run`` calls them to decide PASS;
``certify check`` calls them again on the witnesses stored in a bundle.
"""

from __future__ import annotations

from fractions import Fraction

from certify.trusted.core.exact import (
    Matrix,
    add,
    charpoly,
    identity,
    inertia,
    is_schur,
    is_symmetric,
    kron,
    matmul,
    poly_deriv,
    poly_divide_linear,
    poly_eval,
    rank,
    scale,
    sub,
    transpose,
)
from certify.trusted.core.exact.ldl import inertia_sparse
from certify.trusted.core.graph import Graph

__all__ = [
    "graph_is_simple",
    "lambda2_exceeds",
    "lambda_max_at_most",
    "lambda2_at_most",
    "lambda_max_at_least",
    "controllability_matrix",
    "is_controllable",
    "semistability",
    "riccati_lhs",
    "is_positive_definite",
    "is_negative_definite",
    "disagreement_cost",
    "closed_loop",
    "disagreement_matrix",
    "riccati_slack_holds",
]


def graph_is_simple(g: Graph) -> bool:
    """The graph data describe a simple undirected graph with positive weights: every
    edge {i, j} has 0 ≤ i < j < M, the edge list is strictly increasing (so no edge is
    listed twice) and every weight is positive.  Its Laplacian L = D − W is then
    symmetric with zero row sums and non-positive off-diagonal entries (graph.undirected)."""
    if g.agents < 2:
        return False
    prev: tuple[int, int] | None = None
    for i, j in g.edges:
        if not 0 <= i < j < g.agents or (prev is not None and (i, j) <= prev):
            return False
        prev = (i, j)
    return g.weights is None or (len(g.weights) == len(g.edges) and all(w > 0 for w in g.weights))


def lambda2_exceeds(g: Graph, sigma: Fraction) -> bool:
    """True iff 0 < σ < λ2(L), proved by inertia: L − σI has exactly one negative and no
    zero eigenvalue (the negative one belongs to λ1 = 0).  In particular λ2 > 0, so the
    graph is connected."""
    if sigma <= 0:
        return False
    return inertia_sparse(g.laplacian_rows(sigma)) == (g.agents - 1, 1, 0)


def lambda_max_at_most(g: Graph, sigma: Fraction) -> bool:
    """True iff λM(L) ≤ σ, proved by inertia: σI − L has no negative eigenvalue.  When
    σ ≥ 2·max_i d_i this also follows from Gershgorin's theorem (every eigenvalue lies
    within d_i of d_i), which is checked first and costs O(M)."""
    if g.degrees and sigma >= 2 * max(g.degrees):
        return True
    return inertia_sparse(g.laplacian_rows(-sigma, sign=-1))[1] == 0


def lambda2_at_most(g: Graph, sigma: Fraction) -> bool:
    """True iff λ2(L) ≤ σ: L − σI has at least two nonpositive eigenvalues."""
    _, neg, zero = inertia_sparse(g.laplacian_rows(sigma))
    return neg + zero >= 2


def lambda_max_at_least(g: Graph, sigma: Fraction) -> bool:
    """True iff λM(L) ≥ σ: L − σI has a nonnegative eigenvalue."""
    pos, _, zero = inertia_sparse(g.laplacian_rows(sigma))
    return pos + zero >= 1


def controllability_matrix(A: Matrix, B: Matrix) -> Matrix:
    """[B, AB, …, A^{n−1}B]."""
    n = len(A)
    blocks = [B]
    for _ in range(n - 1):
        blocks.append(matmul(A, blocks[-1]))
    return tuple(tuple(v for blk in blocks for v in blk[i]) for i in range(n))


def is_controllable(A: Matrix, B: Matrix) -> bool:
    """rank [B, AB, …, A^{n−1}B] = n, exactly over Q."""
    return rank(controllability_matrix(A, B)) == len(A)


def semistability(A: Matrix) -> tuple[bool, str]:
    """Semi-stability of A (docs/theory.md §3): p(1) = 0 ≠ p'(1) and p(z)/(z − 1) Schur, where p is
    the characteristic polynomial.  Returns (holds, which condition decided)."""
    p = charpoly(A)
    one = Fraction(1)
    if poly_eval(p, one) != 0:
        return False, "p(1) ≠ 0: 1 is not an eigenvalue of A"
    if poly_eval(poly_deriv(p), one) == 0:
        return False, "p'(1) = 0: the eigenvalue 1 is not simple"
    q = poly_divide_linear(p, one)
    if q and len(q) > 1 and not is_schur(q):
        return False, "p(z)/(z − 1) is not Schur: another eigenvalue has |z| ≥ 1"
    return True, "p(1) = 0 ≠ p'(1) and p(z)/(z − 1) is Schur"


def closed_loop(A: Matrix, B: Matrix, K: Matrix, lam: Fraction) -> Matrix:
    """A + λ B K."""
    return add(A, scale(lam, matmul(B, K)))


def riccati_lhs(A: Matrix, B: Matrix, K: Matrix, P: Matrix, Q: Matrix, R: Matrix, lam: Fraction) -> Matrix:
    """M(λ) = (A + λBK)ᵀ P (A + λBK) − P + λQ + λ² KᵀRK (docs/theory.md §4)."""
    F = closed_loop(A, B, K, lam)
    return add(
        sub(matmul(matmul(transpose(F), P), F), P),
        add(scale(lam, Q), scale(lam * lam, matmul(matmul(transpose(K), R), K))),
    )


def is_positive_definite(S: Matrix) -> bool:
    """S ≻ 0 by exact LDLᵀ inertia (S must be symmetric)."""
    return is_symmetric(S) and inertia(S)[0] == len(S)


def is_negative_definite(S: Matrix) -> bool:
    """S ≺ 0 by exact LDLᵀ inertia (S must be symmetric)."""
    return is_symmetric(S) and inertia(S)[1] == len(S)


def disagreement_cost(x0: Matrix, P: Matrix) -> Fraction:
    """x0ᵀ((I − 11ᵀ/M) ⊗ P) x0 = Σ_i (x_i − x̄)ᵀ P (x_i − x̄), exactly."""
    m = len(x0)
    n = len(x0[0])
    mean = [sum((x0[i][k] for i in range(m)), Fraction(0)) / m for k in range(n)]
    total = Fraction(0)
    for row in x0:
        d = [row[k] - mean[k] for k in range(n)]
        total += sum((d[a] * P[a][b] * d[b] for a in range(n) for b in range(n)), Fraction(0))
    return total


def disagreement_matrix(A: Matrix, B: Matrix, K: Matrix, g: Graph) -> Matrix:
    """Φ restricted to the disagreement subspace D in the rational basis
    x = (V ⊗ I_n) z, V = [I_{M−1}; −1ᵀ] (docs/theory.md §2): Φ_D = (W ⊗ I)Φ(V ⊗ I) where
    W = [I_{M−1}, 0] picks the first M − 1 agents (a left inverse of V on D)."""
    L = g.dense()
    m = len(L)
    V = tuple(tuple(Fraction(1 if i == j else 0) for j in range(m - 1)) for i in range(m - 1)) + (
        tuple(Fraction(-1) for _ in range(m - 1)),
    )
    W = tuple(tuple(Fraction(1 if i == j else 0) for j in range(m)) for i in range(m - 1))
    n = len(A)
    eye_n = identity(n)
    phi = add(kron(identity(m), A), kron(L, matmul(B, K)))
    return matmul(matmul(kron(W, eye_n), phi), kron(V, eye_n))


def riccati_slack_holds(
    A: Matrix, B: Matrix, K: Matrix, P: Matrix, Q: Matrix, R: Matrix, lo: Fraction, hi: Fraction, m: Fraction
) -> bool:
    """gain.riccati with slack m: P − mI ≻ 0, M(λ_lo) + mI ≺ 0 and M(λ_hi) + mI ≺ 0 (the
    margin of the certificate is the largest grid value m for which this holds)."""
    mI = scale(m, identity(len(A)))
    return (
        is_positive_definite(sub(P, mI))
        and is_negative_definite(add(riccati_lhs(A, B, K, P, Q, R, lo), mI))
        and is_negative_definite(add(riccati_lhs(A, B, K, P, Q, R, hi), mI))
    )
