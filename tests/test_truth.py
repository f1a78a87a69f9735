"""What the tool says must be true: it certifies the network the user gave, a campaign
that ran nothing is not a pass, each scheme requires exactly its theorem's premises, and
the tool never blames the user for a field it wrote itself."""

from __future__ import annotations

import math
from fractions import Fraction

import networkx as nx
import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given
from hypothesis import strategies as st
from test_api import OSC  # the oscillators of the shipped example, as arrays

from certify import Scenario, certify
from certify.certificate import Certificate, Status, Verdict
from certify.design import design
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario, scenario_from_dict
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.catalogue import catalogue
from certify.trusted.core.errors import ScenarioError, printable
from certify.trusted.core.exact.poly import charpoly, charpoly_faddeev, is_schur

PATH_L = np.array([[1, -1, 0, 0], [-1, 2, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]], dtype=float)


# ----------------------------------------------------------------- the network the user gave


@pytest.mark.parametrize(
    ("graph", "words"),
    [
        (nx.DiGraph([(0, 1), (1, 2), (2, 3)]), "directed graph (DiGraph)"),
        (nx.MultiDiGraph([(0, 1), (1, 2), (2, 3)]), "directed graph (MultiDiGraph)"),
        (nx.MultiGraph([(0, 1), (0, 1), (1, 2), (2, 3)]), "parallel edges"),
        (nx.Graph([(0, 0), (0, 1), (1, 2), (2, 3)]), "self loop"),
        (sp.csr_matrix(np.triu(PATH_L)), "not symmetric"),
        (np.triu(PATH_L), "symmetric"),
    ],
)
def test_a_network_that_is_not_undirected_and_simple_is_refused(graph, words):
    """A directed path used to come back CERTIFIED as the undirected one."""
    with pytest.raises(ScenarioError, match="graph") as info:
        Scenario.from_arrays(graph=graph, **OSC)
    assert words in str(info.value)


def test_a_directed_graph_whose_links_all_work_both_ways_certifies_once_made_undirected():
    two_way = nx.DiGraph([(0, 1), (1, 0), (1, 2), (2, 1), (2, 3), (3, 2)])
    s = Scenario.from_arrays(graph=two_way.to_undirected(), **OSC)
    assert s.data.graph.edges == ((0, 1), (1, 2), (2, 3))


@pytest.mark.parametrize("fmt", ["csr", "coo", "csc"])
def test_a_scipy_sparse_laplacian_gives_the_scenario_of_the_dense_one(fmt):
    dense = Scenario.from_arrays(graph=PATH_L, **OSC)
    sparse = Scenario.from_arrays(graph=sp.coo_matrix(PATH_L).asformat(fmt), **OSC)
    assert sparse.data.graph == dense.data.graph and sparse.data.sha256 == dense.data.sha256


def test_a_weighted_sparse_laplacian_keeps_its_weights_exactly():
    L = sp.csr_matrix(0.1 * PATH_L)  # 0.1 + 0.1 is not 0.2 in binary64; the decimal text is
    s = Scenario.from_arrays(graph=L, **OSC)
    assert set(s.data.graph.weights or ()) == {Fraction(1, 10)}
    bad = sp.csr_matrix(PATH_L + np.diag([0.5, 0, 0, 0]))
    with pytest.raises(ScenarioError, match="row 0"):
        Scenario.from_arrays(graph=bad, **OSC)


# ----------------------------------------------------------------- claims no more than it ran


def test_a_campaign_whose_properties_ran_nothing_is_exit_3(tmp_path, capsys):
    from certify import cli

    code = cli.main(["fuzz", "--examples", "2", "--time-budget", "0.001", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 3
    assert "ran no example" in out and "untested, not passed" in out and "no counterexample found in 0" in out


def test_the_fuzz_budget_is_shared_between_the_properties(monkeypatch, tmp_path):
    """Each property gets an equal share of what is left, so a slow first one cannot leave
    the others with nothing."""
    import time

    from certify.campaigns import fuzz as fz

    given_deadlines: list[float] = []

    def fake(prop, *, deadline, **_kw):
        given_deadlines.append(deadline - time.monotonic())
        time.sleep(0.05)
        return fz.CampaignResult(prop, "tube", examples=1)

    monkeypatch.setattr(fz, "run_campaign", fake)
    props = ["soundness", "check", "relabel", "coordinates"]
    fz.fuzz(props, budget=4.0, out=tmp_path, progress=False)
    assert len(given_deadlines) == 4
    assert 0.9 < given_deadlines[0] <= 1.0  # a quarter of 4 s
    # what a property leaves unused goes to the ones after it: never less than a fair share
    assert all(d > 0.9 for d in given_deadlines) and given_deadlines[-1] > 3.0


def test_a_sweep_row_names_the_certificate_that_decides_a_not_certified_verdict():
    from certify.bundle import make_bundle
    from certify.campaigns.sweep import RESULT_COLUMNS, _row_from_bundle

    text = example_text("oscillators").replace("w_inf = 0.003", "w_inf = 0.03")
    b = make_bundle(run_certificates(loads_scenario(text)), crosscheck=Crosscheck.skipped("test"), command="t")
    row = _row_from_bundle(b)
    assert row["verdict"] == "NOT CERTIFIED"
    assert row["first_not_pass"] == "tube.tightened_inputs FAIL" and "too large" in row["first_not_pass_reason"]
    assert {"first_not_pass", "first_not_pass_reason"} <= set(RESULT_COLUMNS)


# ----------------------------------------------------------------- each theorem's premises

DOUBLE_INTEGRATORS = """
name = "di_corrected"
protocol = "dmpc"
[agents]
A = [[1, 0.1], [0, 1]]
B = [[0.005], [0.1]]
[graph]
family = "cycle"
agents = 4
[bounds]
u_inf = 1
[design]
Q = [[1, 0], [0, 1]]
R = [[1]]
[mpc]
horizon = 30
[initial]
x0 = [[0.1, 0], [-0.1, 0.05], [0.05, -0.05], [0, 0.02]]
[dmpc]
variant = "corrected"
[simulation]
steps = 40
"""


def test_double_integrators_certify_under_the_corrected_variant():
    """Theorem R does not need semi-stability (docs/theory.md §6.5): the standard consensus
    agent, whose eigenvalue 1 is double, is CERTIFIED, and the check re-derives it."""
    b = certify(Scenario.from_toml(DOUBLE_INTEGRATORS))
    assert b["system.semistable"]["status"] == "FAIL" and not b["system.semistable"]["required"]
    assert b.verdict == "CERTIFIED" and b.check()
    assert not b.data["crosscheck"]["contradictions"]


def test_each_variant_requires_exactly_its_theorems_premises():
    corrected = {e.id for e in catalogue(design(loads_scenario(DOUBLE_INTEGRATORS))) if e.required}
    assert corrected == {
        "graph.undirected",
        "graph.connected",
        "graph.spectrum",
        "dmpc.mode_decrease",
        "dmpc.terminal_admissible",
        "dmpc.reference",
        "dmpc.initial_feasibility",
        "dmpc.recursive_feasibility",
        "dmpc.convergence",
    }
    thesis = {e.id for e in catalogue(design(loads_scenario(example_text("dmpc5")))) if e.required}
    assert {"system.semistable", "dmpc.tightened_inputs", "gain.riccati"} <= thesis


# ----------------------------------------------------------------- fields the tool writes


def _designed_doc(**design: object) -> dict:
    import tomllib

    doc = tomllib.loads(example_text("dmpc5_designed"))
    doc["design"].update(design)
    return doc


@pytest.mark.parametrize(
    ("extra", "field"),
    [({"epsilon": "1/1000"}, "design.epsilon"), ({"P": [[int(i == j) for j in range(5)] for i in range(5)]}, "design.P")],
)
def test_the_distributed_designer_names_the_tube_field_it_does_not_use(extra, field):
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(_designed_doc(**extra))
    assert info.value.field == field and "not both" not in str(info.value)  # the old message blamed the user


def test_a_user_written_generated_from_is_refused_but_the_tools_own_round_trips():
    text = example_text("dmpc5_designed").replace("agents = 5\n", 'agents = 5\ngenerated_from = {family = "x"}\n', 1)
    with pytest.raises(ScenarioError, match="graph.generated_from"):
        design(loads_scenario(text))
    s = design(loads_scenario(example_text("dmpc5_designed")))
    assert "generated_from" in s.canonical["graph"] and "generated_from" in s.canonical["design"]
    assert scenario_from_dict(s.canonical).sha256 == s.sha256  # the tool's canonical form keeps it


def test_a_scenario_written_from_a_canonical_form_reads_back():
    from certify.input.scenario import scenario_to_toml

    s = design(loads_scenario(example_text("dmpc5_designed")))
    text = scenario_to_toml(s.canonical)
    assert "# [graph] was generated" in text
    again = design(loads_scenario(text))
    assert again.A == s.A and again.K == s.K and again.graph == s.graph


# ----------------------------------------------------------------- exact cores that must be fast and right


@given(
    st.integers(5, 8).flatmap(
        lambda n: st.lists(st.lists(st.fractions(-3, 3, max_denominator=7), min_size=n, max_size=n), min_size=n, max_size=n)
    )
)
def test_flints_characteristic_polynomial_is_the_faddeev_leverrier_one(rows):
    A = tuple(tuple(r) for r in rows)
    assert charpoly(A) == charpoly_faddeev(A)


@given(st.lists(st.complex_numbers(max_magnitude=1.6, allow_nan=False, allow_infinity=False), min_size=1, max_size=6))
def test_the_normalised_schur_cohn_test_agrees_with_the_roots(roots):
    """Away from the unit circle the exact test says Schur iff every root is inside."""
    rs = [complex(round(z.real, 2), round(z.imag, 2)) for z in roots]
    rs = rs + [z.conjugate() for z in rs if abs(z.imag) > 0]  # real coefficients
    if any(abs(abs(z) - 1) < 1e-3 for z in rs):
        return
    coeffs = np.real_if_close(np.poly(rs))[::-1]
    p = tuple(Fraction(round(float(np.real(c)) * 10**8), 10**8) for c in coeffs)
    if any(abs(abs(z) - 1) < 1e-2 for z in np.roots([float(c) for c in p[::-1]])):
        return  # rounding moved a root near the circle
    assert is_schur(p) == all(abs(z) < 1 for z in np.roots([float(c) for c in p[::-1]]))


def test_the_schur_test_of_a_thirty_fold_root_is_fast():
    """(z − 1/2)³⁰ took more than a minute before the transform was normalised."""
    import time

    n = 30
    A = tuple(
        tuple(Fraction(1, 2) if i == j else Fraction(1, 10) if j == i + 1 else Fraction(0) for j in range(n))
        for i in range(n)
    )
    t0 = time.perf_counter()
    ok = is_schur(charpoly(A))
    assert ok
    assert time.perf_counter() - t0 < 30  # generous: a regression would take minutes, not seconds


# ----------------------------------------------------------------- what is printed and stored


def test_printable_escapes_what_could_draw_on_a_terminal():
    assert printable("a\x1b[31m\rb\u202e\ud800") == "a\\x1b[31m\\x0db\\u202e\\ud800"
    assert printable("λ ≤ 1, état\n\tnext") == "λ ≤ 1, état\n\tnext"


def test_a_non_finite_float_in_information_is_stored_as_none():
    c = Certificate(id="x", title="t", statement="s", status=Status.PASS, info={"r": [[math.nan, 1.0]], "q": math.inf})
    assert c.to_json()["info"] == {"r": [[None, 1.0]], "q": None}


def test_an_all_zero_s2_gives_a_bundle_and_a_verdict(tmp_path):
    text = example_text("dmpc5")
    start = text.index("S2 = ")
    end = text.index("beta_s")
    zero = "S2 = " + str([[0] * 5] * 5) + "\n"
    b = certify(Scenario.from_toml(text[:start] + zero + text[end:]), simulate=False)
    assert b.verdict == Verdict.NOT_CERTIFIED.value and b.check()
    assert b.report(tmp_path / "r.html").exists()


# ----------------------------------------------------------------- a reference start each agent computes alone


def _local(text: str) -> str:
    return text.replace('variant = "corrected"', 'variant = "corrected"\nreference_start = "local"')


def test_the_local_reference_start_is_theta_times_each_agents_own_state():
    from certify.trusted.core.scenario import disagreement_value
    from certify.trusted.dmpc.corrected import reference

    s = design(loads_scenario(_local(example_text("dmpc5_designed"))))
    assert s.reference_start == "local" and s.canonical["dmpc"]["reference_start"] == "local"
    ref = reference(s, steps=0)
    assert [tuple(v) for v in ref.r[0]] == [tuple(s.theta * v for v in x) for x in s.x0]
    # V is homogeneous and vanishes on agreement: the same θ works for both starts
    assert s.theta**2 * disagreement_value(s.graph, s.S2, s.x0) == ref.V0


def test_the_local_start_certifies_and_claims_consensus_on_theta_xbar():
    b = certify(Scenario.from_toml(_local(DOUBLE_INTEGRATORS.replace("x0 = [[0.1", "x0 = [[0.9"))), simulate=True)
    assert b.verdict == "CERTIFIED" and b.check()
    assert "θx̄" in b["dmpc.convergence"]["statement"] and "θ·x(0)" in b["dmpc.reference"]["statement"]
    assert not b.data["crosscheck"]["contradictions"]


def test_the_reference_start_is_part_of_what_the_checker_re_derives():
    from certify.trusted.core.jsonio import certificates_sha256
    from certify.trusted.core.scenario import scenario_sha256

    b = certify(Scenario.from_toml(_local(example_text("dmpc5_designed"))), simulate=False)
    data = b.data
    del data["scenario"]["dmpc"]["reference_start"]  # claim the mean start with the local witness
    data["scenario_sha256"] = scenario_sha256(data["scenario"])
    data["certificates_sha256"] = certificates_sha256(data["certificates"])
    assert not b.check()


def test_the_reference_start_is_refused_where_it_means_nothing():
    with pytest.raises(ScenarioError, match="dmpc.reference_start"):
        loads_scenario(example_text("dmpc5").replace("delta = 0.3", 'delta = 0.3\nreference_start = "local"'))
    with pytest.raises(ScenarioError, match="dmpc.reference_start"):
        loads_scenario(
            example_text("dmpc5_designed").replace('variant = "corrected"', 'variant = "corrected"\nreference_start = "x"')
        )


# ----------------------------------------------------------------- telling the user what to change


def test_python_dash_m_certify_is_the_command(tmp_path):
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "certify", "example"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "oscillators" in proc.stdout


def test_from_toml_given_a_path_points_to_load():
    with pytest.raises(ScenarioError, match=r"Scenario\.load"):
        Scenario.from_toml("examples/oscillators.toml")


def test_the_index_shows_what_decides_a_verdict_that_is_not_certified(tmp_path):
    from reports.html import _index_rows

    text = example_text("oscillators").replace("w_inf = 0.003", "w_inf = 0.03")
    b = certify(Scenario.from_toml(text), simulate=False)
    (tmp_path / "a").mkdir()
    b.save(tmp_path / "a" / "certificate.json")
    row = _index_rows(tmp_path)[0]
    assert row["verdict"] == "NOT CERTIFIED" and row["margin_id"] == "tube.tightened_inputs FAIL"


def test_the_thesis_variants_open_claim_names_the_corrected_variant():
    r = run_certificates(loads_scenario(example_text("dmpc5")))
    rec = next(c for c in r.certificates if c.id == "dmpc.recursive_feasibility")
    assert rec.status is Status.INCONCLUSIVE and 'variant = "corrected"' in rec.reason


def _six_oscillators() -> str:
    return (
        example_text("oscillators")
        .replace("laplacian = [[1, -1, 0, 0], [-1, 2, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]]", 'family = "path"\nagents = 6')
        .replace("u_inf = 0.1", "u_inf = 0.2")
        .replace("w_inf = 0.003", "w_inf = [0.004, 0.004]")
        .replace("horizon = 10", 'horizon = 5\nterminal = "polytope"')
        .replace(
            "x0 = [[-0.08, 0.11], [0.12, -0.08], [-0.09, -0.14], [-0.12, 0.04]]",
            "x0 = [[0.5, 0.3], [-0.6, 0.3], [0.7, -0.3], [-0.8, -0.3], [0.9, 0.3], [-1.0, 0.3]]",
        )
    )


def test_a_terminal_set_that_is_not_proved_says_what_to_try(monkeypatch):
    """Six oscillators, N = 5, the polytope only, its proof made to fail: not proved, and
    the notes name the other kind and how much of the input bound the disturbance uses."""
    from certify.tube.terminals import PolytopeKind

    monkeypatch.setattr(PolytopeKind, "find", lambda self, tm, mc, say: "no box around X_f was proved")
    r = run_certificates(loads_scenario(_six_oscillators()))
    c = next(c for c in r.certificates if c.id == "tube.terminal_constraints")
    assert c.status is Status.INCONCLUSIVE and "no box around X_f was proved" in c.reason
    notes = c.reason  # no set was returned: the notes are the reason
    assert 'try: terminal = "ellipsoid"' in notes and "the disturbance already uses" in notes and "%" in notes


def test_a_dual_degenerate_box_is_finished_by_exact_pivots_and_rechecks():
    """The same six oscillators: the box LPs around X_f have multipliers like −1e−20 (dual
    degenerate); exact pivots finish them, so the polytope is proved, and the bundle checks."""
    import json

    from certify.bundle import make_bundle
    from certify.results import Crosscheck
    from certify.trusted.checker import check_bundle

    r = run_certificates(loads_scenario(_six_oscillators()))
    by = {c.id: c for c in r.certificates}
    assert by["tube.terminal_constraints"].status is Status.PASS
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert [f for f in check_bundle(b) if not f.ok] == []


def test_the_relabel_law_compares_pass_margins_and_not_the_refutation_found(monkeypatch):
    """A FAIL's margin measures the refutation found (the first agent refuted), which a
    relabelling may change; a PASS margin is a minimum over every agent and must not."""
    from certify.campaigns import fuzz as fz

    outcomes = iter(
        [
            fz.Outcome("NOT CERTIFIED", {"a": -4.16, "b": 0.5}, [], [], {"a": "FAIL", "b": "PASS"}),
            fz.Outcome("NOT CERTIFIED", {"a": -3.36, "b": 0.5}, [], [], {"a": "FAIL", "b": "PASS"}),
            fz.Outcome("NOT CERTIFIED", {"a": -4.16, "b": 0.5}, [], [], {"a": "FAIL", "b": "PASS"}),
            fz.Outcome("NOT CERTIFIED", {"a": -4.16, "b": 0.4}, [], [], {"a": "FAIL", "b": "PASS"}),
        ]
    )
    monkeypatch.setattr(fz, "_evaluate", lambda _s: next(outcomes))
    monkeypatch.setattr(fz, "scenario_from_dict", lambda d: d)
    fz._relational({}, {}, "relabel", margins=True)  # the FAIL margin may move
    with pytest.raises(fz.PropertyViolationError, match="margin of b"):
        fz._relational({}, {}, "relabel", margins=True)


def test_the_corrected_variant_with_the_audit_carries_the_catalogues_audit_finding():
    """audit = "thesis" lists dmpc.terminal_set.as_published for both variants; the
    corrected variant's producers emitted none before the registry (the run stopped on an
    assertion), now the finding is there and the bundle re-checks."""
    import json

    from certify.bundle import make_bundle
    from certify.trusted.checker import check_bundle

    text = 'audit = "thesis"\n' + example_text("dmpc5_designed")
    r = run_certificates(loads_scenario(text))
    ids = [c.id for c in r.certificates]
    assert ids[-1] == "dmpc.terminal_set.as_published" and "dmpc.convergence" in ids
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert [f for f in check_bundle(b) if not f.ok] == []
