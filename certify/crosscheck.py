"""Simulation cross-checks (docs/theory.md §8): run the protocols against the certificates.

A simulation is evidence, never proof.  A trajectory that contradicts a PASS — an
infeasible step while recursive and initial feasibility are PASS, or an input outside U —
is a soundness alarm: it is reported with the offending step and ``certify run`` exits 4.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

from certify.certificate import Certificate, Status
from certify.results import Contradiction, Crosscheck, RunResult
from certify.trusted.core import ids
from certify.trusted.core.network import MODES
from certify.trusted.tube.model import mat_to_rows
from protocols.tube_mpc import BOUND_TOLERANCE

__all__ = [
    "Contradiction",
    "Crosscheck",
    "corrected_crosscheck",
    "tube_crosscheck",
    "dmpc_crosscheck",
    "problem_data",
    "INPUT_TOLERANCE",
    "LYAPUNOV_TOLERANCE",
]

LYAPUNOV_TOLERANCE = 1e-9
"""Relative increase of V = xᵀ(L⊗S2)x in one step that counts as an increase (float
rounding of a strictly decreasing V is ~1e-15 relative)."""

INPUT_TOLERANCE = 1e-6
"""Relative slack below which a simulated input counts as outside U (solver tolerance is
~1e-8, so anything beyond 1e-6 of the bound cannot be numerical noise)."""


def _f(m: Any) -> np.ndarray:
    return np.array(mat_to_rows(m), dtype=float)


def problem_data(result: RunResult) -> Any:
    """Float data of Problem 2 from the exact model of a run."""
    from protocols import TubeProblemData

    tube = result.tube
    assert tube is not None and tube.model is not None and tube.terminal is not None
    tm, term = tube.model, tube.terminal
    s = result.scenario
    M, n, N = tm.M, tm.n, tm.N
    import scipy.sparse as sp

    rows = s.graph.laplacian_rows()
    L = sp.csr_matrix(
        (
            [float(v) for r in rows for v in r.values()],
            ([i for i, r in enumerate(rows) for _ in r], [j for r in rows for j in r]),
        ),
        shape=(M, M),
    )
    A = np.array([[float(v) for v in r] for r in s.A])
    B = np.array([[float(v) for v in r] for r in s.B])
    K = np.array([[float(v) for v in r] for r in tm.K])
    eye = sp.identity(M, format="csr")
    from certify.tube.terminals import KINDS

    return TubeProblemData(
        Phi=(sp.kron(eye, A) + sp.kron(L, B @ K)).tocsr(),
        Bbig=sp.kron(eye, B, format="csr"),
        LK=sp.kron(L, K, format="csr"),
        G=sp.kron(eye, np.array([[float(v) for v in r] for r in s.u_H]), format="csr"),
        g=np.array(tm.g, dtype=float),
        tightened=np.array([[float(v) for v in tm.tightened_bounds(t)] for t in range(N + 1)]),
        horizon=N,
        agents=M,
        n=n,
        terminal=KINDS[term.kind].simulator_terminal(tm, term.data),
        **_state_data(result),
    )


def _state_data(result: RunResult) -> dict[str, Any]:
    """The relative state rows (E⊗H) and their tightened bounds h − τ_t, t = 0..N (float)."""
    s = result.scenario
    tube = result.tube
    if s.rel_H is None or s.rel_h is None or tube is None or tube.model is None or tube.model.state_tau is None:
        return {}
    from certify.tube.initial import float_state_rows

    EH, h = float_state_rows(s)
    tau = np.array([[float(v) for v in row] for row in tube.model.state_tau])
    return {
        "state_rows": EH,
        "state_bounds": h[None, :] - tau,
    }


def _w_vertices(result: RunResult) -> np.ndarray:
    tube = result.tube
    assert tube is not None and tube.model is not None
    return np.array(tube.model.w_vertices, dtype=float)


def _control(say: Any, stop: Any, label: str) -> Any:
    from protocols.control import StepControl

    return StepControl(stop=stop or (lambda: False), say=say, label=label)


def _stopped(summ: dict[str, Any], ran: int, steps: int) -> None:
    """Record in a family's summary that the user stopped it after ``ran`` of ``steps``."""
    if ran < steps:
        summ["stopped_at"] = ran
        summ["requested_steps"] = steps


def tube_crosscheck(result: RunResult, *, progress: Any = None, stop: Any = None) -> Crosscheck:
    """Simulate Algorithm 1 (and the linear protocol) for each disturbance family
    (``stop``: asked before each step; a stopped family keeps what it ran)."""
    from protocols import TubeMPC, make_family, simulate, simulate_linear

    say = progress or (lambda _m: None)
    tube = result.tube
    if tube is None or tube.model is None or tube.terminal is None:
        return Crosscheck.skipped("no terminal set was certified, so Algorithm 1 cannot be set up")
    s = result.scenario
    d = problem_data(result)
    verts = _w_vertices(result)
    byid = {c.id: c for c in result.certificates}
    feasible_claimed = all(
        byid[i].status is Status.PASS for i in (ids.TUBE_RECURSIVE_FEASIBILITY, ids.TUBE_INITIAL_FEASIBILITY)
    )
    bound = float(tube.disagreement_bound) if tube.disagreement_bound is not None else None
    x0 = np.array([float(v) for row in s.x0 for v in row])
    mpc = TubeMPC(d)
    families: dict[str, Any] = {}
    contradictions: list[Contradiction] = []
    scale = float(np.abs(d.g).max())
    state_scale = float(np.abs(d.state_bounds[0]).max()) if d.state_bounds is not None else 1.0
    not_run: dict[str, str] = {}
    for name in s.disturbances:
        if stop is not None and stop():
            not_run[name] = "stopped by the user before it started"
            continue
        say(f"simulating Algorithm 1, {name} disturbances ({s.steps} steps)")
        fam = make_family(name, agents=d.agents, vertices=verts, seed=s.seed, next_input_rows=d.G @ d.LK, phi=d.Phi)
        ctl = _control(say, stop, f"Algorithm 1, {name} disturbances")
        traj = simulate(d, x0, fam, steps=s.steps, family=name, mpc=mpc, control=ctl)
        summ = traj.summary(bound)
        _stopped(summ, len(traj.steps), s.steps)
        families[name] = summ
        if traj.states:
            states = [x.reshape(s.agents, s.n) for x in traj.states]
            summ.update(_state_use(s, states))
            if s.abs_H is not None:
                _absolute_check(s, states, summ, byid.get(ids.TUBE_ABSOLUTE_STATES), contradictions, name)
        if feasible_claimed:
            for k, st in enumerate(traj.steps):
                if not st.feasible:
                    claim = ids.TUBE_INITIAL_FEASIBILITY if k == 0 else ids.TUBE_RECURSIVE_FEASIBILITY
                    contradictions.append(Contradiction(name, k, claim, f"Problem 2 reported {st.status} at step {k}"))
                    break
                if st.state_slack is not None and st.state_slack < -INPUT_TOLERANCE * state_scale:
                    contradictions.append(
                        Contradiction(
                            name,
                            k,
                            ids.TUBE_RECURSIVE_FEASIBILITY,
                            f"a relative state bound is exceeded by {-st.state_slack:.3g}",
                        )
                    )
                    break
                if st.input_slack < -INPUT_TOLERANCE * scale:
                    contradictions.append(
                        Contradiction(
                            name, k, ids.TUBE_TIGHTENED_INPUTS, f"an input leaves U by {-st.input_slack:.3g} at step {k}"
                        )
                    )
                    break
    if s.network is not None and not (stop is not None and stop()):
        claimed = ids.TUBE_SWITCHING in byid and byid[ids.TUBE_SWITCHING].status is Status.PASS
        for name, got in _tube_switching(result, d, x0, mpc, verts, say, stop, claimed, contradictions).items():
            if "skipped" in got:
                not_run[name] = got["skipped"]
            else:
                families[name] = got
    lin = make_family("random", agents=d.agents, vertices=verts, seed=s.seed, next_input_rows=d.G @ d.LK, phi=d.Phi)
    linear = simulate_linear(d, x0, lin, steps=s.steps, family="random").summary(bound)
    return Crosscheck(
        ran=True,
        protocol="Algorithm 1 (cvxpy Parameters, Clarabel), fallback: shifted previous plan",
        families=families,
        linear_protocol={
            k: linear[k]
            for k in ("steps", "min_input_slack", "max_abs_u", "tail_disagreement", "disagreement", "max_abs_u_per_step")
        },
        contradictions=tuple(contradictions),
        not_run=not_run,
    )


def _tube_switching(
    result: RunResult,
    d: Any,
    x0: np.ndarray,
    mpc: Any,
    verts: Any,
    say: Any,
    stop: Any,
    claimed: bool = False,
    contradictions: list[Contradiction] | None = None,
) -> dict[str, Any]:
    """Algorithm 1 planning with the scenario's graph while the feedback and the plant run
    on the member of a failure schedule (:data:`SCHEDULES`; adversarial: at each step the
    member whose feedback uses the most of an input bound, while the family has at most 200
    members), random disturbances.  While tube.switching is PASS (``claimed``: Theorem T′)
    an infeasible Problem 2 or an input outside U is a contradiction; otherwise no
    certificate claims the run (a static member is certified with its own sets from k = 0)
    and what it meets is recorded as information."""
    import scipy.sparse as sp

    from protocols import make_family, simulate

    s = result.scenario
    net = s.network
    assert net is not None and result.tube is not None and result.tube.model is not None
    fam = net.family
    K = np.array([[float(v) for v in r] for r in result.tube.model.K])
    A = np.array([[float(v) for v in r] for r in s.A])
    B = np.array([[float(v) for v in r] for r in s.B])
    eye = sp.identity(s.agents, format="csr")
    cache: dict[tuple[int, ...], tuple[Any, Any]] = {}

    def mats(label: tuple[int, ...]) -> tuple[Any, Any]:
        if label not in cache:
            rows = fam.graph(s.graph, label).laplacian_rows()
            L = sp.csr_matrix(
                (
                    [float(v) for r in rows for v in r.values()],
                    ([i for i, r in enumerate(rows) for _ in r], [j for r in rows for j in r]),
                ),
                shape=(s.agents, s.agents),
            )
            cache[label] = ((sp.kron(eye, A) + sp.kron(L, B @ K)).tocsr(), sp.kron(L, K, format="csr"))
        return cache[label]

    family = list(fam.labels(s.graph)) if net.count(s.graph) <= 200 else None
    powers: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}

    def _powers(label: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """(Φ_σ^H, (Φ_σ^{H−1})ᵀ) of a member, H = LOOKAHEAD, once each."""
        if label not in powers:
            Phi = mats(label)[0].toarray()
            prev = np.linalg.matrix_power(Phi, LOOKAHEAD - 1)
            powers[label] = (prev @ Phi, prev.T)
        return powers[label]

    powers_of = _powers
    envelope = _switching_envelope(result) if claimed else None
    out: dict[str, Any] = {}
    for mode in (*SCHEDULES, "spreading"):
        name = f"{mode} switching"
        if mode in ("adversarial", "spreading") and family is None:
            out[name] = {"skipped": f"{net.count(s.graph)} members: more than 200 to search at every step"}
            continue
        if mode == "spreading" and d.agents * d.n > SPREADING_STATES:
            out[name] = {"skipped": f"{d.agents * d.n} states: the look-ahead adversary is run up to {SPREADING_STATES}"}
            continue
        if stop is not None and stop():
            break
        drawn = MemberSchedule(fam, s.graph, np.random.default_rng(s.seed), mode if mode in SCHEDULES else "random")
        met: list[tuple[int, ...]] = []
        ahead: list[np.ndarray] = []  # the spreading adversary's next disturbance

        def plant_at(
            k: int, dev: np.ndarray, c: np.ndarray, drawn: Any = drawn, met: Any = met, mode: str = mode, ahead: Any = ahead
        ) -> Any:
            if mode == "adversarial":
                assert family is not None
                label = min(family, key=lambda f: float((d.g - d.G @ (mats(f)[1] @ dev + c)).min()))
            elif mode == "spreading":  # the member and disturbance that drive a pair apart LOOKAHEAD steps on
                assert family is not None
                label, w = _look_ahead(family, dev, d.agents, d.n, verts, powers_of)
                ahead[:] = [w]
            else:
                label = drawn.at(k)
            met.append(label)
            return mats(label)

        say(f"simulating Algorithm 1, {name} of the network ({s.steps} steps)")
        noise = (
            (lambda _k, _x, ahead=ahead: ahead[0] if ahead else np.zeros(d.agents * d.n))
            if mode == "spreading"
            else make_family("random", agents=d.agents, vertices=verts, seed=s.seed, next_input_rows=d.G @ d.LK, phi=d.Phi)
        )
        traj = simulate(
            d, x0, noise, steps=s.steps, family=name, mpc=mpc, control=_control(say, stop, name), plant_at=plant_at
        )
        summ = traj.summary(None)  # the disagreement bound is the scenario graph's: not claimed here
        slacks = [st.input_slack for st in traj.steps]
        worst = int(np.argmin(slacks)) if slacks else None
        summ.update(
            schedule=[fam.name(s.graph, lab) for lab in met],
            members_met=len(set(met)),
            worst_member=fam.describe(s.graph, met[worst]) if worst is not None else None,
        )
        if claimed and contradictions is not None:
            summ["claimed_by"] = "tube.switching (Theorem T′)"
            scale = float(np.abs(d.g).max())
            for k, st in enumerate(traj.steps):
                if not st.feasible or st.input_slack < -INPUT_TOLERANCE * scale:
                    what = (
                        f"Problem 2 reported {st.status}" if not st.feasible else f"an input left U by {-st.input_slack:.3g}"
                    )
                    contradictions.append(Contradiction(name, k, ids.TUBE_SWITCHING, f"{what} at step {k}"))
                    break
            if envelope is not None:  # Theorem T′'s bound at every step, not only in the limit
                summ["switching_bound"] = envelope(len(traj.steps))
                for k, st in enumerate(traj.steps):
                    bound = envelope(k)
                    if st.disagreement > bound * (1 + BOUND_TOLERANCE) + 1e-12:
                        contradictions.append(
                            Contradiction(
                                name,
                                k,
                                ids.TUBE_SWITCHING,
                                f"the disagreement {st.disagreement:.4g} exceeds T′'s {bound:.4g}",
                            )
                        )
                        break
        else:
            summ["information"] = (
                "Algorithm 1 plans with the scenario's graph; the links of each step's member carry the feedback. "
                "No certificate claims this run: what it meets is recorded, not an alarm"
            )
        out[name] = summ
    return out


LOOKAHEAD = 50
"""Steps the spreading adversary looks ahead (docs/theory.md §13.6)."""

SPREADING_STATES = 400
"""Largest M·n for which the spreading adversary runs (dense powers of each member's Φ)."""


def _look_ahead(
    family: list[Any], dev: np.ndarray, agents: int, n: int, verts: np.ndarray, powers: Any
) -> tuple[Any, np.ndarray]:
    """The spreading adversary's member and disturbance at one step: for each member σ, the
    pair and coordinate widest apart in Φ_σ^H·Πx (H = LOOKAHEAD, the member kept), and the
    vertex of W₁ per agent that pushes that pair apart H steps on, (Φ_σ^{H−1})ᵀg; the member
    whose pushed value is largest.  A one-step greedy choice stays below the scenario
    graph's β on the oscillators; looking ahead, the disagreement reaches 1.37β there —
    below Theorem T′'s bound, which is what is claimed under switching."""
    best: tuple[float, Any, np.ndarray] | None = None
    for f in family:
        ahead, back = powers(f)
        Y = (ahead @ dev).reshape(agents, n)
        c = int(np.argmax(Y.max(axis=0) - Y.min(axis=0)))
        a, b = int(np.argmax(Y[:, c])), int(np.argmin(Y[:, c]))
        g = np.zeros(agents * n)
        g[a * n + c], g[b * n + c] = 1.0, -1.0
        grad = (back @ g).reshape(agents, n)
        w = verts[np.argmax(grad @ verts.T, axis=1)]
        value = float(g @ (ahead @ dev)) + float((grad * w).sum())
        if best is None or value > best[0]:
            best = (value, f, w.ravel())
    assert best is not None
    return best[1], best[2]


def _switching_envelope(result: RunResult) -> Any:
    """k ↦ Theorem T′'s bound on max ‖x_a(k) − x_b(k)‖∞ at step k (docs/theory.md §13.6):
    √(2 max(P⁻¹)_ii)·(ρᵏ√V(Πx(0)) + σ_W(1 − ρᵏ)/(1 − ρ)), from tube.switching's numbers
    (√(2 max(P⁻¹)_ii) = β′(1 − ρ)/σ_W); None when they are missing."""
    c = next((c for c in result.certificates if c.id == ids.TUBE_SWITCHING), None)
    if c is None or c.status is not Status.PASS:
        return None
    info = c.info
    try:
        beta, rho, sigma, v0 = (float(info[k]) for k in ("beta", "rho", "sigma_W", "V0"))
    except (KeyError, TypeError, ValueError):
        return None
    if sigma <= 0 or not 0 <= rho < 1:
        return None
    gain = beta * (1 - rho) / sigma

    def bound(k: int) -> float:
        return gain * (rho**k * v0**0.5 + sigma * (1 - rho**k) / (1 - rho))

    return bound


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
    out = _corrected_crosscheck(result, passed, say, stop)
    if dask is not None:
        out.families["undisturbed"]["engine"] = {"dask": None, "note": "--dask given; simulated serially"}
    return out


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
        traj = simulate_dmpc(data, x0, steps=s.steps, engine=engine, control=_control(say, stop, "Algorithm 2"))
        if s.network is not None and passed(ids.NETWORK_CONNECTED):
            for mode in SCHEDULES:
                if stop is not None and stop():
                    break
                switched[f"{mode} switching"] = _thesis_switching(result, data, x0, mode, say, stop, engine)
    finally:
        if engine is not None:
            engine.close()
    summ = traj.summary()
    _stopped(summ, len(traj.steps), s.steps)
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
    linear = _linear_crosscheck(s, data, x0, passed, contradictions)
    return Crosscheck(
        ran=True,
        protocol=(
            "Algorithm 2 (one broadcast round per step; cvxpy Parameters, Clarabel), fallback: P_i without (3.10f)–(3.10g)"
        ),
        families=families,
        linear_protocol=linear,
        contradictions=tuple(contradictions),
        not_run=not_run,
    )


def _dense_laplacian(g: Any) -> np.ndarray:
    """A member's Laplacian as a dense float matrix (the families searched are small)."""
    L = np.zeros((g.agents, g.agents))
    for i, row in enumerate(g.laplacian_rows()):
        for j, v in row.items():
            L[i, j] = float(v)
    return L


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
            laps[label] = _dense_laplacian(fam.graph(s.graph, label))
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
        control=_control(say, stop, f"Algorithm 2, {name}"),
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


def _corrected_crosscheck(result: RunResult, passed: Any, say: Any, stop: Any = None) -> Crosscheck:
    """Simulate the corrected scheme (docs/theory.md §6.5) and the linear protocol.

    Contradictions (exit 4): an infeasible local problem while dmpc.initial_feasibility
    (k = 0) or dmpc.recursive_feasibility (k ≥ 1) is PASS, or an input outside U; a
    tracking error ‖x_i(k) − r_i(k)‖² or an optimal cost J_i*(k) above the certified J_i
    while dmpc.convergence is PASS.
    """
    from certify.trusted.dmpc.corrected import reference
    from protocols.dmpc import DmpcData
    from protocols.dmpc_corrected import CorrectedData, simulate_corrected

    s = result.scenario
    data = CorrectedData.from_scenario(s)
    ref = reference(s)
    M, N = s.agents, s.horizon
    r = np.array([ref.r.floats(i, 0, N + 1) for i in range(M)])
    nu = np.array([ref.nu.floats(i, 0, N) for i in range(M)])
    x0 = np.array([[float(v) for v in row] for row in s.x0])
    say(f"simulating the corrected scheme ({s.steps} steps, {M} agents)")
    traj = simulate_corrected(data, x0, r, nu, steps=s.steps, control=_control(say, stop, "the corrected scheme"))
    summ = traj.summary()
    _stopped(summ, len(traj.inputs), s.steps)
    tail = summ["disagreement"][int(0.8 * len(summ["disagreement"])) :]
    summ.update(family="undisturbed", disagreement_bound=None, tail_disagreement=float(max(tail)) if tail else None)
    summ["input_violation"] = bool(summ["min_input_slack"] < -INPUT_TOLERANCE)
    contradictions: list[Contradiction] = []
    if s.rel_H is not None and s.rel_h is not None and traj.states:
        slack = _relative_slack(s, traj.states)
        summ["min_state_slack"] = slack
        if passed(ids.DMPC_STATE_BOUNDS) and passed(ids.DMPC_RECURSIVE_FEASIBILITY) and slack < -INPUT_TOLERANCE:
            contradictions.append(
                Contradiction("undisturbed", None, ids.DMPC_STATE_BOUNDS, f"a relative state bound is off by {-slack:.3g}")
            )
    if traj.states:
        summ.update(_state_use(s, traj.states))
    if s.abs_H is not None and traj.states:
        absolute = next((c for c in result.certificates if c.id == ids.DMPC_ABSOLUTE_STATES), None)
        _absolute_check(s, traj.states, summ, absolute, contradictions, "undisturbed")
    for k, feas in enumerate(traj.feasible):
        claim = ids.DMPC_INITIAL_FEASIBILITY if k == 0 else ids.DMPC_RECURSIVE_FEASIBILITY
        ok = passed(ids.DMPC_INITIAL_FEASIBILITY) and (k == 0 or passed(ids.DMPC_RECURSIVE_FEASIBILITY))
        if ok and not feas.all():
            bad = [i + 1 for i in np.flatnonzero(~feas)]
            contradictions.append(
                Contradiction(
                    "undisturbed", k, claim, f"the local problem of agent(s) {bad[:5]} reported {traj.status[k][bad[0] - 1]}"
                )
            )
            break
    if passed(ids.DMPC_RECURSIVE_FEASIBILITY) and summ["input_violation"]:
        contradictions.append(Contradiction("undisturbed", None, ids.DMPC_RECURSIVE_FEASIBILITY, "an input left U"))
    conv = next((c for c in result.certificates if c.id == ids.DMPC_CONVERGENCE), None)
    if conv is not None and conv.status is Status.PASS:
        J = np.array([float(Fraction(v)) for v in conv.witness["J"]])
        tol = 1e-6 * (1 + J)
        for k, (tr, cost) in enumerate(zip(traj.tracking, traj.cost, strict=True)):
            over = np.flatnonzero((tr > J + tol) | (np.nan_to_num(cost, nan=0.0) > J + tol))
            if over.size:
                i = int(over[0])
                contradictions.append(
                    Contradiction(
                        "undisturbed",
                        k,
                        ids.DMPC_CONVERGENCE,
                        f"agent {i + 1}: ‖x_i − r_i‖² = {tr[i]:.4g}, J_i*(k) = {cost[i]:.4g} > J_i = {J[i]:.4g}",
                    )
                )
                break
    summ["tracking_bound"] = float(J.max()) if conv is not None and conv.status is Status.PASS else None
    families = {"undisturbed": summ}
    not_run: dict[str, str] = {}
    if s.network is not None and not MODES[s.network.switching].members_certify:  # a run meets several members
        for mode in SCHEDULES:
            got = _switched_corrected(result, data, x0, r, nu, passed, contradictions, say, stop, mode)
            if "skipped" in got:
                not_run[f"{mode} switching"] = got["skipped"]
            else:
                families[f"{mode} switching"] = got
    linear = _linear_crosscheck(s, DmpcData.from_scenario(s), x0, passed, contradictions)
    return Crosscheck(
        ran=True,
        protocol=(
            "the corrected scheme (reference tracking with terminal equality; one broadcast of r_i(k+N) per step; "
            "cvxpy Parameters, Clarabel), fallback: the reference input clipped into U"
        ),
        families=families,
        linear_protocol=linear,
        contradictions=tuple(contradictions),
        not_run=not_run,
    )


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
    links up at that step (docs/theory.md §13.5).  While dmpc.switching is PASS, an
    infeasible local problem or an input outside U is a contradiction (Theorem R′)."""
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
            laps[label] = _dense_laplacian(fam.graph(s.graph, label))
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
        control=_control(say, stop, "the corrected scheme, switching"),
        neighbours_at=neighbours_at,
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
    if s.rel_H is not None and s.rel_h is not None and traj.states:  # Theorem R′ₛ
        summ["min_state_slack"] = slack = _relative_slack(s, traj.states)
        if passed(ids.DMPC_STATE_BOUNDS) and passed(ids.DMPC_SWITCHING) and slack < -INPUT_TOLERANCE:
            contradictions.append(
                Contradiction(family, None, ids.DMPC_STATE_BOUNDS, f"a relative state bound is off by {-slack:.3g}")
            )
    if traj.states:
        summ.update(_state_use(s, traj.states))
    if s.abs_H is not None and traj.states:  # Theorem R′ₐ
        absolute = next((c for c in result.certificates if c.id == ids.DMPC_ABSOLUTE_STATES), None)
        _absolute_check(s, traj.states, summ, absolute if passed(ids.DMPC_SWITCHING) else None, contradictions, family)
    if passed(ids.DMPC_SWITCHING):
        bad = next((k for k, feas in enumerate(traj.feasible) if not feas.all()), None)
        if bad is not None:
            contradictions.append(
                Contradiction(family, bad, ids.DMPC_SWITCHING, f"a local problem reported {traj.status[bad]}")
            )
        if summ["input_violation"]:
            contradictions.append(Contradiction(family, None, ids.DMPC_SWITCHING, "an input left U"))
    return summ


def _state_use(s: Any, states: list[np.ndarray]) -> dict[str, list[float]]:
    """Per step, how much of each state bound the simulation uses: max over the constrained
    pairs and rows of H_r(x_i − x_j)/h_r (``relative_use``) and over the agents and rows of
    H_a x_i/h_a (``absolute_use``); 1 is the bound itself (``states``: agent × state arrays)."""
    out: dict[str, list[float]] = {}
    if s.rel_H is not None:
        H = np.array([[float(v) for v in r] for r in s.rel_H])
        h = np.array([float(v) for v in s.rel_h])
        use = []
        for X in states:
            Y = X @ H.T  # agent × row
            if s.relative_pairs == "all":
                use.append(float(((Y.max(axis=0) - Y.min(axis=0)) / h).max()))
            else:
                pairs = np.array(s.state_pairs)
                use.append(float(((Y[pairs[:, 0]] - Y[pairs[:, 1]]) / h[None, :]).max()))
        out["relative_use"] = use
    if s.abs_H is not None:
        Ha = np.array([[float(v) for v in r] for r in s.abs_H])
        ha = np.array([float(v) for v in s.abs_h])
        out["absolute_use"] = [float(((X @ Ha.T) / ha[None, :]).max()) for X in states]
    return out


def _absolute_check(
    s: Any, states: list[np.ndarray], summ: dict[str, Any], claim: Certificate | None, out: list[Contradiction], family: str
) -> None:
    """Record min over the steps, agents and rows of h_a − H_a x_i (``states``: agent × state
    arrays), and a contradiction when the absolute bound's ``claim`` is PASS yet broken."""
    Ha = np.array([[float(v) for v in r] for r in s.abs_H])
    ha = np.array([float(v) for v in s.abs_h])
    slack = min(float((ha[None, :] - X @ Ha.T).min()) for X in states)
    summ["min_absolute_slack"] = slack
    if claim is not None and claim.status is Status.PASS and slack < -INPUT_TOLERANCE * float(np.abs(ha).max()):
        out.append(Contradiction(family, None, claim.id, f"an absolute state bound is off by {-slack:.3g}"))


def _relative_slack(s: Any, states: list[np.ndarray]) -> float:
    """min over the steps, the constrained pairs and the rows of h_r − H_r(x_i − x_j); for
    every pair, max_(i,j) H_r(x_i − x_j) = max_i H_rx_i − min_j H_rx_j, in O(M)."""
    H = np.array([[float(v) for v in r] for r in s.rel_H])
    h = np.array([float(v) for v in s.rel_h])
    worst = float("inf")
    if s.relative_pairs == "all":
        for X in states:
            Y = X @ H.T  # agent × row
            worst = min(worst, float((h - (Y.max(axis=0) - Y.min(axis=0))).min()))
        return worst
    pairs = np.array(s.state_pairs)
    for X in states:
        D = X[pairs[:, 0]] - X[pairs[:, 1]]  # one row per pair
        worst = min(worst, float((h[None, :] - D @ H.T).min()))
    return worst


def _linear_crosscheck(
    s: Any, data: Any, x0: np.ndarray, passed: Any, contradictions: list[Contradiction]
) -> dict[str, Any]:
    """The linear protocol from x0 and from x0's disagreement scaled onto ∂Ω."""
    from protocols.dmpc import simulate_linear_dmpc

    S2 = np.array([[float(v) for v in r] for r in s.S2])
    ops = data.graph
    xv = x0.reshape(-1)
    V0 = ops.lyapunov(x0.reshape(s.agents, s.n), S2)
    starts = {"x0": xv}
    if V0 > 0:
        starts["boundary_of_omega"] = xv * (float(s.beta_s) / np.sqrt(V0)) * (1 - 1e-9)
    linear: dict[str, Any] = {}
    for name, start in starts.items():
        lin = simulate_linear_dmpc(data, start, steps=s.steps)
        V = lin["lyapunov"]
        # V is evaluated in floats on states whose agreement part does not decay, so its
        # rounding error is about eps·‖L⊗S2‖·‖x‖², not a fraction of V: below that floor
        # a "rise" is noise, not a contradiction
        floor = 1e-12 * ops.norm_bound() * float(np.linalg.norm(S2, 2)) * float(start @ start)
        rises = [t for t in range(1, len(V)) if V[t] > V[t - 1] * (1 + LYAPUNOV_TOLERANCE) + floor + 1e-300]
        lin["V_increases"] = rises
        linear[name] = {k_: lin[k_] for k_ in ("steps", "lyapunov", "max_abs_u_per_step", "V_increases")}
        linear[name]["min_input_slack"] = float(min(lin["input_slack"]))
        if passed(ids.DMPC_MODE_DECREASE) and rises:
            contradictions.append(Contradiction(f"linear from {name}", rises[0], ids.DMPC_MODE_DECREASE, "V increased"))
        scale = float(np.abs(data.g).max())
        if (
            name == "boundary_of_omega"
            and passed(ids.DMPC_MODE_DECREASE)
            and passed(ids.DMPC_TERMINAL_ADMISSIBLE)
            and min(lin["input_slack"]) < -INPUT_TOLERANCE * scale
        ):
            t_bad = int(np.argmin(lin["input_slack"]))
            contradictions.append(
                Contradiction(
                    "linear from ∂Ω",
                    t_bad,
                    ids.DMPC_TERMINAL_ADMISSIBLE,
                    f"a linear input leaves U by {-min(lin['input_slack']):.3g} inside Ω",
                )
            )
    return linear


# ----------------------------------------------------------------- a network that changes

SWITCH_PROBABILITY = 0.2
"""The chance that a link is down (failures), or that a listed topology is met
(topologies), at a step of a random schedule."""

BURST_LENGTH = 8
"""The mean number of steps a member lasts in a schedule of bursts."""

SCHEDULES = ("random", "burst", "adversarial")
"""The failure schedules of the crosscheck: a member drawn afresh at each step
(memoryless), a member kept for a geometric number of steps of mean BURST_LENGTH (links
that stay down, then recover), and the member that maximises the next disagreement."""


class MemberSchedule:
    """A schedule of the family's members, drawn lazily: ``at(k)`` is the member's label at
    step k (``mode`` "random" or "burst")."""

    def __init__(self, fam: Any, g: Any, rng: np.random.Generator, mode: str) -> None:
        self.fam, self.g, self.rng, self.mode = fam, g, rng, mode
        self.labels: list[tuple[int, ...]] = []

    def at(self, k: int) -> tuple[int, ...]:
        while len(self.labels) <= k:
            keep = self.mode == "burst" and self.labels and self.rng.random() >= 1 / BURST_LENGTH
            self.labels.append(self.labels[-1] if keep else self.fam.draw(self.g, self.rng, SWITCH_PROBABILITY))
        return self.labels[k]

    def names(self) -> list[Any]:
        return [self.fam.name(self.g, lab) for lab in self.labels]


def network_crosscheck(result: RunResult, *, seed: int = 0) -> tuple[dict[str, Any], list[Contradiction]]:
    """The linear protocol x⁺ = Φ_σ(k)x under failure schedules drawn from the family
    (docs/theory.md §13; :data:`SCHEDULES`; adversarial while the family has at most 200
    members).  Recorded: the schedule, the members met, the largest one-step ratio
    V(x⁺)/V(x) of V(x) = xᵀ((I − 11ᵀ/M)⊗P)x and its member; a ratio ≥ 1 while
    gain.switching is PASS is a contradiction (Theorem N)."""
    s = result.scenario
    net = s.network
    assert net is not None
    fam = net.family
    byid = {c.id: c for c in result.certificates}
    gain = byid.get(ids.GAIN_RICCATI)
    if gain is None or gain.status is not Status.PASS:
        return {"skipped": "gain.riccati is not PASS: no P to measure the disagreement with"}, []
    M, n = s.agents, s.n
    A = np.array([[float(v) for v in r] for r in s.A])
    B = np.array([[float(v) for v in r] for r in s.B])
    K = np.array([[float(Fraction(v)) for v in r] for r in gain.witness["K"]])
    P = np.array([[float(Fraction(v)) for v in r] for r in gain.witness["P"]])
    proj = np.kron(np.eye(M) - np.ones((M, M)) / M, np.eye(n))

    def phi(label: tuple[int, ...]) -> Any:
        return np.kron(np.eye(M), A) + np.kron(_dense_laplacian(fam.graph(s.graph, label)), B @ K)

    def V(x: np.ndarray) -> float:
        d = (proj @ x).reshape(M, n)
        return float(np.einsum("ia,ab,ib->", d, P, d))

    rng = np.random.default_rng(seed)
    family = list(fam.labels(s.graph)) if net.count(s.graph) <= 200 else None
    cache: dict[tuple[int, ...], Any] = {}
    out: dict[str, Any] = {}
    contradictions: list[Contradiction] = []
    x0 = proj @ np.array([float(v) for row in s.x0 for v in row])
    if not np.any(x0):
        x0 = proj @ rng.normal(size=M * n)
    for schedule in SCHEDULES:
        if schedule == "adversarial" and family is None:
            out[schedule] = {"skipped": f"{net.count(s.graph)} members: more than 200 to search at every step"}
            continue
        drawn = MemberSchedule(fam, s.graph, rng, schedule)
        x, sched, ratios = x0.copy(), [], []
        for k in range(s.steps):
            if schedule == "adversarial":
                assert family is not None
                label = max(family, key=lambda f: V(cache.setdefault(f, phi(f)) @ x))
            else:
                label = drawn.at(k)
            step = cache.setdefault(label, phi(label))
            v0 = V(x)
            if v0 <= 1e-300:
                break
            x = proj @ (step @ x)
            ratios.append(V(x) / v0)
            sched.append(label)
            x = x / np.sqrt(V(x)) if V(x) > 0 else x  # renormalised: the claim is the ratio
        worst = int(np.argmax(ratios)) if ratios else None
        out[schedule] = {
            "steps": len(ratios),
            "members_met": len(set(sched)),
            "max_ratio": float(max(ratios)) if ratios else None,
            "worst_member": fam.describe(s.graph, sched[worst]) if worst is not None else None,
            "schedule": [fam.name(s.graph, lab) for lab in sched],
            "ratios": [float(r) for r in ratios],
        }
        sw = byid.get(ids.GAIN_SWITCHING)
        if sw is not None and sw.status is Status.PASS and ratios and max(ratios) >= 1 + LYAPUNOV_TOLERANCE:
            assert worst is not None
            contradictions.append(
                Contradiction(
                    f"network, {schedule} switching",
                    worst,
                    ids.GAIN_SWITCHING,
                    f"V grew by a factor {max(ratios):.6g} on {fam.describe(s.graph, sched[worst])}",
                )
            )
    return out, contradictions
