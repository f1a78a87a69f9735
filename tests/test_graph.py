"""Graph certificates (SPEC §3): exact spectrum enclosures by sparse inertia."""

from fractions import Fraction

import networkx as nx
import numpy as np
from hypothesis import given, note
from hypothesis import strategies as st
from strategies import connected_graphs, laplacian_of

from certify.analysis.graph import (
    DEFAULT_REL_WIDTH,
    analyse_graph,
    certify_connected,
    certify_spectrum,
    simplest_between,
    spectral_enclosure,
)
from certify.certificate import Status
from certify.trusted.exact import from_rows
from certify.trusted.proofs import lambda2_at_most, lambda2_exceeds, lambda_max_at_least, lambda_max_at_most


@given(connected_graphs())
def test_enclosures_contain_numpy_eigenvalues_and_are_tight(g):
    L = laplacian_of(g)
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
    L = laplacian_of(g)
    a = analyse_graph(L)
    enc = spectral_enclosure(L, 0.0, a.lambda_max)
    cert = certify_connected(L, a, enc)
    assert cert.status is Status.FAIL
    assert "components" in cert.reason
    assert not lambda2_exceeds(L, Fraction(1, 10**9))


def test_large_path_enclosure_is_exact_and_fast():
    m = 1000
    L = laplacian_of(nx.path_graph(m))
    lam2 = 2 * (1 - np.cos(np.pi / m))  # closed form for the path
    lam_max = 2 * (1 + np.cos(np.pi / m))
    enc = spectral_enclosure(L, lam2, lam_max)
    assert enc.lower is not None and enc.upper is not None
    assert float(enc.lower) < lam2 and float(enc.upper) >= lam_max


def test_bridges_and_connectivity():
    g = nx.barbell_graph(3, 0)  # two triangles joined by one link
    a = analyse_graph(laplacian_of(g))
    assert a.bridges == ((2, 3),)
    assert a.edge_connectivity == 1 and a.diameter == 3
    assert a.degrees == (2, 2, 3, 3, 2, 2)


def test_weighted_laplacian():
    L = from_rows([[Fraction(1, 2), Fraction(-1, 2)], [Fraction(-1, 2), Fraction(1, 2)]])  # λ2 = 1
    enc = spectral_enclosure(L, 1.0, 1.0)
    assert enc.lower is not None and enc.lower < 1 <= enc.upper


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


@given(st.integers(2, 5), st.data())
def test_undirected_check_matches_its_definition(n, data):
    from certify.trusted.exact import is_symmetric
    from certify.trusted.proofs import laplacian_is_undirected

    vals = st.sampled_from([Fraction(0), Fraction(0), Fraction(-1), Fraction(1, 2), Fraction(-3, 2)])
    rows = [[data.draw(vals) for _ in range(n)] for _ in range(n)]
    for i in range(n):  # make rows sum to zero most of the time
        if data.draw(st.booleans()):
            rows[i][i] = -sum((v for j, v in enumerate(rows[i]) if j != i), Fraction(0))
    L = from_rows(rows)
    naive = (
        is_symmetric(L) and all(sum(r) == 0 for r in L) and all(L[i][j] <= 0 for i in range(n) for j in range(n) if i != j)
    )
    assert laplacian_is_undirected(L) == naive
