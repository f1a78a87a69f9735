"""Graph analysis (float, for reading) and the graph certificates.

graph.undirected and graph.connected are decided exactly on the sparse graph
(connectivity by breadth-first search: for positive weights λ2 > 0 iff the graph is
connected); graph.spectrum gives rational enclosures 0 < λ_lo < λ2 and λM ≤ λ_hi proved
by exact sparse inertia (Sylvester's law).  Float eigenvalues only choose where to look.

The analysis stays linear in the number of edges above :data:`DETAIL_LIMIT` agents: the
diameter, the edge connectivity and the bridges (superlinear in networkx) are skipped
and the analysis says so, and the float spectrum is reduced to λ2 and λM from a sparse
eigensolver.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import networkx as nx
import numpy as np

from certify.certificate import Certificate, Status, Timer, issue
from certify.trusted.common import rump
from certify.trusted.core import ids
from certify.trusted.core.exact import format_rational
from certify.trusted.core.graph import Graph
from certify.trusted.core.limits import MAX_EXACT_SPECTRUM_AGENTS
from certify.trusted.core.proofs import graph_is_simple, lambda2_exceeds, lambda_max_at_most

__all__ = [
    "GraphAnalysis",
    "SpectralEnclosure",
    "analyse_graph",
    "to_networkx",
    "sparse_laplacian",
    "simplest_between",
    "spectral_enclosure",
    "certify_undirected",
    "certify_connected",
    "certify_spectrum",
    "DEFAULT_REL_WIDTH",
    "DETAIL_LIMIT",
    "DENSE_SPECTRUM_LIMIT",
]

DEFAULT_REL_WIDTH = 1e-6
"""Target relative width of the spectral enclosures: λ_lo ∈ [λ2(1−2w), λ2(1−w)]."""

DETAIL_LIMIT = 2000
"""Above this many agents the diameter, edge connectivity and bridges are not computed."""

DENSE_SPECTRUM_LIMIT = 1500
"""Up to this many agents the whole float spectrum is computed (dense); above, only λ2 and λM."""


def to_networkx(g: Graph) -> nx.Graph:
    """The weighted networkx graph (nodes 0..M−1, weight = w_ij)."""
    out = nx.Graph()
    out.add_nodes_from(range(g.agents))
    for k, (i, j) in enumerate(g.edges):
        out.add_edge(i, j, weight=float(g.weight(k)))
    return out


@dataclass(frozen=True, slots=True)
class GraphAnalysis:
    """What a user wants to know about the network (floats are for reading only)."""

    agents: int
    edge_count: int
    degrees: tuple[float, ...]
    components: tuple[tuple[int, ...], ...]
    diameter: int | None
    edge_connectivity: int | None
    bridges: tuple[tuple[int, int], ...] | None
    eigenvalues: tuple[float, ...] | None
    lambda2_float: float
    lambda_max_float: float
    skipped: tuple[str, ...] = ()
    density: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    """(bin edges, agents per bin) of the float spectral density, estimated above
    :data:`DENSE_SPECTRUM_LIMIT` agents (stochastic Lanczos quadrature)."""

    @property
    def connected(self) -> bool:
        """One component."""
        return len(self.components) == 1

    @property
    def algebraic_connectivity(self) -> float:
        """λ2 in floating point."""
        return self.lambda2_float

    @property
    def lambda_max(self) -> float:
        """λM in floating point."""
        return self.lambda_max_float

    @property
    def mode_eigenvalues(self) -> tuple[float, ...]:
        """The nonzero Laplacian eigenvalues when known, else (λ2, λM)."""
        if self.eigenvalues is not None:
            return self.eigenvalues[1:]
        return (self.lambda2_float, self.lambda_max_float)

    def to_json(self) -> dict[str, Any]:
        """Bundle form (1-based agent labels, as in scenario files; the edges are in the
        scenario)."""
        degs = [int(d) if float(d).is_integer() else d for d in self.degrees]
        hist: dict[str, int] = {}
        for d in degs:
            hist[str(d)] = hist.get(str(d), 0) + 1
        return {
            "agents": self.agents,
            "edge_count": self.edge_count,
            "degrees": degs if self.agents <= DETAIL_LIMIT else None,
            "degree_histogram": hist,
            "components": [[i + 1 for i in c] for c in self.components] if len(self.components) <= 20 else None,
            "component_count": len(self.components),
            "connected": self.connected,
            "diameter": self.diameter,
            "edge_connectivity": self.edge_connectivity,
            "bridges": None if self.bridges is None else [[i + 1, j + 1] for i, j in self.bridges],
            "eigenvalues": None if self.eigenvalues is None else list(self.eigenvalues),
            "algebraic_connectivity": self.algebraic_connectivity,
            "lambda_max": self.lambda_max,
            "skipped": list(self.skipped),
            "spectrum_histogram": None
            if self.density is None
            else {
                "edges": list(self.density[0]),
                "counts": list(self.density[1]),
                "method": "float estimate: stochastic Lanczos quadrature (10 probes, 60 steps)",
            },
        }


def sparse_laplacian(g: Graph) -> Any:
    """L as a float scipy CSC matrix, built from the edges in O(|E|)."""
    import scipy.sparse as sp

    M = g.agents
    i = np.fromiter((e[0] for e in g.edges), dtype=np.int64, count=len(g.edges))
    j = np.fromiter((e[1] for e in g.edges), dtype=np.int64, count=len(g.edges))
    w = np.fromiter((float(g.weight(k)) for k in range(len(g.edges))), dtype=float, count=len(g.edges))
    W = sp.coo_matrix((w, (i, j)), shape=(M, M)).tocsr()
    W = W + W.T
    deg = np.asarray(W.sum(axis=1)).ravel()
    return (sp.diags(deg, format="csc") - W).tocsc()


def _grounded_solver(g: Graph, root: int) -> tuple[Any, Any, np.ndarray]:
    """L, a sparse Cholesky factor of L without row and column ``root`` (positive
    definite for a connected graph), and the kept indices."""
    from sksparse.cholmod import cholesky

    L = sparse_laplacian(g).tocsr()
    keep = np.array([k for k in range(g.agents) if k != root], dtype=np.int64)
    return L, cholesky(L[keep][:, keep].tocsc()), keep


def _top_eigenvalue(op: Any, *, tol: float = 1e-10) -> float | None:
    """The largest eigenvalue of a symmetric positive semidefinite operator (Lanczos), or
    ``None`` when it does not converge (clustered top eigenvalues)."""
    from scipy.sparse.linalg import ArpackNoConvergence, eigsh

    try:
        return float(eigsh(op, k=1, which="LA", return_eigenvectors=False, tol=tol, ncv=40, maxiter=300)[0])
    except ArpackNoConvergence:
        return None


def _rayleigh_top(L: Any, iterations: int = 60) -> float | None:
    """A Rayleigh quotient near λM from a short block iteration (LOBPCG, seeded): always
    ≤ λM, and close where λM is separated; clustered tops (long paths) get Gershgorin."""
    from scipy.sparse.linalg import lobpcg

    M = L.shape[0]
    X = np.random.default_rng(0).standard_normal((M, min(4, M - 1)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        vals = lobpcg(L, X, largest=True, maxiter=iterations, tol=1e-9)[0]
    top = float(np.max(vals))
    return top if np.isfinite(top) and top > 0 else None


def lambda2_estimate(g: Graph) -> float:
    """λ2 of a connected graph (float, to place a proof): 1/the top eigenvalue of L⁺ on 1⊥
    (Lanczos on a sparse Cholesky of the grounded Laplacian), 0.0 when it is not found."""
    from scipy.sparse.linalg import LinearOperator

    M = g.agents
    _L, factor, keep = _grounded_solver(g, 0)

    def pinv(b: np.ndarray) -> np.ndarray:
        b = np.asarray(b).ravel()
        b = b - b.mean()
        x = np.zeros(M)
        x[keep] = factor(b[keep])
        return x - x.mean()

    top = _top_eigenvalue(LinearOperator((M, M), matvec=pinv, dtype=float))
    return 1.0 / top if top else 0.0


def _extreme_eigenvalues(g: Graph) -> tuple[float, float]:
    """λ2 and λM of a connected graph (floats, to place the proofs).

    λ2 is 1/the top eigenvalue of the pseudo-inverse L⁺ on 1⊥ (:func:`lambda2_estimate`:
    Lanczos converges at the rate λ2/λ3, fast even on long paths where λ2 ≈ 10⁻⁷); λM by
    Lanczos on L itself.
    """
    lam2 = lambda2_estimate(g)
    lam_max = _rayleigh_top(sparse_laplacian(g).tocsr())
    gershgorin = 2.0 * float(max(g.degrees))
    # the estimates only place the proofs: Gershgorin's bound stands in for a λM that
    # Lanczos could not separate, and a λ2 it could not find leaves the enclosure unproved
    return lam2, (min(lam_max, gershgorin) if lam_max else gershgorin)


def spectral_density(
    g: Graph, *, bins: int = 40, probes: int = 10, steps: int = 60
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """A histogram of the Laplacian spectrum without any dense matrix (float, for the
    report): Lanczos from random ±1 probes; each run's Ritz values weighted by the
    squares of the first eigenvector components estimate the spectral measure."""
    L = sparse_laplacian(g).tocsr()
    M = g.agents
    top = 2.0 * float(max(g.degrees))
    edges = np.linspace(0.0, top, bins + 1)
    counts = np.zeros(bins)
    rng = np.random.default_rng(0)
    k = min(steps, M)
    for _ in range(probes):
        v = rng.choice([-1.0, 1.0], size=M) / math.sqrt(M)
        V = [v]
        alpha: list[float] = []
        beta: list[float] = []
        w = L @ v
        for j in range(k):
            a = float(V[-1] @ w)
            alpha.append(a)
            w = w - a * V[-1] - (beta[-1] * V[-2] if j > 0 else 0)
            for u in V:  # full reorthogonalisation (k is small)
                w = w - float(u @ w) * u
            b = float(np.linalg.norm(w))
            if j == k - 1 or b < 1e-12:
                break
            beta.append(b)
            V.append(w / b)
            w = L @ V[-1]
        T = np.diag(alpha) + np.diag(beta[: len(alpha) - 1], 1) + np.diag(beta[: len(alpha) - 1], -1)
        theta, Y = np.linalg.eigh(T)
        weights = Y[0, :] ** 2
        idx = np.clip(np.searchsorted(edges, theta, side="right") - 1, 0, bins - 1)
        np.add.at(counts, idx, weights)
    counts *= M / probes
    return tuple(float(x) for x in edges), tuple(float(c) for c in counts)


def analyse_graph(g: Graph) -> GraphAnalysis:
    """Degrees, components, diameter, edge connectivity, bridges and the float spectrum
    (reduced above :data:`DETAIL_LIMIT` / :data:`DENSE_SPECTRUM_LIMIT` agents)."""
    comps = g.components
    connected = len(comps) == 1
    skipped: list[str] = []
    diameter = conn = None
    bridges: tuple[tuple[int, int], ...] | None = None
    if g.agents <= DETAIL_LIMIT:
        nxg = to_networkx(g)
        diameter = nx.diameter(nxg) if connected else None
        conn = nx.edge_connectivity(nxg) if connected else 0
        bridges = tuple(sorted((min(e), max(e)) for e in nx.bridges(nxg)))
    else:
        skipped.append(f"diameter, edge connectivity and bridges (superlinear; skipped above {DETAIL_LIMIT} agents)")
    eig: tuple[float, ...] | None = None
    if g.agents <= DENSE_SPECTRUM_LIMIT:
        lap = np.zeros((g.agents, g.agents))
        for i, r in enumerate(g.laplacian_rows()):
            for j, v in r.items():
                lap[i, j] = float(v)
        eig = tuple(float(v) for v in np.linalg.eigvalsh(lap))
        lam2, lam_max = eig[1], eig[-1]
    else:
        skipped.append(f"the full float spectrum (only λ2 and λM are computed above {DENSE_SPECTRUM_LIMIT} agents)")
        lam2, lam_max = _extreme_eigenvalues(g) if connected else (0.0, float(2 * max(g.degrees, default=0)))
    return GraphAnalysis(
        agents=g.agents,
        edge_count=len(g.edges),
        degrees=tuple(float(d) for d in g.degrees),
        components=comps,
        diameter=diameter,
        edge_connectivity=conn,
        bridges=bridges,
        eigenvalues=eig,
        lambda2_float=lam2 if connected else 0.0,
        lambda_max_float=lam_max,
        skipped=tuple(skipped),
        density=spectral_density(g) if eig is None and connected else None,
    )


def simplest_between(lo: Fraction, hi: Fraction) -> Fraction:
    """The rational of smallest denominator in [lo, hi] (0 < lo ≤ hi), by continued
    fractions.  Small denominators keep the exact elimination cheap.

    >>> simplest_between(Fraction(31, 100), Fraction(34, 100))
    Fraction(1, 3)
    """
    if not 0 < lo <= hi:
        raise ValueError("need 0 < lo ≤ hi")
    n = math.floor(lo)
    if n == lo:
        return Fraction(n)
    if n + 1 <= hi:
        return Fraction(n + 1)
    return n + 1 / simplest_between(1 / (hi - n), 1 / (lo - n))


@dataclass(frozen=True, slots=True)
class SpectralEnclosure:
    """Proved bounds 0 < lower < λ2 and λM ≤ upper (``None`` when not proved), and how
    each was proved (the witness keys ``lower_method``, ``root``, ``upper_method``)."""

    lower: Fraction | None
    upper: Fraction | None
    rel_width: float
    attempts: int
    lower_method: str = "inertia"
    upper_method: str = "inertia"
    root: int | None = None
    notes: tuple[str, ...] = ()

    def witness(self) -> dict[str, Any]:
        """The bundle form of a proved enclosure (every certificate that uses it copies it)."""
        assert self.lower is not None and self.upper is not None
        out: dict[str, Any] = {
            "lambda_lo": format_rational(self.lower),
            "lambda_hi": format_rational(self.upper),
            "lower_method": self.lower_method,
            "upper_method": self.upper_method,
        }
        if self.root is not None:
            out["root"] = self.root + 1
        return out


EXACT_SPECTRUM_LIMIT = MAX_EXACT_SPECTRUM_AGENTS
"""Up to this many agents the enclosure is proved by exact sparse LDLᵀ (tight, 1e-6);
above, by Rump's verified floating-point criterion (no fill-in of exact numbers)."""

VERIFIED_WIDTHS = (1e-3, 1e-2, 5e-2, 0.5)
"""Relative distances below the float λ2 (and above λM) tried by the verified criterion:
tight first; the last, loose one is for long paths and cycles, where the criterion's
shift (which grows with M) exceeds a narrow margin."""


def _short_below(x: float, rel: float) -> Fraction:
    """A short rational in [x(1 − rel)(1 − 1e-4), x(1 − rel)]."""
    top = Fraction(x) * (1 - Fraction(rel))
    return simplest_between(top * (1 - Fraction(1, 10**4)), top)


def _grounded_min(g: Graph, root: int) -> float:
    """λ_min of L with row and column ``root`` removed (float: 1/the top eigenvalue of its
    inverse, applied by a sparse Cholesky)."""
    from scipy.sparse.linalg import LinearOperator

    _L, factor, keep = _grounded_solver(g, root)
    n = len(keep)
    top = _top_eigenvalue(LinearOperator((n, n), matvec=lambda b: factor(np.asarray(b).ravel()), dtype=float))
    return 1.0 / top if top else 0.0


def _verified_enclosure(g: Graph, lam2: float, lam_max: float) -> SpectralEnclosure:
    """Rump's criterion: candidates for λ_lo from the tree-reduced and the grounded
    matrices, tightest first; λ_hi from λ_hi·I − L, else Gershgorin's 2·max degree."""

    root = rump.centre(g)
    mu = _grounded_min(g, root)
    cands = [(_short_below(lam2, r), "tree") for r in VERIFIED_WIDTHS]
    cands += [(_short_below(mu, r), "grounded") for r in VERIFIED_WIDTHS if mu > 0]
    cands.sort(key=lambda c: c[0], reverse=True)
    notes: list[str] = []
    lower = None
    method = "tree"
    attempts = 0
    for value, how in cands:
        attempts += 1
        ok, why = rump.lambda2_above(g, value, how, root)
        if ok:
            lower, method = value, how
            break
        notes.append(f"{how} at {float(value):.6g}: {why}")
    upper = None
    up_method = "gershgorin"
    for r in VERIFIED_WIDTHS[:2]:
        attempts += 1
        value = simplest_between(
            Fraction(lam_max) * (1 + Fraction(r)), Fraction(lam_max) * (1 + Fraction(r) * Fraction(10001, 10000))
        )
        ok, why = rump.lambda_max_below(g, value)
        if ok:
            upper, up_method = value, "shifted"
            break
        notes.append(f"shifted at {float(value):.6g}: {why}")
    gersh = Fraction(2 * max(g.degrees))
    if upper is None or gersh < upper:
        upper, up_method = gersh, "gershgorin"
    width = 0.0 if lower is None else 1 - float(lower) / lam2
    return SpectralEnclosure(
        lower, upper, width, attempts, method, up_method, root if method == "grounded" else None, tuple(notes)
    )


def spectral_enclosure(g: Graph, lam2: float, lam_max: float, *, rel_width: float = DEFAULT_REL_WIDTH) -> SpectralEnclosure:
    """Rational λ_lo just below λ2 and λ_hi just above λM, each proved.

    Up to :data:`EXACT_SPECTRUM_LIMIT` agents by exact inertia: the float estimates place
    the candidates; when a float estimate is off by more than the width, the proof fails
    and the width grows tenfold (up to 5 times).  Above, by Rump's criterion
    (:mod:`certify.trusted.common.rump`).  A graph without a positive λ2 (disconnected) gets no
    enclosure.
    """
    lower = upper = None
    attempts = 0
    w = rel_width
    if not (lam2 > 0 and lam_max > 0 and g.is_connected):
        return SpectralEnclosure(None, None, rel_width, 0)
    if g.agents > EXACT_SPECTRUM_LIMIT:
        return _verified_enclosure(g, lam2, lam_max)
    for _ in range(6):
        attempts += 1
        cand = simplest_between(Fraction(lam2 * (1 - 2 * w)), Fraction(lam2 * (1 - w)))
        if lambda2_exceeds(g, cand):
            lower = cand
            break
        w *= 10
    w_hi = rel_width
    for _ in range(6):
        attempts += 1
        cand = simplest_between(Fraction(lam_max * (1 + w_hi)), Fraction(lam_max * (1 + 2 * w_hi)))
        if lambda_max_at_most(g, cand):
            upper = cand
            break
        w_hi *= 10
    return SpectralEnclosure(lower, upper, max(w, w_hi), attempts)


def certify_undirected(g: Graph) -> Certificate:
    """graph.undirected (exact; the scenario reader already refuses other graphs)."""
    with Timer() as t:
        ok = graph_is_simple(g)
    return issue(
        ids.GRAPH_UNDIRECTED,
        Status.PASS if ok else Status.FAIL,
        method="exact: every edge {i, j} once with i < j and a positive weight, so L = D − W has these properties",
        witness={},
        reason="" if ok else "the edge list is not a simple undirected graph with positive weights",
        elapsed=t.seconds,
    )


def certify_connected(g: Graph) -> Certificate:
    """graph.connected: λ2 > 0, decided by breadth-first search (for positive weights the
    kernel of L is spanned by the components' indicator vectors), refuted by a component
    with no link to the rest."""
    with Timer() as t:
        comps = g.components
    if len(comps) > 1:
        part = min(comps, key=len)  # the smallest part: an isolated agent is named, not the rest
        assert g.separates(part)
        shown = [i + 1 for i in part[:20]] + (["…"] if len(part) > 20 else [])
        return issue(
            ids.GRAPH_CONNECTED,
            Status.FAIL,
            method="a component S with no link to the rest: 1_S − |S|/M·1 ∈ ker L, so λ2 = 0",
            witness={"component": [i + 1 for i in part]},
            reason=(
                f"the graph has {len(comps)} components; agents {shown} have no link to the others, "
                "so consensus is impossible"
            ),
            elapsed=t.seconds,
        )
    return issue(
        ids.GRAPH_CONNECTED,
        Status.PASS,
        method="breadth-first search reaches every agent; xᵀLx = Σ_ij w_ij(x_i − x_j)² with w > 0 vanishes only on "
        "vectors constant on each component, so λ2 > 0",
        witness={},
        elapsed=t.seconds,
    )


def _spectrum_method(enc: SpectralEnclosure) -> str:
    if enc.lower_method == "inertia":
        return "Sylvester inertia of L − λ_lo·I and λ_hi·I − L by exact sparse LDLᵀ (minimum-degree order)"
    lower = {
        "tree": "B_Tᵀ(L − λ_lo·I)B_T ≻ 0 (B_T a spanning tree's incidence matrix)",
        "grounded": "L − λ_lo·I without one agent's row and column ≻ 0 (Cauchy interlacing)",
    }[enc.lower_method]
    upper = "λ_hi·I − L ≻ 0" if enc.upper_method == "shifted" else "Gershgorin: λM ≤ 2·max degree"
    return (
        f"{lower}, proved by Rump's verified floating-point Cholesky criterion (BIT 2006) on an integer "
        f"matrix exact in binary64; {upper}"
    )


def certify_spectrum(g: Graph, analysis: GraphAnalysis, enc: SpectralEnclosure, seconds: float) -> Certificate:
    """graph.spectrum: 0 < λ_lo < λ2 and λM ≤ λ_hi, exact."""
    ok = enc.lower is not None and enc.upper is not None
    witness: dict[str, Any] = {}
    if ok:
        assert enc.lower is not None and enc.upper is not None
        witness = enc.witness()
    return issue(
        ids.GRAPH_SPECTRUM,
        Status.PASS if ok else (Status.FAIL if not analysis.connected else Status.INCONCLUSIVE),
        exact=ok or not analysis.connected,
        method=_spectrum_method(enc),
        witness=witness,
        reason=""
        if ok
        else (
            "λ2 = 0: the graph is disconnected (graph.connected FAIL), so no λ_lo > 0 lies below it"
            if not analysis.connected
            else "an enclosure could not be proved" + (f" ({'; '.join(enc.notes[:3])})" if enc.notes else "")
        ),
        elapsed=seconds,
        info={
            "lambda2": analysis.algebraic_connectivity,
            "lambda_max": analysis.lambda_max,
            "rel_width": enc.rel_width,
        },
    )
