"""Rump's verified positive-definiteness criterion and the enclosures built on it.

The criterion is a proof only if it never accepts a matrix that is not positive
definite: these tests put it next to exact LDLᵀ on matrices at the edge (singular plus
or minus a hair) and on random graphs, and feed the checker a λ_lo just above λ2.
"""

from __future__ import annotations

from fractions import Fraction
from types import SimpleNamespace

import networkx as nx
import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, note, settings
from hypothesis import strategies as st
from strategies import connected_graphs, graph_of

from certify.analysis.graph import _extreme_eigenvalues, spectral_enclosure
from certify.trusted.common import rump
from certify.trusted.common.rules import enclosure
from certify.trusted.core.exact import from_rows
from certify.trusted.core.graph import Graph
from certify.trusted.core.proofs import is_positive_definite, lambda2_exceeds, lambda_max_at_most
from certify.trusted.core.rules import Context, Refused


def _path_laplacian(n: int) -> np.ndarray:
    L = np.zeros((n, n))
    for i in range(n - 1):
        L[i, i] += 1
        L[i + 1, i + 1] += 1
        L[i, i + 1] = L[i + 1, i] = -1
    return L


def _lambda2(g: Graph) -> float:
    lap = np.zeros((g.agents, g.agents))
    for i, r in enumerate(g.laplacian_rows()):
        for j, v in r.items():
            lap[i, j] = float(v)
    return float(np.linalg.eigvalsh(lap)[1])


def test_floating_point_environment_is_the_one_the_theorem_assumes():
    assert rump.floating_point_ok() is None


@pytest.mark.parametrize("n", [2, 5, 40, 300])
def test_a_singular_matrix_is_never_accepted_however_small_the_perturbation(n):
    """L of a path is singular; L − εI is indefinite and L + εI positive definite by a
    hair.  The criterion may refuse the second (its shift is larger than ε) but must
    refuse the first."""
    L = _path_laplacian(n)
    for e in (2.0**-20, 2.0**-40, 2.0**-52):
        assert not rump.positive_definite(sp.csc_matrix(L - e * np.eye(n)))[0]
    ok, why = rump.positive_definite(sp.csc_matrix(L + 2.0**-52 * np.eye(n)))
    assert not ok and why  # ε below the criterion's shift c ≈ 8n·u: refused, with a reason
    ok, why = rump.positive_definite(sp.csc_matrix(L + 1e-3 * np.eye(n)))
    assert ok, why


def test_the_shift_grows_with_the_envelope():
    """c is a sum over rows of (t_i + 3)·u·A_ii: a wider envelope costs more."""
    n = 50
    tri = sp.csc_matrix(_path_laplacian(n) + np.eye(n))
    full = sp.csc_matrix(np.ones((n, n)) + n * np.eye(n))
    assert rump.rump_shift(tri) < rump.rump_shift(full)
    assert rump.rump_shift(tri) > 0


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 7), st.data())
def test_criterion_agrees_with_exact_ldlt_on_small_integer_matrices(n, data):
    """Whatever the criterion accepts, exact LDLᵀ confirms (soundness)."""
    entries = data.draw(st.lists(st.integers(-4, 4), min_size=n * n, max_size=n * n))
    G = np.array(entries, dtype=float).reshape(n, n)
    A = G @ G.T + data.draw(st.integers(-3, 3)) * np.eye(n)
    note(repr(A))
    if not (np.diag(A) > 0).all():
        return
    ok, _ = rump.positive_definite(sp.csc_matrix(A))
    exact = is_positive_definite(from_rows([[Fraction(int(v)) for v in r] for r in A]))
    assert not ok or exact


@settings(max_examples=30, deadline=None)
@given(connected_graphs(min_agents=3, max_agents=12), st.sampled_from(["tree", "grounded"]))
def test_lambda2_bound_agrees_with_exact_inertia(nxg, method):
    """σ just below λ2 is proved (the criterion is useful) and σ just above is refused
    (it is sound); exact LDLᵀ is the referee."""
    g = graph_of(nxg)
    lam2 = _lambda2(g)
    root = rump.centre(g)
    below = Fraction(lam2 * (1 - 1e-2))
    above = Fraction(lam2 * (1 + 1e-6))
    ok_above, _ = rump.lambda2_above(g, above, method, root)
    assert not ok_above or lambda2_exceeds(g, above)
    if method == "tree":
        ok, why = rump.lambda2_above(g, below, method, root)
        assert ok, why
        assert lambda2_exceeds(g, below)


@settings(max_examples=30, deadline=None)
@given(connected_graphs(min_agents=3, max_agents=12))
def test_lambda_max_bound_agrees_with_exact_inertia(nxg):
    g = graph_of(nxg)
    lap = np.zeros((g.agents, g.agents))
    for i, r in enumerate(g.laplacian_rows()):
        for j, v in r.items():
            lap[i, j] = float(v)
    top = float(np.linalg.eigvalsh(lap)[-1])
    above, below = Fraction(top * (1 + 1e-3)), Fraction(top * (1 - 1e-6))
    ok, why = rump.lambda_max_below(g, above)
    assert ok, why
    assert lambda_max_at_most(g, above)
    assert not rump.lambda_max_below(g, below)[0]


def test_weighted_graph_is_scaled_to_integers_exactly():
    g = Graph(3, ((0, 1), (1, 2)), (Fraction(1, 3), Fraction(5, 7)))
    lam2 = _lambda2(g)
    assert rump.lambda2_above(g, Fraction(lam2 * 0.99), "tree")[0]
    assert not rump.lambda2_above(g, Fraction(lam2 * 1.000001), "tree")[0]


def test_grounding_needs_an_agent_of_the_graph():
    g = graph_of(nx.path_graph(4))
    assert rump.lambda2_above(g, Fraction(1, 10), "grounded", 7) == (False, "the grounded agent is not in the graph")


def test_centre_of_a_path_is_its_middle():
    g = graph_of(nx.path_graph(101))
    assert abs(rump.centre(g) - 50) <= 1


@pytest.mark.parametrize(
    ("name", "nxg"),
    [("random 3-regular", nx.random_regular_graph(3, 600, seed=1)), ("path", nx.path_graph(900))],
)
def test_big_graph_enclosure_is_tight_and_re_proved(name, nxg):
    """Above the exact limit the enclosure comes from the criterion: within 1 % of λ2
    where its shift allows, and the checker re-proves it; a λ_lo 0.1 % above the float
    λ2, or a method swapped, is refused."""
    g = graph_of(nxg)
    lam2, lam_max = _extreme_eigenvalues(g)
    assert lam2 == pytest.approx(_lambda2(g), rel=1e-6)
    enc = spectral_enclosure(g, lam2, lam_max)
    assert enc.lower is not None and enc.upper is not None, enc.notes
    assert enc.lower_method in ("tree", "grounded")
    assert 0.99 * lam2 < float(enc.lower) < lam2
    assert float(enc.upper) >= lam_max
    s = SimpleNamespace(graph=g, agents=g.agents)
    w = enc.witness()
    assert enclosure(s, w, Context(s, {})) == (enc.lower, enc.upper)  # type: ignore[arg-type]
    forged = {**w, "lambda_lo": str(Fraction(lam2 * 1.001))}
    with pytest.raises(Refused, match="not proved below λ2"):
        enclosure(s, forged, Context(s, {}))  # type: ignore[arg-type]
    with pytest.raises(Refused, match="lower_method"):
        enclosure(s, {**w, "lower_method": "trust me"}, Context(s, {}))  # type: ignore[arg-type]
    with pytest.raises(Refused, match="only up to"):  # no forged witness can ask for a huge exact elimination
        enclosure(s, {**w, "lower_method": "inertia"}, Context(s, {}))  # type: ignore[arg-type]
    low_hi = {**w, "lambda_hi": str(Fraction(lam_max * 0.999)), "upper_method": "shifted"}
    with pytest.raises(Refused, match="λ_hi"):
        enclosure(s, low_hi, Context(s, {}))  # type: ignore[arg-type]


def _spd(n: int = 6) -> sp.csc_matrix:
    return sp.csc_matrix(np.diag(np.full(n, 4.0)) + np.diag(np.full(n - 1, -1.0), 1) + np.diag(np.full(n - 1, -1.0), -1))


@pytest.mark.parametrize("failing_call", [1, 2, 3])
def test_the_environment_is_checked_after_loading_and_around_the_factorisation(monkeypatch, failing_call):
    """Three checks: once CHOLMOD, BLAS and OpenMP are loaded, immediately before the
    factorisation and immediately after it; a failure at any of them is no proof."""
    assert rump.positive_definite(_spd()) == (True, "")
    calls = {"n": 0}

    def env() -> str | None:
        calls["n"] += 1
        return "subnormal numbers are flushed to zero" if calls["n"] == failing_call else None

    monkeypatch.setattr(rump, "floating_point_ok", env)
    ok, why = rump.positive_definite(_spd())
    assert not ok and "flushed" in why and calls["n"] == failing_call


def test_the_factorisation_runs_on_one_thread(monkeypatch):
    from threadpoolctl import threadpool_info

    seen: list[int] = []
    real = rump.floating_point_ok

    def env() -> str | None:
        seen.extend(p["num_threads"] for p in threadpool_info())
        return real()

    monkeypatch.setattr(rump, "floating_point_ok", env)
    assert rump.positive_definite(_spd())[0]
    assert seen and set(seen) == {1}
