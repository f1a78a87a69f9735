"""The corrected distributed scheme with disturbed agents (Theorem R_w, docs/theory.md §6.8):
Lemma F exactly, the shipped example certified and re-checked, refutations with the binding
condition, forged witnesses, bad input, and the soundness law under Hypothesis."""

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
from certify.crosscheck import corrected_crosscheck
from certify.dmpc.disturbance import design_local_tube
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario, scenario_from_dict
from certify.pipeline import run_certificates
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.exact import matvec, sqrt_upper, transpose
from certify.trusted.core.jsonio import certificates_sha256
from certify.trusted.dmpc.disturbance import (
    LocalTube,
    alpha_needed,
    closed_loop,
    tightened_bounds,
    tube_width,
    w_support,
)

DEEP = os.environ.get("HYPOTHESIS_PROFILE") == "deep"
NAME = "dmpc5_designed_disturbed"


def _with_w(text: str, w: str) -> str:
    return text.replace("w_inf = 0.002", f"w_inf = {w}")


@pytest.fixture(scope="module")
def disturbed():
    return run_certificates(loads_scenario(example_text(NAME)))


# ----------------------------------------------------------------- Lemma F, exactly


def _box_scenario(A: list[list[Fraction]], B: list[list[Fraction]], w: Fraction) -> Any:
    f = lambda m: [[str(v) for v in r] for r in m]  # noqa: E731
    doc = {
        "name": "lemma",
        "protocol": "dmpc",
        "agents": {"A": f(A), "B": f(B)},
        "graph": {"edges": [[1, 2]], "agents": 2},
        "bounds": {"u_inf": "1", "w_inf": str(w)},
        "design": {"K": [["0"] * len(A) for _ in B[0]]},
        "mpc": {"horizon": 3},
        "initial": {"x0": [["0"] * len(A), ["0"] * len(A)]},
        "dmpc": {
            "variant": "corrected",
            "S2": [[str(int(i == j)) for j in range(len(A))] for i in range(len(A))],
            "beta_s": "1",
        },
    }
    return scenario_from_dict(doc)


_entries = st.fractions(min_value=-1, max_value=1, max_denominator=10)


@settings(max_examples=300 if DEEP else 40, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    st.lists(_entries, min_size=4, max_size=4),
    st.lists(_entries, min_size=2, max_size=2),
    st.fractions(min_value=Fraction(1, 100), max_value=1, max_denominator=100),
    st.lists(st.lists(st.integers(-3, 3), min_size=2, max_size=2), min_size=1, max_size=4),
)
def test_lemma_f_z_is_invariant_when_phi_s_w_fits_in_alpha_w(a, b, w, dirs):
    """For random 2-state agents and boxes W: whenever the exact α(s) is below 1, the set
    Z = F(α, s) satisfies h_Z(Φ_eᵀd) + h_W(d) ≤ h_Z(d) along every direction drawn — the
    support form of Φ_eZ ⊕ W ⊆ Z, exactly."""
    A = [a[:2], a[2:]]
    B = [[b[0]], [b[1]]]
    s = _box_scenario(A, B, w)
    tube0 = LocalTube.of(s, ((Fraction(0), Fraction(0)),), 6, Fraction(0))
    alpha = alpha_needed(s, tube0)
    event("contracting" if alpha < 1 else "not contracting")
    if alpha >= 1:
        return
    tube = LocalTube(tube0.K, 6, alpha, tube0.powers)
    Phi_t = transpose(closed_loop(s, tube.K))
    for d in dirs:
        dv = tuple(Fraction(v) for v in d)
        assert tube.support(s, matvec(Phi_t, dv)) + w_support(s, dv) <= tube.support(s, dv)


def test_a_larger_alpha_than_needed_is_still_invariant_and_a_smaller_one_is_refused(disturbed):
    """α may be rounded up (Z only grows and stays invariant), never down: the checker
    refuses a witness whose α is below the exact max_j h_W((Φ_eˢ)ᵀF_jᵀ)/f_j."""
    s = disturbed.scenario
    d = design_local_tube(s)
    assert d.tube is not None
    need = alpha_needed(s, d.tube)
    assert need <= d.tube.alpha < 1
    b = _bundle(disturbed)
    cert = next(c for c in b["certificates"] if c["id"] == "dmpc.local_tube")
    cert["witness"]["alpha"] = str(need * Fraction(999, 1000))
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert "dmpc.local_tube" in _failed(b)


# ----------------------------------------------------------------- the shipped example


def test_the_disturbed_five_agents_are_certified_and_re_checked(disturbed):
    by = _by(disturbed)
    assert disturbed.verdict is Verdict.CERTIFIED
    tube = by["dmpc.local_tube"]
    assert tube.status is Status.PASS and tube.required
    s = disturbed.scenario
    d = design_local_tube(s)
    assert d.tube is not None and d.g_bar is not None and d.g_exact is not None
    # ḡ is below the exact tightened bound, which is below g by the tube's feedback share
    for gb, ge, g in zip(d.g_bar, d.g_exact, s.u_h, strict=True):
        assert 0 < gb <= ge < g
    assert d.g_exact == tightened_bounds(s, d.tube)
    assert Fraction(tube.witness["zeta"]) >= tube_width(s, d.tube) > 0
    # Theorem R_w's premises, exactly as the catalogue lists them
    assert set(by["dmpc.recursive_feasibility"].depends_on) == {
        "dmpc.mode_decrease",
        "dmpc.terminal_admissible",
        "dmpc.reference",
        "dmpc.local_tube",
    }
    assert "dmpc.local_tube" in by["dmpc.initial_feasibility"].depends_on
    assert by["dmpc.convergence"].witness["zeta"] == tube.witness["zeta"]
    assert "Z ⊕" in by["dmpc.convergence"].statement
    assert _failed(_bundle(disturbed)) == []


def test_the_disturbance_costs_beta_s_against_the_undisturbed_design(disturbed):
    """(b_w) asks the reference's inputs to fit Ū ⊊ U, so the designed β_s is smaller than
    the undisturbed design's, by the tube's share of the inputs."""
    plain = run_certificates(loads_scenario(example_text("dmpc5_designed")))
    assert disturbed.scenario.beta_s < plain.scenario.beta_s
    assert disturbed.scenario.K == plain.scenario.K


def test_the_simulated_disturbed_runs_respect_every_claim(disturbed):
    x = corrected_crosscheck(disturbed).as_json()
    assert x["contradictions"] == []
    assert set(x["families"]) == {"random", "vertex", "adversarial"}
    zeta = float(Fraction(_by(disturbed)["dmpc.convergence"].witness["zeta"]))
    for fam in x["families"].values():
        assert fam["infeasible_steps"] == [] and not fam["input_violation"]
        assert fam["max_tube_error"] <= zeta  # x_i − z_i ∈ Z, whose ∞-radius is at most ζ
        assert max(fam["tube_use"]) <= 1
    # the adversary spreads the agents more than random draws do
    assert x["families"]["adversarial"]["final_disagreement"] > x["families"]["random"]["final_disagreement"]


# ----------------------------------------------------------------- refutations


def test_a_disturbance_too_large_for_the_inputs_is_refuted_with_the_row():
    r = run_certificates(loads_scenario(_with_w(example_text(NAME), "0.05")))
    by = _by(r)
    assert r.verdict is Verdict.NOT_CERTIFIED
    tube = by["dmpc.local_tube"]
    assert tube.status is Status.FAIL and tube.witness["refutation"] == "input_row"
    assert "input row" in tube.reason
    for later in ("dmpc.terminal_admissible", "dmpc.initial_feasibility", "dmpc.recursive_feasibility"):
        assert by[later].status is Status.INCONCLUSIVE
    b = _bundle(r)
    assert _failed(b) == []
    # the refutation is exact: one term fewer than needed does not use the row up
    cert = next(c for c in b["certificates"] if c["id"] == "dmpc.local_tube")
    if cert["witness"]["terms"] > 1:
        cert["witness"]["terms"] -= 1
        b["certificates_sha256"] = certificates_sha256(b["certificates"])
        assert "dmpc.local_tube" in _failed(b)


def test_a_given_beta_s_too_large_for_the_tightened_inputs_is_refuted(disturbed):
    """β_s admissible for U but not for Ū: dmpc.terminal_admissible FAILs with a point of Ω
    whose linear input breaks a tightened row, re-verified on the nominal scenario."""
    plain = run_certificates(loads_scenario(example_text("dmpc5_designed")))
    beta_max = Fraction(_by(plain)["dmpc.terminal_admissible"].info["beta_max"]) * Fraction(999, 1000)
    doc = copy.deepcopy(disturbed.scenario.canonical)
    doc["dmpc"]["beta_s"] = str(beta_max)
    doc["dmpc"].pop("theta")
    r = run_certificates(scenario_from_dict(doc))
    by = _by(r)
    assert by["dmpc.terminal_admissible"].status is Status.FAIL
    assert by["dmpc.terminal_admissible"].witness["refutation"] == "point_in_omega"
    assert r.verdict is Verdict.NOT_CERTIFIED
    assert _failed(_bundle(r)) == []


# ----------------------------------------------------------------- forged witnesses


@pytest.mark.parametrize(
    ("field", "edit"),
    [
        ("g_bar", lambda w: w.update(g_bar=[str(Fraction(v) * Fraction(1001, 1000)) for v in w["g_bar"]])),
        ("zeta", lambda w: w.update(zeta=str(Fraction(w["zeta"]) / 2))),
        ("s", lambda w: w.update(s=1)),
        ("K_e", lambda w: w.update(K_e=[["0"] * len(w["K_e"][0]) for _ in w["K_e"]])),
    ],
)
def test_a_forged_tube_is_refused(disturbed, field, edit):
    b = _bundle(disturbed)
    cert = next(c for c in b["certificates"] if c["id"] == "dmpc.local_tube")
    edit(cert["witness"])
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert "dmpc.local_tube" in _failed(b), field


def test_convergence_cannot_claim_a_smaller_tube_than_proved(disturbed):
    b = _bundle(disturbed)
    conv = next(c for c in b["certificates"] if c["id"] == "dmpc.convergence")
    conv["witness"]["zeta"] = str(Fraction(conv["witness"]["zeta"]) / 2)
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert "dmpc.convergence" in _failed(b)


# ----------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda t: t.replace('variant = "corrected"', 'variant = "thesis"\nS2 = [[1]]'), "dmpc"),
        (lambda t: t.replace('variant = "corrected"', 'variant = "corrected"\nK_local = [[1, 2]]'), "dmpc.K_local"),
        (
            lambda t: t.replace("w_inf = 0.002\n", "").replace(
                'variant = "corrected"', 'variant = "corrected"\nK_local = 1'
            ),
            "dmpc.K_local",
        ),
    ],
)
def test_bad_disturbed_input_names_the_field(tmp_path, capsys, edit, field):
    path = tmp_path / "bad.toml"
    path.write_text(edit(example_text(NAME)), encoding="utf-8")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err


def test_the_thesis_variant_still_refuses_a_disturbance(tmp_path, capsys):
    text = example_text("dmpc5").replace("u_inf", "w_inf = 0.01\nu_inf", 1)
    path = tmp_path / "thesis.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "bounds.w_inf" in err and "corrected" in err


# ----------------------------------------------------------------- the soundness law


def _disturbed_doc(doc: dict[str, Any], horizon: int, w: Fraction) -> dict[str, Any]:
    doc = copy.deepcopy(doc)
    doc["dmpc"] = {"variant": "corrected", "S2": doc["dmpc"]["S2"], "beta_s": doc["dmpc"]["beta_s"]}
    doc["mpc"] = {"horizon": horizon}
    doc["bounds"]["w_inf"] = str(w)
    doc["simulation"] = {"steps": 80, "seed": 0}
    return doc


@settings(max_examples=60 if DEEP else 6, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    scenario_documents("dmpc", max_agents=4, steps=80),
    st.integers(4, 12),
    st.sampled_from([Fraction(1, 1000), Fraction(1, 200), Fraction(1, 50), Fraction(1, 10)]),
)
def test_certified_disturbed_runs_stay_feasible_inside_u_and_the_tube(doc, horizon, w):
    """Random semi-stable agents, connected graphs and disturbance boxes: CERTIFIED ⇒ under
    random, vertex and adversarial disturbances every local problem is feasible, every
    input lies in U, the nominal tracking error stays below J_i and the disagreement below
    Theorem R_w's bound at every step."""
    try:
        s = scenario_from_dict(_disturbed_doc(doc, horizon, w))
    except ScenarioError as exc:  # a drawn W the reader refuses is not this law's concern
        note(str(exc))
        return
    r = run_certificates(s)
    event(r.verdict.value)
    if r.verdict is not Verdict.CERTIFIED:
        note(str({c.id: c.reason for c in r.certificates if c.status is not Status.PASS}))
        return
    assert _failed(_bundle(r)) == []
    x = corrected_crosscheck(r).as_json()
    assert x["contradictions"] == [], x["contradictions"]
    for fam in x["families"].values():
        assert fam["infeasible_steps"] == [] and not fam["input_violation"]
        assert max(fam["tube_use"]) <= 1 + 1e-6
        assert np.isfinite(fam["final_disagreement"])


# ----------------------------------------------------------------- state bounds and switching (R_w,s, R′_w)


def _spacing(w: str = "0.002", extra: str = "") -> str:
    text = example_text("dmpc5_designed_spacing")
    text = "\n".join(line for line in text.splitlines() if not line.startswith("x_inf"))
    return text.replace("u_inf = 0.3", f"u_inf = 0.3\nw_inf = {w}").replace(
        'variant = "corrected"', 'variant = "corrected"' + extra
    )


def test_relative_bounds_under_disturbance_are_certified_and_hold_in_every_run():
    """Theorem R_w,s: the nominal plans keep |z − r| ≤ ρ − ẑ, so the measured states keep
    |x − r| ≤ ρ and every constrained pair its bound, under every disturbance drawn."""
    r = run_certificates(loads_scenario(_spacing().replace("steps = 60", "steps = 25")))  # runs of 25 steps
    by = _by(r)
    assert r.verdict is Verdict.CERTIFIED
    assert by["dmpc.state_bounds"].status is Status.PASS
    assert "disturbance" in by["dmpc.state_bounds"].statement
    s = r.scenario
    reach = [Fraction(v) for v in by["dmpc.local_tube"].witness["z_hat"]]
    assert s.rho is not None and all(z <= p for z, p in zip(reach, s.rho, strict=True))
    assert _failed(_bundle(r)) == []
    x = corrected_crosscheck(r).as_json()
    assert x["contradictions"] == []
    for fam in x["families"].values():
        assert fam["min_state_slack"] >= 0 and fam["infeasible_steps"] == []


def test_a_radius_below_the_tubes_reach_is_not_certified():
    """ρ < ẑ: no nominal tube is left; the state bound and the initial plans are
    INCONCLUSIVE with the state named, and a forged PASS is refused."""
    r = run_certificates(loads_scenario(_spacing(extra="\nrho = 0.001")))
    by = _by(r)
    assert by["dmpc.state_bounds"].status is Status.INCONCLUSIVE
    assert "ẑ_1" in by["dmpc.state_bounds"].reason
    assert by["dmpc.initial_feasibility"].status is Status.INCONCLUSIVE
    assert r.verdict is Verdict.INCONCLUSIVE
    b = _bundle(r)
    assert _failed(b) == []
    cert = next(c for c in b["certificates"] if c["id"] == "dmpc.state_bounds")
    cert.update(status="PASS", reason="", exact=True, witness={"resistance_bound": "1"})
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert "dmpc.state_bounds" in _failed(b)


def test_a_forged_reach_is_refused():
    r = run_certificates(loads_scenario(_spacing()))
    b = _bundle(r)
    cert = next(c for c in b["certificates"] if c["id"] == "dmpc.local_tube")
    cert["witness"]["z_hat"] = [str(Fraction(v) / 2) for v in cert["witness"]["z_hat"]]
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert "dmpc.local_tube" in _failed(b)


def test_disturbed_agents_under_arbitrary_switching_are_certified_by_theorem_r_prime_w():
    """Theorem R′_w: (b′) with ḡ on the common level set; the designer picks θ for it; the
    switching line rests on the local tube, and the switched runs are disturbed too."""
    text = example_text("dmpc5_designed_switching").replace("u_inf = 0.3", "u_inf = 0.3\nw_inf = 0.002")
    r = run_certificates(loads_scenario(text))
    by = _by(r)
    assert r.verdict is Verdict.CERTIFIED
    sw = by["dmpc.switching"]
    assert sw.status is Status.PASS and "dmpc.local_tube" in sw.depends_on
    assert "R′_w" in sw.title
    # the level is the tightened one: β_c² from ḡ is below β_c² from g
    plain = run_certificates(loads_scenario(example_text("dmpc5_designed_switching")))
    assert Fraction(sw.witness["beta_c_sq"]) < Fraction(_by(plain)["dmpc.switching"].witness["beta_c_sq"])
    assert _failed(_bundle(r)) == []


def test_a_given_local_gain_is_the_one_proved(disturbed):
    """dmpc.K_local: the tube is proved for the given K_e, and a witness with another K_e is
    refused; a K_e that does not stabilise the agent leaves the tube unproved."""
    K = _by(disturbed)["dmpc.local_tube"].witness["K_e"]
    rows = ", ".join("[" + ", ".join(f'"{v}"' for v in row) + "]" for row in K)
    text = example_text(NAME).replace('variant = "corrected"', f'variant = "corrected"\nK_local = [{rows}]')
    r = run_certificates(loads_scenario(text))
    assert r.verdict is Verdict.CERTIFIED
    assert _by(r)["dmpc.local_tube"].witness["K_e"] == K
    b = _bundle(r)
    cert = next(c for c in b["certificates"] if c["id"] == "dmpc.local_tube")
    cert["witness"]["K_e"] = [[str(Fraction(v) * Fraction(101, 100)) for v in row] for row in K]
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert "dmpc.local_tube" in _failed(b)
    zero = ", ".join("[" + ", ".join("0" for _ in row) + "]" for row in K)
    unstable = example_text(NAME).replace('variant = "corrected"', f'variant = "corrected"\nK_local = [{zero}]')
    unstable = unstable.replace("[0.1, 0.1, 0.6, 0.1, 0.1]", "[0.1, 0.1, 1.2, 0.1, 0.1]")
    u = run_certificates(loads_scenario(unstable))
    assert _by(u)["dmpc.local_tube"].status is Status.INCONCLUSIVE
    assert "contract" in _by(u)["dmpc.local_tube"].reason
    assert u.verdict is not Verdict.CERTIFIED


def test_absolute_bounds_under_disturbance_pay_for_the_tube():
    """Theorem R_w,a: the tracking term gains h_Z(aᵀ) (capped by |a|·ρ), so each row's room
    is smaller than without the tube; a bundle claiming the undisturbed design's margin is
    refused."""
    from certify.trusted.dmpc.absolute import tracking_bound

    text = example_text("dmpc5_designed_spacing")
    plain = run_certificates(loads_scenario(text))
    r = run_certificates(loads_scenario(text.replace("u_inf = 0.3", "u_inf = 0.3\nw_inf = 0.002")))
    got, was = _by(r)["dmpc.absolute_states"], _by(plain)["dmpc.absolute_states"]
    assert r.verdict is Verdict.CERTIFIED and got.status is Status.PASS and "R_w,a" in got.title
    s = r.scenario
    d = design_local_tube(s)
    assert d.tube is not None and s.absolute is not None and s.rho is not None
    J = max(Fraction(v) for v in _by(r)["dmpc.initial_feasibility"].witness["J"])
    for a in s.absolute.H:
        with_tube = tracking_bound(s, a, J, lambda d_: d.tube.support(s, d_))  # type: ignore[union-attr]
        assert with_tube >= tracking_bound(s, a, J)
        root = sqrt_upper(sum((v * v for v in a), Fraction(0)) * J)
        assert with_tube == min(
            d.tube.support(s, a) + root, sum((abs(x) * p for x, p in zip(a, s.rho, strict=True)), Fraction(0))
        )
    assert got.margin != was.margin
    b = _bundle(r)
    assert _failed(b) == []
    cert = next(c for c in b["certificates"] if c["id"] == "dmpc.absolute_states")
    cert["margin"] = was.margin
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert "dmpc.absolute_states" in _failed(b)


def test_a_start_moved_inside_the_tube_certifies_what_x0_alone_cannot():
    """w = 0.02: from z_i(0) = x_i(0) some agents cannot reach r_i(N) with inputs in Ū; Pʷ_i(0)
    lets the nominal start move in x_i(0) ⊕ (−Z), and the witness carries ω (every row in
    W) so that the checker forms z_i(0) = x_i(0) − Eω exactly.  A forged ω is refused."""
    r = run_certificates(loads_scenario(_with_w(example_text(NAME), "0.02")))
    init = _by(r)["dmpc.initial_feasibility"]
    assert r.verdict is Verdict.CERTIFIED and init.status is Status.PASS
    starts = init.witness["starts"]
    assert starts and init.info["moved_starts"] == len(starts)
    b = _bundle(r)
    assert _failed(b) == []
    cert = next(c for c in b["certificates"] if c["id"] == "dmpc.initial_feasibility")
    agent, omega = cert["witness"]["starts"][0]
    cert["witness"]["starts"][0] = [agent, [[str(Fraction(v) * 3) for v in row] for row in omega]]  # outside W
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert "dmpc.initial_feasibility" in _failed(b)
    b = _bundle(r)
    cert = next(c for c in b["certificates"] if c["id"] == "dmpc.initial_feasibility")
    cert["witness"]["starts"] = cert["witness"]["starts"][1:]  # that agent from x_i(0): its plan breaks
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    assert "dmpc.initial_feasibility" in _failed(b)
