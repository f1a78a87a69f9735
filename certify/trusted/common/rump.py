"""Verified positive definiteness in floating point, for Laplacian spectra of big graphs.

This is the trusted room's one use of floating-point arithmetic (and of numpy, scipy's
sparse matrices and CHOLMOD); it is imported only when a bundle's spectral enclosure
says it was proved this way, so checking a small scenario never loads it.

The theorem (S. M. Rump, *Verification of positive definiteness*, BIT Numerical
Mathematics 46:433–452, 2006, §2; INTLAB's ``isspd``).  Let A be a symmetric n×n matrix
of IEEE-754 doubles with positive diagonal, and let t_i be the number of positions
left of the diagonal in row i of A's envelope (i minus the column of the first nonzero
of row i).  With u = 2⁻⁵³ and the smallest subnormal η = 2⁻¹⁰⁷⁴, set

    c = Σ_i (t_i + 3)·u·A_ii + 6n(n + max_i A_ii)·η        (n < 67108861).

If a floating-point Cholesky factorisation of a double matrix Ã with Ã_ij = A_ij
(i ≠ j) and Ã_ii ≤ A_ii − c runs to completion, then A is positive definite.  The proof
bounds the backward error of every entry of the factor by its dot-product length, which
the envelope bounds; the order of the sums does not matter.  Assumptions, checked or
stated: IEEE-754 binary64 with rounding to nearest (checked), gradual underflow — no
flush-to-zero (checked), and a Cholesky code whose every operation is a correctly rounded
IEEE operation (CHOLMOD's supernodal LLᵀ over LAPACK/BLAS; a fused multiply-add only
removes a rounding).  The environment is checked after CHOLMOD, BLAS and OpenMP are
loaded and immediately before and after each factorisation, which runs single-threaded
(threadpoolctl limits the BLAS and OpenMP pools to one thread), so the thread checked is
the thread that computes.

Use on graphs.  λ2(L) > σ iff L − σI is positive definite on 1⊥.  Three matrices turn
spectral claims into positive definiteness, each scaled to integers below 2⁵³ so that it
is exact in binary64 (a positive scale changes no sign):

- *tree*: B_Tᵀ(L − σI)B_T ≻ 0 with B_T the incidence matrix of a spanning tree (its
  columns span 1⊥), so λ2 > σ.  Sparse, tight, but as ill-conditioned as the tree's own
  λ2: on long paths and cycles above about 10⁴ agents the shift c exceeds its margin.
- *grounded*: (L − σI) without row and column r ≻ 0, so λ2 ≥ λ_min(L_r) > σ by Cauchy
  interlacing (λ1 ≤ λ_min(L_r) ≤ λ2).  Well conditioned where *tree* is not, looser
  (about λ2/4 on a cycle, close to λ2 on a path grounded at its middle).
- *shifted*: τI − L ≻ 0, so λM < τ.

σ and τ are first moved onto a binary grid in the safe direction (σ up, τ down), so the
claim proved is at least as strong as the one asked.
"""

from __future__ import annotations

import math
import warnings
from collections import deque
from fractions import Fraction
from typing import Any

from certify.trusted.core.graph import Graph

__all__ = [
    "METHODS_LOWER",
    "centre",
    "float_solver",
    "floating_point_ok",
    "lambda2_above",
    "lambda_max_below",
    "positive_definite",
    "rump_shift",
]

METHODS_LOWER = ("tree", "grounded")

U = Fraction(1, 2**53)
ETA = Fraction(1, 2**1074)
MAX_ENVELOPE = 400_000_000
"""Most entries in the envelope of the permuted matrix (it holds the Cholesky factor, so
this bounds the factor's memory, about 3 GB, before any factorisation starts)."""

EXACT_BITS = 52
"""Integer matrices with every |entry| < 2^52 are exact in binary64 (with room to spare)."""


def floating_point_ok() -> str | None:
    """``None`` if this thread computes in binary64 with rounding to nearest and gradual
    underflow; otherwise what is wrong."""
    import numpy as np

    e = 1e-30
    if 1.0 + e != 1.0 - e:
        return "the floating-point rounding mode is not round-to-nearest"
    tiny = np.float64(2.0**-1022)
    if not (tiny / np.float64(4.0) > 0 and float(np.float64(5e-324)) > 0):
        return "subnormal numbers are flushed to zero"
    if np.finfo(np.float64).nmant != 52:
        return "float64 is not IEEE binary64"
    return None


def _lcm(values: Any) -> int:
    out = 1
    for v in values:
        out = out * v // math.gcd(out, v)
    return out


def _weights_int(g: Graph) -> tuple[list[int], int]:
    """Integer edge weights D·w_e and the common denominator D."""
    ws = [g.weight(k) for k in range(len(g.edges))]
    D = _lcm(w.denominator for w in ws)
    return [int(w * D) for w in ws], D


def _bfs_tree(g: Graph, root: int = 0) -> list[tuple[int, int]]:
    """(parent, child) pairs of a breadth-first spanning tree (``[]`` if disconnected)."""
    adj = g.adjacency
    seen = [False] * g.agents
    seen[root] = True
    out: list[tuple[int, int]] = []
    queue = deque([root])
    while queue:
        p = queue.popleft()
        for c, _w in adj[p]:
            if not seen[c]:
                seen[c] = True
                out.append((p, c))
                queue.append(c)
    return out if len(out) == g.agents - 1 else []


def _grid(q: Fraction, bits: int, up: bool) -> tuple[int, int]:
    """q on the grid 2^-bits, rounded up or down: (numerator s, bits) with s/2^bits."""
    scaled = q * (1 << bits)
    s = -((-scaled.numerator) // scaled.denominator) if up else scaled.numerator // scaled.denominator
    return s, bits


def _laplacian_int(g: Graph, wint: list[int]) -> Any:
    """D·L as a scipy CSR matrix of int64 (entries checked below 2^52 by the caller)."""
    import numpy as np
    import scipy.sparse as sp

    M = g.agents
    i = np.array([e[0] for e in g.edges], dtype=np.int64)
    j = np.array([e[1] for e in g.edges], dtype=np.int64)
    w = np.array(wint, dtype=np.int64)
    W = sp.coo_matrix((w, (i, j)), shape=(M, M)).tocsr()
    W = W + W.T
    deg = np.asarray(W.sum(axis=1)).ravel()
    return (sp.diags(deg.astype(np.int64), format="csr", dtype=np.int64) - W).tocsr()


def _integer_matrix(g: Graph, kind: str, value: Fraction, root: int) -> tuple[Any, str] | tuple[None, str]:
    """The integer matrix whose positive definiteness proves the claim, as float64 (exact),
    or ``None`` and why it cannot be formed exactly."""
    import numpy as np
    import scipy.sparse as sp

    if g.agents < 2:
        return None, "a graph with fewer than two agents has no λ2"
    wint, D = _weights_int(g)
    if max(wint, default=0) >= 2**40:
        return None, "the edge weights need more than 40 bits over their common denominator"
    DL = _laplacian_int(g, wint)
    M = g.agents
    if kind == "tree":
        tree = _bfs_tree(g)
        if not tree:
            return None, "the graph is not connected"
        cols = np.arange(M - 1, dtype=np.int64)
        rows = np.array([c for _p, c in tree] + [p for p, _c in tree], dtype=np.int64)
        vals = np.array([1] * (M - 1) + [-1] * (M - 1), dtype=np.int64)
        BT = sp.csr_matrix((vals, (rows, np.concatenate([cols, cols]))), shape=(M, M - 1))
        core = (BT.T @ DL @ BT).tocsr()  # B_Tᵀ(D·L)B_T
        shift = (BT.T @ BT).tocsr() * D  # B_Tᵀ(D·I)B_T
        sign = 1
    elif kind == "grounded":
        keep = np.array([k for k in range(M) if k != root], dtype=np.int64)
        core = DL[keep][:, keep].tocsr()
        shift = sp.identity(M - 1, dtype=np.int64, format="csr") * D
        sign = 1
    elif kind == "shifted":
        core = -DL
        shift = sp.identity(M, dtype=np.int64, format="csr") * D
        sign = -1
    else:
        return None, f"unknown method {kind!r}"
    big = int(abs(core).max()) if core.nnz else 0
    sbig = int(abs(shift).max())
    # scale by 2^k and move the bound onto the grid 2^-k, in the safe direction:
    # tree/grounded prove λ > σ' with σ' ≥ σ (σ up); shifted proves λM < τ' ≤ τ (τ down)
    whole = -(-abs(value.numerator) // value.denominator)  # ⌈|value|⌉
    k = EXACT_BITS - 2 - max(max(big, 1).bit_length(), max(whole, 1).bit_length() + sbig.bit_length())
    if k < 1:
        return None, "the matrix entries are too large for an exact binary64 representation"
    s, k = _grid(value, k, up=(sign == 1))
    if sign == 1 and s <= 0:
        return None, "σ is not positive"
    if (big << k) + abs(s) * sbig >= 2**EXACT_BITS:
        return None, "the shifted matrix is not exact in binary64"
    # 2^k·(core − σ'·shift), or 2^k·(τ'·D·I − D·L)
    Z = core * (1 << k) - shift * s if sign == 1 else shift * s + core * (1 << k)
    return Z.astype(np.float64).tocsc(), ""


def _envelope(A_perm: Any) -> Any:
    """t_i: positions left of the diagonal in row i of the envelope."""
    import numpy as np

    csr = A_perm.tocsr()
    csr.sort_indices()
    n = csr.shape[0]
    first = csr.indices[csr.indptr[:-1]]  # first stored column of each row (sorted; rows are nonempty)
    return np.maximum(np.arange(n) - first, 0)


def rump_shift(A_perm: Any) -> Fraction:
    """c of the theorem for the (already permuted) symmetric matrix, exactly."""
    t = _envelope(A_perm)
    n = A_perm.shape[0]
    diag = A_perm.diagonal()
    total = sum((int(ti) + 3) * Fraction(float(d)) for ti, d in zip(t.tolist(), diag.tolist(), strict=True))
    return total * U + 6 * n * (n + Fraction(float(diag.max()))) * ETA


def positive_definite(A: Any) -> tuple[bool, str]:
    """Whether the symmetric double matrix A (CSC) is proved positive definite by the
    theorem, with a fill-reducing order from CHOLMOD; (False, why) otherwise."""
    try:
        from sksparse.cholmod import CholmodError, analyze
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - an installation without scikit-sparse
        return False, "scikit-sparse (CHOLMOD) and threadpoolctl are needed"
    # the environment is checked after CHOLMOD, BLAS and OpenMP are loaded (a library may
    # change the rounding mode or flush subnormals when it loads), and around the
    # factorisation, which runs on one thread: this one, the thread that is checked
    with threadpool_limits(limits=1):
        return _positive_definite(A, CholmodError, analyze)


def _positive_definite(A: Any, CholmodError: Any, analyze: Any) -> tuple[bool, str]:
    import numpy as np

    why = floating_point_ok()
    if why:
        return False, why
    n = A.shape[0]
    if n >= 67108861:
        return False, "the matrix is too large for the theorem's constants"
    diag = A.diagonal()
    if not (diag > 0).all():
        return False, "a diagonal entry is not positive"
    if n == 1:
        return True, ""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a CHOLMOD warning (e.g. not positive definite) is a failure
            sym = analyze(A, mode="supernodal", ordering_method="default")
            p = sym.P()
            # CHOLMOD factors P·A·Pᵀ: the envelope, hence c, belongs to the permuted matrix
            Ap = A[p][:, p]
            if int(_envelope(Ap).sum()) > MAX_ENVELOPE:
                return False, f"the factor's envelope exceeds {MAX_ENVELOPE:,} entries (too much fill for this check)"
            c = rump_shift(Ap)
            c_up = float(c)
            if Fraction(c_up) < c:
                c_up = math.nextafter(c_up, math.inf)
            shifted = np.nextafter(diag - c_up, -np.inf)
            At = A.copy()
            At.setdiag(shifted)
            At = At.tocsc()
            At.sort_indices()
            # Ã_ii ≤ A_ii − c and Ã_ij = A_ij, verified exactly rather than trusted to rounding
            if (At != A).nnz != n or not np.array_equal(At.diagonal(), shifted):
                return False, "the shifted matrix differs from A off the diagonal"
            if any(Fraction(x) > Fraction(a) - c for x, a in zip(shifted.tolist(), diag.tolist(), strict=True)):
                return False, "the shifted diagonal could not be bounded"
            why = floating_point_ok()  # immediately before the factorisation
            if why:
                return False, why
            sym.cholesky_inplace(At)
            why = floating_point_ok()  # and after it: nothing changed the mode meanwhile
            if why:
                return False, f"{why} (after the factorisation)"
    except (CholmodError, Warning) as exc:
        return False, f"the floating-point Cholesky of A − cI stopped ({str(exc)[:80]})"
    return True, ""


def float_solver(g: Graph, sigma: Fraction) -> Any:
    """x ≈ (L − σI)⁻¹b in binary64 by a sparse LU (SuperLU), for the downdate test's
    guesses on large graphs (common/downdate.py: the guesses are proved exactly, so this
    solve is not part of any proof); None when the factorisation fails."""
    import numpy as np
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    n = g.agents
    rows = [e[0] for e in g.edges] + [e[1] for e in g.edges]
    cols = [e[1] for e in g.edges] + [e[0] for e in g.edges]
    w = [float(g.weight(k)) for k in range(len(g.edges))] * 2
    W = sp.coo_matrix((w, (rows, cols)), shape=(n, n)).tocsc()
    A = (sp.diags(np.asarray(W.sum(axis=1)).ravel() - float(sigma)) - W).tocsc()
    try:
        lu = splu(A)
    except RuntimeError:
        return None
    return lambda b: lu.solve(np.asarray(b, dtype=float)).tolist()


def centre(g: Graph) -> int:
    """An agent near the middle of a longest shortest path (two breadth-first sweeps):
    the agent to ground, so that both halves are short."""

    def sweep(src: int) -> tuple[int, list[int]]:
        adj = g.adjacency
        parent = [-2] * g.agents
        parent[src] = -1
        queue = deque([src])
        last = src
        while queue:
            last = queue.popleft()
            for c, _w in adj[last]:
                if parent[c] == -2:
                    parent[c] = last
                    queue.append(c)
        return last, parent

    a, _ = sweep(0)
    b, parent = sweep(a)
    path = [b]
    while parent[path[-1]] >= 0:
        path.append(parent[path[-1]])
    return path[len(path) // 2]


def lambda2_above(g: Graph, sigma: Fraction, method: str = "tree", root: int = 0) -> tuple[bool, str]:
    """Whether λ2(L) > σ is proved by the criterion on the ``tree`` or ``grounded`` matrix."""
    if method not in METHODS_LOWER:
        return False, f"unknown method {method!r}"
    if not 0 <= root < g.agents:
        return False, "the grounded agent is not in the graph"
    A, why = _integer_matrix(g, method, sigma, root)
    if A is None:
        return False, why
    return positive_definite(A)


def lambda_max_below(g: Graph, tau: Fraction) -> tuple[bool, str]:
    """Whether λM(L) < τ is proved by the criterion on τI − L."""
    A, why = _integer_matrix(g, "shifted", tau, 0)
    if A is None:
        return False, why
    return positive_definite(A)
