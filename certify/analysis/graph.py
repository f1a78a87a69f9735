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
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import networkx as nx
import numpy as np

from certify.certificate import Certificate, Status, Timer
from certify.trusted.exact import format_rational
from certify.trusted.graphs import Graph
from certify.trusted.proofs import graph_is_simple, lambda2_exceeds, lambda_max_at_most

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
        }


def sparse_laplacian(g: Graph) -> Any:
    import scipy.sparse as sp

    rows, cols, vals = [], [], []
    for i, r in enumerate(g.laplacian_rows()):
        for j, v in r.items():
            rows.append(i)
            cols.append(j)
            vals.append(float(v))
    return sp.csc_matrix((vals, (rows, cols)), shape=(g.agents, g.agents))


def _extreme_eigenvalues(g: Graph) -> tuple[float, float]:
    """λ2 and λM of a connected graph by a sparse eigensolver (shift-invert near 0)."""
    from scipy.sparse.linalg import eigsh

    L = sparse_laplacian(g)
    dmax = float(max(g.degrees))
    lam_max = float(eigsh(L, k=1, which="LA", return_eigenvectors=False, tol=1e-12)[0])
    sigma = -1e-6 * max(dmax, 1.0)
    small = np.sort(eigsh(L, k=2, sigma=sigma, which="LM", return_eigenvectors=False, tol=1e-14))
    return float(small[1]), lam_max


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
    """Proved bounds 0 < lower < λ2 and λM ≤ upper (``None`` when not proved)."""

    lower: Fraction | None
    upper: Fraction | None
    rel_width: float
    attempts: int


def spectral_enclosure(g: Graph, lam2: float, lam_max: float, *, rel_width: float = DEFAULT_REL_WIDTH) -> SpectralEnclosure:
    """Rational λ_lo just below λ2 and λ_hi just above λM, each proved by exact inertia.

    The float estimates place the candidates; when a float estimate is off by more than
    the width, the proof fails and the width grows tenfold (up to 5 times).  A graph
    without a positive λ2 (disconnected) gets no enclosure.
    """
    lower = upper = None
    attempts = 0
    w = rel_width
    if not (lam2 > 0 and lam_max > 0 and g.is_connected):
        return SpectralEnclosure(None, None, rel_width, 0)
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
    return Certificate(
        id="graph.undirected",
        title="Undirected simple graph",
        statement="L = Lᵀ, L·1 = 0, L_ij ≤ 0 for i ≠ j",
        status=Status.PASS if ok else Status.FAIL,
        method="exact: every edge {i, j} once with i < j and a positive weight, so L = D − W has these properties",
        witness={},
        reason="" if ok else "the edge list is not a simple undirected graph with positive weights",
        elapsed=t.seconds,
    )


def certify_connected(g: Graph) -> Certificate:
    """graph.connected: λ2 > 0, decided by breadth-first search (for positive weights the
    kernel of L is spanned by the components' indicator vectors), refuted by a component
    with no link to the rest."""
    base: dict[str, Any] = dict(id="graph.connected", title="Connected graph", statement="λ2(L) > 0")
    with Timer() as t:
        comps = g.components
    if len(comps) > 1:
        part = comps[0]
        assert g.separates(part)
        shown = [i + 1 for i in part[:20]] + (["…"] if len(part) > 20 else [])
        return Certificate(
            status=Status.FAIL,
            method="a component S with no link to the rest: 1_S − |S|/M·1 ∈ ker L, so λ2 = 0",
            witness={"component": [i + 1 for i in part]},
            reason=(
                f"the graph has {len(comps)} components; agents {shown} have no link to the others, "
                "so consensus is impossible"
            ),
            elapsed=t.seconds,
            **base,
        )
    return Certificate(
        status=Status.PASS,
        method="breadth-first search reaches every agent; xᵀLx = Σ_ij w_ij(x_i − x_j)² with w > 0 vanishes only on "
        "vectors constant on each component, so λ2 > 0",
        witness={},
        elapsed=t.seconds,
        **base,
    )


def certify_spectrum(g: Graph, analysis: GraphAnalysis, enc: SpectralEnclosure, seconds: float) -> Certificate:
    """graph.spectrum: 0 < λ_lo < λ2 and λM ≤ λ_hi, exact."""
    ok = enc.lower is not None and enc.upper is not None
    witness: dict[str, Any] = {}
    if ok:
        assert enc.lower is not None and enc.upper is not None
        witness = {"lambda_lo": format_rational(enc.lower), "lambda_hi": format_rational(enc.upper)}
    return Certificate(
        id="graph.spectrum",
        title="Laplacian spectrum enclosure",
        statement="0 < λ_lo < λ2 and λM ≤ λ_hi",
        status=Status.PASS if ok else (Status.FAIL if not analysis.connected else Status.INCONCLUSIVE),
        exact=ok or not analysis.connected,
        method="Sylvester inertia of L − λ_lo·I and λ_hi·I − L by exact sparse LDLᵀ (minimum-degree order)",
        witness=witness,
        reason=""
        if ok
        else (
            "λ2 = 0: the graph is disconnected (graph.connected FAIL), so no λ_lo > 0 lies below it"
            if not analysis.connected
            else "an enclosure could not be proved"
        ),
        elapsed=seconds,
        info={
            "lambda2": analysis.algebraic_connectivity,
            "lambda_max": analysis.lambda_max,
            "rel_width": enc.rel_width,
        },
    )
