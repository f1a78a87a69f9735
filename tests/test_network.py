"""Networks that change (docs/theory.md §13): reading [network], the exact connectivity
and the cut, one spectral enclosure for every member (member by member and Fiedler's
bound), Theorem N's common Lyapunov function, tampering, and the honest family verdict."""

from __future__ import annotations

import copy
import json
import math
import os
import re
from fractions import Fraction
from typing import Any

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from certify.bundle import make_bundle
from certify.campaigns.strategies import connected_graphs
from certify.certificate import Status, Verdict
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.checker import check_bundle
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.graph import Graph
from certify.trusted.core.jsonio import certificates_sha256
from certify.trusted.core.network import (
    Failures,
    cut_disconnects,
    edge_connectivity,
    fiedler_lower,
    member_count,
    member_graph,
    members,
    minimum_cut,
)

OSC = example_text("oscillators")


def _text(family: str, agents: int, network: str, base: str = OSC) -> str:
    t = re.sub(r"laplacian = \[\[.*\]\]", f'family = "{family}"\nagents = {agents}', base)
    if agents != 4:
        x0 = ", ".join(["[0.01, -0.02]", "[-0.02, 0.01]"] * (agents // 2) + ["[0, 0]"] * (agents % 2))
        t = re.sub(r"x0 = \[\[.*\]\]", f"x0 = [{x0}]", t)
    return t + "\n[network]\n" + network + "\n"


def _graph(g: nx.Graph) -> Graph:
    return Graph(g.number_of_nodes(), tuple(sorted((min(a, b), max(a, b)) for a, b in g.edges())))


def _bundle(r: Any) -> dict[str, Any]:
    return json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))


def _cert(b: dict[str, Any], ident: str) -> dict[str, Any]:
    return next(c for c in b["certificates"] if c["id"] == ident)


def _refused(b: dict[str, Any], ident: str) -> bool:
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    return any(not f.ok and f.subject == ident for f in check_bundle(b))


# ----------------------------------------------------------------- reading


@pytest.mark.parametrize(
    ("network", "field", "words"),
    [
        ("failures = 4", "network.failures", "[0, 3]"),  # a cycle of 4 has 4 links
        ("failures = -1", "network.failures", "[0, 3]"),
        ("failures = 1000000000", "network.failures", "[0, 3]"),
        ("failures = 1.0", "network.failures", "integer"),
        ("failures = true", "network.failures", "integer"),
        ('switching = "static"', "network.failures", "missing"),
        ('failures = 1\nswitching = "sometimes"', "network.switching", "arbitrary"),
        ("failures = 1\nlinks = 2", "network.links", "unknown"),
        ("failures = 1\ntopologies = [{edges = [[1, 2]]}]", "network.topologies", "failures = k"),
    ],
)
def test_hostile_network_values_are_refused_by_name(network: str, field: str, words: str) -> None:
    with pytest.raises(ScenarioError) as err:
        loads_scenario(_text("cycle", 4, network))
    assert err.value.field == field and words in str(err.value)


def test_the_network_is_part_of_the_canonical_scenario() -> None:
    s = loads_scenario(_text("cycle", 4, 'failures = 1\nswitching = "arbitrary"'))
    assert s.canonical["network"] == {"failures": 1, "switching": "arbitrary"} and s.network is not None
    assert s.network.count(s.graph) == 5
    plain = loads_scenario(_text("cycle", 4, "failures = 0"))
    assert plain.canonical["network"] == {"failures": 0, "switching": "static"}


# ----------------------------------------------------------------- exact graph facts


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(connected_graphs(min_agents=2, max_agents=9), st.integers(0, 3))
def test_edge_connectivity_and_the_cut_agree_with_networkx(g: nx.Graph, k: int) -> None:
    G = _graph(g)
    kappa = edge_connectivity(G)
    assert kappa == nx.edge_connectivity(g)
    assert edge_connectivity(G, cap=k + 1) == min(kappa, k + 1)
    cut = minimum_cut(G)
    assert len(cut) == kappa and cut_disconnects(G, cut)
    assert all(not cut_disconnects(G, cut[:i] + cut[i + 1 :]) for i in range(len(cut)))  # minimal


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(connected_graphs(min_agents=2, max_agents=7), st.integers(0, 2))
def test_members_are_every_set_of_at_most_k_links_down_and_deletion_lowers_the_spectrum(g: nx.Graph, k: int) -> None:
    G = _graph(g)
    k = min(k, len(G.edges) - 1)
    got = list(members(G, k))
    assert len(got) == len(set(got)) == member_count(G, k) == sum(math.comb(len(G.edges), i) for i in range(k + 1))

    def spectrum(h: Graph) -> np.ndarray:
        L = np.zeros((h.agents, h.agents))
        for i, row in enumerate(h.laplacian_rows()):
            for j, v in row.items():
                L[i, j] = float(v)
        return np.linalg.eigvalsh(L)

    base = spectrum(G)
    for failed in got:
        assert np.all(spectrum(member_graph(G, failed)) <= base + 1e-9)  # L_G − L_member ⪰ 0


@pytest.mark.parametrize("M", [3, 8, 20, 100])
def test_fiedlers_bound_is_below_the_true_lambda2_of_paths_and_cycles(M: int) -> None:
    """The path (κ = 1) attains λ2 = 2(1 − cos(π/M)); the rational bound lies below it."""
    path = 2 * (1 - math.cos(math.pi / M))
    assert 0 < float(fiedler_lower(1, M)) <= path < float(fiedler_lower(1, M)) * (1 + 1e-3 + 2 / M**2)
    cyc = nx.laplacian_spectrum(nx.cycle_graph(M))
    assert float(fiedler_lower(2, M)) <= sorted(cyc)[1] + 1e-12


# ----------------------------------------------------------------- certificates


@pytest.fixture(scope="module")
def cycle():
    text = _text("cycle", 6, 'failures = 1\nswitching = "arbitrary"').replace("w_inf = 0.003", "w_inf = 0.001")
    r = run_certificates(loads_scenario(text))
    return r, _bundle(r)


def test_a_cycle_survives_one_failure_with_a_common_lyapunov_function(cycle) -> None:
    r, b = cycle
    c = {x.id: x for x in r.certificates}
    for ident in ("network.connected", "network.spectrum", "gain.riccati", "gain.switching"):
        assert c[ident].status is Status.PASS, (ident, c[ident].reason)
    lo = Fraction(c["network.spectrum"].witness["lambda_lo"])
    assert lo < Fraction(2) * (1 - Fraction(math.cos(math.pi / 6)))  # the weakest member is a path of 6
    assert Fraction(c["gain.riccati"].witness["lambda_lo"]) <= lo  # the gain is proved on the family's interval
    # every certificate of the base graph PASS: the family's line alone (Theorem T′, whose
    # premises fail for this polytopic X_f) keeps the verdict open
    assert [x.id for x in r.certificates if x.status is not Status.PASS] == ["tube.switching"]
    assert r.verdict is Verdict.INCONCLUSIVE
    assert all(f.ok for f in check_bundle(b))


def test_theorem_n_the_disagreement_decreases_under_random_switching(cycle) -> None:
    """V = xᵀ((I − 11ᵀ/M)⊗P)x decreases at every step of the linear protocol while the
    active member changes at random (the common Lyapunov function of Theorem N)."""
    r, _b = cycle
    s = r.scenario
    K = np.array([[float(v) for v in row] for row in r.gain.K])
    P = np.array([[float(Fraction(v)) for v in row] for row in r.gain.certificate.witness["P"]])
    A = np.array([[float(v) for v in row] for row in s.A])
    B = np.array([[float(v) for v in row] for row in s.B])
    M, n = s.agents, s.n
    Pi = np.eye(M) - np.ones((M, M)) / M
    V = np.kron(Pi, P)
    fam = list(members(s.graph, 1))
    rng = np.random.default_rng(0)
    proj = np.kron(Pi, np.eye(n))
    x = proj @ rng.normal(size=M * n)  # the consensus part moves apart from V: leave it out
    for _ in range(200):
        h = member_graph(s.graph, fam[int(rng.integers(len(fam)))])
        L = np.zeros((M, M))
        for i, row in enumerate(h.laplacian_rows()):
            for j, v in row.items():
                L[i, j] = float(v)
        x_next = (np.kron(np.eye(M), A) + np.kron(L, B @ K)) @ x
        assert x_next @ V @ x_next < x @ V @ x
        x = proj @ x_next / np.sqrt(x_next @ V @ x_next)  # renormalise: the claim is the strict decrease


@pytest.mark.parametrize(
    ("ident", "edit"),
    [
        ("network.connected", {"disjoint_paths": 3}),
        ("network.spectrum", {"lambda_lo": "3/5"}),  # above λ2 of a path of 6 (≈ 0.268)
        ("network.spectrum", {"lower": "fiedler", "lambda_lo": "1/2"}),  # above Fiedler's bound
        ("network.spectrum", {"lower": "guess"}),
        ("network.spectrum", {"upper_method": "faith"}),
    ],
)
def test_tampering_with_the_network_witnesses_is_caught(cycle, ident: str, edit: dict[str, Any]) -> None:
    _r, b = cycle
    forged = copy.deepcopy(b)
    _cert(forged, ident)["witness"].update(edit)
    assert _refused(forged, ident)


def test_a_forged_pass_of_the_family_is_refused(cycle) -> None:
    _r, b = cycle
    forged = copy.deepcopy(b)
    _cert(forged, "tube.switching").update(status="PASS", exact=True, witness={})
    forged["verdict"] = "CERTIFIED"
    assert _refused(forged, "tube.switching")


def test_a_path_with_one_failure_is_not_certified_and_the_cut_is_the_witness() -> None:
    r = run_certificates(loads_scenario(_text("path", 4, "failures = 1")))
    c = {x.id: x for x in r.certificates}
    assert r.verdict is Verdict.NOT_CERTIFIED and c["network.connected"].status is Status.FAIL
    cut = c["network.connected"].witness["cut"]
    assert len(cut) == 1 and cut[0] in ([1, 2], [2, 3], [3, 4])
    b = _bundle(r)
    assert all(f.ok for f in check_bundle(b))
    for bad in ([], [[1, 3]], [[1, 2], [2, 3]]):  # empty, not a link, more than k
        forged = copy.deepcopy(b)
        _cert(forged, "network.connected")["witness"]["cut"] = bad
        assert _refused(forged, "network.connected")
    forged = copy.deepcopy(b)
    _cert(forged, "network.connected").update(status="PASS", witness={"disjoint_paths": 2})
    assert _refused(forged, "network.connected")


def test_a_cut_that_leaves_a_cycle_connected_is_refused() -> None:
    r = run_certificates(loads_scenario(_text("cycle", 4, "failures = 1")))
    b = _bundle(r)
    forged = copy.deepcopy(b)
    _cert(forged, "network.connected").update(status="FAIL", witness={"cut": [[1, 2]]})
    assert _refused(forged, "network.connected")


def test_a_large_family_uses_fiedlers_bound_and_reports_its_looseness() -> None:
    """K_8 with four links down: 24,158 members, more than the 10⁴ proved one by one; every
    member keeps κ ≥ 7 − 4 = 3, so λ2 ≥ 6(1 − cos(π/8))."""
    r = run_certificates(loads_scenario(_text("complete", 8, "failures = 4")))
    c = {x.id: x for x in r.certificates}["network.spectrum"]
    assert c.status is Status.PASS and c.witness["lower"] == "fiedler" and c.info["members"] == 24158
    assert Fraction(c.witness["lambda_lo"]) == fiedler_lower(3, 8) < 6 * (1 - Fraction(math.cos(math.pi / 8)))
    assert all(f.ok for f in check_bundle(_bundle(r)))


# ----------------------------------------------------------------- the family, member by member


@pytest.fixture(scope="module")
def static_cycle():
    r = run_certificates(loads_scenario(_text("cycle", 4, "failures = 1")))
    return r, _bundle(r)


def test_static_failures_certify_the_family_member_by_member(static_cycle) -> None:
    """A cycle of four oscillators with one link down for the whole run: each of the four
    paths left is certified in full with the one deployed gain, and certify check
    re-derives every member's certificates from the scenario it rebuilds."""
    r, b = static_cycle
    c = {x.id: x for x in r.certificates}["network.scheme"]
    assert r.verdict is Verdict.CERTIFIED and c.status is Status.PASS
    got = c.witness["members"]
    assert [m["member"] for m in got] == [[[1, 2]], [[1, 4]], [[2, 3]], [[3, 4]]]
    assert all(m["verdict"] == "CERTIFIED" for m in got)
    K = r.gain.certificate.witness["K"]
    for m in got:  # the deployed gain, not one designed per member
        gain = next(x for x in m["certificates"] if x["id"] == "gain.riccati")
        assert gain["witness"]["K"] == K
    assert all(f.ok for f in check_bundle(b))


def _members(b: dict[str, Any]) -> list[dict[str, Any]]:
    return _cert(b, "network.scheme")["witness"]["members"]


@pytest.mark.parametrize("how", ["drop", "swap", "edit", "verdict"])
def test_tampering_with_a_member_is_caught(static_cycle, how: str) -> None:
    _r, b = static_cycle
    forged = copy.deepcopy(b)
    ms = _members(forged)
    if how == "drop":
        ms.pop()
    elif how == "swap":
        ms[0], ms[1] = ms[1], ms[0]
    elif how == "edit":  # a member's tightened bound raised: its own checker refuses it
        cert = next(x for x in ms[2]["certificates"] if x["id"] == "tube.tightened_inputs")
        cert["witness"]["min_bounds"][3] = str(Fraction(cert["witness"]["min_bounds"][3]) * 2)
    else:
        ms[1]["verdict"] = "INCONCLUSIVE"
    assert _refused(forged, "network.scheme")


def test_a_member_that_fails_refutes_the_family_and_the_refutation_rechecks() -> None:
    text = _text("cycle", 4, "failures = 1").replace("w_inf = 0.003", "w_inf = 0.003\nrelative_inf = 0.2")
    r = run_certificates(loads_scenario(text))
    c = {x.id: x for x in r.certificates}["network.scheme"]
    assert c.status is Status.FAIL and r.verdict is Verdict.NOT_CERTIFIED
    (member,) = c.witness["members"]
    assert member["verdict"] == "NOT CERTIFIED" and member["member"] == [[1, 2]]
    b = _bundle(r)
    assert all(f.ok for f in check_bundle(b))
    forged = copy.deepcopy(b)
    _members(forged)[0]["member"] = [[1, 3]]  # not a link
    assert _refused(forged, "network.scheme")


def test_switching_and_large_families_leave_the_scheme_undecided(cycle) -> None:
    r, _b = cycle
    c = {x.id: x for x in r.certificates}["tube.switching"]
    assert c.status is Status.INCONCLUSIVE and "modal ellipsoid" in c.reason
    thesis = run_certificates(loads_scenario(example_text("dmpc5") + '\n[network]\nfailures = 1\nswitching = "arbitrary"\n'))
    c = {x.id: x for x in thesis.certificates}["network.scheme"]
    assert c.status is Status.INCONCLUSIVE and "arbitrary" in c.reason
    big = run_certificates(loads_scenario(_text("complete", 8, "failures = 2")))
    c = {x.id: x for x in big.certificates}["network.scheme"]
    assert c.status is Status.INCONCLUSIVE and "407 members" in c.reason


def test_the_report_shows_the_family_the_weakest_member_and_the_cut(static_cycle) -> None:
    from reports.html import render_report

    _r, b = static_cycle
    html = render_report(b)
    assert "members: algebraic connectivity" in html and "Weakest member found: without" in html
    assert "network.scheme): PASS" in html and "re-checked): λ_lo = " in html
    r = run_certificates(loads_scenario(example_text("oscillators_link_failure")))
    html = render_report(_bundle(r))
    assert "disconnects the agents (network.connected FAIL)" in html


def test_the_report_does_not_show_commentary_as_evidence(static_cycle) -> None:
    """A forged ``reason`` on a PASS line was printed as "Why it fails: …", and a forged
    ``info`` as "weakest member … λ2 ≈ 3.142e+04" above the proved λ_hi: neither is shown."""
    from reports.html import render_report

    _r, b = static_cycle
    forged = copy.deepcopy(b)
    _cert(forged, "tube.terminal_invariance")["reason"] = "FORGED-REASON the invariance fails"
    _cert(forged, "network.scheme")["reason"] = "FORGED-SCHEME-REASON"
    info = _cert(forged, "network.spectrum")["info"]
    info["weakest_lambda2"] = 31415.9
    html = render_report(forged)
    assert "FORGED-REASON" not in html and "FORGED-SCHEME-REASON" not in html
    assert "3.142e+04" not in html and "Weakest member found" not in html
    assert "re-checked): λ_lo = " in html  # the proved enclosure is still shown


def test_the_switching_simulation_agrees_with_theorem_n_and_a_wrong_gain_is_an_alarm(cycle) -> None:
    """Random and adversarial failure schedules: V = xᵀ((I − 11ᵀ/M)⊗P)x shrinks at every
    step (ratio < 1); with the gain's K made ten times larger while gain.switching still
    says PASS, the simulation raises the contradiction (the soundness alarm, exit 4)."""
    from dataclasses import replace

    from certify.crosscheck import network_crosscheck

    r, _b = cycle
    got, alarms = network_crosscheck(r)
    assert alarms == []
    for schedule in ("random", "adversarial"):
        fam = got[schedule]
        assert fam["steps"] == r.scenario.steps and 0 < fam["max_ratio"] < 1 and fam["members_met"] >= 1
        assert all(len(f) <= 1 for f in fam["schedule"])  # at most k = 1 link down at a time
    assert got["random"]["members_met"] >= 3
    certs = []
    for c in r.certificates:
        if c.id == "gain.riccati":
            K = [[str(10 * Fraction(v)) for v in row] for row in c.witness["K"]]
            c = replace(c, witness={**c.witness, "K": K})
        certs.append(c)
    _got, alarms = network_crosscheck(replace(r, certificates=tuple(certs)))
    assert alarms and alarms[0].claim == "gain.switching"


def test_a_family_of_trillions_is_counted_never_enumerated() -> None:
    """K_30 with six links down: about 9·10¹² members. Connectivity and Fiedler's bound
    come from the count and κ alone (an enumeration would not finish)."""
    from certify.analysis.graph import analyse_graph, spectral_enclosure
    from certify.analysis.network import certify_network_connected, certify_network_spectrum

    s = loads_scenario(_text("complete", 30, "failures = 6"))
    assert s.network is not None and s.network.count(s.graph) > 9 * 10**12
    a = analyse_graph(s.graph)
    enc = spectral_enclosure(s.graph, a.algebraic_connectivity, a.lambda_max)
    conn = certify_network_connected(s.graph, s.network)
    spec, fam = certify_network_spectrum(s.graph, s.network, enc, True)
    assert conn.status is Status.PASS and spec.status is Status.PASS and spec.witness["lower"] == "fiedler"
    assert fam is not None and fam.lower == fiedler_lower(29 - 6, 30)


# ----------------------------------------------------------------- Theorem R′


@pytest.fixture(scope="module")
def switching():
    r = run_certificates(loads_scenario(example_text("dmpc5_designed_switching")))
    return r, _bundle(r)


def test_the_corrected_scheme_is_certified_under_any_switching(switching) -> None:
    """Theorem R′: dmpc.switching takes network.scheme's place, PASS with V_c(r(0)) ≤ β_c²,
    re-derived by the checker; the default θ is the largest six-decimal one that both Ω and
    the common level set admit, and a larger θ leaves the claim undecided."""
    r, b = switching
    c = {x.id: x for x in r.certificates}
    assert "network.scheme" not in c and c["dmpc.switching"].status is Status.PASS and r.verdict is Verdict.CERTIFIED
    w = c["dmpc.switching"].witness
    assert Fraction(w["V_c0"]) <= Fraction(w["beta_c_sq"])
    assert all(f.ok for f in check_bundle(b))
    for key, value in (("V_c0", "1/1000"), ("beta_c_sq", "7")):
        forged = copy.deepcopy(b)
        _cert(forged, "dmpc.switching")["witness"][key] = value
        assert _refused(forged, "dmpc.switching")
    theta = r.scenario.theta  # the default, chosen for Ω and for the common level set
    assert (
        theta is not None and Fraction(w["V_c0"]) * (theta + Fraction(1, 10**6)) ** 2 > Fraction(w["beta_c_sq"]) * theta**2
    )
    wider = example_text("dmpc5_designed_switching").replace(
        'variant = "corrected"', 'variant = "corrected"\ntheta = 0.0685'
    )
    d = {x.id: x for x in run_certificates(loads_scenario(wider)).certificates}["dmpc.switching"]
    assert d.status is Status.INCONCLUSIVE and "exceeds the largest admissible" in d.reason


def test_theorem_r_prime_the_switched_reference_stays_admissible(switching) -> None:
    """The switched linear protocol from r(0), members drawn at random for 300 steps:
    V_c never grows and every reference input ν_i stays inside U (the premises of R′ at work)."""
    r, _b = switching
    s = r.scenario
    M = s.agents
    A = np.array([[float(v) for v in row] for row in s.A])
    B = np.array([[float(v) for v in row] for row in s.B])
    K = np.array([[float(v) for v in row] for row in s.K])
    S2 = np.array([[float(v) for v in row] for row in s.S2])
    x0 = np.array([[float(v) for v in row] for row in s.x0])
    mean = x0.mean(axis=0)
    ref = mean + float(s.theta) * (x0 - mean)
    u_max = float(max(s.u_h))
    fam = list(members(s.graph, 1))
    rng = np.random.default_rng(1)

    def vc(z: np.ndarray) -> float:
        d = z - z.mean(axis=0)
        return float(np.einsum("ia,ab,ib->", d, S2, d))

    v_prev = vc(ref)
    for _ in range(300):
        h = member_graph(s.graph, fam[int(rng.integers(len(fam)))])
        nu = np.zeros((M, K.shape[0]))
        for i, row in enumerate(h.laplacian_rows()):
            for j, w in row.items():
                nu[i] += float(w) * (K @ ref[j])
        assert np.abs(nu).max() <= u_max * (1 + 1e-9)
        ref = ref @ A.T + nu @ B.T
        assert vc(ref) <= v_prev * (1 + 1e-9) + 1e-15
        v_prev = vc(ref)


def test_the_corrected_simulation_under_random_failures_keeps_theorem_r_prime(switching) -> None:
    from certify.crosscheck import corrected_crosscheck

    r, _b = switching
    x = corrected_crosscheck(r).as_json()
    fam = x["families"]["random switching"]
    assert x["contradictions"] == [] and fam["infeasible_steps"] == [] and not fam["input_violation"]
    assert len(fam["schedule"]) == r.scenario.steps and all(len(f) <= 1 for f in fam["schedule"])
    assert sum(1 for f in fam["schedule"] if f) >= r.scenario.steps // 4  # links did fail
    assert max(fam["max_tracking_per_step"]) <= fam["tracking_bound"] * (1 + 1e-6) + 1e-9


@pytest.fixture(scope="module")
def switching_bounded():
    text = example_text("dmpc5_designed_switching").replace("u_inf = 0.3", "u_inf = 0.3\nrelative_inf = 4\nx_inf = 4")
    r = run_certificates(loads_scenario(text))
    return r, _bundle(r)


def test_state_bounds_under_switching_rest_on_the_common_set(switching_bounded) -> None:
    """Theorems R′ₛ and R′ₐ (docs/theory.md §13.5): under arbitrary switching the relative
    bound is checked with V_c(r(0)) and ‖e_i − e_j‖² = 2 (not the graph's V and resistance),
    the absolute one with V_c(r(0)) and no λ_lo; the default ρ is the largest meeting R′ₛ
    (one more millionth breaks it); the switched simulations keep both bounds; a witness
    with the graph's resistance bound is refused."""
    from certify.crosscheck import corrected_crosscheck
    from certify.trusted.core.spread import spread_margin, spread_rows
    from certify.trusted.dmpc.switching import common_start

    r, b = switching_bounded
    s = r.scenario
    by = {x.id: x for x in r.certificates}
    assert r.verdict is Verdict.CERTIFIED, [
        (c.id, c.status.value, c.reason) for c in r.certificates if c.status.value != "PASS"
    ]
    assert by["dmpc.state_bounds"].witness == {"resistance_bound": "2"} and "R′ₛ" in by["dmpc.state_bounds"].method
    assert "R′ₐ" in by["dmpc.absolute_states"].method and by["dmpc.switching"].status is Status.PASS
    assert s.relative is not None and s.rho is not None and s.S2 is not None
    rows = spread_rows(s.relative.H, s.S2, common_start(s), Fraction(2))
    assert rows is not None and spread_margin(s.relative.H, s.relative.h, rows, s.rho) is not None
    wider = tuple(v + Fraction(1, 10**6) for v in s.rho)
    assert spread_margin(s.relative.H, s.relative.h, rows, wider) is None  # the default ρ is the largest
    assert all(f.ok for f in check_bundle(b))
    x = corrected_crosscheck(r).as_json()
    assert x["contradictions"] == []
    for mode in ("random", "burst", "adversarial"):
        fam = x["families"][f"{mode} switching"]
        assert fam["min_state_slack"] >= 0 and fam["min_absolute_slack"] >= 0
    forged = copy.deepcopy(b)
    _cert(forged, "dmpc.state_bounds")["witness"] = {"resistance_bound": "1"}
    assert _refused(forged, "dmpc.state_bounds")


def test_a_large_family_s_enclosure_is_one_the_checker_can_prove_on_a_large_graph() -> None:
    """210 agents (above the exact-inertia size), two links down: 49,455 members, Fiedler's
    bound; the family's enclosure (which the gain's witness copies) names Rump's criterion,
    and that criterion proves λ_lo below the base graph's λ2, as certify check will."""
    from certify.analysis.graph import analyse_graph, spectral_enclosure
    from certify.analysis.network import certify_network_connected, certify_network_spectrum
    from certify.trusted.common import rump
    from certify.trusted.core.network import Network

    g0 = nx.random_regular_graph(3, 210, seed=1)
    G = Graph(210, tuple(sorted((min(a, b), max(a, b)) for a, b in g0.edges())))
    net = Network(Failures(2), "static")
    a = analyse_graph(G)
    enc = spectral_enclosure(G, a.algebraic_connectivity, a.lambda_max)
    conn = certify_network_connected(G, net)
    spec, fam = certify_network_spectrum(G, net, enc, conn.status is Status.PASS)
    assert spec.status is Status.PASS and spec.witness["lower"] == "fiedler" and fam is not None
    assert fam.lower_method == "tree" and fam.lower is not None
    assert rump.lambda2_above(G, fam.lower, "tree", 0)[0]


# ----------------------------------------------------------------- an explicit list of topologies

_PATHS = (
    "[{edges = [[2, 3], [3, 4], [1, 4]]}, {edges = [[1, 2], [3, 4], [1, 4]]}, "
    "{edges = [[1, 2], [2, 3], [1, 4]]}, {edges = [[1, 2], [2, 3], [3, 4]]}]"
)


@pytest.mark.parametrize(
    ("topologies", "field", "words"),
    [
        ("[]", "network.topologies", "non-empty"),
        ('"path"', "network.topologies", "non-empty"),
        ("[1, 2]", "network.topologies[0]", "table"),
        ("[{edges = [[1, 2], [2, 3], [3, 4], [1, 4]]}]", "network.topologies[0]", "same graph as [graph]"),
        (
            "[{edges = [[1, 2], [2, 3], [3, 4]]}, {edges = [[3, 4], [2, 3], [1, 2]]}]",
            "network.topologies[1]",
            "same graph as network.topologies[0]",
        ),
        ("[{edges = [[1, 2], [2, 3]]}]", "network.topologies[0].agents", "has 3 agents"),
        ('[{family = "path", agents = 5}]', "network.topologies[0].agents", "has 5 agents"),
        ('[{family = "moebius", agents = 4}]', "network.topologies[0].family", "unknown family"),
        ("[{edges = [[1, 1]], agents = 4}]", "network.topologies[0].edges[0]", "self loop"),
        ("[{edges = [[1, 2]], agents = 4, colour = 3}]", "network.topologies[0].colour", "unknown"),
    ],
)
def test_hostile_topologies_are_refused_by_name(topologies: str, field: str, words: str) -> None:
    with pytest.raises(ScenarioError) as err:
        loads_scenario(_text("cycle", 4, f"topologies = {topologies}"))
    assert err.value.field == field and words in str(err.value)


def test_a_huge_list_of_topologies_is_refused_before_it_is_read() -> None:
    many = ", ".join("{edges = [[1, 2], [2, 3], [3, 4]]}" for _ in range(2000))
    with pytest.raises(ScenarioError) as err:
        loads_scenario(_text("cycle", 4, f"topologies = [{many}]"))
    assert err.value.field == "network.topologies" and "at most 1999" in str(err.value)
    both = _text("cycle", 4, "failures = 1\ntopologies = [{edges = [[1, 2], [2, 3], [3, 4]]}]")
    with pytest.raises(ScenarioError, match="got both"):
        loads_scenario(both)


@pytest.fixture(scope="module")
def listed_paths():
    r = run_certificates(loads_scenario(_text("cycle", 4, f"topologies = {_PATHS}")))
    return r, _bundle(r)


def test_listing_the_failure_family_certifies_the_same_members(listed_paths, static_cycle) -> None:
    """The cycle's four paths listed as topologies are the members of failures = 1: the
    same enclosure, and each member's certificates equal those of the same graph in the
    failures family (matched by its links); the bundle names members by position and
    re-checks."""
    r, b = listed_paths
    r1, _b1 = static_cycle
    by, by1 = ({c.id: c for c in x.certificates} for x in (r, r1))
    assert r.verdict is Verdict.CERTIFIED and by["network.scheme"].status is Status.PASS
    assert by["network.spectrum"].witness == by1["network.spectrum"].witness  # the cover graph is the cycle
    assert by["network.connected"].witness == {"connected_members": 5}
    got = by["network.scheme"].witness["members"]
    assert [m["member"] for m in got] == [1, 2, 3, 4]
    listed = r.scenario.network.family.graphs  # type: ignore[union-attr]
    failures = {
        r1.scenario.network.family.graph(
            r1.scenario.graph, r1.scenario.network.family.parse(r1.scenario.graph, m["member"])
        ).edges: m  # type: ignore[union-attr]
        for m in by1["network.scheme"].witness["members"]
    }
    for m, h in zip(got, listed, strict=True):
        assert m["certificates"] == failures[h.edges]["certificates"]
    assert all(f.ok for f in check_bundle(b))
    forged = copy.deepcopy(b)
    _cert(forged, "network.scheme")["witness"]["members"][0]["member"] = 2  # another member's certificates
    assert not all(f.ok for f in check_bundle(forged))
    forged = copy.deepcopy(b)
    _cert(forged, "network.connected")["witness"] = {"connected_members": 4}
    assert not all(f.ok for f in check_bundle(forged))


def test_a_topology_beyond_the_graph_raises_the_upper_end_to_its_cover() -> None:
    """A path with a star listed: λ_hi must lie above λM of the union (the star has λM = 4,
    the path 2 + √2); a forged λ_hi between the two is refused."""
    r = run_certificates(loads_scenario(_text("path", 4, 'topologies = [{family = "star", agents = 4}]')))
    c = {x.id: x for x in r.certificates}["network.spectrum"]
    assert c.status is Status.PASS
    cover = r.scenario.network.family.cover(r.scenario.graph)  # type: ignore[union-attr]
    assert (
        len(cover.edges) == 5 and Fraction(c.witness["lambda_hi"]) >= float(max(np.linalg.eigvalsh(_dense(cover)))) - 1e-12
    )
    assert Fraction(c.witness["lambda_hi"]) >= 4 > 2 + math.sqrt(2)
    b = _bundle(r)
    assert all(f.ok for f in check_bundle(b))
    forged = copy.deepcopy(b)
    _cert(forged, "network.spectrum")["witness"].update(lambda_hi="7/2", upper_method="inertia")
    bad = [f for f in check_bundle(forged) if not f.ok]
    assert bad and any("network.spectrum" in f.subject for f in bad)


def _dense(g: Graph) -> np.ndarray:
    L = np.zeros((g.agents, g.agents))
    for i, row in enumerate(g.laplacian_rows()):
        for j, v in row.items():
            L[i, j] = float(v)
    return L


def test_a_disconnected_topology_is_refuted_by_a_part_of_its_agents() -> None:
    r = run_certificates(loads_scenario(_text("path", 4, "topologies = [{edges = [[1, 2], [3, 4]], agents = 4}]")))
    c = {x.id: x for x in r.certificates}["network.connected"]
    assert c.status is Status.FAIL and c.witness == {"member": 1, "part": [1, 2]} and r.verdict is Verdict.NOT_CERTIFIED
    b = _bundle(r)
    assert all(f.ok for f in check_bundle(b))
    for w in ({"member": 1, "part": [1, 3]}, {"member": 0, "part": [1, 2]}, {"member": 1, "part": [1, 2, 3, 4]}):
        forged = copy.deepcopy(b)
        _cert(forged, "network.connected")["witness"] = w
        assert not all(f.ok for f in check_bundle(forged)), w


def test_switching_among_topologies_uses_their_largest_laplacian_row() -> None:
    """The corrected scheme on a 5-cycle that may switch to the cycle with the chord 1–3
    (degree 3 at agents 1 and 3): β_c² is computed with ℓ² = 3² + 3 = 12, not the cycle's
    6; the switched simulation among the two keeps Theorem R′."""
    from certify.crosscheck import corrected_crosscheck
    from certify.trusted.core.network import common_level_sq

    chord = "{edges = [[1, 2], [2, 3], [3, 4], [4, 5], [1, 5], [1, 3]]}"
    text = example_text("dmpc5_designed_switching").replace("failures = 1", f"topologies = [{chord}]")
    r = run_certificates(loads_scenario(text))
    s = r.scenario
    c = {x.id: x for x in r.certificates}["dmpc.switching"]
    assert c.status is Status.PASS and r.verdict is Verdict.CERTIFIED
    assert s.K is not None and s.S2 is not None
    want = common_level_sq(s.K, s.S2, s.u_H, s.u_h, Fraction(12))
    assert want is not None and Fraction(c.witness["beta_c_sq"]) == want
    assert want < common_level_sq(s.K, s.S2, s.u_H, s.u_h, Fraction(6))  # type: ignore[operator]
    assert all(f.ok for f in check_bundle(_bundle(r)))
    x = corrected_crosscheck(r).as_json()
    assert x["contradictions"] == []
    for mode in ("random", "burst"):
        fam = x["families"][f"{mode} switching"]
        assert set(fam["schedule"]) == {0, 1} and fam["infeasible_steps"] == [] and not fam["input_violation"]
    changes = {
        m: sum(a != b for a, b in zip(f["schedule"], f["schedule"][1:], strict=False))
        for m, f in ((k, x["families"][f"{k} switching"]) for k in ("random", "burst"))
    }
    assert changes["burst"] < changes["random"]  # a burst keeps its member


def test_the_members_proofs_on_spawned_processes_equal_the_serial_ones(monkeypatch: Any) -> None:
    """prove_lower on two spawned workers (the work threshold lowered) gives the serial
    answer: None for a λ_lo below every member's λ2, and the same first failing member for
    one above the weakest member's."""
    from certify.trusted.common import members as netmod

    g = _graph(nx.circulant_graph(12, [1, 2]))
    fam = Failures(2)
    lam = min(float(np.linalg.eigvalsh(_dense(fam.graph(g, lab)))[1]) for lab in fam.labels(g))
    good, bad = Fraction(lam * 0.99), Fraction(lam * 1.01)
    serial = (netmod.prove_lower(g, fam, good, "inertia"), netmod.prove_lower(g, fam, bad, "inertia"))
    monkeypatch.setattr(netmod, "PARALLEL_MEMBER_WORK", 10)
    monkeypatch.setattr(netmod, "PARALLEL_DOWNDATE_WORK", 10)
    monkeypatch.setenv("MASCERT_WORKERS", "2")
    pooled = (netmod.prove_lower(g, fam, good, "inertia"), netmod.prove_lower(g, fam, bad, "inertia"))
    assert serial == pooled and serial[0] is None and serial[1] is not None
    h = fam.graph(g, serial[1])
    assert float(np.linalg.eigvalsh(_dense(h))[1]) < float(bad)  # the member named does fail


def test_algorithm_1_runs_under_every_failure_schedule_as_information(static_cycle) -> None:
    """The tube's crosscheck under [network]: Algorithm 1 planning with the cycle while the
    plant runs on each step's member — random, burst and adversarial schedules, each step's
    member recorded, no alarm raised (no certificate claims it); the adversary picks the
    member using the most of an input bound."""
    from certify.crosscheck import tube_crosscheck

    r, _b = static_cycle
    x = tube_crosscheck(r).as_json()
    fams = x["families"]
    for mode in ("random", "burst", "adversarial"):
        f = fams[f"{mode} switching"]
        assert f["steps"] == r.scenario.steps == len(f["schedule"]) and "No certificate claims" in f["information"]
        assert all(len(m) <= 1 for m in f["schedule"]) and f["disagreement_bound"] is None
    assert fams["random switching"]["members_met"] >= 3
    rand = fams["random switching"]["schedule"]
    burst = fams["burst switching"]["schedule"]
    assert sum(a != b for a, b in zip(burst, burst[1:], strict=False)) < sum(
        a != b for a, b in zip(rand, rand[1:], strict=False)
    )
    assert not any("switching" in c["family"] for c in x["contradictions"])


def test_the_corrected_scheme_under_an_adversarial_schedule_keeps_theorem_r_prime(switching) -> None:
    """At each step the member that drives the next reference points farthest apart in
    V_c: Theorem R′ holds for any schedule, so no local problem fails and no input leaves U."""
    from certify.crosscheck import corrected_crosscheck

    r, _b = switching
    x = corrected_crosscheck(r).as_json()
    fam = x["families"]["adversarial switching"]
    assert x["contradictions"] == [] and fam["infeasible_steps"] == [] and not fam["input_violation"]
    assert len(fam["schedule"]) == r.scenario.steps and fam["schedule"] != x["families"]["random switching"]["schedule"]
    assert fam["members_met"] >= 1 and max(fam["max_tracking_per_step"]) <= fam["tracking_bound"] * (1 + 1e-6) + 1e-9
    assert isinstance(fam["worst_member"], str)


def test_algorithm_2_under_a_schedule_sends_each_steps_plans_over_its_links() -> None:
    """The thesis' Algorithm 2 with a failure schedule: the schedule that always names the
    scenario's graph reproduces the plain run exactly; a schedule alternating the cycle
    and the cycle without link 1–2 sends 2·|E| messages over the member's links at each
    step, and the plans differ from the plain run's; on a Dask cluster, bit for bit the same
    (the thesis' variant is simulated only)."""
    from protocols.dmpc import DmpcData, simulate_dmpc

    s = loads_scenario(example_text("dmpc5"))
    data = DmpcData.from_scenario(s)
    x0 = np.array([[float(v) for v in r] for r in s.x0])
    plain = simulate_dmpc(data, x0, steps=6)
    same = simulate_dmpc(data, x0, steps=6, neighbours_at=lambda _k, _x: data.neighbours)
    assert all(np.array_equal(a, b) for a, b in zip(plain.states, same.states, strict=True))
    down = member_graph(s.graph, (0,))
    cut = [list(down.neighbours(i)) for i in range(s.agents)]
    members = [cut if k % 2 else data.neighbours for k in range(8)]
    got = simulate_dmpc(data, x0, steps=6, neighbours_at=lambda k, _x: members[k])
    assert [st.messages for st in got.steps] == [2 * (len(s.graph.edges) - (k + 1) % 2) for k in range(6)]
    assert not np.array_equal(got.states[-1], plain.states[-1])  # the missing link changed the plans
    from protocols.dmpc import DaskEngine

    engine = DaskEngine("local", data, workers=2, processes=False)  # each step's links shipped with its batches
    try:
        dist = simulate_dmpc(data, x0, steps=6, engine=engine, neighbours_at=lambda k, _x: members[k])
    finally:
        engine.close()
    for a, b in zip(got.states, dist.states, strict=True):
        assert np.array_equal(a, b)


def test_the_static_members_on_spawned_processes_give_the_serial_witness(static_cycle, monkeypatch: Any) -> None:
    """network.scheme with its members certified on two spawned workers: the same member
    certificates, in the family's order, as the serial run (timings are not evidence)."""
    from certify.analysis import network as producer

    _r, b = static_cycle
    monkeypatch.setattr(producer, "PARALLEL_SCHEME_SECONDS", 0.0)
    monkeypatch.setenv("MASCERT_WORKERS", "2")
    said: list[str] = []
    r = run_certificates(loads_scenario(_text("cycle", 4, "failures = 1")), progress=said.append)
    assert any("on 2 processes" in m for m in said)
    assert {x.id: x for x in r.certificates}["network.scheme"].witness == _cert(b, "network.scheme")["witness"]


def test_the_topologies_example_and_its_report() -> None:
    """examples/oscillators_topologies.toml: CERTIFIED member by member (the cycle, a star
    and a path), and the report names the family, each member's verdict and the switched
    simulations of Algorithm 1 as information."""
    from certify.api import Scenario, certify
    from reports.html import render_report

    b = json.loads(certify(Scenario.from_toml(example_text("oscillators_topologies"))).to_json())
    assert b["verdict"] == "CERTIFIED" and all(f.ok for f in check_bundle(b))
    assert [m["member"] for m in _cert(b, "network.scheme")["witness"]["members"]] == [1, 2]
    page = render_report(b)
    assert "one of the 2 listed topologies" in page and "topologies[0]: CERTIFIED; topologies[1]: CERTIFIED" in page
    runs = [k for k in b["crosscheck"]["families"] if k.endswith(" switching")]
    assert len(runs) == 4 and page.count("(information: ") == len(runs)  # random, burst, adversarial, spreading


def test_a_hostile_list_of_generated_topologies_is_refused_before_anything_is_generated() -> None:
    """Two thousand lines of text can ask for 1999 random graphs of 10⁵ agents: refused by
    name, before one edge is generated, whether the sizes differ from the scenario's or the
    total is beyond the limit."""
    big = ", ".join('{family = "random_regular", agents = 100000, degree = 3}' for _ in range(1999))
    with pytest.raises(ScenarioError) as err:
        loads_scenario(_text("cycle", 4, f"topologies = [{big}]"))
    assert err.value.field == "network.topologies[0].agents" and "has 100000 agents" in str(err.value)
    same = ", ".join('{family = "random_regular", agents = 1000, degree = 3}' for _ in range(1999))
    with pytest.raises(ScenarioError) as err:
        loads_scenario(_text("cycle", 1000, f"topologies = [{same}]"))
    assert err.value.field == "network.topologies" and "agents accepted in all" in str(err.value)


# ----------------------------------------------------------------- Theorem T′: the tube under switching


def _t_prime(w_inf: str = "0.0005", terminal: str = "ellipsoid", small: bool = True) -> str:
    t = _text("cycle", 6, 'failures = 1\nswitching = "arbitrary"').replace("w_inf = 0.003", f"w_inf = {w_inf}")
    t = t.replace("horizon = 10", f'horizon = 10\nterminal = "{terminal}"')
    if small:  # a start nearer agreement, inside the common ellipsoid
        t = t.replace("[0.01, -0.02]", "[0.005, -0.01]").replace("[-0.02, 0.01]", "[-0.01, 0.005]")
    else:  # farther: outside it
        t = t.replace("[0.01, -0.02]", "[0.02, -0.04]").replace("[-0.02, 0.01]", "[-0.04, 0.02]")
    return t


@pytest.fixture(scope="module")
def t_prime():
    r = run_certificates(loads_scenario(_t_prime()))
    return r, _bundle(r)


def test_theorem_t_prime_certifies_the_tube_under_arbitrary_switching(t_prime) -> None:
    """Six oscillators on a cycle, any one link down at any step, the modal ellipsoid as
    X_f: tube.switching PASS with α_s = min(α, min_r g_r²/(ℓ²·k_rP⁻¹k_rᵀ)), ℓ² = 2² + 2
    (recomputed here in floats, independently), and Algorithm 1 under random, burst and
    adversarial schedules keeps every input in U with Problem 2 always feasible."""
    from certify.crosscheck import tube_crosscheck

    r, b = t_prime
    by = {c.id: c for c in r.certificates}
    assert r.verdict is Verdict.CERTIFIED and by["tube.switching"].status is Status.PASS and "network.scheme" not in by
    w_inv = by["tube.terminal_invariance"].witness
    P = np.array([[float(Fraction(v)) for v in row] for row in w_inv["P"]])
    K = np.array([[float(Fraction(v)) for v in row] for row in by["gain.riccati"].witness["K"]])
    k = K[0]  # one input, |u| ≤ 0.1: rows ±k
    level = 0.1**2 / (6 * float(k @ np.linalg.solve(P, k)))
    want = min(float(Fraction(w_inv["alpha"])), level)
    assert float(Fraction(by["tube.switching"].witness["alpha_s"])) == pytest.approx(want, rel=1e-12)
    X = np.array([[float(v) for v in row] for row in r.scenario.x0])
    D = X - X.mean(axis=0)
    assert float(Fraction(by["tube.switching"].witness["V0"])) == pytest.approx(float(np.einsum("ia,ab,ib->", D, P, D)))
    assert all(f.ok for f in check_bundle(b))
    x = tube_crosscheck(r).as_json()
    assert x["contradictions"] == []
    for mode in ("random", "burst", "adversarial"):
        f = x["families"][f"{mode} switching"]
        assert f["claimed_by"].startswith("tube.switching") and "information" not in f
        assert f["infeasible_steps"] == [] and f["max_abs_u"] <= 0.1 * (1 + 1e-9) and f["members_met"] >= 1
    from reports.html import render_report

    assert "The scheme on the family (tube.switching): PASS" in render_report(b)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"terminal": "polytope"}, "modal ellipsoid"),
        ({"small": False}, "start's disagreement"),
        ({"w_inf": "0.001"}, "not robustly invariant"),
    ],
)
def test_theorem_t_prime_is_undecided_outside_its_premises(kwargs: dict[str, Any], words: str, t_prime) -> None:
    """A polytopic X_f, a start outside the common ellipsoid, a disturbance that the
    ellipsoid cannot absorb: INCONCLUSIVE with the reason, and a PASS forged from the
    certified run's witness is refused (the checker decides the status outright)."""
    r = run_certificates(loads_scenario(_t_prime(**kwargs)))
    c = {x.id: x for x in r.certificates}["tube.switching"]
    assert c.status is Status.INCONCLUSIVE and words in c.reason and r.verdict is not Verdict.CERTIFIED
    forged = _bundle(r)
    _cert(forged, "tube.switching").update(
        status="PASS", exact=True, margin=0.5, witness=_cert(t_prime[1], "tube.switching")["witness"]
    )
    assert _refused(forged, "tube.switching")


def test_a_forged_level_and_a_false_claim_are_caught(t_prime) -> None:
    """An α_s one part in 10⁹ larger is refused; and with tube.switching forged to PASS on
    a design whose switched Algorithm 1 leaves U (the reconfigurable oscillators, made to
    switch at every step), the simulation raises the soundness alarm."""
    from dataclasses import replace

    from certify.crosscheck import tube_crosscheck

    _r, b = t_prime
    forged = copy.deepcopy(b)
    w = _cert(forged, "tube.switching")["witness"]
    w["alpha_s"] = format(Fraction(w["alpha_s"]) * (1 + Fraction(1, 10**9)))
    assert _refused(forged, "tube.switching")
    text = example_text("oscillators_topologies").replace('switching = "static"', 'switching = "arbitrary"')
    r = run_certificates(loads_scenario(text))
    assert {x.id: x for x in r.certificates}["tube.switching"].status is Status.INCONCLUSIVE
    lie = [replace(c, status=Status.PASS, exact=True) if c.id == "tube.switching" else c for c in r.certificates]
    x = tube_crosscheck(replace(r, certificates=tuple(lie))).as_json()
    assert any(a["claim"] == "tube.switching" for a in x["contradictions"])


@settings(
    max_examples=400 if os.environ.get("HYPOTHESIS_PROFILE") == "deep" else 25,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(seed=st.integers(0, 2**32 - 1), level=st.floats(0.0, 1.0))
def test_theorem_t_prime_holds_from_any_start_in_the_ellipsoid_under_random_switching(t_prime, seed, level) -> None:
    """Theorem T′'s conclusion, in floats, from a random start on the level set
    {V(Πx) = level·α_s}: with c = 0, a random member at each step and a random disturbance
    in W (often a vertex), V(Πx) ≤ α_s and every input |u_i| ≤ u_inf for 40 steps."""
    r, _b = t_prime
    s = r.scenario
    by = {c.id: c for c in r.certificates}
    P = np.array([[float(Fraction(v)) for v in row] for row in by["tube.terminal_invariance"].witness["P"]])
    K = np.array([[float(Fraction(v)) for v in row] for row in by["gain.riccati"].witness["K"]])
    A = np.array([[float(v) for v in row] for row in s.A])
    B = np.array([[float(v) for v in row] for row in s.B])
    alpha_s = float(Fraction(by["tube.switching"].witness["alpha_s"]))
    w_max = 0.0005
    M, n = s.agents, s.n
    rng = np.random.default_rng(seed)
    fam = list(members(s.graph, 1))

    def V(x: np.ndarray) -> float:
        d = x - x.mean(axis=0)
        return float(np.einsum("ia,ab,ib->", d, P, d))

    x = rng.normal(size=(M, n))
    x *= np.sqrt(level * alpha_s / V(x)) if V(x) > 0 else 0.0
    for _k in range(40):
        L = _dense(member_graph(s.graph, fam[int(rng.integers(len(fam)))]))
        u = (L @ x) @ K.T
        assert np.abs(u).max() <= 0.1 * (1 + 1e-9)
        w = rng.choice([-w_max, w_max], size=(M, n)) if rng.random() < 0.5 else rng.uniform(-w_max, w_max, size=(M, n))
        x = x @ A.T + u @ B.T + w
        assert V(x) <= alpha_s * (1 + 1e-9)


def test_the_member_budget_follows_the_work() -> None:
    """10⁴ members on small graphs, 2000 on 1000 agents, never fewer: a family of 7,807
    members on 12 agents (more than the 2000 of a large graph) is proved member by member."""
    from certify.analysis.graph import analyse_graph, spectral_enclosure
    from certify.analysis.network import certify_network_connected, certify_network_spectrum
    from certify.trusted.core.network import Network, member_proof_budget

    assert member_proof_budget(12) == 10_000 and member_proof_budget(1000) == 2000 == member_proof_budget(10**5)
    assert member_proof_budget(400) == 5000
    # a family of downdates (failures = k) affords ten times the work
    assert member_proof_budget(1000, True) == 10_000 and member_proof_budget(4000, True) == 5000
    assert member_proof_budget(10**5, True) == 2000
    g = _graph(nx.circulant_graph(12, [1, 2, 3]))  # 36 links, three down: 1 + 36 + 630 + 7140 members
    net = Network(Failures(3), "arbitrary")
    a = analyse_graph(g)
    enc = spectral_enclosure(g, a.algebraic_connectivity, a.lambda_max)
    c, _fam = certify_network_spectrum(g, net, enc, certify_network_connected(g, net).status is Status.PASS)
    assert c.status is Status.PASS and c.witness["lower"] == "members" and net.count(g) == 7807


def test_algorithm_2_under_random_burst_and_adversarial_schedules() -> None:
    """The thesis' variant with one link of its cycle allowed down at any step: Algorithm 2
    runs under the three schedules as information; the adversary's first member is the
    one that maximises the next disagreement of the linear part, recomputed here."""
    from certify.crosscheck import dmpc_crosscheck
    from protocols.dmpc import DmpcData

    text = example_text("dmpc5") + '\n[network]\nfailures = 1\nswitching = "arbitrary"\n'
    r = run_certificates(loads_scenario(text))
    x = dmpc_crosscheck(r).as_json()
    fams = x["families"]
    for mode in ("random", "burst", "adversarial"):
        f = fams[f"{mode} switching"]
        assert f["steps"] == r.scenario.steps and "simulated only" in f["information"] and f["members_met"] >= 1
    s = r.scenario
    data = DmpcData.from_scenario(s)
    X = np.array([[float(v) for v in row] for row in s.x0])

    def spread(failed: tuple[int, ...]) -> float:
        Y = X @ data.A.T + (_dense(member_graph(s.graph, failed)) @ X) @ data.K.T @ data.B.T
        return float(((Y - Y.mean(axis=0)) ** 2).sum())

    best = max(members(s.graph, 1), key=spread)
    assert fams["adversarial switching"]["schedule"][0] == [[s.graph.edges[e][0] + 1, s.graph.edges[e][1] + 1] for e in best]


@pytest.mark.parametrize("switching", ["static", "arbitrary"])
def test_a_complete_graph_of_40_with_four_links_down_ends_undecided_without_the_exact_refutation(switching: str) -> None:
    """1.5·10¹⁰ members: counted, never enumerated; the gain is not proved on the family's
    wide interval, and the exact Schur–Cohn refutation of Φ|_D (dimension 78, which took
    minutes) is not tried beyond dimension 48 — the reason says so."""
    r = run_certificates(loads_scenario(_text("complete", 40, f'failures = 4\nswitching = "{switching}"')))
    gain = next(c for c in r.certificates if c.id == "gain.riccati")
    assert r.verdict is Verdict.INCONCLUSIVE
    assert gain.status is Status.INCONCLUSIVE and "dimension 78; the exact refutation is limited to 48" in gain.reason
