"""The gain certificate (docs/theory.md §4), reproduced where the thesis is right and refuted
where it is wrong (Table 2.1, docs/theory.md §9.1, §9.2, §9.6)."""

from fractions import Fraction

import numpy as np
import pytest
import scipy.linalg
from hypothesis import assume, given, note
from hypothesis import strategies as st
from strategies import connected_graphs, laplacian_of, matrices

from certify.analysis.gain import certify_gain
from certify.analysis.graph import analyse_graph, spectral_enclosure
from certify.certificate import Status
from certify.design.tube import design_gain
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario, scenario_from_dict
from certify.pipeline import run_certificates
from certify.trusted.core.exact import from_rows, identity
from certify.trusted.core.proofs import is_controllable


def _by_id(result):
    return {c.id: c for c in result.certificates}


def test_dare_special_case_matches_scipy():
    """With λ2 = λM (γ = 1) the modified equation is the DARE with weight λM·Q + εI."""
    A = np.array([[0.0, 1.0], [-1.0, 0.0]])
    B = np.array([[0.5], [0.5]])
    Q, R, eps, lam = np.diag([2.0, 1.0]), np.eye(1), 1e-3, 2.0
    d = design_gain(A, B, Q, R, eps, lam, lam)
    ref = scipy.linalg.solve_discrete_are(A, B, lam * Q + eps * np.eye(2), R)
    assert d.gamma == pytest.approx(1.0)
    assert np.allclose(d.P, ref, rtol=1e-9, atol=1e-9)


def test_designed_oscillator_gain_solves_the_modified_riccati_equation():
    """Thesis §2.6 / docs/theory.md §4 with the corrected sign: residual ≤ 1e-10·‖P‖."""
    s = loads_scenario(example_text("oscillators"))
    ev = np.linalg.eigvalsh(np.array(s.laplacian, dtype=float))
    lam2, lamM = ev[1], ev[-1]
    A, B = np.array(s.A, dtype=float), np.array(s.B, dtype=float)
    Q, R = np.array(s.Q, dtype=float), np.array(s.R, dtype=float)
    d = design_gain(A, B, Q, R, 1e-3, lam2, lamM)
    S = R + B.T @ d.P @ B
    X = A.T @ d.P @ B @ np.linalg.solve(S, B.T @ d.P @ A)
    res = A.T @ d.P @ A - d.P + lamM * Q - d.gamma * X + 1e-3 * np.eye(2)
    assert np.abs(res).max() <= 1e-10 * np.abs(d.P).max()
    assert d.c == pytest.approx(2 / (lam2 + lamM))
    assert np.allclose(d.K, -d.c * np.linalg.solve(S, B.T @ d.P @ A))
    # and every disagreement mode is Schur
    for lam in ev[1:]:
        assert max(abs(np.linalg.eigvals(A + lam * B @ d.K))) < 1


@pytest.mark.parametrize("name", ["oscillators", "stable", "unstable"])
def test_seed_examples_gain_pass_and_modes_schur(name):
    r = _by_id(run_certificates(loads_scenario(example_text(name))))
    g = r["gain.riccati"]
    assert g.status is Status.PASS and g.exact
    assert all(rho < 1 for rho in g.info["mode_spectral_radii"])
    assert Fraction(g.witness["lambda_lo"]) < Fraction(r["graph.spectrum"].witness["lambda_hi"])
    assert r["gain.cost_bound"].status is Status.PASS


def test_table_2_1_gain_fails_because_modes_are_not_schur():
    """Thesis Table 2.1 (P = [9.1328 1.1642; 1.1642 9.1328], K = [-0.4052 0.2078]):
    docs/theory.md §9.2 — the modes are not Schur, so FAIL (not INCONCLUSIVE)."""
    r = _by_id(run_certificates(loads_scenario(example_text("oscillators_as_published"))))
    g = r["gain.riccati"]
    assert g.status is Status.FAIL
    assert "not Schur" in g.reason and "given P rejected" in g.reason
    assert max(g.info["mode_spectral_radii"]) > 1
    pub = r["gain.as_published"]
    assert pub.status is Status.FAIL and not pub.required
    assert "docs/theory.md §9.1" in pub.reason and "docs/theory.md §9.2" in pub.reason


def test_lemma5_as_printed_is_not_refuted_for_a_schur_A():
    text = example_text("oscillators_as_published").replace("A = [[0, 1], [-1, 0]]", "A = [[0.8, 0], [0, -0.7]]")
    pub = _by_id(run_certificates(loads_scenario(text)))["gain.as_published"]
    assert pub.status is Status.INCONCLUSIVE


def test_dmpc5_gain_thesis_3_5():
    """Thesis §3.5, docs/theory.md §9.6: K(1,5) = −0.2443 stabilises the modes, −2.443 does not."""
    good = _by_id(run_certificates(loads_scenario(example_text("dmpc5"))))
    bad = _by_id(run_certificates(loads_scenario(example_text("dmpc5_as_published"))))
    assert good["system.semistable"].status is Status.PASS
    assert good["gain.riccati"].status is Status.PASS
    assert bad["gain.riccati"].status is Status.FAIL and "not Schur" in bad["gain.riccati"].reason


def test_given_k_without_p_is_certified_by_lmi():
    text = example_text("unstable_as_published")
    g = _by_id(run_certificates(loads_scenario(text)))["gain.riccati"]
    assert g.status is Status.PASS and g.witness["P_source"] == "lmi"


@st.composite
def controllable_pairs(draw):
    n = draw(st.integers(2, 3))
    A = draw(matrices(n, n))
    B = draw(matrices(n, 1))
    assume(is_controllable(A, B))
    return A, B


@given(controllable_pairs(), connected_graphs(max_agents=6))
def test_gain_pass_implies_every_mode_schur(pair, g):
    A, B = pair
    L = laplacian_of(g)
    n = len(A)
    doc = {
        "name": "random",
        "protocol": "tube",
        "agents": {"A": [[str(v) for v in r] for r in A], "B": [[str(v) for v in r] for r in B]},
        "graph": {"laplacian": [[str(v) for v in r] for r in L]},
        "bounds": {"u_inf": "1", "w_inf": "1/100"},
        "design": {"Q": [[str(v) for v in r] for r in identity(n)], "R": [["1"]], "epsilon": "1/1000"},
        "mpc": {"horizon": 5},
        "initial": {"x0": [["0"] * n for _ in range(len(L))]},
    }
    s = scenario_from_dict(doc)
    a = analyse_graph(s.graph)
    enc = spectral_enclosure(s.graph, a.algebraic_connectivity, a.lambda_max)
    res = certify_gain(s, enc, a.algebraic_connectivity, a.lambda_max, a.mode_eigenvalues)
    note(f"{res.certificate!r} {res.certificate.reason}")
    if res.certificate.status is Status.PASS:
        Af, Bf = np.array(A, dtype=float), np.array(B, dtype=float)
        K = np.array(res.K, dtype=float)
        for lam in a.eigenvalues[1:]:
            assert max(abs(np.linalg.eigvals(Af + lam * Bf @ K))) < 1


def test_from_rows_guard():
    with pytest.raises(ValueError):
        from_rows([[1, 2], [3]])
