"""Algorithm 1 simulator and the cross-checks (docs/theory.md §8): determinism, recorded quantities
recomputed independently, soundness of CERTIFIED verdicts under vertex and adversarial
disturbances, and the soundness alarm."""

import os

import numpy as np
from hypothesis import HealthCheck, assume, given, note, settings, target
from hypothesis import strategies as st
from strategies import connected_graphs, laplacian_of

from certify.certificate import Verdict
from certify.cli import main
from certify.crosscheck import problem_data, tube_crosscheck
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario, scenario_from_dict
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.core.proofs import is_controllable
from protocols import TubeMPC, box_vertices, make_family, simulate


def _osc():
    return run_certificates(loads_scenario(example_text("oscillators")))


def test_simulation_is_deterministic_for_a_seed():
    r = _osc()
    a = tube_crosscheck(r).as_json()
    b = tube_crosscheck(r).as_json()
    for fam in a["families"]:
        assert a["families"][fam]["disagreement"] == b["families"][fam]["disagreement"]


def test_recorded_quantities_match_an_independent_recomputation():
    r = _osc()
    d = problem_data(r)
    verts = box_vertices(np.full(2, -0.003), np.full(2, 0.003))
    ws = []
    base = make_family("vertex", agents=4, vertices=verts, seed=7)

    def recording(k, x):
        w = base(k, x)
        ws.append(w)
        return w

    x0 = np.array([float(v) for row in r.scenario.x0 for v in row])
    traj = simulate(d, x0, recording, steps=25, family="vertex", mpc=TubeMPC(d))
    for k, step in enumerate(traj.steps):
        x = traj.states[k]
        assert np.allclose(step.u, d.LK @ x + step.c)
        X = x.reshape(4, 2)
        assert np.isclose(
            step.disagreement, max(abs(X[a, i] - X[b, i]) for a in range(4) for b in range(4) for i in range(2))
        )
        assert np.isclose(step.input_slack, (0.1 - np.abs(step.u)).min())
        if k + 1 < len(traj.states):  # the plant: x⁺ = Ax + Bu + w per agent
            A = np.array([[0.0, 1.0], [-1.0, 0.0]])
            B = np.array([0.5, 0.5])
            nxt = np.concatenate([A @ X[a] + B * step.u[a] + ws[k][2 * a : 2 * a + 2] for a in range(4)])
            assert np.allclose(traj.states[k + 1], nxt)
        assert step.feasible


def test_certified_oscillators_simulate_inside_bounds():
    cc = tube_crosscheck(_osc()).as_json()
    assert cc["contradictions"] == []
    for fam in cc["families"].values():
        assert fam["infeasible_steps"] == [] and fam["min_input_slack"] > -1e-7
        assert fam["tail_within_bound"]
    # the unconstrained linear protocol violates the bound (thesis Fig. 2.2)
    assert cc["linear_protocol"]["min_input_slack"] < 0


def test_the_checker_rejects_a_mutant_that_forgets_the_tightening(monkeypatch):
    """A producer whose tightening forgets every term (U_t = U) writes a bundle that
    `certify check` refuses: the checker recomputes the exact support sums itself."""
    from certify.bundle import make_bundle
    from certify.trusted.checker import check_bundle
    from certify.trusted.tube import model as tube_model

    with monkeypatch.context() as mp:
        mp.setattr(tube_model.TubeModel, "tightened_bounds", lambda self, t: list(self.g))
        r = run_certificates(loads_scenario(example_text("oscillators")))
        b = make_bundle(r, crosscheck=Crosscheck.skipped("test"), command="mutant")
    bad = {f.subject for f in check_bundle(b) if not f.ok}
    assert "tube.tightened_inputs" in bad


def test_a_false_pass_raises_the_soundness_alarm(tmp_path, monkeypatch):
    """A mutant that claims initial feasibility for an x0 far outside the feasible set is
    contradicted by the simulation at step 0, and the run exits 4 naming the step."""
    from certify.certificate import Certificate, Status
    from certify.tube import certificates as tube

    def fake_initial(tm, terminal, ready, *, say):
        return Certificate(id="tube.initial_feasibility", title="x", statement="x", status=Status.PASS, witness={})

    monkeypatch.setattr(tube, "certify_initial", fake_initial)
    far = "x0 = [[-8, 11], [12, -8], [-9, -14], [-12, 4]]"
    text = example_text("oscillators").replace("x0 = [[-0.08, 0.11], [0.12, -0.08], [-0.09, -0.14], [-0.12, 0.04]]", far)
    scen = tmp_path / "mutant.toml"
    scen.write_text(text)
    assert main(["run", str(scen), "--out", str(tmp_path / "o"), "--no-report"]) == 4


@st.composite
def small_tube_scenarios(draw):
    n = draw(st.integers(2, 3))
    ent = st.integers(-6, 6)
    A = [[draw(ent) for _ in range(n)] for _ in range(n)]
    den = draw(st.integers(4, 8))
    B = [[draw(st.integers(-2, 2))] for _ in range(n)]
    g = draw(connected_graphs(min_agents=2, max_agents=4))
    L = laplacian_of(g)
    M = len(L)
    from fractions import Fraction

    Aq = [[Fraction(v, den) for v in r] for r in A]
    Bq = [[Fraction(v[0], 2)] for v in B]
    assume(is_controllable(tuple(map(tuple, Aq)), tuple(map(tuple, Bq))))
    w = draw(st.sampled_from(["1/1000", "1/500", "1/200"]))
    x0 = [[str(Fraction(draw(st.integers(-5, 5)), 100)) for _ in range(n)] for _ in range(M)]
    doc = {
        "name": "random",
        "protocol": "tube",
        "agents": {"A": [[str(v) for v in r] for r in Aq], "B": [[str(v) for v in r] for r in Bq]},
        "graph": {"laplacian": [[str(v) for v in r] for r in L]},
        "bounds": {"u_inf": "1/10", "w_inf": w},
        "design": {"Q": [["1" if i == j else "0" for j in range(n)] for i in range(n)], "R": [["1"]], "epsilon": "1/1000"},
        "mpc": {"horizon": draw(st.integers(3, 8))},
        "initial": {"x0": x0},
        "simulation": {"steps": 100, "disturbances": ["vertex", "adversarial"], "seed": draw(st.integers(0, 5))},
    }
    return scenario_from_dict(doc)


_DEEP = os.environ.get("HYPOTHESIS_PROFILE") == "deep"


@settings(
    max_examples=200 if _DEEP else 8,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(small_tube_scenarios())
def test_certified_implies_no_simulated_violation(s):
    """docs/theory.md §7/§8 soundness: CERTIFIED ⇒ 100-step vertex and adversarial simulations stay
    feasible, inside the input bound, and end inside the certified disagreement bound."""
    r = run_certificates(s)
    note(str([repr(c) for c in r.certificates]))
    if r.verdict is not Verdict.CERTIFIED:
        return
    margin = min(c.margin for c in r.certificates if c.id == "tube.tightened_inputs")
    target(-float(margin), label="small tightening margin")
    cc = tube_crosscheck(r).as_json()
    assert cc["contradictions"] == []
    for fam in cc["families"].values():
        assert fam["infeasible_steps"] == []
        assert fam["min_input_slack"] > -1e-7
        assert fam["tail_within_bound"], (fam["tail_disagreement"], fam["disagreement_bound"])


def test_an_unstable_agreed_mode_does_not_break_the_simulation():
    """Found by the soundness property in a fresh CI run: A with eigenvalue 2.47 (the agents
    agree and diverge together).  The simulator once propagated Πx without re-projecting,
    so rounding along C grew like 2.47^k and Problem 2 looked infeasible at step 88 — a
    false soundness alarm.  The certificates were right; the simulation must agree."""
    doc = {
        "name": "unstable_mean",
        "protocol": "tube",
        "agents": {"A": [["0", "0", "1/2"], ["3/2", "3/2", "-5/4"], ["0", "-1", "3/2"]], "B": [["0"], ["0"], ["1"]]},
        "graph": {"agents": 2, "edges": [[1, 2]]},
        "bounds": {"u_inf": ["1/10"], "w_inf": ["1/1000", "1/1000", "1/1000"]},
        "design": {"Q": [["1", "0", "0"], ["0", "1", "0"], ["0", "0", "1"]], "R": [["1"]], "epsilon": "1/1000"},
        "mpc": {"horizon": 3},
        "initial": {"x0": [["0", "0", "0"], ["0", "0", "0"]]},
        "simulation": {"steps": 100, "disturbances": ["vertex", "adversarial"], "seed": 0},
    }
    r = run_certificates(scenario_from_dict(doc))
    assert r.verdict is Verdict.CERTIFIED
    cc = tube_crosscheck(r).as_json()
    assert cc["contradictions"] == []
    for fam in cc["families"].values():
        assert fam["infeasible_steps"] == []
        assert fam["tail_within_bound"]


_RUNS: dict = {}


def _terminal_run(terminal: str):
    """The oscillators example with the given terminal set (certified once per session)."""
    import tomllib

    if terminal not in _RUNS:
        doc = tomllib.loads(example_text("oscillators"))
        doc["mpc"]["terminal"] = terminal
        _RUNS[terminal] = run_certificates(scenario_from_dict(doc))
    return _RUNS[terminal]


@given(scale=st.floats(0.01, 30.0), seed=st.integers(0, 2**32 - 1))
@settings(max_examples=25, deadline=None)
def test_the_zero_shortcut_is_the_qp_optimum(scale, seed):
    """When c = 0 meets every constraint, the QP's optimum is c = 0 (its cost is ‖c‖²); when
    the shortcut says no, the QP's optimum is not 0 (or the QP is infeasible): the two
    agree on random states near and far from agreement, for both terminal sets."""
    import warnings

    import cvxpy as cp

    for terminal in ("polytope", "ellipsoid"):
        r = _terminal_run(terminal)
        d = problem_data(r)
        rng = np.random.default_rng(seed)
        x = np.array([float(v) for row in r.scenario.x0 for v in row]) * scale + rng.normal(0, 0.01 * scale, d.Phi.shape[0])
        mpc = TubeMPC(d)
        mpc.x0.value = x
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mpc.problem.solve(solver=cp.CLARABEL)
        note(f"{terminal}: zero feasible {mpc.zero_is_feasible(x)}, QP {mpc.problem.status}")
        if mpc.zero_is_feasible(x):
            # an interior-point optimum sits off an almost active bound by its tolerance
            assert mpc.problem.status == cp.OPTIMAL and float(np.abs(mpc.c.value).max()) < 1e-4
            c, status, _ = mpc.solve(x)
            assert status == "optimal" and c is not None and not c.any()
        elif mpc.problem.status == cp.OPTIMAL:
            assert float(np.sum(mpc.c.value**2)) > 0
