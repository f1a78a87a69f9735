"""The tube scheme's simulations: Algorithm 1 under each disturbance family, and under
switching of a ``[network]`` (Theorem T′'s per-step envelope, the spreading adversary)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from certify.certificate import Status
from certify.crosscheck.common import INPUT_TOLERANCE, fleet_for, runs, step_control, stopped, true_w_vertices
from certify.crosscheck.network import SCHEDULES, MemberSchedule
from certify.extensions import check_runs
from certify.results import Contradiction, Crosscheck, RunResult
from certify.trusted.core import ids
from protocols.tube_mpc import BOUND_TOLERANCE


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
    if s.relative is None or tube is None or tube.model is None or tube.model.state_tau is None:
        return {}
    from certify.tube.initial import float_state_rows

    EH, h = float_state_rows(s)
    tau = np.array([[float(v) for v in row] for row in tube.model.state_tau])
    return {
        "state_rows": EH,
        "state_bounds": h[None, :] - tau,
    }


def _w_vertices(result: RunResult) -> np.ndarray:
    """The vertices the runs draw disturbances from: W's (with model error, the W the
    scenario gave, not the lumped W̃ the certificates use)."""
    true = true_w_vertices(result.scenario)
    if true is not None:
        return true
    tube = result.tube
    assert tube is not None and tube.model is not None
    return np.array(tube.model.w_vertices, dtype=float)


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
        ctl = step_control(say, stop, f"Algorithm 1, {name} disturbances")
        traj = simulate(d, x0, fam, steps=s.steps, family=name, mpc=mpc, control=ctl, fleet=fleet_for(s, name))
        summ = traj.summary(bound)
        stopped(summ, len(traj.steps), s.steps)
        families[name] = summ
        if traj.states:
            states = [x.reshape(s.agents, s.n) for x in traj.states]
            check_runs(s, states, byid, summ, contradictions, name)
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
        families=runs(families),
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
    from protocols import make_family, simulate

    s = result.scenario
    net = s.network
    assert net is not None and result.tube is not None and result.tube.model is not None
    fam = net.family
    mats = _member_matrices(result)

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
            d, x0, noise, steps=s.steps, family=name, mpc=mpc, control=step_control(say, stop, name), plant_at=plant_at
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
            _hold_to_theorem_t_prime(name, traj, d, envelope, contradictions, summ)
        else:
            summ["information"] = (
                "Algorithm 1 plans with the scenario's graph; the links of each step's member carry the feedback. "
                "No certificate claims this run: what it meets is recorded, not an alarm"
            )
        out[name] = summ
    return out


def _member_matrices(result: RunResult) -> Callable[[tuple[int, ...]], tuple[Any, Any]]:
    """label ↦ (I⊗A + L_σ⊗BK, L_σ⊗K) of a member, as sparse float matrices, built once each."""
    import scipy.sparse as sp

    s = result.scenario
    assert s.network is not None and result.tube is not None and result.tube.model is not None
    fam = s.network.family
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

    return mats


def _hold_to_theorem_t_prime(
    name: str,
    traj: Any,
    d: Any,
    envelope: Callable[[int], float] | None,
    contradictions: list[Contradiction],
    summ: dict[str, Any],
) -> None:
    """A switched run claimed by tube.switching: an infeasible Problem 2 or an input outside
    U is a contradiction, and so is a step whose disagreement exceeds Theorem T′'s bound."""
    summ["claimed_by"] = "tube.switching (Theorem T′)"
    scale = float(np.abs(d.g).max())
    for k, st in enumerate(traj.steps):
        if not st.feasible or st.input_slack < -INPUT_TOLERANCE * scale:
            what = f"Problem 2 reported {st.status}" if not st.feasible else f"an input left U by {-st.input_slack:.3g}"
            contradictions.append(Contradiction(name, k, ids.TUBE_SWITCHING, f"{what} at step {k}"))
            break
    if envelope is None:
        return
    summ["switching_bound"] = envelope(len(traj.steps))  # T′'s bound at every step, not only in the limit
    for k, st in enumerate(traj.steps):
        bound = envelope(k)
        if st.disagreement > bound * (1 + BOUND_TOLERANCE) + 1e-12:
            why = f"the disagreement {st.disagreement:.4g} exceeds T′'s {bound:.4g}"
            contradictions.append(Contradiction(name, k, ids.TUBE_SWITCHING, why))
            break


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
