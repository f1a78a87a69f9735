"""The corrected distributed scheme (docs/theory.md §6.5): Theorem R's candidate, exactly;
the shipped examples; soundness under Hypothesis; relabelling; tampering; bad input."""

from __future__ import annotations

import copy
import json
import os
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, note, settings
from hypothesis import strategies as st

from certify.bundle import make_bundle
from certify.campaigns.strategies import scenario_documents
from certify.certificate import Status, Verdict
from certify.cli import main
from certify.crosscheck import corrected_crosscheck
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario, scenario_from_dict
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.checker import check_bundle
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.exact import matvec
from certify.trusted.core.jsonio import certificates_sha256
from certify.trusted.core.scenario import scenario_sha256
from certify.trusted.dmpc.corrected import (
    corrected_plan,
    correction_map,
    plan_check,
    plan_states,
    reachability_matrix,
    reference,
)
from protocols.dmpc_corrected import CorrectedData, simulate_corrected

DEEP = os.environ.get("HYPOTHESIS_PROFILE") == "deep"


def _by(result: Any) -> dict[str, Any]:
    return {c.id: c for c in result.certificates}


@pytest.fixture(scope="module")
def designed():
    return run_certificates(loads_scenario(example_text("dmpc5_designed")))


@pytest.fixture(scope="module")
def short():
    return run_certificates(loads_scenario(example_text("dmpc5_designed_short")))


def _bundle(result: Any) -> dict[str, Any]:
    return json.loads(json.dumps(make_bundle(result, crosscheck=Crosscheck.skipped("t"), command="t")))


def _failed(b: dict[str, Any]) -> dict[str, str]:
    return {f.subject: f.detail for f in check_bundle(b) if not f.ok}


def _reseal(b: dict[str, Any]) -> dict[str, Any]:
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    b["scenario_sha256"] = scenario_sha256(b["scenario"])
    return b


# ----------------------------------------------------------------- the examples


def test_the_designed_five_agents_are_certified_under_the_corrected_scheme(designed):
    c = _by(designed)
    assert designed.verdict is Verdict.CERTIFIED
    for ident in (
        "dmpc.mode_decrease",
        "dmpc.terminal_admissible",
        "dmpc.reference",
        "dmpc.initial_feasibility",
        "dmpc.recursive_feasibility",
        "dmpc.convergence",
    ):
        assert c[ident].status is Status.PASS, (ident, c[ident].reason)
    assert "dmpc.tightened_inputs" not in c  # no deviation bound in this variant
    assert c["dmpc.recursive_feasibility"].depends_on == (
        "dmpc.mode_decrease",
        "dmpc.terminal_admissible",
        "dmpc.reference",
    )
    assert _failed(_bundle(designed)) == {}


def test_the_short_horizon_is_refuted_by_an_exact_farkas_vector(short):
    """An independent float LP agrees that agent 1 cannot reach r_1(N) with |u| ≤ 0.3."""
    from scipy.optimize import linprog

    c = _by(short)["dmpc.initial_feasibility"]
    assert short.verdict is Verdict.NOT_CERTIFIED
    assert c.status is Status.FAIL and c.witness["refutation"] == "farkas"
    s = short.scenario
    i = int(c.witness["agent"]) - 1
    ref = reference(s)
    C = np.array([[float(v) for v in r] for r in reachability_matrix(s)])
    free = tuple(s.x0[i])
    for _ in range(s.horizon):
        free = matvec(s.A, free)
    target = np.array([float(a - b) for a, b in zip(ref.r[s.horizon][i], free, strict=True)])
    bound = float(s.u_h[0])
    lp = linprog(np.zeros(C.shape[1]), A_eq=C, b_eq=target, bounds=[(-bound, bound)] * C.shape[1])
    assert lp.status == 2  # infeasible
    assert _by(short)["dmpc.convergence"].status is Status.INCONCLUSIVE
    assert _failed(_bundle(short)) == {}


def test_theorem_r_candidate_is_exactly_feasible_and_decreases_the_cost(designed):
    """Step 2 and 3 of the proof, exactly: from the certified plan of every agent, the
    shifted plan with ν_i(k+N) appended satisfies the problem at k + 1 exactly, and its
    cost is J − ℓ(k); repeated for five steps."""
    s = designed.scenario
    N, steps = s.horizon, 5
    ref = reference(s, steps=N + steps)
    W = correction_map(s)
    assert W is not None
    plans = designed.dmpc.k0_plans
    assert plans is not None
    for i in range(s.agents):
        u = list(plans[i])
        x = tuple(s.x0[i])
        bad, _sl, J = plan_check(s, ref, i, u, start=0, x0=x)
        assert not bad
        for k in range(steps):
            xs = plan_states(s, x, u)
            stage = sum((a - b) ** 2 for a, b in zip(xs[0], ref.r[k][i], strict=True)) + sum(
                (a - b) ** 2 for a, b in zip(u[0], ref.nu[k][i], strict=True)
            )
            u, x = u[1:] + [ref.nu[k + N][i]], xs[1]
            bad, _sl, J_next = plan_check(s, ref, i, u, start=k + 1, x0=x)
            assert not bad, (i, k, bad)
            assert J_next == J - stage
            J = J_next


def test_a_rounded_plan_is_corrected_to_the_exact_terminal_point(designed):
    s = designed.scenario
    ref = reference(s)
    W = correction_map(s)
    assert W is not None
    u = [tuple(Fraction(0) for _ in range(s.m)) for _ in range(s.horizon)]
    fixed = corrected_plan(s, ref, 0, u, W)
    assert plan_states(s, tuple(s.x0[0]), fixed)[-1] == ref.r[s.horizon][0]


def test_the_simulation_respects_every_certified_claim(designed):
    x = corrected_crosscheck(designed).as_json()
    assert x["ran"] and x["contradictions"] == []
    fam = x["families"]["undisturbed"]
    assert fam["infeasible_steps"] == [] and not fam["input_violation"]
    assert max(fam["max_tracking_per_step"]) <= fam["tracking_bound"] * (1 + 1e-6)
    assert fam["disagreement"][-1] < 1e-2 * fam["disagreement"][0]


# ----------------------------------------------------------------- tampering


def _cert(b: dict[str, Any], ident: str) -> dict[str, Any]:
    return next(c for c in b["certificates"] if c["id"] == ident)


def test_tampered_corrected_witnesses_are_caught(designed, short):
    good = _bundle(designed)
    b = copy.deepcopy(good)
    _cert(b, "dmpc.convergence")["witness"]["J"][0] = "1/1000"
    assert "dmpc.convergence" in _failed(_reseal(b))
    b = copy.deepcopy(good)
    _cert(b, "dmpc.initial_feasibility")["witness"]["J"][2] = "0"
    assert "dmpc.initial_feasibility" in _failed(_reseal(b))
    b = copy.deepcopy(good)
    plan = _cert(b, "dmpc.initial_feasibility")["witness"]["plans"][1]
    plan[0][0] = "0.31"  # beyond |u| ≤ 0.3 even after the correction
    assert "dmpc.initial_feasibility" in _failed(_reseal(b))
    b = copy.deepcopy(good)
    _cert(b, "dmpc.reference")["witness"]["V0"] = "1/1000"
    assert "dmpc.reference" in _failed(_reseal(b))
    b = copy.deepcopy(good)  # a larger θ in the scenario: r(0) leaves Ω, the reference FAILs
    b["scenario"]["dmpc"]["theta"] = "1"
    assert "dmpc.reference" in _failed(_reseal(b))
    b = copy.deepcopy(good)  # the thesis' variant with the corrected certificates
    del b["scenario"]["dmpc"]["variant"]
    assert _failed(_reseal(b))
    bad = _bundle(short)
    _cert(bad, "dmpc.initial_feasibility")["witness"]["y"] = ["1", "0", "0", "0", "0"]
    assert "dmpc.initial_feasibility" in _failed(_reseal(bad))
    bad = _bundle(short)  # convergence claimed although the reference is out of reach
    c = _cert(bad, "dmpc.convergence")
    c.update(status="PASS", reason="", witness={"J": ["0"] * 5})
    bad["verdict"] = "CERTIFIED"
    assert "dmpc.convergence" in _failed(_reseal(bad))


def test_recursive_feasibility_of_the_thesis_variant_cannot_be_forged():
    r = run_certificates(loads_scenario(example_text("dmpc5")))
    b = _bundle(r)
    c = _cert(b, "dmpc.recursive_feasibility")
    c.update(status="PASS", reason="", exact=True, witness={"theorem": "R"})
    assert "dmpc.recursive_feasibility" in _failed(_reseal(b))


# ----------------------------------------------------------------- input


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        ('[dmpc]\nvariant = "corrected"\ndelta = 0.1\n', "dmpc.delta"),
        ('[dmpc]\nvariant = "corrected"\ntheta = 1.5\n', "dmpc.theta"),
        ('[dmpc]\nvariant = "corrected"\ntheta = "-1/3"\n', "dmpc.theta"),
        ('[dmpc]\nvariant = "thesis"\ntheta = 0.5\n', "dmpc.theta"),
        ('[dmpc]\nvariant = "fixed"\n', "dmpc.variant"),
        ("[dmpc]\nvariant = 3\n", "dmpc.variant"),
    ],
)
def test_bad_variant_input_names_the_field(tmp_path, capsys, edit, field):
    text = example_text("dmpc5_designed").replace('[dmpc]\nvariant = "corrected"\n', edit)
    with pytest.raises(ScenarioError) as err:
        loads_scenario(text)
    assert err.value.field == field
    p = tmp_path / "s.toml"
    p.write_text(text)
    assert main(["run", str(p), "--no-sim", "--no-report", "--out", str(tmp_path / "o")]) == 2
    assert field in capsys.readouterr().err


def test_theta_chosen_automatically_is_the_largest_six_decimal_value(designed):
    s = designed.scenario
    assert s.theta is not None and s.beta_s is not None
    V0 = reference(s).V0
    Vx = V0 / (s.theta * s.theta)
    assert s.theta**2 * Vx <= s.beta_s**2 < (s.theta + Fraction(1, 10**6)) ** 2 * Vx


# ----------------------------------------------------------------- laws


def _corrected_doc(doc: dict[str, Any], horizon: int) -> dict[str, Any]:
    doc = copy.deepcopy(doc)
    doc["dmpc"] = {"variant": "corrected", "S2": doc["dmpc"]["S2"], "beta_s": doc["dmpc"]["beta_s"]}
    doc["mpc"] = {"horizon": horizon}
    return doc


@settings(max_examples=200 if DEEP else 10, deadline=None, suppress_health_check=list(HealthCheck))
@given(scenario_documents("dmpc", max_agents=4, steps=200), st.integers(4, 12))
def test_certified_corrected_runs_stay_feasible_inside_u_and_within_the_bound(doc, horizon):
    """Random semi-stable agents and connected graphs: CERTIFIED ⇒ 200 simulated steps
    with every local problem feasible, every input in U and ‖x_i − r_i‖² ≤ J_i."""
    r = run_certificates(scenario_from_dict(_corrected_doc(doc, horizon)))
    event(r.verdict.value)
    if r.verdict is not Verdict.CERTIFIED:
        note(str({c.id: c.reason for c in r.certificates if c.status is not Status.PASS}))
        return
    x = corrected_crosscheck(r).as_json()
    fam = x["families"]["undisturbed"]
    assert x["contradictions"] == [], x["contradictions"]
    assert fam["steps"] == 200 and fam["infeasible_steps"] == []
    assert not fam["input_violation"]
    assert max(fam["max_tracking_per_step"]) <= fam["tracking_bound"] * (1 + 1e-6) + 1e-9


@settings(max_examples=50 if DEEP else 5, deadline=None, suppress_health_check=list(HealthCheck))
@given(scenario_documents("dmpc", max_agents=5), st.integers(4, 10), st.randoms(use_true_random=False))
def test_relabelling_keeps_verdict_theta_and_costs(doc, horizon, rnd):
    doc = _corrected_doc(doc, horizon)
    M = len(doc["initial"]["x0"])
    perm = list(range(M))
    rnd.shuffle(perm)  # new label of agent a is perm[a]
    other = copy.deepcopy(doc)
    other["graph"]["edges"] = [[perm[a - 1] + 1, perm[b - 1] + 1] for a, b in doc["graph"]["edges"]]
    x0 = [None] * M
    for a in range(M):
        x0[perm[a]] = doc["initial"]["x0"][a]
    other["initial"]["x0"] = x0
    r1, r2 = (run_certificates(scenario_from_dict(d)) for d in (doc, other))
    assert r1.verdict == r2.verdict
    assert r1.scenario.theta == r2.scenario.theta
    c1, c2 = _by(r1), _by(r2)
    for ident in ("dmpc.reference", "dmpc.initial_feasibility", "dmpc.recursive_feasibility", "dmpc.convergence"):
        assert c1[ident].status == c2[ident].status
    assert c1["dmpc.reference"].witness["V0"] == c2["dmpc.reference"].witness["V0"]


def test_the_simulator_matches_the_exact_reference(designed):
    """The agents' float reference, built from messages, follows the exact one."""
    s = designed.scenario
    steps = 8
    ref = reference(s, steps=s.horizon + steps)
    data = CorrectedData.from_scenario(s)
    N = s.horizon
    r = np.array([[[float(v) for v in ref.r[t][i]] for t in range(N + 1)] for i in range(s.agents)])
    nu = np.array([[[float(v) for v in ref.nu[t][i]] for t in range(N)] for i in range(s.agents)])
    traj = simulate_corrected(data, np.array([[float(v) for v in row] for row in s.x0]), r, nu, steps=steps)
    for k in range(steps):
        exact = np.array([[float(v) for v in ref.r[k][i]] for i in range(s.agents)])
        track = np.array([np.sum((traj.states[k][i] - exact[i]) ** 2) for i in range(s.agents)])
        assert np.allclose(track, traj.tracking[k], rtol=1e-7, atol=1e-9)


def test_a_reference_too_large_to_hold_is_refused_before_any_work():
    """3·10⁴ agents over N = 100: the exact reference would hold ~10¹⁰ digits; refused
    before anything is built (a ScenarioError naming mpc.horizon: exit 2 on the CLI)."""
    import time
    import tomllib

    doc = tomllib.loads(example_text("dmpc5_designed"))
    M = 30_000
    doc["graph"] = {"family": "cycle", "agents": M}
    doc["mpc"]["horizon"] = 100
    doc["design"] = {
        "K": [["0.1258", "-0.1015", "0.0542", "0.0071", "-0.2443"], ["-0.0787", "0.1863", "0.0637", "0.0982", "-0.1376"]]
    }
    doc["dmpc"] = {"variant": "corrected", "S2": [[int(i == j) for j in range(5)] for i in range(5)], "beta_s": "0.1"}
    doc["initial"] = {"x0": [["0.1", "0", "0", "0", str(i % 7)] for i in range(M)]}
    t = time.perf_counter()
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(doc)
    assert err.value.field == "mpc.horizon" and "digits" in str(err.value)
    assert time.perf_counter() - t < 60


def test_the_refutation_is_the_same_when_the_plans_run_on_workers(monkeypatch, short):
    """The failed agent's search may run in a forked worker; the refutation is rebuilt in
    the parent from that agent's own data, so the FAIL and its Farkas vector are those of
    the serial run."""
    import certify.trusted.core.pool as pool
    from certify.dmpc.corrected import certify_initial_corrected

    s = short.scenario
    monkeypatch.setattr(pool, "MIN_PARALLEL", 1)
    monkeypatch.setenv("MASCERT_WORKERS", "2")
    cert, _ = certify_initial_corrected(s, reference(s))
    serial = _by(short)["dmpc.initial_feasibility"]
    assert cert.status is Status.FAIL and cert.witness == serial.witness


@given(seed=st.integers(0, 2**32 - 1), shrink=st.sampled_from([1.0, 0.5, 3.0]))
@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_the_direct_tracking_problem_is_the_cvxpy_problem(designed, seed, shrink):
    """protocols.dmpc_corrected.DirectTracking is the cvxpy tracking problem with the
    states eliminated: on random starts (some too far to reach the reference) both agree
    on feasibility, the plan and the optimal cost, with and without the certificate's
    shrunk bounds."""
    from certify.dmpc.corrected import PLAN_MARGIN, _Search
    from protocols.dmpc_corrected import DirectTracking, TrackingProblem

    s = designed.scenario
    ref = reference(s)
    rng = np.random.default_rng(seed)
    i = int(rng.integers(0, s.agents))
    N = s.horizon
    x0 = np.array([float(v) for v in s.x0[i]]) * shrink + rng.uniform(-0.05, 0.05, s.n)
    r = np.array(ref.r.floats(i, 0, N + 1))
    nu = np.array(ref.nu.floats(i, 0, N))
    data = CorrectedData.from_scenario(s)
    st, u, J, _ = DirectTracking(data).solve(x0, r, nu)
    st_ref, u_ref, J_ref, _ = TrackingProblem(data).solve(x0, r, nu)
    note(f"{st} / {st_ref}")
    assert (u is None) == (u_ref is None)
    if u is not None:
        # the cost is strictly convex, but with many saturated inputs the optimum is flat
        # along some directions: interior-point tolerances move u more than J
        assert np.abs(u - u_ref).max() < 1e-3 and abs(J - J_ref) < 1e-5 * max(1.0, J_ref)
    search = _Search(s)
    search.set(s, ref, i)
    search.x0.value = x0
    want = search.plan()
    _st, got, _J, _ = DirectTracking(data, PLAN_MARGIN).solve(x0, r, nu)
    assert (got is None) == (want is None)
    if got is not None:
        assert np.abs(got - want).max() < 1e-3


@pytest.fixture(scope="module")
def _plan_cases():
    """Two corrected scenarios (with and without the local tube ρ), their exact references
    over a few more steps than N, and each agent's certified initial plan."""
    from certify.trusted.dmpc.corrected import reference

    out = []
    for name in ("dmpc5_designed", "dmpc5_designed_spacing"):
        r = run_certificates(loads_scenario(example_text(name)))
        s = r.scenario
        plans = next(c for c in r.certificates if c.id == "dmpc.initial_feasibility").witness["plans"]
        u0 = [[tuple(Fraction(v) for v in row) for row in plan] for plan in plans]
        out.append((s, reference(s, s.horizon + 3), u0))
    return out


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_the_integer_plan_check_decides_as_the_rational_one(_plan_cases, data) -> None:
    """plan_check (integers over common denominators) returns exactly what
    plan_check_rational (FLINT rationals) returns — the broken constraints in order, the
    slack and the cost — for certified plans, perturbed ones that break input rows, the
    terminal equality or the tube, later starts and other initial states."""
    import flint

    from certify.trusted.dmpc.corrected import plan_check, plan_check_rational, plan_states

    s, ref, plans = data.draw(st.sampled_from(_plan_cases))
    i = data.draw(st.integers(0, s.agents - 1))
    u = [list(row) for row in plans[i]]
    certified = data.draw(st.booleans())  # the certified plan as the checker corrects it, or a variation
    for _ in range(0 if certified else data.draw(st.integers(0, 3))):  # perturb entries, some far outside U
        t, a = data.draw(st.integers(0, s.horizon - 1)), data.draw(st.integers(0, s.m - 1))
        u[t][a] += Fraction(data.draw(st.integers(-400, 400)), data.draw(st.integers(1, 997)))
    start = 0 if certified else data.draw(st.integers(0, 3))
    x0 = None
    if not certified and data.draw(st.booleans()):
        x0 = tuple(Fraction(data.draw(st.integers(-50, 50)), 100) for _ in range(s.n))
    plan = [tuple(row) for row in u]
    if certified or data.draw(st.booleans()):  # the checker's correction: x(N) = r_i(N) exactly
        from certify.trusted.dmpc.corrected import corrected_plan, correction_map

        if start == 0:
            W = correction_map(s)
            plan = corrected_plan(s, ref, i, plan, W, x0)
            # the integer correction equals δ = W·(r_i(N) − x(N)) in FLINT rationals
            xN = plan_states(s, tuple(s.x0[i]) if x0 is None else x0, [tuple(r) for r in u])[-1]
            e = flint.fmpq_mat(
                s.n,
                1,
                [
                    flint.fmpq(v.numerator, v.denominator)
                    for v in (a - b for a, b in zip(ref.r[s.horizon][i], xN, strict=True))
                ],
            )
            d = [Fraction(int(v.p), int(v.q)) for v in (W * e).entries()]
            want_plan = [tuple(u[t][a] + d[t * s.m + a] for a in range(s.m)) for t in range(s.horizon)]
            assert plan == want_plan
    got = plan_check(s, ref, i, plan, start=start, x0=x0)
    want = plan_check_rational(s, ref, i, plan, start=start, x0=x0)
    event("feasible" if not want[0] else "broken")
    assert got == want


def test_the_checkers_corrected_check_is_the_check_of_the_corrected_plan(_plan_cases) -> None:
    """corrected_check (the correction kept in integers) decides each certified plan, and a
    perturbed one, exactly as plan_check of corrected_plan's rational plan does."""
    from certify.trusted.dmpc.corrected import corrected_check, corrected_plan, correction_map, plan_check

    for s, ref, plans in _plan_cases:
        W = correction_map(s)
        for i in range(s.agents):
            u = plans[i]
            bent = [tuple(v + Fraction(i + 1, 7) for v in row) for row in u]  # far outside U on some rows
            for plan in (u, bent):
                assert corrected_check(s, ref, i, plan, W) == plan_check(s, ref, i, corrected_plan(s, ref, i, plan, W))
