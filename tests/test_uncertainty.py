"""Model error as a disturbance (Theorem H, docs/theory.md §15): Lemma H exactly, the
shipped examples certified and refuted, forged witnesses, bad input, the runs on true
models, and the soundness law under Hypothesis."""

from __future__ import annotations

import copy
import os
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, note, settings
from hypothesis import strategies as st
from results import bundle_of as _bundle
from results import by_id as _by
from results import failed_subjects as _failed

from certify.campaigns.strategies import scenario_documents
from certify.certificate import Status, Verdict
from certify.cli import main
from certify.crosscheck import corrected_crosscheck, tube_crosscheck
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario, scenario_from_dict
from certify.pipeline import run_certificates
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.jsonio import certificates_sha256
from certify.trusted.core.uncertainty import INTERIOR_FRACTION, lumped_box
from protocols.fleets import random_fleet, switching_fleet

DEEP = os.environ.get("HYPOTHESIS_PROFILE") == "deep"


@pytest.fixture(scope="module")
def uncertain():
    return run_certificates(loads_scenario(example_text("platoon6_spacing_uncertain")))


# ----------------------------------------------------------------- Lemma H, exactly

_q = st.fractions(min_value=-1, max_value=1, max_denominator=20)
_pos = st.fractions(min_value=0, max_value=1, max_denominator=20)


@settings(max_examples=300 if DEEP else 60, deadline=None)
@given(
    st.lists(_pos, min_size=4, max_size=4),
    st.lists(_pos, min_size=2, max_size=2),
    st.lists(_pos, min_size=2, max_size=2),
    st.lists(_pos, min_size=2, max_size=2),
    st.lists(_pos, min_size=1, max_size=1),
    st.lists(_q, min_size=12, max_size=12),
)
def test_lemma_h_the_lumped_disturbance_lies_in_the_box(a_abs, b_abs, w_hat, x_hat, u_hat, t):
    """For any ΔA, ΔB within the bounds and x, u, w within their boxes (scaled draws t),
    every coordinate of w + ΔA x + ΔB u is within W̃'s half-width, exactly."""
    A_abs = ((a_abs[0], a_abs[1]), (a_abs[2], a_abs[3]))
    B_abs = ((b_abs[0],), (b_abs[1],))
    box = lumped_box(A_abs, B_abs, w_hat, x_hat, u_hat)
    dA = [[t[0] * A_abs[0][0], t[1] * A_abs[0][1]], [t[2] * A_abs[1][0], t[3] * A_abs[1][1]]]
    dB = [[t[4] * B_abs[0][0]], [t[5] * B_abs[1][0]]]
    x = [t[6] * x_hat[0], t[7] * x_hat[1]]
    u = [t[8] * u_hat[0]]
    w = [t[9] * w_hat[0], t[10] * w_hat[1]]
    for c in range(2):
        lumped = w[c] + dA[c][0] * x[0] + dA[c][1] * x[1] + dB[c][0] * u[0]
        assert abs(lumped) <= box[c]
    # the box is attained by the pushing vertex, except that a coordinate nothing reaches gets
    # a sliver of the smallest other width (W̃ needs an interior)
    reach = [w_hat[c] + A_abs[c][0] * x_hat[0] + A_abs[c][1] * x_hat[1] + B_abs[c][0] * u_hat[0] for c in range(2)]
    positive = [v for v in reach if v > 0]
    for c in range(2):
        if reach[c] > 0 or not positive:
            assert box[c] == reach[c]
        else:
            assert box[c] == min(positive) * INTERIOR_FRACTION > 0


def test_the_pushing_fleet_attains_the_model_error_bound():
    """switching_fleet is the worst case: |Δ_c| = (A_abs|x|)_c + (B_abs|u|)_c, and a random
    fleet stays inside it."""
    A_abs, B_abs = np.array([[0.1, 0.02], [0.0, 0.05]]), np.array([[0.01], [0.2]])
    X, U = np.array([[1.0, -2.0], [-0.5, 0.3]]), np.array([[0.7], [-1.0]])
    worst = np.abs(X) @ A_abs.T + np.abs(U) @ B_abs.T
    assert np.allclose(np.abs(switching_fleet(A_abs, B_abs)(0, X, U)), worst)
    for seed in range(20):
        assert np.all(np.abs(random_fleet(A_abs, B_abs, 2, seed)(0, X, U)) <= worst + 1e-15)


# ----------------------------------------------------------------- the shipped examples


def test_the_platoon_with_ten_percent_actuator_error_is_certified(uncertain):
    by = _by(uncertain)
    s = uncertain.scenario
    assert uncertain.verdict is Verdict.CERTIFIED
    line = by["model.uncertainty"]
    assert line.status is Status.PASS and line.required
    assert set(line.depends_on) == {"tube.initial_feasibility", "tube.recursive_feasibility"}
    # W̃ = W ⊕ 0.1·|B|·û, exactly: (0.001 + 0.1·0.005·1, 0.001 + 0.1·0.1·1)
    assert s.uncertainty is not None
    assert s.uncertainty.lumped == (Fraction(15, 10000), Fraction(11, 1000))
    assert s.w_h == (Fraction(15, 10000), Fraction(11, 1000)) * 2
    assert _failed(_bundle(uncertain)) == []


def test_too_much_actuator_error_is_refuted_with_the_input_row():
    r = run_certificates(loads_scenario(example_text("platoon6_spacing_uncertain_too_much")))
    by = _by(r)
    assert r.verdict is Verdict.NOT_CERTIFIED
    assert by["tube.tightened_inputs"].status is Status.FAIL
    assert "input row" in by["tube.tightened_inputs"].reason
    assert by["model.uncertainty"].status is Status.INCONCLUSIVE
    assert _failed(_bundle(r)) == []


def test_the_runs_use_true_models_and_respect_every_claim(uncertain):
    x = tube_crosscheck(uncertain).as_json()
    assert x["contradictions"] == []
    for fam in x["families"].values():
        assert fam["min_input_slack"] >= 0
        assert fam["min_state_slack"] >= 0
    nominal = run_certificates(loads_scenario(example_text("platoon6_spacing")))
    y = tube_crosscheck(nominal).as_json()
    # the fleet is not the nominal model: the same seed gives another trajectory
    assert x["families"]["random"]["states"] != y["families"]["random"]["states"]


def test_a_forged_lumped_box_is_refused(uncertain):
    b = _bundle(uncertain)
    cert = next(c for c in b["certificates"] if c["id"] == "model.uncertainty")
    cert["witness"]["w_tilde"] = [str(Fraction(v) / 2) for v in cert["witness"]["w_tilde"]]
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert "model.uncertainty" in _failed(b)


def test_the_disturbed_distributed_scheme_tolerates_model_error():
    """The corrected variant takes W̃ as its disturbance set: B_rel alone, no w_inf, gives a
    disturbed scheme with local tubes; an error in A rests on the absolute bound too."""
    text = example_text("dmpc5_designed_spacing").replace("steps = 60", "steps = 25")  # runs of 25 steps
    text += "\n[uncertainty]\nA_rel = 0.0001\nB_rel = 0.01\n"
    r = run_certificates(loads_scenario(text))
    by = _by(r)
    assert r.verdict is Verdict.CERTIFIED
    assert by["dmpc.local_tube"].status is Status.PASS
    assert "dmpc.absolute_states" in by["model.uncertainty"].depends_on
    assert _failed(_bundle(r)) == []
    x = corrected_crosscheck(r).as_json()
    assert x["contradictions"] == []


# ----------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ("\n[uncertainty]\nA_rel = 0.01\n", "uncertainty.A_rel"),
        ("\n[uncertainty]\nB_rel = -0.1\n", "uncertainty.B_rel"),
        ("\n[uncertainty]\nB_rel = 0.1\nB_abs = [[0.001], [0.01]]\n", "uncertainty.B_rel"),
        ("\n[uncertainty]\nB_abs = [[0.001], [-0.01]]\n", "uncertainty.B_abs[1][0]"),
        ("\n[uncertainty]\nB_abs = [[0.001, 0], [0.01, 0]]\n", "uncertainty.B_abs"),
        ("\n[uncertainty]\nB_rel = 0.1\nscale = 0\n", "uncertainty.scale"),
        ("\n[uncertainty]\nC_rel = 0.1\n", "uncertainty"),
        ("\n[uncertainty]\nB_rel = 1e400\n", "uncertainty.B_rel"),
    ],
)
def test_bad_uncertainty_names_the_field(tmp_path, capsys, extra, field):
    path = tmp_path / "bad.toml"
    path.write_text(example_text("platoon6_spacing") + extra, encoding="utf-8")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err


def test_the_thesis_variant_and_arbitrary_switching_refuse_model_error(tmp_path, capsys):
    for name, field in (("dmpc5", "[uncertainty]"), ("oscillators_switching", "[uncertainty]")):
        path = tmp_path / f"{name}.toml"
        path.write_text(example_text(name) + "\n[uncertainty]\nB_rel = 0.01\n", encoding="utf-8")
        assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
        assert field in capsys.readouterr().err


# ----------------------------------------------------------------- the soundness law


def _certified_runs(doc: dict[str, Any], crosscheck: Any) -> dict[str, Any] | None:
    """The simulated runs of a drawn scenario when it is CERTIFIED (re-checked, no
    contradiction), else None; a drawn combination the reader refuses is not the laws'
    concern, anything else the reader raises fails the test."""
    try:
        s = scenario_from_dict(doc)
    except ScenarioError as exc:
        note(str(exc))
        return None
    r = run_certificates(s)
    event(r.verdict.value)
    if r.verdict is not Verdict.CERTIFIED:
        return None
    assert _failed(_bundle(r)) == []
    x: dict[str, Any] = crosscheck(r).as_json()
    assert x["contradictions"] == [], x["contradictions"]
    return x


@settings(max_examples=60 if DEEP else 6, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    scenario_documents("tube", max_agents=4, steps=40),
    st.sampled_from([Fraction(1, 100), Fraction(1, 20), Fraction(1, 5)]),
)
def test_certified_uncertain_fleets_stay_inside_u_and_the_bounds(doc, b_rel):
    """Random nominal agents and graphs with a relative actuator error: CERTIFIED ⇒ the runs
    on a random fleet and on the pushing fleet (random, vertex and adversarial
    disturbances) stay feasible, inside U and within the disagreement bound."""
    doc = copy.deepcopy(doc)
    doc["uncertainty"] = {"B_rel": str(b_rel)}
    x = _certified_runs(doc, tube_crosscheck)
    for fam in (x or {}).get("families", {}).values():
        assert fam["min_input_slack"] >= -1e-9


# ----------------------------------------------------------------- a heterogeneous fleet


def test_a_heterogeneous_fleet_is_certified_with_its_largest_deviations():
    r = run_certificates(loads_scenario(example_text("platoon6_fleet")))
    s = r.scenario
    assert r.verdict is Verdict.CERTIFIED
    assert s.uncertainty is not None and len(s.uncertainty.models) == s.agents
    want = [[max(abs(Bi[row][0] - s.B[row][0]) for _, Bi in s.uncertainty.models)] for row in range(s.n)]
    assert [list(r_) for r_ in s.uncertainty.B_abs] == want
    assert not s.uncertainty.needs_states  # every A_i is the nominal A
    w = _by(r)["model.uncertainty"].witness
    assert w["B_abs"] == [["1/2500"], ["1/125"]]  # 8 % of |B| = (0.005, 0.1)
    assert _failed(_bundle(r)) == []


def test_the_nominal_of_a_fleet_is_its_midpoint_when_omitted():
    text = example_text("platoon6_fleet").replace("A = [[1, 0.1], [0, 1]]\nB = [[0.005], [0.1]]\n", "", 1)
    s = loads_scenario(text)
    s = getattr(s, "placeholder", s)
    Bs = [Bi for _, Bi in s.uncertainty.models]
    for row in range(s.n):
        col = [b[row][0] for b in Bs]
        assert s.B[row][0] == (max(col) + min(col)) / 2


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda t: t.replace("    {A = [[1, 0.1], [0, 1]], B = [[0.005], [0.1]]},\n]", "]", 1), "agents.models"),
        (lambda t: t.replace("B = [[0.00475], [0.095]]", "B = [[0.00475, 1], [0.095, 1]]"), "agents.models[1].B"),
        (lambda t: t.replace("B = [[0.00475], [0.095]]", "B = [[0.00475], [0.095]], C = 1"), "agents.models[1]"),
        (lambda t: t + "\n[uncertainty]\nB_rel = 0.1\n", "[uncertainty]"),
        (lambda t: t.replace("models = [", "models = 3\nx = [", 1), "agents"),
    ],
)
def test_bad_fleets_name_the_field(tmp_path, capsys, edit, field):
    path = tmp_path / "bad.toml"
    path.write_text(edit(example_text("platoon6_fleet")), encoding="utf-8")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err


def test_the_python_interface_takes_the_bounds_and_the_fleet():
    """Scenario.from_arrays takes [uncertainty]'s keys and agents.models as the file does."""
    from certify.api import Scenario

    A, B = np.array([[1, 0.1], [0, 1]]), np.array([[0.005], [0.1]])
    kw: dict[str, Any] = {
        "A": A,
        "B": B,
        "graph": [[1, 2], [2, 3]],
        "u_inf": 1,
        "w_inf": 0.001,
        "Q": np.eye(2),
        "R": np.eye(1),
        "epsilon": 1e-3,
        "horizon": 10,
        "x0": np.zeros((3, 2)),
    }
    s = Scenario.from_arrays(**kw, B_rel=0.1).data
    assert getattr(s, "placeholder", s).uncertainty.lumped == (Fraction(3, 2000), Fraction(11, 1000))
    fleet = [{"A": A, "B": B * f} for f in (1.0, 1.25, 0.75)]
    s = Scenario.from_arrays(**kw, models=fleet).data
    u = getattr(s, "placeholder", s).uncertainty
    assert len(u.models) == 3 and u.B_abs[1][0] == Fraction(1, 40)  # |0.125 − 0.1| (floats read by their decimal text)


def _corrected_with_error(doc: dict[str, Any], horizon: int, b_rel: Fraction) -> dict[str, Any]:
    doc = copy.deepcopy(doc)
    doc["dmpc"] = {"variant": "corrected", "S2": doc["dmpc"]["S2"], "beta_s": doc["dmpc"]["beta_s"]}
    doc["mpc"] = {"horizon": horizon}
    doc["uncertainty"] = {"B_rel": str(b_rel)}
    doc["simulation"] = {"steps": 40, "seed": 0}
    return doc


@settings(max_examples=40 if DEEP else 4, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    scenario_documents("dmpc", max_agents=4, steps=40),
    st.integers(4, 12),
    st.sampled_from([Fraction(1, 200), Fraction(1, 50), Fraction(1, 20)]),
)
def test_certified_uncertain_distributed_fleets_stay_inside_u(doc, horizon, b_rel):
    """The distributed scheme's law: random semi-stable agents and graphs with a relative
    actuator error and no other disturbance (the corrected variant's local tubes take the
    lumped W̃): CERTIFIED ⇒ the runs on a random fleet and on the pushing fleet stay
    feasible, inside U and within Theorem R_w's bound at every step."""
    x = _certified_runs(_corrected_with_error(doc, horizon, b_rel), corrected_crosscheck)
    for fam in (x or {}).get("families", {}).values():
        assert fam["infeasible_steps"] == [] and not fam["input_violation"]
