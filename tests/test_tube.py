"""The tube certificates (docs/theory.md §5, thesis Chapter 2): the seed examples certify, scenarios
that must not certify fail the right certificate, relabelling and monotonicity laws."""

import copy
import json
from fractions import Fraction

import numpy as np
import pytest

from certify.bundle import certificates_sha256, make_bundle
from certify.certificate import Status, Verdict
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario, scenario_from_dict, scenario_sha256
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.checker import check_bundle

TUBE_IDS = [
    "tube.tightened_inputs",
    "tube.terminal_constraints",
    "tube.terminal_invariance",
    "tube.terminal_nonempty",
    "tube.initial_feasibility",
    "tube.recursive_feasibility",
    "tube.disagreement_bound",
]


def _run(text):
    return run_certificates(loads_scenario(text))


def _ids(r):
    return {c.id: c for c in r.certificates}


@pytest.mark.parametrize("name", ["oscillators", "stable", "unstable"])
def test_seed_examples_are_certified_with_exact_witnesses(name):
    """Thesis §2.6 with the corrected design (docs/theory.md §4, §5): every tube certificate PASS."""
    r = _run(example_text(name))
    assert r.verdict is Verdict.CERTIFIED
    c = _ids(r)
    for ident in TUBE_IDS:
        assert c[ident].status is Status.PASS and c[ident].exact, ident
    b = make_bundle(r, crosscheck=Crosscheck.skipped("test"), command="test")
    assert all(f.ok for f in check_bundle(b))


def test_unstable_agents_agree_but_diverge():
    """docs/theory.md §9.5: for unstable A only the disagreement is bounded."""
    mode = _ids(_run(example_text("unstable")))["tube.consensus_mode"]
    assert mode.witness["class"] == "unstable" and "diverge" in mode.info["meaning"]


def test_large_disturbance_empties_a_tightened_set():
    r = _run(example_text("oscillators").replace("w_inf = 0.003", "w_inf = 0.03"))
    c = _ids(r)
    assert c["tube.tightened_inputs"].status is Status.FAIL
    assert "too large" in c["tube.tightened_inputs"].reason
    assert r.verdict is Verdict.NOT_CERTIFIED


def test_far_initial_state_fails_initial_feasibility_with_a_farkas_certificate():
    far = "x0 = [[-8, 11], [12, -8], [-9, -14], [-12, 4]]"
    text = example_text("oscillators").replace("x0 = [[-0.08, 0.11], [0.12, -0.08], [-0.09, -0.14], [-0.12, 0.04]]", far)
    r = _run(text)
    c = _ids(r)
    assert c["tube.initial_feasibility"].status is Status.FAIL and "farkas" in c["tube.initial_feasibility"].witness
    assert c["tube.recursive_feasibility"].status is Status.PASS  # the design itself is fine
    assert r.verdict is Verdict.NOT_CERTIFIED
    findings = {f.subject: f for f in check_bundle(make_bundle(r, crosscheck=Crosscheck.skipped("test"), command="test"))}
    assert findings["tube.initial_feasibility"].ok and "infeasible" in findings["tube.initial_feasibility"].detail


P2_POLYTOPE = """
name = "p2infeasible"
protocol = "tube"
[agents]
A = [[0.95, 0], [0, 0.7]]
B = [[1], [0.5]]
[graph]
laplacian = [[1, -1, 0, 0, 0, 0], [-1, 2, -1, 0, 0, 0], [0, -1, 2, -1, 0, 0], [0, 0, -1, 2, -1, 0],
             [0, 0, 0, -1, 2, -1], [0, 0, 0, 0, -1, 1]]
[bounds]
u_inf = 0.2
w_inf = 0.004
[design]
Q = [[1, 0], [0, 1]]
R = [[1]]
epsilon = 0.01
[mpc]
horizon = 5
[initial]
x0 = [[0.8, -1.5], [4, 2.2], [-3.1, 0.9], [1.7, -4], [-2.6, 3.3], [2.9, -0.85]]
"""


def test_an_infeasible_problem_2_with_a_polytopic_terminal_set_is_refuted_exactly():
    """The hold-out (a path of 6, X_f a polytope of 84 rows): it was INCONCLUSIVE, "no exactly
    admissible plan was found (Clarabel: infeasible)", because the float LP behind the Farkas
    search, with X_f's integer rows of very different sizes, was called unbounded.  An exact
    Farkas vector refutes it; the checker re-verifies it, and a forged one is refused."""
    r = _run(P2_POLYTOPE)
    c = _ids(r)["tube.initial_feasibility"]
    assert c.status is Status.FAIL and "farkas" in c.witness and r.verdict is Verdict.NOT_CERTIFIED
    assert _ids(r)["tube.terminal_constraints"].witness["kind"] == "polytope"
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("test"), command="test")))
    assert all(f.ok for f in check_bundle(b))
    cert = next(x for x in b["certificates"] if x["id"] == "tube.initial_feasibility")
    y = cert["witness"]["farkas"]["y"]
    first = next(iter(y))
    y[first] = str(Fraction(y[first]) * 2)
    assert not all(f.ok for f in check_bundle(b))


def _permuted(text, perm):
    s = loads_scenario(text)
    doc = copy.deepcopy(s.canonical)
    doc["graph"] = s.graph.relabelled(perm).to_canonical()
    new = [None] * len(perm)
    for i, row in enumerate(doc["initial"]["x0"]):
        new[perm[i]] = row
    doc["initial"]["x0"] = new
    relabelled = scenario_from_dict(doc)
    # the relabelled Laplacian is P L Pᵀ
    L, L2 = s.laplacian, relabelled.laplacian
    assert all(L2[perm[i]][perm[j]] == L[i][j] for i in range(len(perm)) for j in range(len(perm)))
    return relabelled


@pytest.mark.parametrize("perm", [(3, 2, 1, 0), (1, 3, 0, 2)])
def test_relabelling_agents_keeps_verdict_and_margins(perm):
    base = _run(example_text("oscillators"))
    other = run_certificates(_permuted(example_text("oscillators"), perm))
    assert other.verdict is base.verdict
    a, b = _ids(base), _ids(other)
    for ident in TUBE_IDS + ["gain.riccati", "graph.spectrum"]:
        assert a[ident].status is b[ident].status, ident
        if a[ident].margin is not None:
            assert b[ident].margin == pytest.approx(a[ident].margin, rel=1e-6, abs=1e-12), ident
    assert a["tube.terminal_invariance"].info["index"] == b["tube.terminal_invariance"].info["index"]


@pytest.mark.parametrize("w, u", [("0.002", "0.1"), ("0.001", "0.1"), ("0.003", "0.12"), ("0.0015", "0.2")])
def test_shrinking_w_or_enlarging_u_keeps_certified(w, u):
    text = example_text("oscillators").replace("w_inf = 0.003", f"w_inf = {w}").replace("u_inf = 0.1", f"u_inf = {u}")
    assert _run(text).verdict is Verdict.CERTIFIED


def test_tightening_margin_is_monotone_in_w():
    margins = []
    for w in ("0.001", "0.002", "0.003", "0.004"):
        c = _ids(_run(example_text("oscillators").replace("w_inf = 0.003", f"w_inf = {w}")))
        margins.append(c["tube.tightened_inputs"].margin)
    assert margins == sorted(margins, reverse=True)


def test_edited_tube_witness_fails_the_check():
    r = _run(example_text("oscillators"))
    b = make_bundle(r, crosscheck=Crosscheck.skipped("test"), command="test")
    for ident, mutate in [
        ("tube.terminal_invariance", lambda w: w["rows"][0]["y"].update({k: "3" for k in list(w["rows"][0]["y"])[:1]})),
        ("tube.terminal_constraints", lambda w: w["f"].__setitem__(0, w["f"][0] * 4)),
        ("tube.initial_feasibility", lambda w: w["c"].__setitem__(0, "1")),
        ("tube.disagreement_bound", lambda w: w.__setitem__("beta", "1/1000")),
        ("tube.tightened_inputs", lambda w: w["bounds"][3].__setitem__(0, "1/10")),
        ("tube.tightened_inputs", lambda w: w["min_bounds"].__setitem__(3, "1/10")),
    ]:
        bb = copy.deepcopy(b)
        cert = next(c for c in bb["certificates"] if c["id"] == ident)
        mutate(cert["witness"])
        bb["certificates_sha256"] = certificates_sha256(bb["certificates"])
        bb["scenario_sha256"] = scenario_sha256(bb["scenario"])
        bad = {f.subject for f in check_bundle(bb) if not f.ok}
        assert ident in bad, ident


def test_terminal_set_is_invariant_under_sampled_disturbances():
    """Brute force: points of X_f (in z-coordinates), pushed by Φ_D and a disturbance
    vertex, stay in X_f (condition (ii))."""
    from certify.trusted.tube.model import mat_to_rows

    r = _run(example_text("oscillators"))
    term, tm = r.tube.terminal, r.tube.model
    assert term.kind == "polytope"
    PhiD = np.array(mat_to_rows(tm.Phi_D), dtype=float)
    DN = np.array(mat_to_rows(tm.phi_d_power(tm.N) * tm.T), dtype=float)
    scale = term.data["scale"]
    H, h = np.array(term.data["F"], dtype=float) / scale, np.array(term.data["f"], dtype=float) / scale
    rng = np.random.default_rng(1)
    wbar = 0.003
    checked = 0
    for _ in range(2000):
        z = rng.uniform(-1, 1, H.shape[1]) * 0.05
        if np.any(H @ z > h):
            continue
        w = rng.choice([-wbar, wbar], size=DN.shape[1])
        assert np.all(H @ (PhiD @ z + DN @ w) <= h + 1e-12)
        checked += 1
    assert checked > 20


def test_designed_gain_is_the_one_the_tube_uses():
    r = _run(example_text("oscillators"))
    K = r.gain.K
    assert r.tube.model.K == K and all(isinstance(v, Fraction) for row in K for v in row)


def test_thesis_terminal_set_fails_condition_ii():
    """Thesis Lemma 6 (docs/theory.md §9.3, §9.4): the nominal maximal admissible set ⊖ R_N is not
    robustly invariant; the audit FAILs with an exact counterexample while the corrected
    construction certifies the same scenario."""
    r = _run(example_text("oscillators_audit"))
    c = _ids(r)
    pub = c["tube.terminal.as_published"]
    assert pub.status is Status.FAIL and not pub.required
    assert "§9.4" in pub.reason and "§9.3" in pub.reason
    assert c["gain.as_published"].status is Status.FAIL
    assert r.verdict is Verdict.CERTIFIED
    findings = {f.subject: f for f in check_bundle(make_bundle(r, crosscheck=Crosscheck.skipped("test"), command="test"))}
    assert findings["tube.terminal.as_published"].ok


SIX_STABLE = """
name = "six_stable_far"
protocol = "tube"
[agents]
A = [[0.8, 0], [0, -0.7]]
B = [[0.5], [0.5]]
[graph]
family = "path"
agents = 6
[bounds]
u_inf = 0.2
w_inf = [0.004, 0.004]
[design]
Q = [[2, 0], [0, 1]]
R = [[1]]
epsilon = 0.001
[mpc]
horizon = 10
terminal = "ellipsoid"
[initial]
x0 = [[3.0, 1.8], [-3.6, 1.8], [4.2, -1.8], [-4.8, -1.8], [5.4, 1.8], [-6.0, 1.8]]
"""


def test_an_infeasible_problem_2_with_an_ellipsoidal_terminal_set_is_refuted_exactly():
    """Regression (found from outside): with the ellipsoid the search said 'infeasible' and
    the certificate stayed INCONCLUSIVE.  Now the ellipsoid is replaced by a polytope that
    contains it (docs/theory.md §5.3) and an exact Farkas vector refutes Problem 2."""
    r = _run(SIX_STABLE)
    c = _ids(r)
    assert c["tube.terminal_constraints"].witness["kind"] == "ellipsoid"
    fail = c["tube.initial_feasibility"]
    assert fail.status is Status.FAIL and "farkas" in fail.witness and "outer" in fail.witness
    assert r.verdict is Verdict.NOT_CERTIFIED
    b = make_bundle(r, crosscheck=Crosscheck.skipped("test"), command="test")
    findings = {f.subject: f for f in check_bundle(b)}
    assert findings["tube.initial_feasibility"].ok
    # a bound below the ellipsoid's support would make the polytope too small: refused
    forged = copy.deepcopy(b)
    w = next(x for x in forged["certificates"] if x["id"] == "tube.initial_feasibility")["witness"]
    w["outer"]["bounds"] = [str(Fraction(w["outer"]["bounds"][0]) / 2)]
    forged["certificates_sha256"] = certificates_sha256(forged["certificates"])
    bad = {f.subject: f for f in check_bundle(forged)}
    assert not bad["tube.initial_feasibility"].ok and "does not contain" in bad["tube.initial_feasibility"].detail
