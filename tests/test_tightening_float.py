"""The tube tightening in binary64 with rigorous error bounds (docs/theory.md §12.4):
upper bounds of the exact supports, bit-reproducible, never a FAIL; and the tube scheme
certified on a graph beyond the exact size."""

from __future__ import annotations

import copy
import json
from fractions import Fraction

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from certify.bundle import make_bundle
from certify.campaigns.strategies import connected_graphs
from certify.certificate import Status, Verdict
from certify.input.examples import example_text
from certify.input.scenario import scenario_from_dict
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.checker import check_bundle
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.jsonio import certificates_sha256
from certify.trusted.core.scenario import scenario_sha256
from certify.trusted.tube.tightening import state_increments, support_increments


def _doc(edges, M, w="0.003", horizon=8, terminal=None, u=None):
    import tomllib

    doc = tomllib.loads(example_text("oscillators"))
    doc["graph"] = {"edges": [[a + 1, b + 1] for a, b in edges], "agents": M}
    doc["bounds"]["w_inf"] = w
    if u is not None:
        doc["bounds"]["u_inf"] = u
    doc["mpc"]["horizon"] = horizon
    if terminal:
        doc["mpc"]["terminal"] = terminal
    base = [[-0.8, 1.1], [1.2, -0.8], [-0.9, -1.4], [-1.2, 0.4]]
    doc["initial"] = {"x0": [[f"{v * 10 * float(w):.3g}" for v in base[i % 4]] for i in range(M)]}
    return doc


@settings(max_examples=20, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    connected_graphs(min_agents=2, max_agents=7),
    st.lists(st.integers(-900, -10), min_size=2, max_size=2),
    st.integers(1, 25),
)
def test_float_bounds_dominate_the_exact_supports_and_repeat_bit_for_bit(g, k, steps):
    """Safe always; tight (within 10⁻⁶ relative) for a gain whose disagreement modes
    A + λBK are Schur, the only gains the tube uses (gain.riccati proves it): with an
    unstable mode Φˢ grows and its rigorous error bound with it, while the exact sums
    cancel (found by Hypothesis: K = (−0.121, −0.305), 25 steps, 100 % excess)."""
    s = scenario_from_dict(_doc(sorted(g.edges()), g.number_of_nodes()))
    K = ((Fraction(k[0], 1000), Fraction(k[1], 1000)),)
    A, BK = np.array(s.A, dtype=float), np.array(s.B, dtype=float) @ np.array(K, dtype=float)
    lams = np.linalg.eigvalsh(nx.laplacian_matrix(g).toarray().astype(float))[1:]
    schur = all(max(abs(np.linalg.eigvals(A + lam * BK))) < 0.999 for lam in lams)
    exact = support_increments(s, K, steps)
    upper = support_increments(s, K, steps, floats=True)
    assert len(upper) == len(exact)
    excess = total = Fraction(0)
    for row_u, row_e in zip(upper, exact, strict=True):
        for u, e in zip(row_u, row_e, strict=True):
            assert u >= e
            excess, total = excess + (u - e), total + e
    if schur:
        assert excess <= Fraction(1, 10**6) * total + Fraction(1, 10**200)  # the sums σ_t are tight, not just safe
    assert support_increments(s, K, steps, floats=True) == upper


def test_where_the_float_path_does_not_apply_it_says_so_instead_of_falling_back():
    """A weighted graph: the float bounds refuse (ValueError) rather than hand a big problem
    to the exact propagation; the reader refuses such a tube scenario beyond 400 states."""
    doc = _doc([(0, 1), (1, 2)], 3)
    doc["graph"]["weights"] = ["1/2", "3"]
    s = scenario_from_dict(doc)
    K = ((Fraction(-3, 10), Fraction(-1, 2)),)
    with pytest.raises(ValueError, match="weighted"):
        support_increments(s, K, 6, floats=True)
    big = _doc(_cubic(210), 210, w="0.0005", horizon=40, terminal="ellipsoid", u="1")
    big["graph"]["weights"] = ["2"] * len(big["graph"]["edges"])
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(big)
    assert err.value.field == "graph" and "weighted" in str(err.value)


def _cubic(M: int) -> list[tuple[int, int]]:
    return sorted(nx.random_regular_graph(3, M, seed=1).edges())


@pytest.fixture(scope="module")
def beyond_exact():
    """210 oscillators (420 states, beyond the exact tightening) on a 3-regular graph."""
    return run_certificates(scenario_from_dict(_doc(_cubic(210), 210, w="0.0005", horizon=40, terminal="ellipsoid", u="1")))


def test_beyond_the_exact_size_the_ellipsoid_certifies_and_checks(beyond_exact):
    r = beyond_exact
    c = {x.id: x for x in r.certificates}
    assert "binary64" in c["tube.tightened_inputs"].method
    assert r.verdict is Verdict.CERTIFIED, {k: v.reason for k, v in c.items() if v.status is not Status.PASS}
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert all(f.ok for f in check_bundle(b))
    forged = copy.deepcopy(b)
    cert = next(x for x in forged["certificates"] if x["id"] == "tube.tightened_inputs")
    cert["witness"]["min_bounds"][5] = str(Fraction(cert["witness"]["min_bounds"][5]) + Fraction(1, 10**9))
    forged["certificates_sha256"] = certificates_sha256(forged["certificates"])
    forged["scenario_sha256"] = scenario_sha256(forged["scenario"])
    assert any(not f.ok and f.subject == "tube.tightened_inputs" for f in check_bundle(forged))


def test_upper_bounds_prove_no_fail():
    """A disturbance too large for the tightening: exactly that would be a FAIL; from upper
    bounds it is INCONCLUSIVE, and a bundle that claims FAIL is refused."""
    r = run_certificates(scenario_from_dict(_doc(_cubic(210), 210, w="0.05", horizon=40, terminal="ellipsoid", u="1")))
    c = {x.id: x for x in r.certificates}["tube.tightened_inputs"]
    assert c.status is Status.INCONCLUSIVE and "upper bounds prove no FAIL" in c.reason
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert all(f.ok for f in check_bundle(b))
    cert = next(x for x in b["certificates"] if x["id"] == "tube.tightened_inputs")
    cert.update(status="FAIL", exact=True, margin=-1.0, witness={"min_bounds": ["-1"]})
    b["verdict"] = "NOT CERTIFIED"
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert any(not f.ok and f.subject == "tube.tightened_inputs" for f in check_bundle(b))


@settings(max_examples=20, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    connected_graphs(min_agents=2, max_agents=7),
    st.lists(st.integers(-900, -10), min_size=2, max_size=2),
    st.integers(1, 25),
    st.sampled_from(["edges", "all"]),
)
def test_float_pair_bounds_dominate_the_exact_state_supports(g, k, steps, pairs):
    """Theorem S's τ at scale: the binary64 bounds of every pair's support are upper bounds
    of the exact ones, tight, and repeat bit for bit."""
    doc = _doc(sorted(g.edges()), g.number_of_nodes())
    doc["bounds"].update(relative_inf=["1/2", "2/5"], relative_pairs=pairs)
    s = scenario_from_dict(doc)
    K = ((Fraction(k[0], 1000), Fraction(k[1], 1000)),)
    exact = state_increments(s, K, steps)
    upper = state_increments(s, K, steps, floats=True)
    assert len(upper) == len(exact) == steps and len(exact[0]) == len(s.state_pairs) * 4
    excess = total = Fraction(0)
    for row_u, row_e in zip(upper, exact, strict=True):
        for u, e in zip(row_u, row_e, strict=True):
            assert u >= e
            excess, total = excess + (u - e), total + e
    assert excess <= Fraction(1, 10**6) * total + Fraction(1, 10**200)
    assert state_increments(s, K, steps, floats=True) == upper


def _spaced(bound: str) -> dict:
    doc = _doc(_cubic(210), 210, w="0.0005", horizon=40, terminal="ellipsoid", u="1")
    doc["bounds"]["relative_inf"] = bound
    return doc


def test_beyond_the_exact_size_a_relative_bound_certifies_and_checks():
    """210 oscillators with a bound on every neighbour pair: τ from the float bounds, PASS
    re-derived by the checker, a forged τ_N caught."""
    r = run_certificates(scenario_from_dict(_spaced("0.2")))
    c = {x.id: x for x in r.certificates}
    assert "binary64" in c["tube.tightened_states"].method
    assert r.verdict is Verdict.CERTIFIED, {k: v.reason for k, v in c.items() if v.status is not Status.PASS}
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert all(f.ok for f in check_bundle(b))
    cert = next(x for x in b["certificates"] if x["id"] == "tube.tightened_states")
    cert["witness"]["tau_N"] = str(Fraction(cert["witness"]["tau_N"]) * Fraction(999, 1000))
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert any(not f.ok and f.subject == "tube.tightened_states" for f in check_bundle(b))


def test_upper_bounds_of_the_state_tightening_prove_no_fail():
    """A relative bound the disturbance's reach fills: INCONCLUSIVE from upper bounds, and a
    bundle that claims FAIL is refused."""
    r = run_certificates(scenario_from_dict(_spaced("0.0001")))
    c = {x.id: x for x in r.certificates}["tube.tightened_states"]
    assert c.status is Status.INCONCLUSIVE and "upper bounds prove no FAIL" in c.reason
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert all(f.ok for f in check_bundle(b))
    cert = next(x for x in b["certificates"] if x["id"] == "tube.tightened_states")
    cert.update(status="FAIL", exact=True, margin=-1.0, witness={"pair": [1, 2], "row": 1, "step": 1})
    b["verdict"] = "NOT CERTIFIED"
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert any(not f.ok and f.subject == "tube.tightened_states" for f in check_bundle(b))
