"""The members of a failure family proved as downdates of the scenario's graph
(docs/theory.md §13.2, Proposition 13.2a): sound against the members' own exact proofs,
complete where a member's λ2 clears σ, and the same network.spectrum as before."""

from __future__ import annotations

import itertools
from fractions import Fraction

import networkx as nx
import numpy as np
import pytest
from hypothesis import event, given
from hypothesis import strategies as st
from strategies import connected_graphs

from certify.certificate import Status
from certify.trusted.common.downdate import prepare
from certify.trusted.core.graph import Graph
from certify.trusted.core.network import Failures, Network, member_graph
from certify.trusted.core.proofs import lambda2_exceeds


def _dense(h: Graph) -> np.ndarray:
    return np.array([[float(v) for v in r] for r in h.dense()])


def _lambda2(h: Graph) -> float:
    return float(np.linalg.eigvalsh(_dense(h))[1])


def _weighted(nxg: nx.Graph, weights: list[Fraction]) -> Graph:
    idx = {v: i for i, v in enumerate(sorted(nxg.nodes))}
    edges = sorted((min(idx[a], idx[b]), max(idx[a], idx[b])) for a, b in nxg.edges)
    ws = tuple(weights[k % len(weights)] for k in range(len(edges)))
    return Graph(len(idx), tuple(edges), None if all(w == 1 for w in ws) else ws)


@given(
    connected_graphs(min_agents=4, max_agents=9),
    st.lists(st.fractions(Fraction(1, 4), Fraction(3), max_denominator=4), min_size=1, max_size=4),
    st.integers(1, 2),
    st.floats(0.0, 1.0),
)
def test_a_downdate_proves_only_members_whose_own_proof_holds(nxg, weights, k, q) -> None:
    """Soundness, with every member: when the downdate test proves λ2(L_F) > σ, so does the
    member's own exact inertia; and a member whose float λ2 clears σ by 1 % is proved (the
    test loses only ‖R‖²/μ).  σ is a quantile of the members' λ2, so both kinds occur."""
    g = _weighted(nxg, weights)
    labels = [c for r in range(1, k + 1) for c in itertools.combinations(range(len(g.edges)), r)]
    lam = [_lambda2(member_graph(g, c)) for c in labels]
    sigma = Fraction(float(np.quantile(lam, q)) * 0.999).limit_denominator(10**6)
    if sigma <= 0 or not lambda2_exceeds(g, sigma):
        event("σ not below λ2(G)")
        return
    dd = prepare(g, sigma, "inertia", keep=k > 1)
    if dd is None:  # λ2(G) − σ too small to place μ: the caller proves each member itself
        event("no μ")
        return
    event("tested")
    for c, lam_c in zip(labels, lam, strict=True):
        proved = dd.proves(c)
        if proved:
            assert lambda2_exceeds(member_graph(g, c), sigma), (c, sigma)
        if lam_c > float(sigma) * 1.01:
            assert proved, (c, lam_c, float(sigma))


def test_a_sigma_at_the_graphs_own_lambda2_sets_nothing_up() -> None:
    """The downdate needs λ2(L_G) > σ + μ proved: σ just above λ2(G) gives no test (and no
    member is passed on its strength)."""
    g = Graph(6, tuple((i, (i + 1) % 6) if i < 5 else (0, 5) for i in range(6)))
    g = Graph(6, tuple(sorted(g.edges)))
    lam = _lambda2(g)  # 1 for the cycle of 6
    assert prepare(g, Fraction(lam) + Fraction(1, 10**6), "inertia") is None
    assert prepare(g, Fraction(lam) * Fraction(99, 100), "inertia") is not None


def test_a_failed_link_that_cuts_the_graph_is_never_proved() -> None:
    """A bridge: its member is disconnected (λ2 = 0), and S = 1/w − b_eᵀA⁻¹b_e is then
    negative for every σ > 0, so the test cannot pass it."""
    nxg = nx.barbell_graph(4, 0)  # two K4 joined by one bridge
    g = _weighted(nxg, [Fraction(1)])
    bridge = next(e for e, (a, b) in enumerate(g.edges) if (a < 4) != (b < 4))
    dd = prepare(g, Fraction(1, 1000), "inertia")
    assert dd is not None and not dd.proves((bridge,))
    assert all(dd.proves((e,)) for e in range(len(g.edges)) if e != bridge)


@pytest.mark.parametrize("method", ["inertia", "tree"])
def test_network_spectrum_is_the_same_with_and_without_the_downdate(monkeypatch, method) -> None:
    """The certificate's λ_lo and method are unchanged when the downdate test is switched
    off (every member then proved on its own), and the checker's proof agrees."""
    from certify.analysis.graph import analyse_graph, spectral_enclosure
    from certify.analysis.network import certify_network_connected, certify_network_spectrum
    from certify.trusted.common import members

    M = 30 if method == "inertia" else 210
    g0 = nx.random_regular_graph(3, M, seed=5)
    g = Graph(M, tuple(sorted((min(a, b), max(a, b)) for a, b in g0.edges())))
    net = Network(Failures(1), "arbitrary")
    a = analyse_graph(g)
    enc = spectral_enclosure(g, a.algebraic_connectivity, a.lambda_max)
    conn = certify_network_connected(g, net).status is Status.PASS
    with_dd, _ = certify_network_spectrum(g, net, enc, conn)
    monkeypatch.setattr(members, "prepare", lambda *a, **k: None)
    without, _ = certify_network_spectrum(g, net, enc, conn)
    assert with_dd.status is Status.PASS and with_dd.witness == without.witness
    assert with_dd.witness["lower_method"] == method


def test_the_members_float_lambda2_by_the_secular_equation_matches_each_eigenvalue_problem() -> None:
    """The producer's λ2 of every single-failure member, from one eigendecomposition of L_G
    (interlacing and the secular equation), equals each member's own dense eigenvalue."""
    from certify.analysis.network import _secular_lambda2

    g0 = nx.random_regular_graph(3, 40, seed=7)
    nxg = nx.Graph(g0)
    g = _weighted(nxg, [Fraction(1), Fraction(1, 2), Fraction(5, 2)])
    fam = Failures(1)
    labels = list(fam.labels(g))
    got = _secular_lambda2(g, fam, labels)
    assert got is not None
    want = [_lambda2(member_graph(g, c)) for c in labels]
    assert np.allclose(got, want, rtol=1e-9, atol=1e-12)
    assert _secular_lambda2(g, Failures(2), list(Failures(2).labels(g))) is None


def test_a_sigma_beyond_binary64_falls_back_to_each_members_own_proof() -> None:
    """A forged λ_lo of 10⁴⁰⁰ has no float guess: no downdate is set up (no overflow
    escapes), and the members' own proofs refuse it."""
    from certify.trusted.common.members import prove_lower

    g = Graph(6, tuple(sorted((i, (i + 1) % 6) if i < 5 else (0, 5) for i in range(6))))
    huge = Fraction(10**400)
    assert prepare(g, huge, "inertia") is None and prepare(g, huge, "tree") is None
    assert prove_lower(g, Failures(1), huge, "inertia") is not None
