"""Graph analysis (networkx) and the graph certificates of SPEC §3.

graph.undirected and graph.connected are decided exactly; graph.spectrum gives rational
enclosures 0 < λ_lo < λ2 and λM ≤ λ_hi proved by sparse exact inertia (Sylvester's law).
Float eigenvalues only choose where to look.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import networkx as nx
import numpy as np

from certify.certificate import Certificate, Status, Timer
from certify.trusted.exact import Matrix, format_rational
from certify.trusted.proofs import (
    lambda2_exceeds,
    lambda_max_at_most,
    laplacian_is_undirected,
    separates,
)

__all__ = [
    "GraphAnalysis",
    "SpectralEnclosure",
    "analyse_graph",
    "laplacian_to_graph",
    "simplest_between",
    "spectral_enclosure",
    "certify_undirected",
    "certify_connected",
    "certify_spectrum",
    "DEFAULT_REL_WIDTH",
]

DEFAULT_REL_WIDTH = 1e-6
"""Target relative width of the spectral enclosures: λ_lo ∈ [λ2(1−2w), λ2(1−w)]."""


def laplacian_to_graph(L: Matrix) -> nx.Graph:
    """The weighted undirected graph of a Laplacian (nodes 0..M−1, weight = −L_ij)."""
    g = nx.Graph()
    g.add_nodes_from(range(len(L)))
    for i, row in enumerate(L):
        for j in range(i + 1, len(row)):
            if row[j] != 0:
                g.add_edge(i, j, weight=float(-row[j]))
    return g


@dataclass(frozen=True, slots=True)
class GraphAnalysis:
    """What a user wants to know about the network (floats are for reading only)."""

    agents: int
    edges: tuple[tuple[int, int], ...]
    degrees: tuple[int, ...]
    components: tuple[tuple[int, ...], ...]
    diameter: int | None
    edge_connectivity: int
    bridges: tuple[tuple[int, int], ...]
    eigenvalues: tuple[float, ...]

    @property
    def connected(self) -> bool:
        """One component."""
        return len(self.components) == 1

    @property
    def algebraic_connectivity(self) -> float:
        """λ2 in floating point."""
        return self.eigenvalues[1]

    @property
    def lambda_max(self) -> float:
        """λM in floating point."""
        return self.eigenvalues[-1]

    def to_json(self) -> dict[str, Any]:
        """Bundle form (1-based agent labels, as in scenario files)."""
        return {
            "agents": self.agents,
            "edges": [[i + 1, j + 1] for i, j in self.edges],
            "degrees": list(self.degrees),
            "components": [[i + 1 for i in c] for c in self.components],
            "connected": self.connected,
            "diameter": self.diameter,
            "edge_connectivity": self.edge_connectivity,
            "bridges": [[i + 1, j + 1] for i, j in self.bridges],
            "eigenvalues": list(self.eigenvalues),
            "algebraic_connectivity": self.algebraic_connectivity,
            "lambda_max": self.lambda_max,
        }


def analyse_graph(L: Matrix) -> GraphAnalysis:
    """Degrees, components, diameter, edge connectivity, bridges and the float spectrum."""
    g = laplacian_to_graph(L)
    comps = tuple(sorted(tuple(sorted(c)) for c in nx.connected_components(g)))
    connected = len(comps) == 1
    lap = np.array([[float(v) for v in r] for r in L])
    eig = np.linalg.eigvalsh(lap)
    return GraphAnalysis(
        agents=len(L),
        edges=tuple(sorted((min(e), max(e)) for e in g.edges)),
        degrees=tuple(int(d) for _, d in sorted(g.degree)),
        components=comps,
        diameter=nx.diameter(g) if connected else None,
        edge_connectivity=nx.edge_connectivity(g) if connected else 0,
        bridges=tuple(sorted((min(e), max(e)) for e in nx.bridges(g))),
        eigenvalues=tuple(float(v) for v in eig),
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


def spectral_enclosure(L: Matrix, lam2: float, lam_max: float, *, rel_width: float = DEFAULT_REL_WIDTH) -> SpectralEnclosure:
    """Rational λ_lo just below λ2 and λ_hi just above λM, each proved by exact inertia.

    The float estimates place the candidates; when a float estimate is off by more than
    the width, the proof fails and the width grows tenfold (up to 5 times).
    """
    lower = upper = None
    attempts = 0
    w = rel_width
    if lam2 > 0:
        for _ in range(6):
            attempts += 1
            cand = simplest_between(Fraction(lam2 * (1 - 2 * w)), Fraction(lam2 * (1 - w)))
            if lambda2_exceeds(L, cand):
                lower = cand
                break
            w *= 10
    w_hi = rel_width
    for _ in range(6):
        attempts += 1
        cand = simplest_between(Fraction(lam_max * (1 + w_hi)), Fraction(lam_max * (1 + 2 * w_hi)))
        if lambda_max_at_most(L, cand):
            upper = cand
            break
        w_hi *= 10
    return SpectralEnclosure(lower, upper, max(w, w_hi), attempts)


def certify_undirected(L: Matrix) -> Certificate:
    """graph.undirected (exact; the scenario loader already rejects other matrices)."""
    with Timer() as t:
        ok = laplacian_is_undirected(L)
    return Certificate(
        id="graph.undirected",
        title="Undirected simple graph",
        statement="L = Lᵀ, L·1 = 0, L_ij ≤ 0 for i ≠ j",
        status=Status.PASS if ok else Status.FAIL,
        method="exact rational comparison of the Laplacian entries",
        witness={},
        reason="" if ok else "L is not a symmetric Laplacian",
        elapsed=t.seconds,
    )


def certify_connected(L: Matrix, analysis: GraphAnalysis, enc: SpectralEnclosure) -> Certificate:
    """graph.connected: λ2 > 0, proved by inertia of L − σI for 0 < σ (or refuted by a
    separating agent set)."""
    with Timer() as t:
        if not analysis.connected:
            part = analysis.components[0]
            assert separates(L, part)
            return Certificate(
                id="graph.connected",
                title="Connected graph",
                statement="λ2(L) > 0",
                status=Status.FAIL,
                margin=0.0,
                method="a component S with no link to the rest: 1_S − |S|/M·1 ∈ ker L, so λ2 = 0",
                witness={"component": [i + 1 for i in part]},
                reason=(
                    f"the graph has {len(analysis.components)} components; agents "
                    f"{[i + 1 for i in part]} have no link to the others, so consensus is impossible"
                ),
                elapsed=t.seconds,
            )
        ok = enc.lower is not None
    return Certificate(
        id="graph.connected",
        title="Connected graph",
        statement="λ2(L) > 0",
        status=Status.PASS if ok else Status.INCONCLUSIVE,
        margin=float(enc.lower) if enc.lower is not None else None,
        method="exact sparse LDLᵀ: L − σI has exactly one negative and no zero eigenvalue, so λ2 > σ > 0",
        witness={"sigma": format_rational(enc.lower)} if enc.lower is not None else {},
        depends_on=("graph.undirected",),
        reason="" if ok else "no σ > 0 with a proved inertia was found",
        elapsed=t.seconds,
    )


def certify_spectrum(L: Matrix, analysis: GraphAnalysis, enc: SpectralEnclosure, seconds: float) -> Certificate:
    """graph.spectrum: 0 < λ_lo < λ2 and λM ≤ λ_hi, exact."""
    ok = enc.lower is not None and enc.upper is not None
    witness: dict[str, Any] = {}
    if enc.lower is not None:
        witness["lambda_lo"] = format_rational(enc.lower)
    if enc.upper is not None:
        witness["lambda_hi"] = format_rational(enc.upper)
    return Certificate(
        id="graph.spectrum",
        title="Laplacian spectrum enclosure",
        statement="0 < λ_lo < λ2 and λM ≤ λ_hi",
        status=Status.PASS if ok else (Status.FAIL if not analysis.connected else Status.INCONCLUSIVE),
        margin=float(enc.lower) if enc.lower is not None else None,
        method="Sylvester inertia of L − λ_lo·I and λ_hi·I − L by exact sparse LDLᵀ (minimum-degree order)",
        witness=witness,
        depends_on=("graph.connected",),
        reason=""
        if ok
        else ("λ2 = 0: the graph is disconnected" if not analysis.connected else "an enclosure could not be proved"),
        elapsed=seconds,
        info={
            "lambda2": analysis.algebraic_connectivity,
            "lambda_max": analysis.lambda_max,
            "rel_width": enc.rel_width,
        },
    )
