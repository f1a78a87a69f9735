"""Relative state bounds in the tube scheme (docs/theory.md §5.6, Theorem S): reading,
the exact tightening against an independent float computation, the shipped platoon
examples, tampering, monotonicity and the simulations."""

from __future__ import annotations

import copy
import json
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, note, settings
from hypothesis import strategies as st
from strategies import connected_graphs, laplacian_of

from certify.bundle import make_bundle
from certify.certificate import Status, Verdict
from certify.crosscheck import tube_crosscheck
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario, scenario_from_dict
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.checker import check_bundle
from certify.trusted.core.errors import ScenarioError
from certify.trusted.tube.states import state_rows, state_tightening

OSC = example_text("oscillators")


def _with(text: str, bounds: str) -> str:
    return text.replace("w_inf = 0.003", "w_inf = 0.003\n" + bounds)


@pytest.mark.parametrize(
    ("bounds", "field", "words"),
    [
        ("relative_inf = -1", "bounds.relative_inf", "positive"),
        ("relative_inf = [0.5, 0]", "bounds.relative_inf[1]", "positive"),
        ("relative_inf = [0.5]", "bounds.relative_inf", "2"),
        ("relative_H = [[1, 0]]\nrelative_h = [1]", "bounds.relative_H", "unbounded"),
        ("relative_H = [[1, 0], [-1, 0], [0, 1], [0, -1]]", "bounds.relative_H", "go together"),
        ("relative_H = [[1, 0], [-1, 0], [0, 1], [0, -1]]\nrelative_h = [1, 1, 1, -1]", "bounds.relative_h[3]", "positive"),
        ('relative_inf = 1\nrelative_pairs = "some"', "bounds.relative_pairs", "edges"),
        ('relative_pairs = "all"', "bounds.relative_pairs", "goes with"),
        ("relative_inf = 1\nrelative_H = [[1, 0]]\nrelative_h = [1]", "bounds.relative_inf", "not both"),
        ("x_inf = [5]", "bounds.x_inf", "2"),
        ("x_H = [[1, 0]]\nx_h = [1]", "bounds.x_H", "unbounded"),
        ("x_inf = -5", "bounds.x_inf", "positive"),
        ("relative_inf = 1e40", "bounds.relative_inf", ""),
    ],
)
def test_hostile_state_bounds_are_refused_by_name(bounds: str, field: str, words: str) -> None:
    with pytest.raises(ScenarioError) as err:
        loads_scenario(_with(OSC, bounds))
    assert err.value.field == field
    assert words in str(err.value)


def test_the_thesis_variant_refuses_state_bounds_and_names_the_corrected_one() -> None:
    thesis = example_text("dmpc5").replace("u_inf = 0.3", "u_inf = 0.3\nrelative_inf = 1")
    with pytest.raises(ScenarioError) as err:
        loads_scenario(thesis)
    assert err.value.field == "bounds.relative_inf" and 'variant = "corrected"' in str(err.value)
    with pytest.raises(ScenarioError) as err:
        loads_scenario(example_text("dmpc5").replace("u_inf = 0.3", "u_inf = 0.3\nx_inf = 1"))
    assert err.value.field == "bounds.x_inf"


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ("rho = -1", "dmpc.rho[0]"),
        ("rho = [1, 1]", "dmpc.rho"),
        ("rho = 1e40", "dmpc.rho"),
    ],
)
def test_hostile_tube_radii_are_refused_by_name(change: str, field: str) -> None:
    text = example_text("dmpc5_designed_spacing").replace('variant = "corrected"', f'variant = "corrected"\n{change}')
    with pytest.raises(ScenarioError) as err:
        loads_scenario(text)
    assert err.value.field == field


def test_a_radius_without_a_state_bound_is_refused() -> None:
    text = example_text("dmpc5_designed").replace('variant = "corrected"', 'variant = "corrected"\nrho = 1')
    with pytest.raises(ScenarioError) as err:
        loads_scenario(text)
    assert err.value.field == "dmpc.rho" and "goes with" in str(err.value)


@pytest.fixture(scope="module")
def corrected():

    r = run_certificates(loads_scenario(example_text("dmpc5_designed_spacing")))
    return r, json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))


def test_theorem_rs_certifies_the_corrected_spacing_example_exactly(corrected) -> None:
    """The condition of Theorem Rₛ recomputed here from the scenario's numbers: the
    default ρ leaves room s_r ≥ √(V(r(0))·R̄·(S2⁻¹)_cc) in every state (R̄ = 1 on edges)."""
    from certify.trusted.core.exact import solve

    r, b = corrected
    s = r.scenario
    assert r.verdict is Verdict.CERTIFIED and [f for f in check_bundle(b) if not f.ok] == []
    by = {c.id: c for c in r.certificates}
    assert by["dmpc.state_bounds"].status is Status.PASS and by["dmpc.state_bounds"].required
    V0 = Fraction(by["dmpc.reference"].witness["V0"])
    assert s.rho is not None and all(v > 0 for v in s.rho)
    for c in range(s.n):
        e = tuple((Fraction(int(k == c)),) for k in range(s.n))
        inv_cc = solve(s.S2, e)[c][0]
        room = Fraction(4) - 2 * s.rho[c]
        assert room > 0 and room * room >= V0 * inv_cc
        # the default is the largest with six decimals: one more millionth breaks it
        over = Fraction(4) - 2 * (s.rho[c] + Fraction(1, 10**6))
        assert over < 0 or over * over < V0 * inv_cc


def test_the_corrected_plans_keep_the_local_tube_and_a_forged_one_is_caught(corrected) -> None:
    from certify.bundle import certificates_sha256

    r, b = corrected
    forged = copy.deepcopy(b)
    forged["scenario"]["dmpc"]["rho"] = ["1/1000"] * r.scenario.n  # a tube the plans do not keep
    from certify.trusted.core.scenario import scenario_sha256

    forged["scenario_sha256"] = scenario_sha256(forged["scenario"])
    forged["certificates_sha256"] = certificates_sha256(forged["certificates"])
    bad = {f.subject for f in check_bundle(forged) if not f.ok}
    assert "dmpc.initial_feasibility" in bad


def test_the_corrected_simulation_keeps_the_relative_bound(corrected) -> None:
    from certify.crosscheck import corrected_crosscheck

    r, _b = corrected
    cc = corrected_crosscheck(r).as_json()
    fam = cc["families"]["undisturbed"]
    assert cc["contradictions"] == [] and fam["infeasible_steps"] == []
    assert fam["min_state_slack"] >= 0


def test_the_canonical_form_keeps_the_bound_and_is_a_fixed_point() -> None:
    from certify.trusted.core.scenario import scenario_from_dict

    s = loads_scenario(_with(OSC, 'relative_inf = [0.5, 0.4]\nrelative_pairs = "all"'))
    assert s.canonical["bounds"]["relative_inf"] == ["1/2", "2/5"] and s.canonical["bounds"]["relative_pairs"] == "all"
    assert scenario_from_dict(s.canonical).canonical == s.canonical
    assert len(s.state_pairs) == 6 and len(state_rows(s)) == 6 * 4
    edges = loads_scenario(_with(OSC, "relative_inf = 0.5"))
    assert "relative_pairs" not in edges.canonical["bounds"] and edges.state_pairs == ((0, 1), (1, 2), (2, 3))


@pytest.mark.parametrize("pairs", ["edges", "all"])
def test_the_exact_tightening_is_the_float_support_sum(pairs: str) -> None:
    """τ_N computed independently with dense float powers of Φ."""
    s = loads_scenario(_with(OSC, f'relative_inf = [0.5, 0.4]\nrelative_pairs = "{pairs}"'))
    K = run_certificates(loads_scenario(OSC)).gain.K
    tau = state_tightening(s, K, s.horizon)
    A, B, Kf = (np.array(v, dtype=float) for v in (s.A, s.B, K))
    L = np.array(s.laplacian, dtype=float)
    M, n = s.agents, s.n
    Phi = np.kron(np.eye(M), A) + np.kron(L, B @ Kf)
    H = np.array(s.relative.H, dtype=float)
    rows = state_rows(s)
    R = np.zeros((len(rows), M * n))
    for k, (i, j, r) in enumerate(rows):
        R[k, i * n : (i + 1) * n] = H[r]
        R[k, j * n : (j + 1) * n] = -H[r]
    acc, P = np.zeros(len(rows)), np.eye(M * n)
    for t in range(s.horizon):
        assert np.allclose([float(v) for v in tau[t]], acc, rtol=1e-12, atol=1e-15)
        acc = acc + np.abs(R @ P).sum(axis=1) * 0.003
        P = Phi @ P
    assert np.allclose([float(v) for v in tau[s.horizon]], acc, rtol=1e-12, atol=1e-15)
    assert all(b >= a for a, b in zip(tau[1], tau[2], strict=True))  # the sets shrink


@pytest.fixture(scope="module")
def platoon():
    r = run_certificates(loads_scenario(example_text("platoon6_spacing")))
    return r, json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("test"), command="t")))


def test_the_platoon_is_certified_with_its_state_bounds_and_rechecks(platoon) -> None:
    r, b = platoon
    assert r.verdict is Verdict.CERTIFIED
    by = {c.id: c for c in r.certificates}
    for ident in ("tube.tightened_states", "tube.terminal_states"):
        assert by[ident].status is Status.PASS and by[ident].required
    assert "tube.terminal_states" in by["tube.recursive_feasibility"].depends_on
    assert [f for f in check_bundle(b) if not f.ok] == []


def test_the_too_tight_platoon_names_the_pair_the_row_and_the_step() -> None:
    r = run_certificates(loads_scenario(example_text("platoon6_spacing_too_tight")))
    assert r.verdict is Verdict.NOT_CERTIFIED
    c = next(c for c in r.certificates if c.id == "tube.tightened_states")
    assert c.status is Status.FAIL and c.witness["row"] == 1 and 1 <= c.witness["step"] <= r.scenario.horizon
    i, j = c.witness["pair"]
    assert abs(i - j) == 1  # an edge of the path
    tau = Fraction(c.witness["tau_N"])
    assert tau >= Fraction(1, 100)  # the disturbance's reach is at least the bound
    b = make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")
    assert [f for f in check_bundle(json.loads(json.dumps(b))) if not f.ok] == []


@pytest.mark.parametrize(
    ("ident", "key", "value"),
    [
        ("tube.tightened_states", "pair", [1, 2]),
        ("tube.tightened_states", "row", 2),
        ("tube.tightened_states", "tau_N", "1/1000"),
        ("tube.terminal_states", "kind", "ellipsoid"),
        ("tube.terminal_states", "rows", []),
    ],
)
def test_tampering_with_a_state_witness_is_caught(platoon, ident: str, key: str, value: object) -> None:
    _r, b = platoon
    forged = copy.deepcopy(b)
    c = next(c for c in forged["certificates"] if c["id"] == ident)
    assert c["witness"].get(key) != value
    c["witness"][key] = value
    from certify.bundle import certificates_sha256

    forged["certificates_sha256"] = certificates_sha256(forged["certificates"])
    bad = {f.subject for f in check_bundle(forged) if not f.ok}
    assert ident in bad


def test_a_forged_pass_of_the_too_tight_platoon_is_refused() -> None:
    r = run_certificates(loads_scenario(example_text("platoon6_spacing_too_tight")))
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    c = next(c for c in b["certificates"] if c["id"] == "tube.tightened_states")
    c["status"], c["reason"] = "PASS", ""
    c["witness"].pop("step")
    from certify.bundle import certificates_sha256

    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert "tube.tightened_states" in {f.subject for f in check_bundle(b) if not f.ok}


def test_both_terminal_kinds_prove_condition_iii_and_a_forged_multiplier_is_caught() -> None:
    """The polytope (state rows in its search) and the ellipsoid (level capped by (iii))."""
    from certify.bundle import certificates_sha256

    for kind in ("polytope", "ellipsoid"):
        text = example_text("platoon6_spacing").replace("horizon = 10", f'horizon = 10\nterminal = "{kind}"')
        r = run_certificates(loads_scenario(text))
        c = next(c for c in r.certificates if c.id == "tube.terminal_states")
        assert r.verdict is Verdict.CERTIFIED and c.status is Status.PASS and c.witness["kind"] == kind, kind
        b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
        assert [f for f in check_bundle(b) if not f.ok] == []
        if kind == "polytope":  # scale up one multiplier of a state row's safe bound
            cw = next(c for c in b["certificates"] if c["id"] == "tube.terminal_states")["witness"]
            row = next(w for w in cw["rows"] if "y" in w and w["y"])
            k = next(iter(row["y"]))
            row["y"][k] = str(Fraction(row["y"][k]) * 1000)
            b["certificates_sha256"] = certificates_sha256(b["certificates"])
            assert "tube.terminal_states" in {f.subject for f in check_bundle(b) if not f.ok}


@pytest.mark.parametrize("looser", ["[0.6, 0.5]", "[0.5, 0.8]", "[2, 2]"])
def test_a_looser_bound_keeps_the_platoon_certified(looser: str) -> None:
    text = example_text("platoon6_spacing").replace("relative_inf = [0.5, 0.5]", f"relative_inf = {looser}")
    assert run_certificates(loads_scenario(text)).verdict is Verdict.CERTIFIED


def test_the_simulations_keep_every_relative_state_inside_its_bound(platoon) -> None:
    """Random, vertex and adversarial disturbances: the smallest slack of the untightened
    relative rows stays ≥ 0 and nothing contradicts a PASS."""
    r, _b = platoon
    cc = tube_crosscheck(r).as_json()
    assert cc["ran"] and cc["contradictions"] == []
    for fam in cc["families"].values():
        assert fam["infeasible_steps"] == []
        assert fam["min_state_slack"] is not None and fam["min_state_slack"] >= -1e-9


def test_the_report_shows_the_state_bounds_and_the_simulated_slack(platoon) -> None:
    from reports import render_report

    r, _b = platoon
    b = json.loads(json.dumps(make_bundle(r, crosscheck=tube_crosscheck(r), command="t")))
    html = render_report(b)
    i, j = next(c for c in b["certificates"] if c["id"] == "tube.tightened_states")["witness"]["pair"]
    assert "Tightened relative state bounds" in html and f"the binding pair is agents {i} and {j}" in html
    assert "Simulated relative states" in html and "inside the bound" in html


_DEEP = __import__("os").environ.get("HYPOTHESIS_PROFILE") == "deep"


@st.composite
def _bounded_scenarios(draw: Any) -> Any:
    """Small random tube scenarios with a relative state bound of the size of x0's spread."""
    from certify.trusted.core.proofs import is_controllable
    from certify.trusted.core.scenario import scenario_from_dict

    n = 2
    den = draw(st.integers(4, 8))
    Aq = [[Fraction(draw(st.integers(-6, 6)), den) for _ in range(n)] for _ in range(n)]
    Bq = [[Fraction(draw(st.integers(-2, 2)), 2)] for _ in range(n)]
    assume(is_controllable(tuple(map(tuple, Aq)), tuple(map(tuple, Bq))))
    g = draw(connected_graphs(min_agents=2, max_agents=4))
    L = laplacian_of(g)
    M = len(L)
    x0 = [[str(Fraction(draw(st.integers(-5, 5)), 100)) for _ in range(n)] for _ in range(M)]
    rel = [draw(st.sampled_from(["3/20", "3/10", "1"])) for _ in range(n)]
    doc = {
        "name": "random",
        "protocol": "tube",
        "agents": {"A": [[str(v) for v in r] for r in Aq], "B": [[str(v) for v in r] for r in Bq]},
        "graph": {"laplacian": [[str(v) for v in r] for r in L]},
        "bounds": {
            "u_inf": "1/10",
            "w_inf": draw(st.sampled_from(["1/1000", "1/500"])),
            "relative_inf": rel,
            "relative_pairs": draw(st.sampled_from(["edges", "all"])),
        },
        "design": {"Q": [["1", "0"], ["0", "1"]], "R": [["1"]], "epsilon": "1/1000"},
        "mpc": {"horizon": draw(st.integers(3, 8))},
        "initial": {"x0": x0},
        "simulation": {"steps": 60, "disturbances": ["random", "vertex", "adversarial"], "seed": draw(st.integers(0, 5))},
    }
    return scenario_from_dict(doc)


@settings(
    max_examples=200 if _DEEP else 6,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(_bounded_scenarios())
def test_certified_state_bounds_hold_in_every_simulation(s: Any) -> None:
    """Theorem S's soundness: CERTIFIED ⇒ random, vertex and adversarial disturbances keep
    every constrained pair's relative state inside its bound, every step feasible."""
    r = run_certificates(s)
    note(str([(c.id, c.status.value, c.reason[:80]) for c in r.certificates]))
    if r.verdict is not Verdict.CERTIFIED:
        return
    cc = tube_crosscheck(r).as_json()
    assert cc["contradictions"] == []
    for fam in cc["families"].values():
        assert fam["infeasible_steps"] == []
        assert fam["min_state_slack"] is not None and fam["min_state_slack"] > -1e-7


def test_relabelling_the_agents_leaves_the_tightening_and_the_verdict() -> None:
    """The tightening of a pair depends on the graph, not on the agents' names: relabel a
    path (1 2 3 4 ↦ 4 3 2 1 and 2 4 1 3) and the multiset of τ_N and the verdict stay."""
    text = _with(OSC, 'relative_inf = [0.5, 0.4]\nrelative_pairs = "all"')
    s = loads_scenario(text)
    K = run_certificates(loads_scenario(OSC)).gain.K
    base = sorted(state_tightening(s, K, s.horizon)[-1])
    for perm in ([3, 2, 1, 0], [1, 3, 0, 2]):
        from certify.trusted.core.scenario import scenario_from_dict

        doc = copy.deepcopy(s.canonical)
        inv = {old: new for new, old in enumerate(perm)}
        doc["graph"]["edges"] = [[inv[a - 1] + 1, inv[b - 1] + 1] for a, b in doc["graph"]["edges"]]
        doc["initial"]["x0"] = [doc["initial"]["x0"][old] for old in perm]
        t = scenario_from_dict(doc)
        assert sorted(state_tightening(t, K, t.horizon)[-1]) == base
        assert run_certificates(t).verdict is run_certificates(s).verdict


def test_an_uncertified_gain_leaves_the_state_certificates_undecided() -> None:
    """The published oscillator gain fails gain.riccati: every tube line, the state ones
    included, is INCONCLUSIVE, and the bundle still re-checks."""
    text = _with(example_text("oscillators_as_published"), "relative_inf = 0.5")
    r = run_certificates(loads_scenario(text))
    by = {c.id: c for c in r.certificates}
    assert by["gain.riccati"].status is Status.FAIL
    assert by["tube.tightened_states"].status is Status.INCONCLUSIVE and by["tube.terminal_states"].required
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert [f for f in check_bundle(b) if not f.ok] == []


@settings(
    max_examples=100 if _DEEP else 5,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(
    st.builds(
        lambda doc, d, pairs: {**doc, "bounds": {**doc["bounds"], "relative_inf": d, "relative_pairs": pairs}},
        __import__("certify.campaigns.strategies", fromlist=["scenario_documents"]).scenario_documents(
            "dmpc", variant="corrected", steps=40
        ),
        st.sampled_from(["1/2", "1", "3"]),
        st.sampled_from(["edges", "all"]),
    )
)
def test_theorem_rs_is_sound_in_simulation(doc: dict[str, Any]) -> None:
    """Theorem Rₛ's soundness on random semi-stable agents and graphs: CERTIFIED ⇒ the
    corrected scheme's simulation keeps every constrained pair inside the bound and every
    local problem feasible."""
    from certify.crosscheck import corrected_crosscheck
    from certify.trusted.core.scenario import scenario_from_dict

    r = run_certificates(scenario_from_dict(doc))
    note(str([(c.id, c.status.value, c.reason[:80]) for c in r.certificates]))
    if r.verdict is not Verdict.CERTIFIED:
        return
    cc = corrected_crosscheck(r).as_json()
    fam = cc["families"]["undisturbed"]
    assert cc["contradictions"] == [] and fam["infeasible_steps"] == []
    assert fam["min_state_slack"] >= -1e-9


def test_a_start_outside_the_bound_is_refuted_by_a_farkas_vector_naming_the_state_row() -> None:
    """Agents 1 and 2 start 0.8 apart in position, beyond the spacing bound 0.5: Problem 2
    is infeasible at x0, and the exact Farkas vector uses the state row of that pair at t = 0."""
    text = example_text("platoon6_spacing").replace("x0 = [[0.2, 0.05]", "x0 = [[0.9, 0.05]")
    r = run_certificates(loads_scenario(text))
    c = next(c for c in r.certificates if c.id == "tube.initial_feasibility")
    assert r.verdict is Verdict.NOT_CERTIFIED and c.status is Status.FAIL
    assert "row 1 of agents 1 and 2 at t = 0" in c.reason
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert [f for f in check_bundle(b) if not f.ok] == []
    # without its state rows the vector is no refutation: the checker refuses the rest
    forged = copy.deepcopy(b)
    cf = next(c for c in forged["certificates"] if c["id"] == "tube.initial_feasibility")
    term = next(c for c in forged["certificates"] if c["id"] == "tube.terminal_constraints")["witness"]
    assert term["kind"] == "polytope"
    start = r.scenario.horizon * 2 * r.scenario.agents + len(term["F"])  # input rows, terminal rows, state rows
    y = cf["witness"]["farkas"]["y"]
    kept = {k: v for k, v in y.items() if int(k) < start}
    assert kept != y
    cf["witness"]["farkas"]["y"] = kept
    from certify.bundle import certificates_sha256

    forged["certificates_sha256"] = certificates_sha256(forged["certificates"])
    assert "tube.initial_feasibility" in {f.subject for f in check_bundle(forged) if not f.ok}


def _stable(bounds: str) -> str:
    return example_text("stable").replace("w_inf = 0.003", "w_inf = 0.003\n" + bounds)


def test_absolute_bounds_for_schur_agents_are_certified_from_the_mean_and_the_deviation() -> None:
    """Schur A: sup_k H_a x̄(k) plus the deviation the relative bound allows; exact, and the
    simulations stay inside."""
    r = run_certificates(loads_scenario(_stable("relative_inf = [0.5, 0.5]\nx_inf = [2, 2]")))
    c = next(c for c in r.certificates if c.id == "tube.absolute_states")
    assert r.verdict is Verdict.CERTIFIED and c.status is Status.PASS and c.required and 0 < c.margin < 1
    cc = tube_crosscheck(r).as_json()
    assert cc["contradictions"] == [] and all(f["min_absolute_slack"] > 0 for f in cc["families"].values())
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert [f for f in check_bundle(b) if not f.ok] == []
    # a bound below what the proof gives is undecided, never refuted by it
    tight = run_certificates(loads_scenario(_stable("relative_inf = [0.5, 0.5]\nx_inf = [1, 1]")))
    assert next(c for c in tight.certificates if c.id == "tube.absolute_states").status is Status.INCONCLUSIVE
    # without a relative bound the deviation from the mean is not bounded for all k
    alone = run_certificates(loads_scenario(_stable("x_inf = [2, 2]")))
    c = next(c for c in alone.certificates if c.id == "tube.absolute_states")
    assert c.status is Status.INCONCLUSIVE and "relative_inf" in c.reason


def _platoon_in_agreement(extra: str = "x_inf = [5, 1]") -> str:
    return (
        example_text("platoon6_spacing")
        .replace("relative_inf = [0.5, 0.5]", "relative_inf = [0.5, 0.5]\n" + extra)
        .replace(
            "x0 = [[0.2, 0.05], [0.1, -0.05], [0, 0], [-0.1, 0.05], [-0.15, 0], [-0.2, -0.05]]",
            "x0 = [[0.1, 0], [0.1, 0], [0.1, 0], [0.1, 0], [0.1, 0], [0.1, 0]]",
        )
    )


def test_double_integrators_in_agreement_are_driven_out_of_an_absolute_bound() -> None:
    """A = [1 0.1; 0 1] is not Schur: the same disturbance on every agent moves the platoon,
    in agreement, out of |x_i| ≤ (5, 1); the FAIL names the step, the checker re-simulates
    it exactly, and a forged step or disturbance is caught."""
    from certify.bundle import certificates_sha256

    r = run_certificates(loads_scenario(_platoon_in_agreement()))
    c = next(c for c in r.certificates if c.id == "tube.absolute_states")
    assert r.verdict is Verdict.NOT_CERTIFIED and c.status is Status.FAIL
    step = c.witness["step"]
    assert 0 < step <= 5000 and f"at step {step}" in c.reason
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert [f for f in check_bundle(b) if not f.ok] == []
    for key, value in (("step", step + 1), ("w", [["1", "1"]])):
        forged = copy.deepcopy(b)
        next(c for c in forged["certificates"] if c["id"] == "tube.absolute_states")["witness"][key] = value
        forged["certificates_sha256"] = certificates_sha256(forged["certificates"])
        assert "tube.absolute_states" in {f.subject for f in check_bundle(forged) if not f.ok}, key


def test_an_absolute_bound_is_undecided_for_a_start_out_of_agreement_and_refused_elsewhere() -> None:
    text = example_text("platoon6_spacing").replace("relative_inf = [0.5, 0.5]", "relative_inf = [0.5, 0.5]\nx_inf = 5")
    r = run_certificates(loads_scenario(text))
    c = next(c for c in r.certificates if c.id == "tube.absolute_states")
    assert c.status is Status.INCONCLUSIVE and "agreement" in c.reason
    with pytest.raises(ScenarioError) as err:  # the thesis' variant has no reference to bound them by
        loads_scenario(example_text("dmpc5").replace("u_inf = 0.3", "u_inf = 0.3\nx_inf = 5"))
    assert err.value.field == "bounds.x_inf" and "corrected" in str(err.value)


def test_oscillators_in_agreement_are_driven_out_by_a_resonant_disturbance() -> None:
    """A = [0 1; −1 0] has eigenvalues ±i: a constant disturbance keeps x̄ bounded, the
    orbit w, Aw, A²w, A³w (all in the box) makes x̄(k) = A^k x̄(0) + k·A^(k−1)w grow; the
    checker re-simulates the cycle exactly."""
    text = (
        example_text("oscillators")
        .replace("w_inf = 0.003", "w_inf = 0.003\nx_inf = [5, 5]")
        .replace(
            "x0 = [[-0.08, 0.11], [0.12, -0.08], [-0.09, -0.14], [-0.12, 0.04]]",
            "x0 = [[0.1, 0], [0.1, 0], [0.1, 0], [0.1, 0]]",
        )
    )
    r = run_certificates(loads_scenario(text))
    c = next(c for c in r.certificates if c.id == "tube.absolute_states")
    assert c.status is Status.FAIL and len(c.witness["w"]) == 4
    # 5 = |k·w̄| needs about 5/0.003 steps: the crossing is not early by accident
    assert 1000 < c.witness["step"] < 5000
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert [f for f in check_bundle(b) if not f.ok] == []


def test_the_corrected_report_states_the_tube_radius_and_the_simulated_slack(corrected) -> None:
    from certify.crosscheck import corrected_crosscheck
    from reports import render_report

    r, _b = corrected
    b = json.loads(json.dumps(make_bundle(r, crosscheck=corrected_crosscheck(r), command="t")))
    html = render_report(b)
    first = f"{float(r.scenario.rho[0]):.4g}"
    assert "dmpc.state_bounds, PASS" in html and f"ρ = ({first}" in html and "Simulated relative states" in html


def test_every_pair_of_a_large_graph_is_refused_at_read_without_listing_the_pairs() -> None:
    """300 agents, every pair: 44,850 pairs are counted, not listed, and the exact
    tightening's workload is refused by name before any work."""
    x0 = "x0 = [" + ", ".join(["[0, 0]"] * 300) + "]"
    text = (
        OSC.replace(
            "laplacian = [[1, -1, 0, 0], [-1, 2, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]]", 'family = "path"\nagents = 300'
        )
        .replace("x0 = [[-0.08, 0.11], [0.12, -0.08], [-0.09, -0.14], [-0.12, 0.04]]", x0)
        .replace("horizon = 10", 'horizon = 10\nterminal = "ellipsoid"')
    )
    with pytest.raises(ScenarioError) as err:
        loads_scenario(_with(text, 'relative_inf = 1\nrelative_pairs = "all"'))
    assert err.value.field == "bounds.relative_pairs" and "44850 pairs" in str(err.value)


def test_without_a_decreasing_v_the_relative_bound_is_undecided_on_both_sides(corrected) -> None:
    """S2 = −I: no default radius (the reader says why, by name), and with a given rho
    dmpc.mode_decrease fails, so dmpc.state_bounds is INCONCLUSIVE; the checker agrees."""
    from certify.trusted.core.scenario import scenario_from_dict

    r, _b = corrected
    doc = copy.deepcopy(r.scenario.canonical)
    n = r.scenario.n
    doc["dmpc"]["S2"] = [["-1" if i == j else "0" for j in range(n)] for i in range(n)]
    doc["dmpc"].pop("theta")
    doc["dmpc"].pop("rho")
    doc["design"].pop("generated_from", None)
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(doc)
    assert err.value.field == "dmpc.rho" and "positive definite" in str(err.value)
    doc["dmpc"]["rho"] = ["1/2"] * n
    t = run_certificates(scenario_from_dict(doc))
    by = {c.id: c for c in t.certificates}
    assert by["dmpc.mode_decrease"].status is Status.FAIL
    assert by["dmpc.state_bounds"].status is Status.INCONCLUSIVE and "mode_decrease" in by["dmpc.state_bounds"].reason
    b = json.loads(json.dumps(make_bundle(t, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert [f for f in check_bundle(b) if not f.ok] == []


def test_a_loose_bound_is_proved_over_the_input_only_terminal_set() -> None:
    """Where the relative bound does not shape X_f, the polytope is the one found without
    it (the same rows as with no state bound), (iii) is proved by float-LP multipliers
    against its box, the checker re-derives it, and a forged multiplier is caught."""
    from certify.bundle import certificates_sha256

    osc = OSC.replace("horizon = 10", 'horizon = 10\nterminal = "polytope"')
    plain = run_certificates(loads_scenario(osc))
    r = run_certificates(loads_scenario(_with(osc, "relative_inf = [2, 2]")))
    by = {c.id: c for c in r.certificates}
    rows = {c.id: c for c in plain.certificates}["tube.terminal_constraints"].info["rows"]
    assert r.verdict is Verdict.CERTIFIED and by["tube.terminal_constraints"].info["rows"] == rows
    assert by["tube.terminal_states"].status is Status.PASS and by["tube.terminal_states"].margin > 0.1
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert [f for f in check_bundle(b) if not f.ok] == []
    cw = next(c for c in b["certificates"] if c["id"] == "tube.terminal_states")["witness"]
    row = next(w for w in cw["rows"] if "y" in w and w["y"])
    k = next(iter(row["y"]))
    row["y"][k] = str(Fraction(row["y"][k]) * 10**6)
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert "tube.terminal_states" in {f.subject for f in check_bundle(b) if not f.ok}


def _bundle_of(r: Any) -> dict[str, Any]:
    return json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))


def test_a_start_outside_a_state_bound_is_an_exact_fail_at_k_0_in_every_scheme() -> None:
    """x(0) itself refutes "for every k ≥ 0": the corrected scheme's relative bound and the
    absolute bound of both schemes were INCONCLUSIVE ("no exactly admissible plan was
    found"); each is now an exact FAIL naming the agent(s), the row and k = 0, re-checked,
    and a witness naming other agents is refused."""
    spacing = example_text("dmpc5_designed_spacing")
    start = "x0 = [[0.9442, 1.2174, -1.1190, 1.2401, 0.3971],"
    outside = spacing.replace(start, "x0 = [[0.9442, 1.2174, -1.1190, 1.2401, 4.5],")
    apart = spacing.replace("x_inf = 4 ", "x_inf = 9 ").replace(start, "x0 = [[0.9442, 1.2174, -1.1190, 1.2401, 6.5],")
    stable = loads_scenario(_stable("relative_inf = [0.5, 0.5]\nx_inf = [2, 2]"))
    doc = copy.deepcopy(stable.canonical)
    doc["initial"]["x0"][2][1] = "-5/2"  # agent 3, state 2: |x| = 2.5 > 2
    runs = [
        (loads_scenario(outside), "dmpc.absolute_states", [1], 5),  # row +e_5 of |x|∞ ≤ 4
        (loads_scenario(apart), "dmpc.state_bounds", [1, 2], 5),  # x_1 − x_2 = 5.1 > 4 in state 5
        (scenario_from_dict(doc), "tube.absolute_states", [3], 4),  # row −e_2
    ]
    for s, ident, agents, row in runs:
        r = run_certificates(s)
        c = next(c for c in r.certificates if c.id == ident)
        assert c.status is Status.FAIL and c.witness == {"step": 0, "agents": agents, "row": row}, ident
        assert "k = 0" in c.reason and r.verdict is Verdict.NOT_CERTIFIED
        b = _bundle_of(r)
        assert [f for f in check_bundle(b) if not f.ok] == [], ident
        forged = copy.deepcopy(b)
        cert = next(x for x in forged["certificates"] if x["id"] == ident)
        cert["witness"]["agents"] = [a % len(b["scenario"]["initial"]["x0"]) + 1 for a in agents]
        assert not all(f.ok for f in check_bundle(forged)), ident


def test_advice_comes_once_from_checked_facts_with_one_numbering_of_rows() -> None:
    """A too-tight spacing bound on an 8-agent platoon printed the same paragraph on three
    lines, ending "a horizon N ≥ 50 would close the gap … or a longer horizon" (N = 50 is
    still not certified: the state tightening grows with every step), and called one
    constraint "row 12" and "row 1"."""
    text = (
        example_text("platoon6_spacing_too_tight")
        .replace("agents = 6", "agents = 8")
        .replace("relative_inf = [0.01, 0.5]", "relative_inf = [0.05, 0.5]")
        .replace("[-0.2, -0.05]]", "[-0.2, -0.05], [0.05, 0], [0.1, 0]]")
    )
    r = run_certificates(loads_scenario(text))
    by = {c.id: c for c in r.certificates}
    first = by["tube.terminal_constraints"].reason
    assert "row 1 for agents" in first and "relative state row 1" not in first
    assert "would close the gap" not in first and "longer horizon" not in first
    for other in ("tube.terminal_invariance", "tube.terminal_nonempty"):
        assert by[other].reason == "no terminal set was proved (why: tube.terminal_constraints)"
