"""The distributed scheme's simulations: the thesis' Algorithm 2 and the corrected
variant, static and under switching of a ``[network]`` (Theorems R, R′)."""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction
from typing import Any

import numpy as np

from certify.certificate import Status
from certify.crosscheck.common import (
    INPUT_TOLERANCE,
    dense_laplacian,
    fleet_for,
    runs,
    step_control,
    stopped,
    true_w_vertices,
)
from certify.crosscheck.network import SCHEDULES, MemberSchedule, linear_crosscheck
from certify.extensions import check_runs
from certify.results import Contradiction, Crosscheck, RunResult
from certify.trusted.core import ids
from certify.trusted.core.network import MODES
from certify.trusted.core.polytope import vertices
from certify.trusted.dmpc.corrected import reference
from protocols.disturbances import make_family
from protocols.dmpc_corrected import TubeData


def _dmpc_premises(result: RunResult) -> tuple[Any, Any] | Crosscheck:
    """What both distributed cross-checks start from: the PASS test of a certificate, or
    the reason they cannot run (S2 not positive semidefinite)."""
    s = result.scenario
    assert s.S2 is not None and s.beta_s is not None
    S2 = np.array([[float(v) for v in r] for r in s.S2])
    if np.linalg.eigvalsh(S2).min() < 0:
        return Crosscheck.skipped("S2 is not positive semidefinite: the local terminal constraint is not convex")
    byid = {c.id: c for c in result.certificates}

    def passed(i: str) -> bool:
        return i in byid and byid[i].status is Status.PASS

    return passed, byid


def corrected_crosscheck(
    result: RunResult, *, progress: Any = None, dask: str | None = None, workers: int = 2, stop: Any = None
) -> Crosscheck:
    """Simulate the corrected scheme (reference tracking) from x0; see
    :func:`_corrected_crosscheck` for the contradictions it looks for.  It runs in this
    process (``dask`` is recorded as not used)."""
    say = progress or (lambda _m: None)
    got = _dmpc_premises(result)
    if isinstance(got, Crosscheck):
        return got
    passed, _byid = got
    if dask is not None:
        say("--dask runs the thesis' variant's local problems; the corrected scheme is simulated in this process")
    return _corrected_crosscheck(result, passed, say, stop, serial_note=dask is not None)


def dmpc_crosscheck(
    result: RunResult, *, progress: Any = None, dask: str | None = None, workers: int = 2, stop: Any = None
) -> Crosscheck:
    """Simulate Algorithm 2 (the thesis' variant) from x0 and the linear protocol from a
    point of ∂Ω.

    Contradictions (exit 4): an infeasible local problem at k = 0 or 1 while
    dmpc.initial_feasibility is PASS; V increasing along the linear protocol while
    dmpc.mode_decrease is PASS; a linear input outside U from a point of Ω while
    dmpc.terminal_admissible and dmpc.mode_decrease are PASS.
    """
    from protocols.dmpc import DmpcData, simulate_dmpc

    say = progress or (lambda _m: None)
    s = result.scenario
    got = _dmpc_premises(result)
    if isinstance(got, Crosscheck):
        return got
    passed, byid = got
    data = DmpcData.from_scenario(s)
    x0 = np.array([[float(v) for v in r] for r in s.x0])
    engine = None
    if dask is not None:
        from protocols.dmpc import DaskEngine

        say(f"starting Dask ({dask}, {workers} workers)")
        engine = DaskEngine(dask, data, workers=workers)
    say(f"simulating Algorithm 2 ({s.steps} steps, {s.agents} agents)" + (f" on Dask ({dask})" if dask else ""))
    switched: dict[str, Any] = {}
    try:
        traj = simulate_dmpc(data, x0, steps=s.steps, engine=engine, control=step_control(say, stop, "Algorithm 2"))
        if s.network is not None and passed(ids.NETWORK_CONNECTED):
            for mode in SCHEDULES:
                if stop is not None and stop():
                    break
                switched[f"{mode} switching"] = _thesis_switching(result, data, x0, mode, say, stop, engine)
    finally:
        if engine is not None:
            engine.close()
    summ = traj.summary()
    stopped(summ, len(traj.steps), s.steps)
    if engine is not None:
        summ["engine"] = {"dask": dask, "batches_per_step": engine.batches, "seconds_per_step": engine.step_seconds}
    k = len(summ["disagreement"])
    tail = summ["disagreement"][int(0.8 * k) :]
    summ.update(
        family="undisturbed",
        tail_disagreement=float(max(tail)) if tail else None,
        disagreement_bound=None,
        input_violation=bool(summ["min_input_slack"] < -INPUT_TOLERANCE),
    )
    contradictions: list[Contradiction] = []
    if passed(ids.DMPC_INITIAL_FEASIBILITY):
        for st in traj.steps[:2]:
            if not st.feasible.all():
                bad = [i + 1 for i in np.flatnonzero(~st.feasible)]
                contradictions.append(
                    Contradiction(
                        "undisturbed",
                        st.k,
                        ids.DMPC_INITIAL_FEASIBILITY,
                        f"P_i of agent(s) {bad} reported {st.status[bad[0] - 1]} at k = {st.k}",
                    )
                )
                break
    init = byid.get(ids.DMPC_INITIAL_FEASIBILITY)
    if (
        init is not None
        and init.status is Status.FAIL
        and init.witness.get("refutation") == "lagrangian"
        and len(traj.steps) > 1
    ):
        i = int(init.witness["agent"]) - 1
        if traj.steps[1].feasible[i]:
            contradictions.append(
                Contradiction(
                    "undisturbed",
                    1,
                    "dmpc.initial_feasibility (FAIL)",
                    f"the refuted P_{i + 1} at k = 1 was solved by the simulator",
                )
            )
    families = {"undisturbed": summ, **{k: v for k, v in switched.items() if "skipped" not in v}}
    not_run = {k: v["skipped"] for k, v in switched.items() if "skipped" in v}
    linear = linear_crosscheck(s, data, x0, passed, contradictions)
    return Crosscheck(
        ran=True,
        protocol=(
            "Algorithm 2 (one broadcast round per step; cvxpy Parameters, Clarabel), fallback: P_i without (3.10f)–(3.10g)"
        ),
        families=runs(families),
        linear_protocol=linear,
        contradictions=tuple(contradictions),
        not_run=not_run,
    )


def _thesis_switching(
    result: RunResult, data: Any, x0: np.ndarray, mode: str, say: Any, stop: Any, engine: Any = None
) -> dict[str, Any]:
    """Algorithm 2 under a failure schedule of the family (:class:`MemberSchedule`): each
    step's plans travel over the links of that step's member, each agent solving the
    problem of its degree there.  Information: the thesis' variant is simulated only under
    switching (no certificate claims it), so what it meets is recorded, never an alarm."""
    from protocols.dmpc import simulate_dmpc

    s = result.scenario
    assert s.network is not None
    fam = s.network.family
    schedule = MemberSchedule(fam, s.graph, np.random.default_rng(s.seed), mode)
    labels = list(fam.labels(s.graph)) if s.network.count(s.graph) <= 200 else None
    if mode == "adversarial" and labels is None:
        return {"skipped": f"{s.network.count(s.graph)} members: more than 200 to search at every step"}
    laps: dict[tuple[int, ...], np.ndarray] = {}

    def spread(label: tuple[int, ...], X: np.ndarray) -> float:
        """‖Π((I⊗A) + (L_σ⊗BK))x‖²: the next disagreement of the linear part on the member."""
        if label not in laps:
            laps[label] = dense_laplacian(fam.graph(s.graph, label))
        Y = X @ data.A.T + (laps[label] @ X) @ data.K.T @ data.B.T
        return float(((Y - Y.mean(axis=0)) ** 2).sum())

    def neighbours_at(k: int, X: np.ndarray) -> list[list[int]]:
        if mode == "adversarial":
            assert labels is not None
            best = max(labels, key=lambda f: spread(f, X))
            while len(schedule.labels) <= k:
                schedule.labels.append(best)
        h = fam.graph(s.graph, schedule.at(k))
        return [list(h.neighbours(i)) for i in range(h.agents)]

    name = f"{mode} switching"
    say(f"simulating Algorithm 2, {name} of the network ({s.steps} steps)")
    traj = simulate_dmpc(
        data,
        x0,
        steps=s.steps,
        engine=engine,
        control=step_control(say, stop, f"Algorithm 2, {name}"),
        neighbours_at=neighbours_at,
    )
    summ = traj.summary()
    tail = summ["disagreement"][int(0.8 * len(summ["disagreement"])) :] if summ.get("disagreement") else []
    summ.update(
        family=name,
        tail_disagreement=float(max(tail)) if tail else None,
        disagreement_bound=None,
        input_violation=bool(summ.get("min_input_slack", 0.0) < -INPUT_TOLERANCE),
        schedule=schedule.names()[: len(traj.steps)],
        members_met=len(set(schedule.labels[: len(traj.steps)])),
        worst_member=(  # the member of the step with the largest input
            fam.describe(s.graph, schedule.labels[int(np.argmax(summ["max_abs_u_per_step"]))])
            if summ.get("max_abs_u_per_step")
            else None
        ),
        information="the thesis' variant under switching is simulated only: no certificate claims it",
    )
    return summ


def _corrected_crosscheck(
    result: RunResult, passed: Any, say: Any, stop: Any = None, *, serial_note: bool = False
) -> Crosscheck:
    """Simulate the corrected scheme (docs/theory.md §6.5) and the linear protocol.

    Contradictions (exit 4): an infeasible local problem while dmpc.initial_feasibility
    (k = 0) or dmpc.recursive_feasibility (k ≥ 1) is PASS, or an input outside U; a
    tracking error ‖x_i(k) − r_i(k)‖² or an optimal cost J_i*(k) above the certified J_i
    while dmpc.convergence is PASS.
    """
    from protocols.dmpc import DmpcData
    from protocols.dmpc_corrected import CorrectedData, simulate_corrected

    s = result.scenario
    data = CorrectedData.from_scenario(s)
    tube_cert = next((c for c in result.certificates if c.id == ids.DMPC_LOCAL_TUBE), None)
    if tube_cert is not None and tube_cert.status is Status.PASS:
        data = _with_tube(s, data, tube_cert.witness)
    ref = reference(s)
    M, N = s.agents, s.horizon
    r = np.array([ref.r.floats(i, 0, N + 1) for i in range(M)])
    nu = np.array([ref.nu.floats(i, 0, N) for i in range(M)])
    x0 = np.array([[float(v) for v in row] for row in s.x0])
    contradictions: list[Contradiction] = []
    families: dict[str, dict[str, Any]] = {}
    not_run: dict[str, str] = {}
    if tube_cert is not None and data.tube is None:
        not_run["disturbed runs"] = "dmpc.local_tube is not PASS: there is no proved tube to simulate the scheme with"
    names = list(s.disturbances) if data.tube is not None else ["undisturbed"]
    for name in names:
        dist = None if name == "undisturbed" else _disturbance(s, data, name)
        say(f"simulating the corrected scheme ({s.steps} steps, {M} agents, {name})")
        traj = simulate_corrected(
            data,
            x0,
            r,
            nu,
            steps=s.steps,
            control=step_control(say, stop, "the corrected scheme"),
            disturbance=dist,
            fleet=fleet_for(s, name),
        )
        summ = traj.summary()
        stopped(summ, len(traj.inputs), s.steps)
        tail = summ["disagreement"][int(0.8 * len(summ["disagreement"])) :]
        summ.update(family=name, disagreement_bound=None, tail_disagreement=float(max(tail)) if tail else None)
        _corrected_alarms(result, passed, name, traj, summ, contradictions)
        families[name] = summ
    if serial_note:  # --dask runs the thesis' local problems; this scheme ran here
        for summ in families.values():
            summ["engine"] = {"dask": None, "note": "--dask given; simulated serially"}
    if s.network is not None and not MODES[s.network.switching].members_certify:  # a run meets several members
        for mode in SCHEDULES:
            got = _switched_corrected(result, data, x0, r, nu, passed, contradictions, say, stop, mode)
            if "skipped" in got:
                not_run[f"{mode} switching"] = got["skipped"]
            else:
                families[f"{mode} switching"] = got
    linear = linear_crosscheck(s, DmpcData.from_scenario(s), x0, passed, contradictions)
    return Crosscheck(
        ran=True,
        protocol=(
            "the corrected scheme (reference tracking with terminal equality; one broadcast of r_i(k+N) per step; "
            "cvxpy Parameters, Clarabel), fallback: the reference input clipped into U"
        ),
        families=runs(families),
        linear_protocol=linear,
        contradictions=tuple(contradictions),
        not_run=not_run,
    )


def _corrected_alarms(
    result: RunResult,
    passed: Any,
    family: str,
    traj: Any,
    summ: dict[str, Any],
    contradictions: list[Contradiction],
) -> None:
    """The contradictions of one corrected run (see :func:`_corrected_crosscheck`)."""
    s = result.scenario
    summ["input_violation"] = bool(summ["min_input_slack"] < -INPUT_TOLERANCE)
    check_runs(s, traj.states, {c.id: c for c in result.certificates}, summ, contradictions, family)
    for k, feas in enumerate(traj.feasible):
        claim = ids.DMPC_INITIAL_FEASIBILITY if k == 0 else ids.DMPC_RECURSIVE_FEASIBILITY
        ok = passed(ids.DMPC_INITIAL_FEASIBILITY) and (k == 0 or passed(ids.DMPC_RECURSIVE_FEASIBILITY))
        if ok and not feas.all():
            bad = [i + 1 for i in np.flatnonzero(~feas)]
            contradictions.append(
                Contradiction(
                    family, k, claim, f"the local problem of agent(s) {bad[:5]} reported {traj.status[k][bad[0] - 1]}"
                )
            )
            break
    if passed(ids.DMPC_RECURSIVE_FEASIBILITY) and summ["input_violation"]:
        contradictions.append(Contradiction(family, None, ids.DMPC_RECURSIVE_FEASIBILITY, "an input left U"))
    conv = next((c for c in result.certificates if c.id == ids.DMPC_CONVERGENCE), None)
    certified = conv is not None and conv.status is Status.PASS
    if conv is not None and certified:
        J = np.array([float(Fraction(v)) for v in conv.witness["J"]])
        tol = 1e-6 * (1 + J)
        for k, (tr, cost) in enumerate(zip(traj.tracking, traj.cost, strict=True)):
            over = np.flatnonzero((tr > J + tol) | (np.nan_to_num(cost, nan=0.0) > J + tol))
            if over.size:
                i = int(over[0])
                contradictions.append(
                    Contradiction(
                        family,
                        k,
                        ids.DMPC_CONVERGENCE,
                        f"agent {i + 1}: the tracking error {tr[i]:.4g} or J_i*(k) = {cost[i]:.4g} exceeds J_i = {J[i]:.4g}",
                    )
                )
                break
        summ["tracking_bound"] = float(J.max())
    else:
        summ["tracking_bound"] = None


def _with_tube(s: Any, data: Any, w: dict[str, Any]) -> Any:
    """The float data of the disturbed scheme from dmpc.local_tube's witness: the local
    problems use ḡ, the tube Z = (1 − α)⁻¹⊕_(i<s)Φ_eⁱW is written as Eω."""
    K = np.array([[float(Fraction(v)) for v in row] for row in w["K_e"]])
    F = np.array([[float(v) for v in row] for row in s.w_H])
    f = np.array([float(v) for v in s.w_h])
    tube = TubeData.of(data.A, data.B, K, int(w["s"]), float(Fraction(w["alpha"])), F, f, data.g)
    g_bar = np.array([float(Fraction(v)) for v in w["g_bar"]])
    rho = data.rho  # with a relative bound the nominal tube is ρ − ẑ (Theorem R_w,s)
    if rho is not None:
        rho = rho - np.array([float(Fraction(v)) for v in w["z_hat"]])
    return replace(data, g=g_bar, rho=rho, tube=tube)


def _disturbance(s: Any, data: Any, name: str) -> Any:
    """Random (uniform in W), vertex (a random vertex per step) or adversarial: the vertex
    of W that pushes each agent's tube error Φ_e e outward, or, while the error is still
    zero, agents of odd and even index in opposite directions (neighbours apart)."""
    M, n = s.agents, s.n
    true = true_w_vertices(s)  # with model error: the W the scenario gave (W̃ is the certificates')
    V = true if true is not None else np.array([[float(v) for v in p] for p in vertices(s.w_H, s.w_h)])
    if name != "adversarial":
        fam = make_family(name, agents=M, vertices=V, seed=s.seed)
        return lambda k, X, errs: np.asarray(fam(k, X.ravel())).reshape(M, n)
    tube = data.tube
    Phi = data.A + data.B @ tube.K_e
    sign = np.where(np.arange(M) % 2 == 0, 1.0, -1.0)[:, None] * np.ones((M, n))

    def push(k: int, X: np.ndarray, errs: np.ndarray) -> np.ndarray:
        d = errs @ Phi.T
        small = np.abs(d).max(axis=1) < 1e-12
        d[small] = sign[small]
        return np.asarray(V[np.argmax(d @ V.T, axis=1)])

    return push


def _switched_corrected(
    result: RunResult,
    data: Any,
    x0: np.ndarray,
    r: np.ndarray,
    nu: np.ndarray,
    passed: Any,
    contradictions: list[Contradiction],
    say: Any,
    stop: Any,
    mode: str,
) -> dict[str, Any]:
    """The corrected scheme under a schedule of the family's members (``mode``: a fresh
    member at each step, or in bursts; :class:`MemberSchedule`), every reference extension computed with the
    links up at that step (docs/theory.md §13.5); disturbed agents (a local tube) draw a
    random vertex of W per agent and step.  While dmpc.switching is PASS, an infeasible
    local problem or an input outside U is a contradiction (Theorems R′, R′_w)."""
    from protocols.dmpc_corrected import simulate_corrected

    s = result.scenario
    net = s.network
    assert net is not None
    fam = net.family
    schedule = MemberSchedule(fam, s.graph, np.random.default_rng(s.seed), mode)
    family = f"{mode} switching"
    labels = list(fam.labels(s.graph)) if net.count(s.graph) <= 200 else None
    if mode == "adversarial" and labels is None:
        return {"skipped": f"{net.count(s.graph)} members: more than 200 to search at every step"}
    A, B, K = data.A, data.B, data.K
    S2 = np.array([[float(v) for v in row] for row in s.S2]) if s.S2 is not None else np.eye(s.n)
    laps: dict[tuple[int, ...], np.ndarray] = {}

    def lap(label: tuple[int, ...]) -> np.ndarray:
        if label not in laps:
            laps[label] = dense_laplacian(fam.graph(s.graph, label))
        return laps[label]

    def v_c(ends: np.ndarray) -> float:
        dev = ends - ends.mean(axis=0)
        return float(np.einsum("ia,ab,ib->", dev, S2, dev))

    def neighbours_at(k: int, ends: np.ndarray) -> list[list[int]]:
        if mode == "adversarial":  # the member that keeps the next reference points farthest apart in V_c
            assert labels is not None
            best = max(labels, key=lambda f: v_c(ends @ A.T + (lap(f) @ ends) @ K.T @ B.T))
            while len(schedule.labels) <= k:
                schedule.labels.append(best)
        h = fam.graph(s.graph, schedule.at(k))
        return [list(h.neighbours(i)) for i in range(h.agents)]

    say(f"simulating the corrected scheme, {family} ({s.steps} steps)")
    traj = simulate_corrected(
        data,
        x0,
        r,
        nu,
        steps=s.steps,
        control=step_control(say, stop, "the corrected scheme, switching"),
        neighbours_at=neighbours_at,
        disturbance=None if data.tube is None else _disturbance(s, data, "vertex"),
    )
    summ = traj.summary()
    tail = summ["disagreement"][int(0.8 * len(summ["disagreement"])) :]
    summ.update(family=family, disagreement_bound=None, tail_disagreement=float(max(tail)) if tail else None)
    summ["input_violation"] = bool(summ["min_input_slack"] < -INPUT_TOLERANCE)
    summ["schedule"] = schedule.names()
    summ["members_met"] = len(set(schedule.labels))
    per = summ.get("max_tracking_per_step") or []
    if per and schedule.labels:  # the member of the step with the largest tracking error
        k = min(int(np.argmax(per)), len(schedule.labels) - 1)
        summ["worst_member"] = fam.describe(s.graph, schedule.labels[k])
    conv = next((c for c in result.certificates if c.id == ids.DMPC_CONVERGENCE), None)
    ok = conv is not None and conv.status is Status.PASS
    summ["tracking_bound"] = max(float(Fraction(v)) for v in conv.witness["J"]) if ok and conv is not None else None
    claims = {c.id: c for c in result.certificates} if passed(ids.DMPC_SWITCHING) else {}  # Theorems R′ₛ, R′ₐ
    check_runs(s, traj.states, claims, summ, contradictions, family)
    if passed(ids.DMPC_SWITCHING):
        bad = next((k for k, feas in enumerate(traj.feasible) if not feas.all()), None)
        if bad is not None:
            contradictions.append(
                Contradiction(family, bad, ids.DMPC_SWITCHING, f"a local problem reported {traj.status[bad]}")
            )
        if summ["input_violation"]:
            contradictions.append(Contradiction(family, None, ids.DMPC_SWITCHING, "an input left U"))
    return summ
