"""The distributed scheme (thesis Chapter 3, docs/theory.md §6): the dmpc5 design of thesis §3.5,
its as-published variant, the exact witnesses, and Hypothesis laws over random
semi-stable systems."""

import copy
from dataclasses import replace
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given, note
from hypothesis import strategies as st
from strategies import connected_graphs, laplacian_of

from certify.analysis.graph import analyse_graph, spectral_enclosure
from certify.bundle import certificates_sha256, make_bundle
from certify.certificate import Status, Verdict
from certify.cli import main
from certify.crosscheck import dmpc_crosscheck
from certify.dmpc.certificates import certify_mode_decrease, certify_terminal_admissible
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario, scenario_from_dict
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.checker import check_bundle
from certify.trusted.core.exact import format_rational
from certify.trusted.dmpc.model import (
    k0_data,
    k0_kkt_holds,
    k1_data,
    lagrangian_minimum,
    local_violations,
    plan,
    sqrt_lower,
    sqrt_upper,
    tightening_margins,
)

# ----------------------------------------------------------------- the thesis' §3.5 example


@pytest.fixture(scope="module")
def dmpc5():
    return run_certificates(loads_scenario(example_text("dmpc5")))


@pytest.fixture(scope="module")
def published():
    return run_certificates(loads_scenario(example_text("dmpc5_as_published")))


@pytest.fixture(scope="module")
def admissible():
    return run_certificates(loads_scenario(example_text("dmpc5_admissible")))


def _by(result):
    return {c.id: c for c in result.certificates}


def _floats(s):
    def f(m):
        return np.array([[float(v) for v in r] for r in m])

    return f(s.A), f(s.B), f(s.K), f(s.S2), f(s.laplacian)


def test_dmpc5_statuses(dmpc5):
    """Thesis §3.5 with K(1,5) = −0.2443 (docs/theory.md §9.6): the modes decrease V, the
    tightened inputs keep room, k = 0 and k = 1 are feasible; β_s = 13.9 is far too large
    (docs/theory.md §9.7); recursive feasibility stays undecided (docs/theory.md §9.9)."""
    c = _by(dmpc5)
    assert c["system.semistable"].status is Status.PASS
    assert c["dmpc.mode_decrease"].status is Status.PASS
    assert c["dmpc.tightened_inputs"].status is Status.PASS
    assert c["dmpc.initial_feasibility"].status is Status.PASS
    assert c["dmpc.terminal_admissible"].status is Status.FAIL
    assert c["dmpc.recursive_feasibility"].status is Status.INCONCLUSIVE
    assert "§9.9" in c["dmpc.recursive_feasibility"].reason
    assert dmpc5.verdict is Verdict.NOT_CERTIFIED


def test_largest_admissible_beta_matches_an_independent_float_computation(dmpc5):
    """β_max = min_{i,l} ū/√(L_ii·k_lᵀS2⁻¹k_l), from numpy; the exact β_max² brackets it."""
    s = dmpc5.scenario
    A, B, K, S2, L = _floats(s)
    Si = np.linalg.inv(S2)
    beta = min(0.3 / np.sqrt(L[i, i] * k @ Si @ k) for i in range(5) for k in K)
    b2 = Fraction(_by(dmpc5)["dmpc.terminal_admissible"].witness["beta_max_sq"])
    assert abs(float(b2) - beta**2) < 1e-9 * beta**2
    assert 1.6 < beta < 1.65 < 13.9  # the thesis' β_s is 8.5 times too large


def test_inverse_optimality_recovers_R_about_11_BtS2B(dmpc5):
    """docs/theory.md §9.6: the corrected K is K = −R⁻¹BᵀS2A with R ≈ 11·BᵀS2B; the printed
    4-digit K is not exactly of that form (an exact kernel-vector refutation)."""
    c = _by(dmpc5)["dmpc.inverse_optimality"]
    assert not c.required
    ratio = np.array(c.info["R_over_BtS2B"])
    assert np.allclose(ratio, 11, atol=0.01)
    assert c.info["relative_residual"] < 1e-3
    assert c.status is Status.FAIL and c.witness["refutation"] == "kernel_vector"


def test_published_gain_fails_the_mode_decrease_and_the_audit_findings(published):
    """docs/theory.md §9.6 (K(1,5) = −2.443 makes A + λBK unstable) and item 10 (the local
    terminal set does not bound the input), each with an exact refutation."""
    c = _by(published)
    assert c["dmpc.mode_decrease"].status is Status.FAIL
    assert c["dmpc.mode_decrease"].witness["refutation"] == "increase_on_D"
    assert "§9.6" in c["dmpc.mode_decrease"].reason
    assert c["gain.riccati"].status is Status.FAIL
    t = c["dmpc.terminal_set.as_published"]
    assert t.status is Status.FAIL and "§9.10" in t.reason
    assert c["dmpc.terminal_admissible"].status is Status.FAIL and "§9.7" in c["dmpc.terminal_admissible"].reason
    # the deviation of agent 1 excites the unstable mode: ρ(A + λBK) > 1 at λ = λ_M
    A, B, K, S2, L = _floats(published.scenario)
    lam = np.linalg.eigvalsh(L)
    assert max(max(abs(np.linalg.eigvals(A + x * B @ K))) for x in lam[1:]) > 1


def test_admissible_beta_makes_k1_infeasible_with_an_exact_refutation(admissible):
    c = _by(admissible)
    assert c["dmpc.terminal_admissible"].status is Status.PASS
    init = c["dmpc.initial_feasibility"]
    assert init.status is Status.FAIL and init.witness["refutation"] == "lagrangian"


@pytest.mark.parametrize("name", ["dmpc5", "dmpc5_as_published", "dmpc5_admissible"])
def test_every_dmpc_pass_and_fail_reverifies(name):
    r = run_certificates(loads_scenario(example_text(name)))
    b = make_bundle(r, crosscheck=Crosscheck.skipped("test"), command="test")
    findings = {f.subject: f for f in check_bundle(b)}
    assert all(f.ok for f in findings.values()), [str(f) for f in findings.values() if not f.ok]
    for cert in b["certificates"]:
        if cert["id"].startswith("dmpc.") and cert["status"] in ("PASS", "FAIL") and cert["witness"]:
            assert "re-verified" in findings[cert["id"]].detail, cert["id"]


def _tamper(b, ident, edit):
    b = copy.deepcopy(b)
    cert = next(c for c in b["certificates"] if c["id"] == ident)
    edit(cert["witness"])
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    return [f for f in check_bundle(b) if f.subject == ident][0]


def test_tampered_dmpc_witnesses_are_rejected(dmpc5, published, admissible):
    b5 = make_bundle(dmpc5, crosscheck=Crosscheck.skipped("t"), command="t")
    bp = make_bundle(published, crosscheck=Crosscheck.skipped("t"), command="t")
    ba = make_bundle(admissible, crosscheck=Crosscheck.skipped("t"), command="t")

    def bump_c(w):
        w["k1"][2][3][0] = format_rational(Fraction(w["k1"][2][3][0]) + Fraction(1, 2))

    def bump_k0(w):
        w["k0"][0]["c"][0][1] = format_rational(Fraction(w["k0"][0]["c"][0][1]) + Fraction(1, 10**9))

    def shrink_alpha(w):
        w["alpha"] = "1/100"

    def lam_zero(w):
        w["nu"] = "0"
        w["mu"] = ["0"] * len(w["mu"])

    def tiny_xhat(w):
        w["x_hat_j"] = ["1/1000"] * len(w["x_hat_j"])

    assert not _tamper(b5, "dmpc.initial_feasibility", bump_c).ok
    assert not _tamper(b5, "dmpc.initial_feasibility", bump_k0).ok  # not the exact optimum any more
    assert not _tamper(b5, "dmpc.terminal_admissible", shrink_alpha).ok
    assert not _tamper(ba, "dmpc.initial_feasibility", lam_zero).ok
    assert not _tamper(bp, "dmpc.terminal_set.as_published", tiny_xhat).ok


def test_run_and_check_exit_codes(tmp_path):
    out = tmp_path / "o"
    assert main(["run", "examples/dmpc5_admissible.toml", "--out", str(out), "--no-report"]) == 1
    assert main(["check", str(out / "certificate.json")]) == 0


def test_dmpc_rejects_disturbances_with_exit_2(tmp_path, capsys):
    text = example_text("dmpc5").replace("[simulation]", '[simulation]\ndisturbances = ["random"]')
    p = tmp_path / "bad.toml"
    p.write_text(text)
    assert main(["run", str(p)]) == 2
    err = capsys.readouterr().err
    assert "simulation.disturbances" in err and "Traceback" not in err


# ----------------------------------------------------------------- exact pieces


@given(st.fractions(min_value=0, max_value=10**6, max_denominator=10**6))
def test_sqrt_bounds_bracket_the_root(q):
    up, lo = sqrt_upper(q), sqrt_lower(q)
    assert lo * lo <= q <= up * up
    assert up - lo <= Fraction(2, 2**64)


def test_k0_plan_is_the_exact_optimum_and_kkt_rejects_perturbations(dmpc5):
    s = dmpc5.scenario
    init = _by(dmpc5)["dmpc.initial_feasibility"]
    ld = k0_data(s)[0]
    e = init.witness["k0"][0]
    c = [tuple(Fraction(v) for v in row) for row in e["c"]]
    lam = [Fraction(v) for v in e["multipliers"]]
    act = [tuple(a) for a in e["active"]]
    assert k0_kkt_holds(s, ld, c, lam, act)
    # an independent float solve of the same QP (scipy SLSQP on u) agrees to solver accuracy
    from scipy.optimize import minimize

    from certify.trusted.dmpc.model import _affine_c

    T, q = _affine_c(s, ld)
    Tf = np.array([[float(v) for v in r] for r in T])
    qf = np.array([float(v) for v in q])
    res = minimize(
        lambda u: np.sum((Tf @ u - qf) ** 2),
        np.zeros(len(qf)),
        jac=lambda u: 2 * Tf.T @ (Tf @ u - qf),
        bounds=[(-0.3, 0.3)] * len(qf),
        method="L-BFGS-B",
        options={"ftol": 1e-15, "gtol": 1e-12},
    )
    c_float = Tf @ res.x - qf
    assert np.abs(c_float - np.array([float(v) for row in c for v in row])).max() < 1e-5
    worse = [tuple(v + Fraction(1, 1000) for v in row) for row in c]
    assert not k0_kkt_holds(s, ld, worse, lam, act)


def test_weak_duality_bound_is_nonpositive_when_a_feasible_point_exists(dmpc5):
    """Law: if P_i has a feasible c, no nonnegative multipliers make ℓ > 0 (min ℓ ≤ ℓ(c) ≤ 0)."""
    s = dmpc5.scenario
    init = _by(dmpc5)["dmpc.initial_feasibility"]
    plans = [
        plan(s, ld, [tuple(Fraction(v) for v in r) for r in e["c"]])[0]
        for ld, e in zip(k0_data(s), init.witness["k0"], strict=True)
    ]
    ld = k1_data(s, plans)[0]
    c1 = [tuple(Fraction(v) for v in r) for r in init.witness["k1"][0]]
    assert local_violations(s, ld, c1) == []
    rng = np.random.default_rng(0)
    for _ in range(5):
        lam = [[Fraction(int(v), 7) for v in rng.integers(0, 5, len(s.u_H))] for _t in range(s.horizon)]
        mu = [Fraction(int(v), 3) for v in rng.integers(1, 5, s.horizon)]
        low = lagrangian_minimum(s, ld, lam, mu, Fraction(1, 2))
        assert low is not None and low <= 0


def test_tightening_bounds_bracket_a_float_recomputation(dmpc5):
    s = dmpc5.scenario
    A, B, K, S2, L = _floats(s)
    d, om = 2, 0.6
    Acl, BK = A + d * B @ K, B @ K
    low = tightening_margins(s.A, s.B, s.K, s.u_H, s.u_h, d, Fraction(3, 5), s.horizon)
    up = tightening_margins(s.A, s.B, s.K, s.u_H, s.u_h, d, Fraction(3, 5), s.horizon, upper=True)
    G = np.array([[float(v) for v in r] for r in s.u_H])
    for t in range(s.horizon - 1):
        acc = np.linalg.norm(G @ K, axis=1) * om + d * om * sum(
            (np.linalg.norm(G @ K @ np.linalg.matrix_power(Acl, t - 1 - k) @ BK, axis=1) for k in range(t)),
            np.zeros(len(G)),
        )
        for r in range(len(G)):
            f = 0.3 - acc[r]
            assert float(low[t][r]) <= f + 1e-12 and f - 1e-12 <= float(up[t][r])
            assert up[t][r] - low[t][r] < Fraction(1, 10**15)


# ----------------------------------------------------------------- Hypothesis laws


@st.composite
def semistable_dmpc(draw):
    """A = I − αL_a (symmetric doubly stochastic, semi-stable for a connected agent graph),
    S2 = I + a·A² (S2 − AᵀS2A = S2(I − A²) ⪰ 0), K = −R⁻¹BᵀS2A with R = ρ·BᵀS2B or a
    random small K; a random communication graph and bounds."""
    n = draw(st.integers(2, 3))
    La = [[Fraction(0)] * n for _ in range(n)]
    for i in range(n - 1):  # a path between states keeps A semi-stable
        La[i][i] += 1
        La[i + 1][i + 1] += 1
        La[i][i + 1] -= 1
        La[i + 1][i] -= 1
    alpha = Fraction(draw(st.integers(1, 4)), 10)
    A = [[(1 if i == j else 0) - alpha * La[i][j] for j in range(n)] for i in range(n)]
    a = Fraction(draw(st.integers(0, 4)), 2)
    A2 = [[sum(A[i][k] * A[k][j] for k in range(n)) for j in range(n)] for i in range(n)]
    S2 = [[(1 if i == j else 0) + a * A2[i][j] for j in range(n)] for i in range(n)]
    B = [[Fraction(draw(st.integers(-4, 4)), 4)] for _ in range(n)]
    assume(any(b[0] for b in B))
    g = draw(connected_graphs(min_agents=3, max_agents=5))
    L = laplacian_of(g)
    lam_max = max(np.linalg.eigvalsh(np.array([[float(v) for v in r] for r in L])))
    Af, Bf, Sf = (np.array([[float(v) for v in r] for r in M]) for M in (A, B, S2))
    if draw(st.booleans()):
        rho = lam_max * draw(st.sampled_from([0.6, 1.1, 2.0, 5.0]))
        Kf = -np.linalg.solve(rho * Bf.T @ Sf @ Bf, Bf.T @ Sf @ Af)
    else:
        Kf = np.array([[draw(st.integers(-8, 8)) / 8 for _ in range(n)]])
    K = [[Fraction(round(float(v) * 1000), 1000) for v in Kf[0]]]
    doc = {
        "name": "h",
        "protocol": "dmpc",
        "agents": {"A": [[format_rational(v) for v in r] for r in A], "B": [[format_rational(v) for v in r] for r in B]},
        "graph": {"laplacian": [[int(v) for v in r] for r in L]},
        "bounds": {"u_inf": format_rational(Fraction(draw(st.integers(1, 10)), 10))},
        "design": {"K": [[format_rational(v) for v in K[0]]]},
        "mpc": {"horizon": 4},
        "initial": {"x0": [[format_rational(Fraction(draw(st.integers(-9, 9)), 10)) for _ in range(n)] for _ in L]},
        "dmpc": {
            "S2": [[format_rational(v) for v in r] for r in S2],
            "beta_s": format_rational(Fraction(draw(st.integers(1, 30)), 10)),
            "delta": "1/5",
        },
        "simulation": {"steps": 20},
    }
    return scenario_from_dict(doc)


def _enc(s):
    an = analyse_graph(s.graph)
    return spectral_enclosure(s.graph, an.algebraic_connectivity, an.lambda_max)


@given(semistable_dmpc(), st.integers(0, 2**31))
def test_terminal_admissible_pass_means_no_linear_input_outside_the_bound_on_omega(s, seed):
    cert, _b = certify_terminal_admissible(s)
    note(repr(cert))
    assume(cert.status is Status.PASS)
    A, B, K, S2, L = _floats(s)
    LK, LS = np.kron(L, K), np.kron(L, S2)
    beta = float(s.beta_s)
    rng = np.random.default_rng(seed)
    M, n = L.shape[0], A.shape[0]
    Si = np.linalg.inv(S2)
    points = [rng.standard_normal(M * n) for _ in range(50)]
    for i in range(M):  # the maximisers of each agent's input: x = e_i ⊗ S2⁻¹kᵀ
        e = np.zeros(M)
        e[i] = 1
        points.append(np.kron(e, Si @ K[0]))
        points.append(-np.kron(e, Si @ K[0]))
    for x in points:
        V = x @ LS @ x
        if V <= 0:
            continue
        x = x * beta / np.sqrt(V) * rng.uniform(0.5, 1.0) if rng.random() < 0.5 else x * beta / np.sqrt(V)
        assert np.abs(LK @ x).max() <= float(s.u_h[0]) * (1 + 1e-9)


@given(semistable_dmpc(), st.integers(0, 2**31))
def test_mode_decrease_pass_means_V_never_increases_along_the_linear_protocol(s, seed):
    cert = certify_mode_decrease(s, _enc(s))
    note(repr(cert))
    assume(cert.status is Status.PASS)
    A, B, K, S2, L = _floats(s)
    M, n = L.shape[0], A.shape[0]
    Phi = np.kron(np.eye(M), A) + np.kron(L, B @ K)
    LS = np.kron(L, S2)
    Pi = np.kron(np.eye(M) - np.ones((M, M)) / M, np.eye(n))
    x = Pi @ np.random.default_rng(seed).standard_normal(M * n)  # V only sees the disagreement part
    V = V0 = x @ LS @ x
    for _ in range(60):
        x = Phi @ x
        V2 = x @ LS @ x
        assert V2 <= V * (1 + 1e-9) + 1e-14 * V0  # float rounding only
        V = V2


@given(semistable_dmpc())
def test_mode_decrease_fail_witness_shows_an_increase(s):
    cert = certify_mode_decrease(s, _enc(s))
    assume(cert.status is Status.FAIL and cert.witness.get("refutation") == "increase_on_D")
    A, B, K, S2, L = _floats(s)
    M, n = L.shape[0], A.shape[0]
    z = np.array([float(Fraction(v)) for v in cert.witness["z"]])
    V = np.vstack([np.eye(M - 1), -np.ones((1, M - 1))])
    x = np.kron(V, np.eye(n)) @ z
    Phi = np.kron(np.eye(M), A) + np.kron(L, B @ K)
    LS = np.kron(L, S2)
    assert (Phi @ x) @ LS @ (Phi @ x) >= x @ LS @ x * (1 - 1e-9)


# ----------------------------------------------------------------- the simulator


def test_simulator_message_counts_and_determinism(dmpc5):
    from protocols.dmpc import DmpcData, simulate_dmpc

    d = DmpcData.from_scenario(dmpc5.scenario)
    x0 = np.array([[float(v) for v in r] for r in dmpc5.scenario.x0])
    a = simulate_dmpc(d, x0, steps=6)
    b = simulate_dmpc(d, x0, steps=6)
    edges = 5  # the 5-cycle: one message per directed edge per step
    assert a.initial_messages == 2 * edges
    assert all(rec.messages == 2 * edges for rec in a.steps)
    for sa, sb in zip(a.steps, b.steps, strict=True):
        assert np.array_equal(sa.u, sb.u) and np.array_equal(sa.c, sb.c)


def test_recorded_quantities_match_an_independent_recomputation(dmpc5):
    """Recompute u, x(k+1), the deviations, ‖Πx‖ and V from the states and the logged
    messages alone (the plans each agent broadcast), using (3.6), (3.11) and the dynamics."""
    from protocols.dmpc import DmpcData, simulate_dmpc

    s = dmpc5.scenario
    d = DmpcData.from_scenario(s)
    A, B, K, S2, L = _floats(s)
    x0 = np.array([[float(v) for v in r] for r in s.x0])
    tr = simulate_dmpc(d, x0, steps=5, keep_messages=True)
    M = 5
    nb = d.neighbours
    for k, rec in enumerate(tr.steps):
        X = tr.states[k]
        Xn = tr.states[k + 1]
        inbox = tr.messages_log[k]  # round k: the plans of step k − 1 (round 0: A^t x_j0)
        for i in range(M):
            assert set(inbox[i]) == set(nb[i])  # exactly the neighbours' messages arrived
            if k == 0:
                hat = {j: inbox[i][j] for j in nb[i]}
            else:
                hat = {j: np.vstack([inbox[i][j][1:], A @ inbox[i][j][-1]]) for j in nb[i]}
            u = K @ (len(nb[i]) * X[i] - sum(hat[j][0] for j in nb[i])) + rec.c[i]
            assert np.allclose(u, rec.u[i], atol=1e-9)
            assert np.allclose(Xn[i], A @ X[i] + B @ rec.u[i], atol=1e-12)
            assert np.all(np.abs(rec.u[i]) <= 0.3 * (1 + 1e-6))
            # the plan agent i broadcast after step k, against its own assumed trajectory
            plan_i = tr.messages_log[k + 1][nb[i][0]][i]
            if k > 0:
                own = np.vstack([tr.messages_log[k][nb[i][0]][i][1:], A @ tr.messages_log[k][nb[i][0]][i][-1]])
                dev = np.linalg.norm(plan_i[:-1] - own[:-1], axis=1).max()
                assert abs(dev - rec.deviation[i]) < 1e-12
                assert dev <= 0.3 * (1 + 1e-6)
            assert np.allclose(plan_i[0], X[i])
        x = X.reshape(-1)
        Pi = np.kron(np.eye(M) - np.ones((M, M)) / M, np.eye(5))
        assert abs(np.linalg.norm(Pi @ x) - rec.disagreement) < 1e-12
        assert abs(x @ np.kron(L, S2) @ x - rec.lyapunov) < 1e-9 * rec.lyapunov


def test_crosscheck_agrees_with_the_refutation_and_flags_a_false_pass(published, admissible):
    cc = dmpc_crosscheck(admissible).as_json()
    assert cc["ran"] and cc["contradictions"] == []
    assert 1 in cc["families"]["undisturbed"]["infeasible_steps"]  # the refuted P_1 at k = 1
    # a mutant: claim mode_decrease PASS for the published (unstable) gain
    certs = tuple(
        replace(c, status=Status.PASS, reason="", exact=True) if c.id == "dmpc.mode_decrease" else c
        for c in published.certificates
    )
    cc = dmpc_crosscheck(replace(published, certificates=certs)).as_json()
    assert any(a["claim"] == "dmpc.mode_decrease" for a in cc["contradictions"])


def test_algorithm_2_on_a_dask_cluster_equals_the_serial_run():
    """The local problems of every step as task batches on a LocalCluster of two worker
    processes: the inputs and states are the serial run's, bit for bit (no warm starts,
    so a solve depends only on its data)."""
    import numpy as np

    from protocols.dmpc import DaskEngine, DmpcData, simulate_dmpc

    s = loads_scenario(example_text("dmpc5"))
    data = DmpcData.from_scenario(s)
    x0 = np.array([[float(v) for v in r] for r in s.x0])
    serial = simulate_dmpc(data, x0, steps=8)
    engine = DaskEngine("local", data, workers=2)
    try:
        dist = simulate_dmpc(data, x0, steps=8, engine=engine)
    finally:
        engine.close()
    assert engine.batches == 2 and len(engine.step_seconds) == 8
    for a, b in zip(serial.steps, dist.steps, strict=True):
        assert np.array_equal(a.u, b.u) and np.array_equal(a.feasible, b.feasible) and a.messages == b.messages
    for a, b in zip(serial.states, dist.states, strict=True):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("name", ["dmpc5_admissible", "dmpc5_designed"])
def test_the_process_pool_gives_the_serial_answer(monkeypatch, name):
    """Initial feasibility on two forked workers equals the serial run, witness for
    witness (every local solve is made without warm starts)."""
    import certify.trusted.core.pool as pool

    s = loads_scenario(example_text(name))

    def initial(workers: str) -> dict:
        monkeypatch.setenv("MASCERT_WORKERS", workers)
        monkeypatch.setattr(pool, "MIN_PARALLEL", 1)
        r = run_certificates(s)
        c = next(c for c in r.certificates if c.id == "dmpc.initial_feasibility")
        return {"status": c.status, "witness": c.witness, "margin": c.margin}

    assert initial("1") == initial("2")


@given(
    seed=st.integers(0, 2**32 - 1),
    spread=st.sampled_from([0.02, 0.1, 0.3]),
    wobble=st.sampled_from([0.01, 0.05, 0.4]),
    mu=st.sampled_from([0.0, 1e-3]),
)
def test_the_direct_problems_are_the_cvxpy_problems(dmpc5, seed, spread, wobble, mu):
    """protocols.dmpc.DirectProblem (the plan eliminated, posed for Clarabel) is the cvxpy
    LocalProblem / Phase1Problem: the same feasibility verdict and the same optimum for
    the full and the relaxed P_i, and the same σ* in phase 1, on random data (a wrong row,
    sign or cone scaling would move them far apart)."""
    from protocols.dmpc import DirectProblem, DmpcData, LocalProblem, Phase1Problem

    s = dmpc5.scenario
    rng = np.random.default_rng(seed)
    N, n = s.horizon, s.n
    d = int(rng.integers(1, 4))
    data = DmpcData.from_scenario(s)
    x0 = rng.uniform(-spread, spread, n)
    s_hat = rng.uniform(-d * spread, d * spread, (N + 1, n))
    x_hat = x0 + rng.uniform(-wobble, wobble, (N, n))
    x_hat[0] = x0
    ref = Phase1Problem(data, d, 0.3).solve(x0, s_hat, x_hat)
    assert ref is not None
    # within 1 % of the feasibility boundary two interior-point solvers may disagree on the
    # verdict; there only the answers they both give are compared
    borderline = abs(ref["sigma"]) < 1e-2
    for full in (False, True):
        got = DirectProblem(data, d, 0.3, full=full).solve(x0, s_hat, x_hat, mu=mu)
        want = LocalProblem(data, d, 0.3, full=full).solve(x0, s_hat, x_hat, mu=mu)
        note(f"full={full}: {got.status} / {want.status}, σ* = {ref['sigma']:.3g}")
        assert got.ok == want.ok or (full and borderline)
        if got.ok and want.ok:
            assert abs(float(np.sum(got.c**2)) - float(np.sum(want.c**2))) < 1e-6 * max(1.0, float(np.sum(want.c**2)))
            assert np.abs(got.u - want.u).max() < 1e-4
    ph = DirectProblem(data, d, 0.3).phase1(x0, s_hat, x_hat)
    assert ph is not None
    assert abs(ph[0] - ref["sigma"]) < 1e-5 * max(1.0, abs(ref["sigma"]))


def test_initial_feasibility_without_the_direct_searches_gives_the_same_k0_optimum(monkeypatch):
    """When the direct Clarabel searches fail, the cvxpy searches take over; the k = 0
    optimum is unique, so its exact witness is the same either way, and it re-checks."""
    from certify.dmpc.certificates import certify_initial_feasibility
    from protocols.dmpc import DirectProblem, LocalSolution

    s = loads_scenario(example_text("dmpc5"))
    fast, _ = certify_initial_feasibility(s)
    N, n, m = s.horizon, s.n, s.m
    failed = LocalSolution(False, "solver error: test", np.zeros((N, m)), np.zeros((N + 1, n)), np.zeros((N, m)), 0.0)
    monkeypatch.setattr(DirectProblem, "solve", lambda self, *a, **k: failed)
    monkeypatch.setattr(DirectProblem, "phase1", lambda self, *a: None)
    slow, _ = certify_initial_feasibility(s)
    assert fast.status == slow.status == Status.PASS
    assert fast.witness["k0"] == slow.witness["k0"]
    r = run_certificates(s)
    from certify.pipeline import conform_to_catalogue

    swapped = [slow if c.id == slow.id else c for c in r.certificates]
    r = replace(r, certificates=conform_to_catalogue(s, swapped))  # the catalogue's premises and flags
    b = make_bundle(r, crosscheck=Crosscheck.skipped("test"), command="test")
    finding = next(f for f in check_bundle(b) if f.subject == slow.id)
    assert finding.ok and "re-verified" in finding.detail


@given(g=connected_graphs(max_agents=12), seed=st.integers(0, 2**32 - 1))
def test_sparse_graph_operations_equal_the_dense_kronecker_forms(g, seed):
    """The simulators' O(|E|) diagnostics are the dense forms: L·X, xᵀ(L⊗S)x, ‖Πx‖₂, and
    the Gershgorin bound is ≥ ‖L‖₂."""
    from protocols.dmpc import GraphOps

    nodes = sorted(g.nodes)
    nbrs = tuple(tuple(sorted(nodes.index(j) for j in g.neighbors(v))) for v in nodes)
    M = len(nodes)
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(M, 3))
    R = rng.normal(size=(3, 3))
    S = R @ R.T
    L = np.array([[float(v) for v in r] for r in laplacian_of(g)])
    ops = GraphOps(nbrs)
    x = X.reshape(-1)
    Pi = np.kron(np.eye(M) - np.ones((M, M)) / M, np.eye(3))
    assert np.allclose(ops.laplacian_times(X), L @ X)
    assert np.isclose(ops.lyapunov(X, S), x @ np.kron(L, S) @ x)
    assert np.isclose(ops.disagreement(X), np.linalg.norm(Pi @ x))
    assert ops.norm_bound() >= np.linalg.norm(L, 2) - 1e-9


@pytest.mark.parametrize("name", ["dmpc5", "dmpc5_admissible", "dmpc5_designed"])
def test_the_checker_on_workers_finds_what_the_serial_checker_finds(monkeypatch, name):
    """certify check's per-agent loops on two forked workers: the same findings, word for
    word, for an intact bundle and for one whose witness was edited (a refusal raised in a
    worker reaches the parent as the same refusal)."""
    import certify.trusted.core.pool as pool

    r = run_certificates(loads_scenario(example_text(name)))
    b = make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")
    bad = copy.deepcopy(b)
    cert = next(c for c in bad["certificates"] if c["id"] == "dmpc.initial_feasibility")
    w = cert["witness"]
    if "plans" in w:
        w["plans"][-1][0][0] = format_rational(Fraction(w["plans"][-1][0][0]) + Fraction(1, 10**6))
    else:
        w["k0"][-1]["c"][0][0] = format_rational(Fraction(w["k0"][-1]["c"][0][0]) + Fraction(1, 10**9))
    bad["certificates_sha256"] = certificates_sha256(bad["certificates"])

    def findings(bundle: dict, workers: str) -> list[tuple[str, bool, str]]:
        monkeypatch.setenv("MASCERT_WORKERS", workers)
        monkeypatch.setattr(pool, "MIN_PARALLEL", 1 if workers != "1" else 10**9)
        return [(f.subject, f.ok, f.detail) for f in check_bundle(bundle)]

    for bundle in (b, bad):
        assert findings(bundle, "1") == findings(bundle, "2")
    assert not dict((s, ok) for s, ok, _ in findings(bad, "2"))["dmpc.initial_feasibility"]


def test_a_singular_s2_is_simulated_not_crashed():
    """S2 ⪰ 0 but singular (the terminal constraint stays convex): the direct problem
    factors it by its eigenvalues and the cross-check runs (a Cholesky factor would not
    exist); its plans match the cvxpy formulation's."""
    import tomllib

    from protocols.dmpc import DirectProblem, DmpcData, LocalProblem

    doc = tomllib.loads(example_text("dmpc5"))
    S2 = [["1" if a == b else "0" for b in range(5)] for a in range(5)]
    S2[4][4] = "0"
    doc["dmpc"]["S2"] = S2
    s = scenario_from_dict(doc)
    out = dmpc_crosscheck(run_certificates(s)).as_json()
    assert out["ran"] and out["families"]["undisturbed"]["steps"] == s.steps
    data = DmpcData.from_scenario(s)
    x0 = np.array([float(v) for v in s.x0[0]])
    s_hat = np.tile(x0, (s.horizon + 1, 1)) * 2
    got = DirectProblem(data, 2, 0.3).solve(x0, s_hat, np.tile(x0, (s.horizon, 1)))
    want = LocalProblem(data, 2, 0.3).solve(x0, s_hat, np.tile(x0, (s.horizon, 1)))
    assert got.ok == want.ok
    if got.ok:
        assert np.abs(got.u - want.u).max() < 1e-4
