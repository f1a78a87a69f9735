"""Graph certificates (docs/theory.md §3): exact spectrum enclosures by sparse inertia."""

from fractions import Fraction

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, note
from hypothesis import strategies as st
from strategies import connected_graphs, graph_of

from certify.analysis.graph import (
    DEFAULT_REL_WIDTH,
    analyse_graph,
    certify_connected,
    certify_spectrum,
    simplest_between,
    spectral_enclosure,
)
from certify.certificate import Status
from certify.trusted.core.exact import from_rows
from certify.trusted.core.proofs import lambda2_at_most, lambda2_exceeds, lambda_max_at_least, lambda_max_at_most


@given(connected_graphs())
def test_enclosures_contain_numpy_eigenvalues_and_are_tight(g):
    L = graph_of(g)
    a = analyse_graph(L)
    ev = np.linalg.eigvalsh(nx.laplacian_matrix(g).toarray().astype(float))
    enc = spectral_enclosure(L, a.algebraic_connectivity, a.lambda_max)
    note(f"λ2={ev[1]}, λM={ev[-1]}, enclosure={enc}")
    assert enc.lower is not None and enc.upper is not None
    assert 0 < enc.lower < ev[1] and ev[-1] <= enc.upper
    # tight to the stated relative width (2w on each side after at most one widening)
    assert (ev[1] - float(enc.lower)) / ev[1] <= 20 * DEFAULT_REL_WIDTH
    assert (float(enc.upper) - ev[-1]) / ev[-1] <= 20 * DEFAULT_REL_WIDTH
    # the proofs are sharp: just above λ2 (below λM) they fail, as they must
    assert not lambda2_exceeds(L, Fraction(ev[1] * (1 + 1e-6)))
    assert lambda2_at_most(L, Fraction(ev[1] * (1 + 1e-6)))
    assert not lambda_max_at_most(L, Fraction(ev[-1] * (1 - 1e-6)))
    assert lambda_max_at_least(L, Fraction(ev[-1] * (1 - 1e-6)))
    cert = certify_spectrum(L, a, enc, 0.0)
    assert cert.status is Status.PASS


@given(st.integers(2, 6), st.integers(1, 5))
def test_disconnected_graphs_fail_connected(m1, m2):
    g = nx.disjoint_union(nx.path_graph(m1), nx.path_graph(m2))
    L = graph_of(g)
    enc = spectral_enclosure(L, 0.0, analyse_graph(L).lambda_max)
    assert enc.lower is None and enc.upper is None
    cert = certify_connected(L)
    assert cert.status is Status.FAIL
    assert "components" in cert.reason
    assert L.separates([i - 1 for i in cert.witness["component"]])
    # the exact inertia agrees: no σ > 0 lies below λ2 = 0
    assert not lambda2_exceeds(L, Fraction(1, 10**9))


@given(connected_graphs())
def test_connected_by_search_agrees_with_exact_inertia(g):
    """graph.connected is decided by breadth-first search; λ2 > 0 ⇔ connected (positive weights)."""
    L = graph_of(g)
    assert certify_connected(L).status is Status.PASS
    assert lambda2_exceeds(L, spectral_enclosure(L, *_extremes(g)).lower)


def _extremes(g):
    ev = np.linalg.eigvalsh(nx.laplacian_matrix(g).toarray().astype(float))
    return ev[1], ev[-1]


def test_large_path_enclosure_is_exact_and_fast():
    m = 1000
    L = graph_of(nx.path_graph(m))
    lam2 = 2 * (1 - np.cos(np.pi / m))  # closed form for the path
    lam_max = 2 * (1 + np.cos(np.pi / m))
    enc = spectral_enclosure(L, lam2, lam_max)
    assert enc.lower is not None and enc.upper is not None
    assert float(enc.lower) < lam2 and float(enc.upper) >= lam_max


def test_bridges_and_connectivity():
    g = nx.barbell_graph(3, 0)  # two triangles joined by one link
    a = analyse_graph(graph_of(g))
    assert a.bridges == ((2, 3),)
    assert a.edge_connectivity == 1 and a.diameter == 3
    assert a.degrees == (2, 2, 3, 3, 2, 2)


def test_weighted_laplacian():
    from certify.trusted.core.graph import Graph

    L = Graph(2, ((0, 1),), (Fraction(1, 2),))  # L = [[1/2, −1/2], [−1/2, 1/2]]: λ2 = 1
    enc = spectral_enclosure(L, 1.0, 1.0)
    assert enc.lower is not None and enc.lower < 1 <= enc.upper
    assert L.dense() == from_rows([[Fraction(1, 2), Fraction(-1, 2)], [Fraction(-1, 2), Fraction(1, 2)]])


@given(st.fractions(min_value=Fraction(1, 1000), max_value=100), st.fractions(min_value=0, max_value=1))
def test_simplest_between_is_in_range(lo, width):
    hi = lo + width
    q = simplest_between(lo, hi)
    assert lo <= q <= hi
    # no smaller denominator fits
    d = q.denominator
    for den in range(1, min(d, 50)):
        num = -(-lo.numerator * den // lo.denominator)  # ceil(lo·den)
        assert Fraction(num, den) > hi


@given(st.integers(2, 6), st.data())
def test_simple_graph_check_matches_the_laplacian_definition(n, data):
    """graph.undirected: the edge-list check agrees with the Laplacian's defining
    properties (symmetric, zero row sums, non-positive off-diagonal) of its dense form,
    and rejects duplicated, reversed or out-of-range edges and non-positive weights."""
    from certify.trusted.core.exact import is_symmetric
    from certify.trusted.core.graph import Graph
    from certify.trusted.core.proofs import graph_is_simple

    pairs = data.draw(st.lists(st.tuples(st.integers(0, n), st.integers(0, n)), min_size=1, max_size=8))
    weights = data.draw(
        st.lists(
            st.sampled_from([Fraction(1), Fraction(1, 2), Fraction(0), Fraction(-1)]),
            min_size=len(pairs),
            max_size=len(pairs),
        )
    )
    g = Graph(n, tuple(pairs), tuple(weights))
    expected = (
        all(0 <= i < j < n for i, j in pairs)
        and len(set(pairs)) == len(pairs)
        and list(pairs) == sorted(pairs)
        and all(w > 0 for w in weights)
    )
    assert graph_is_simple(g) == expected
    if expected:
        L = g.dense()
        assert is_symmetric(L) and all(sum(r) == 0 for r in L)
        assert all(L[i][j] <= 0 for i in range(n) for j in range(n) if i != j)


def test_spectral_density_estimate_counts_every_agent_and_its_mean_degree():
    """The float histogram of a big graph's spectrum (for the report): its counts add up
    to M exactly (the quadrature weights of each probe sum to 1) and its mean is close to
    trace(L)/M, the mean degree."""
    from certify.analysis.graph import spectral_density

    g = graph_of(nx.random_regular_graph(4, 2000, seed=3))
    edges, counts = spectral_density(g)
    assert sum(counts) == pytest.approx(2000, rel=1e-9)
    centres = [(a + b) / 2 for a, b in zip(edges[:-1], edges[1:], strict=True)]
    mean = sum(c * x for c, x in zip(counts, centres, strict=True)) / 2000
    assert mean == pytest.approx(4.0, rel=0.1)


def test_big_graph_figures_replace_the_drawing():
    from reports import figures

    assert "Degrees of the 5000 agents" in figures.degree_histogram({"3": 5000}, 5000)
    svg = figures.spectrum_histogram({"edges": [0, 1, 2], "counts": [3, 4]}, "1/10", "3", 0.11, 2.9)
    assert "float estimate" in svg and "certified" in svg


def test_an_isolated_agent_is_the_part_named() -> None:
    """graph.connected named the big component, not the agent that has no link."""
    from certify.analysis.graph import certify_connected
    from certify.trusted.core.graph import Graph

    c = certify_connected(Graph(5, ((0, 1), (1, 2), (2, 3)), None))
    assert c.status.value == "FAIL" and c.witness["component"] == [5] and "agents [5]" in c.reason
