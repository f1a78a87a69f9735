"""Algorithm 2 of the thesis (Chapter 3; docs/theory.md §6): distributed MPC with assumed
neighbour trajectories, simulated with explicit message passing.

Simulation only: nothing here certifies.  Each :class:`Agent` owns its state, its last
plan and its outbox; at every step it reads the trajectories its neighbours broadcast one
step earlier, builds the assumed trajectories of (3.11), solves its local problem P_i
(3.10) and applies the first input.  Then one broadcast round delivers every agent's new
plan to its neighbours: one message per directed edge per step, no iteration.

The local problem is a convex QCQP (second-order cones for the deviation bound (3.10f),
the Euclidean norm; a convex quadratic for the terminal set (3.10g), which needs S2 ⪰ 0).
It is built once per distinct (degree, Δ_i) with cvxpy Parameters and solved with
Clarabel.  Agents of equal degree and Δ share the compiled problem; each agent writes its
own parameter values before it solves, so no data passes between agents except through
the outboxes.

Fallback (documented, never hidden): when P_i is infeasible or the solver fails, the step
is recorded as infeasible and agent i solves P_i without (3.10f)–(3.10g), as in the
thesis' initialisation.  That problem is always feasible (u = 0 is admissible because
0 ∈ U_i), so the applied input stays inside U_i; the plan it broadcasts may break the
promised deviation bound, and the record says so.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from protocols.tube_mpc import series

__all__ = [
    "DmpcData",
    "GraphOps",
    "graph_ops",
    "LocalProblem",
    "LocalSolution",
    "Agent",
    "DmpcStep",
    "DmpcTrajectory",
    "simulate_dmpc",
    "simulate_linear_dmpc",
]


def float_matrices(s: Any) -> dict[str, np.ndarray]:
    """A, B, K, S2 and one agent's input polytope (G, g) of a dmpc scenario, as floats."""

    def f(m: Any) -> np.ndarray:
        return np.array([[float(v) for v in r] for r in m], dtype=float)

    return {
        "A": f(s.A),
        "B": f(s.B),
        "K": f(s.K),
        "S2": f(s.S2),
        "G": f(s.u_H),
        "g": np.array([float(v) for v in s.u_h]),
    }


class GraphOps:
    """Neighbour sums and graph quadratic forms of an unweighted graph in O(|E|): no
    M × M (or Mn × Mn) matrix is ever formed, so diagnostics scale to 10⁵ agents.

    ``laplacian_times(X)`` is L·X (rows are agents); ``lyapunov(X, S)`` is
    xᵀ(L⊗S)x = Σ_{(i,j)∈E} (x_i − x_j)ᵀS(x_i − x_j); ``disagreement(X)`` is ‖Πx‖₂, the
    distance to the agreement subspace."""

    def __init__(self, neighbours: tuple[tuple[int, ...], ...]) -> None:
        import scipy.sparse as sp

        M = len(neighbours)
        self.degree = np.array([len(nb) for nb in neighbours], dtype=float)
        rows = np.repeat(np.arange(M), [len(nb) for nb in neighbours])
        cols = np.fromiter((j for nb in neighbours for j in nb), dtype=np.int64, count=int(self.degree.sum()))
        self.adjacency = sp.csr_matrix((np.ones(cols.size), (rows, cols)), shape=(M, M))
        keep = rows < cols
        self.heads, self.tails = rows[keep], cols[keep]

    def laplacian_times(self, X: np.ndarray) -> np.ndarray:
        return self.degree[:, None] * X - self.adjacency @ X

    def lyapunov(self, X: np.ndarray, S: np.ndarray) -> float:
        D = X[self.heads] - X[self.tails]
        return float(np.einsum("ea,ab,eb->", D, S, D))

    def norm_bound(self) -> float:
        """An upper bound of ‖L‖₂ (Gershgorin: 2·max degree)."""
        return 2.0 * float(self.degree.max(initial=0.0))

    @staticmethod
    def disagreement(X: np.ndarray) -> float:
        return float(np.linalg.norm(X - X.mean(axis=0)))


_GRAPH_OPS: dict[int, tuple[tuple[tuple[int, ...], ...], GraphOps]] = {}


def graph_ops(neighbours: tuple[tuple[int, ...], ...]) -> GraphOps:
    """:class:`GraphOps` of a neighbour list, cached while the list lives."""
    hit = _GRAPH_OPS.get(id(neighbours))
    if hit is None or hit[0] is not neighbours:
        if len(_GRAPH_OPS) > 8:
            _GRAPH_OPS.clear()
        hit = _GRAPH_OPS[id(neighbours)] = (neighbours, GraphOps(neighbours))
    return hit[1]


@dataclass(frozen=True)
class DmpcData:
    """Float data of Algorithm 2 (from the exact scenario)."""

    A: np.ndarray
    B: np.ndarray
    K: np.ndarray
    S2: np.ndarray
    G: np.ndarray  # rows of one agent's U_i = {u : G u ≤ g}
    g: np.ndarray
    beta2_over_M: float
    horizon: int
    neighbours: tuple[tuple[int, ...], ...]
    delta: np.ndarray  # Δ_i per agent

    @property
    def agents(self) -> int:
        return len(self.neighbours)

    @property
    def n(self) -> int:
        return int(self.A.shape[0])

    @property
    def m(self) -> int:
        return int(self.B.shape[1])

    @property
    def graph(self) -> GraphOps:
        """Sparse neighbour operations of the graph (built on first use)."""
        return graph_ops(self.neighbours)

    @classmethod
    def from_scenario(cls, s: Any) -> DmpcData:
        """From a validated ``protocol = "dmpc"`` scenario."""
        nbrs = tuple(s.graph.neighbours(i) for i in range(s.agents))
        return cls(
            **float_matrices(s),
            beta2_over_M=float(s.beta_s * s.beta_s / s.agents),
            horizon=s.horizon,
            neighbours=nbrs,
            delta=np.array([float(v) for v in s.delta]) if s.delta is not None else np.zeros(len(nbrs)),
        )


@dataclass
class LocalSolution:
    """The outcome of one local solve."""

    ok: bool
    status: str
    c: np.ndarray  # N × m
    x: np.ndarray  # (N+1) × n
    u: np.ndarray  # N × m
    solve_time: float


class LocalProblem:
    """P_i (3.10) for one degree d and deviation bound Δ, built once.

    Parameters (set per solve): the measured state x_i(k), the neighbour sum
    ŝ(t) = Σ_{j∈N_i} x̂_j(k+t|k) for t = 0..N, the agent's own assumed trajectory
    x̂_i(k+t|k) for t = 0..N−1, and a relative margin μ ≥ 0 that shrinks every bound by the
    factor (1 − μ) (μ = 0 in simulation; the certificates search with μ > 0 so that a
    rounded solution still satisfies the exact constraints).

    ``full=False`` drops (3.10f)–(3.10g): the initialisation and fallback problem.
    """

    def __init__(self, data: DmpcData, degree: int, delta: float, *, full: bool = True) -> None:
        import cvxpy as cp

        self.data, self.degree, self.delta, self.full = data, degree, delta, full
        N, n, m = data.horizon, data.n, data.m
        self.x0 = cp.Parameter(n, name="x0")
        self.s_hat = cp.Parameter((N + 1, n), name="s_hat")
        self.x_hat = cp.Parameter((N, n), name="x_hat")
        self.mu = cp.Parameter(nonneg=True, name="mu", value=0.0)
        self.c = cp.Variable((N, m), name="c")
        self.x = cp.Variable((N + 1, n), name="x")
        u = (degree * self.x[:-1] - self.s_hat[:-1]) @ data.K.T + self.c
        cons = [
            self.x[0] == self.x0,
            self.x[1:] == self.x[:-1] @ data.A.T + u @ data.B.T,
            u @ data.G.T <= np.ones((N, 1)) @ data.g[None, :] * (1 - self.mu),
        ]
        if full:
            cons.append(cp.norm(self.x[:-1] - self.x_hat, 2, axis=1) <= delta * (1 - self.mu))
            xN = self.x[N]
            cons.append(
                degree * cp.quad_form(xN, cp.psd_wrap(data.S2)) - xN @ (data.S2 @ self.s_hat[N])
                <= data.beta2_over_M * (1 - self.mu)
            )
        self.u = u
        self.problem = cp.Problem(cp.Minimize(cp.sum_squares(self.c)), cons)
        self._cp = cp

    def solve(self, x0: np.ndarray, s_hat: np.ndarray, x_hat: np.ndarray | None = None, *, mu: float = 0.0) -> LocalSolution:
        """Solve for one agent's data; an infeasible or failed solve gives ``ok=False``."""
        N, n, m = self.data.horizon, self.data.n, self.data.m
        self.x0.value = np.asarray(x0, dtype=float)
        self.s_hat.value = np.asarray(s_hat, dtype=float)
        self.x_hat.value = np.zeros((N, n)) if x_hat is None else np.asarray(x_hat, dtype=float)
        self.mu.value = float(mu)
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                # no warm start: a solve depends only on its data, not on the solves before
                # it (so a Dask run equals the serial one bit for bit)
                self.problem.solve(solver=self._cp.CLARABEL, warm_start=False)
            status = str(self.problem.status)
        except self._cp.error.SolverError as exc:
            status = f"solver error: {exc}"
        elapsed = time.perf_counter() - t0
        if status != self._cp.OPTIMAL or self.c.value is None:
            return LocalSolution(False, status, np.zeros((N, m)), np.zeros((N + 1, n)), np.zeros((N, m)), elapsed)
        return LocalSolution(
            True, status, np.asarray(self.c.value), np.asarray(self.x.value), np.asarray(self.u.value), elapsed
        )


class Phase1Problem:
    """Phase 1 of P_i for one degree and Δ, built once: minimise σ ≥ −1 subject to every
    constraint relaxed by σ times its scale — G u ≤ g(1 + σ), ‖x(t) − x̂_i(t)‖² ≤ Δ²(1 + σ)
    for t = 1..N−1, and the terminal constraint ≤ (β_s²/M)(1 + σ).

    σ* < 0 gives the point with the largest uniform relative slack −σ*; σ* > 0 proves (after
    the exact check of its duals, in certify.dmpc.certificates) that P_i is infeasible.
    """

    def __init__(self, data: DmpcData, degree: int, delta: float) -> None:
        import cvxpy as cp

        self.data = data
        N, n, m = data.horizon, data.n, data.m
        self.x0 = cp.Parameter(n)
        self.s_hat = cp.Parameter((N + 1, n))
        self.x_hat = cp.Parameter((N, n))
        self.c = cp.Variable((N, m))
        self.x = cp.Variable((N + 1, n))
        self.sigma = cp.Variable()
        u = (degree * self.x[:-1] - self.s_hat[:-1]) @ data.K.T + self.c
        g = np.ones((N, 1)) @ data.g[None, :]
        self.inputs = u @ data.G.T - g <= self.sigma * g
        self.deviation = [cp.sum_squares(self.x[t] - self.x_hat[t]) - delta**2 <= self.sigma * delta**2 for t in range(1, N)]
        xN = self.x[N]
        cap = data.beta2_over_M
        self.terminal = (
            degree * cp.quad_form(xN, cp.psd_wrap(data.S2)) - xN @ (data.S2 @ self.s_hat[N]) - cap <= self.sigma * cap
        )
        cons = [
            self.x[0] == self.x0,
            self.x[1:] == self.x[:-1] @ data.A.T + u @ data.B.T,
            self.inputs,
            *self.deviation,
            self.terminal,
            self.sigma >= -1,
        ]
        self.problem = cp.Problem(cp.Minimize(self.sigma), cons)
        self._cp = cp

    def solve(self, x0: np.ndarray, s_hat: np.ndarray, x_hat: np.ndarray) -> dict[str, Any] | None:
        """σ*, the c-sequence and the duals (λ: N × rows, μ: t = 1..N−1, ν), or None."""
        self.x0.value, self.s_hat.value, self.x_hat.value = (np.asarray(v, dtype=float) for v in (x0, s_hat, x_hat))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.problem.solve(solver=self._cp.CLARABEL, warm_start=False)
        except self._cp.error.SolverError:
            return None
        if self.problem.status != self._cp.OPTIMAL or self.sigma.value is None or self.c.value is None:
            return None
        return {
            "sigma": float(self.sigma.value),
            "c": np.asarray(self.c.value),
            "lam": np.asarray(self.inputs.dual_value),
            "mu": [float(np.squeeze(d.dual_value)) for d in self.deviation],
            "nu": float(np.squeeze(self.terminal.dual_value)),
        }


def assumed(message: np.ndarray, A: np.ndarray) -> np.ndarray:
    """(3.11): from a plan x*(k−1+t|k−1), t = 0..N, the assumed trajectory
    x̂(k+t|k), t = 0..N: the plan shifted by one step, then A times its last point."""
    return np.vstack([message[1:], (A @ message[-1])[None, :]])


def open_loop(x0: np.ndarray, A: np.ndarray, N: int) -> np.ndarray:
    """A^t x0 for t = 0..N (the initial assumed trajectories of Algorithm 2)."""
    out = [np.asarray(x0, dtype=float)]
    for _ in range(N):
        out.append(A @ out[-1])
    return np.array(out)


@dataclass
class Agent:
    """One agent of Algorithm 2: its state, its last plan, its inbox and outbox."""

    index: int
    neighbours: tuple[int, ...]
    x: np.ndarray
    problem: LocalProblem
    relaxed: LocalProblem
    plan: np.ndarray | None = None  # x_i*(k+t|k), t = 0..N, of the last solve
    outbox: np.ndarray | None = None
    inbox: dict[int, np.ndarray] = field(default_factory=dict)

    @property
    def degree(self) -> int:
        return len(self.neighbours)

    def solve(self, k: int, A: np.ndarray) -> tuple[LocalSolution, bool, np.ndarray, np.ndarray]:
        """Solve P_i at time k from the inbox; returns (solution, used fallback, ŝ, x̂_i)."""
        if k == 0:  # initialisation: x̂_j(t|0) = A^t x_j0, received in round 0
            s_hat = sum((self.inbox[j] for j in self.neighbours), np.zeros_like(self.inbox[self.index]))
            own = self.inbox[self.index]
            sol = self.relaxed.solve(self.x, s_hat)
            return sol, False, s_hat, own
        N = self.problem.data.horizon
        s_hat = sum((assumed(self.inbox[j], A) for j in self.neighbours), np.zeros((N + 1, self.x.size)))
        own = assumed(self.inbox[self.index], A)
        sol = self.problem.solve(self.x, s_hat, own[:-1])
        if sol.ok:
            return sol, False, s_hat, own
        fb = self.relaxed.solve(self.x, s_hat)
        fb.status = f"{sol.status}; fallback {fb.status}"
        return fb, True, s_hat, own


@dataclass
class DmpcStep:
    """One step of Algorithm 2 (all agents)."""

    k: int
    feasible: np.ndarray  # per agent: P_i solved (the full problem at k ≥ 1)
    fallback: np.ndarray  # per agent: the relaxed problem's input was applied
    status: list[str]
    u: np.ndarray  # M × m applied inputs
    c: np.ndarray  # M × m applied c_i(k|k)
    c_plan_norm: np.ndarray  # ‖c_i*(·|k)‖ over the horizon
    input_slack: np.ndarray  # per agent min_r (g_r − G_r u_i), relative to max g
    deviation: np.ndarray  # per agent max_t ‖x_i*(k+t|k) − x̂_i(k+t|k)‖, t = 0..N−1
    delta: np.ndarray
    disagreement: float  # ‖Πx‖₂ before the step
    lyapunov: float  # xᵀ(L⊗S2)x before the step
    messages: int
    solve_time: np.ndarray  # per agent, seconds (cvxpy + Clarabel)


@dataclass
class DmpcTrajectory:
    """A simulated run of Algorithm 2; ``states[k]`` is x(k) (M × n)."""

    states: list[np.ndarray] = field(default_factory=list)
    steps: list[DmpcStep] = field(default_factory=list)
    initial_messages: int = 0
    messages_log: list[dict[int, dict[int, np.ndarray]]] = field(default_factory=list, repr=False)

    def summary(self) -> dict[str, Any]:
        """Per-run cross-check summary (docs/theory.md §8)."""
        st = self.steps
        if not st:
            return {"steps": 0}
        return {
            "steps": len(st),
            "infeasible_steps": [s.k for s in st if not s.feasible.all()],
            "infeasible_agent_steps": int(sum(int((~s.feasible).sum()) for s in st)),
            "fallback_agent_steps": int(sum(int(s.fallback.sum()) for s in st)),
            "min_input_slack": float(min(s.input_slack.min() for s in st)),
            "max_abs_u": float(max(np.abs(s.u).max() for s in st)),
            "max_deviation_ratio": float(max((s.deviation / s.delta).max() for s in st[1:])) if len(st) > 1 else 0.0,
            "messages_per_step": int(st[-1].messages),
            "initial_messages": int(self.initial_messages),
            "mean_solve_ms_per_agent": float(1000 * np.mean([s.solve_time.mean() for s in st])),
            "disagreement": [s.disagreement for s in st],
            "lyapunov": [s.lyapunov for s in st],
            "c_norm": [float(np.linalg.norm(s.c)) for s in st],
            "max_abs_u_per_step": [float(np.abs(s.u).max()) for s in st],
            "max_deviation_per_step": [float(s.deviation.max()) for s in st],
            "final_disagreement": st[-1].disagreement,
            "states": series(self.states),
            "inputs": series([s.u for s in st]),
            "deviation": series([s.deviation for s in st]),
            "delta": [float(v) for v in st[0].delta],
            "messages": [int(s.messages) for s in st],
            "feasible": series([s.feasible.astype(float) for s in st]),
        }


def make_agents(data: DmpcData, x0: np.ndarray) -> list[Agent]:
    """One agent per row of ``x0``; problems compiled once per distinct (degree, Δ)."""
    cache: dict[tuple[int, float, bool], LocalProblem] = {}

    def problem(d: int, delta: float, full: bool) -> LocalProblem:
        key = (d, delta, full)
        if key not in cache:
            cache[key] = LocalProblem(data, d, delta, full=full)
        return cache[key]

    agents = []
    for i, nb in enumerate(data.neighbours):
        dlt = float(data.delta[i])
        agents.append(Agent(i, nb, np.array(x0[i], dtype=float), problem(len(nb), dlt, True), problem(len(nb), dlt, False)))
    return agents


def _broadcast(agents: list[Agent], keep_log: bool, log: list[dict[int, dict[int, np.ndarray]]]) -> int:
    """One round: every agent's outbox to each neighbour (and to itself, which is local
    memory, not a message).  Returns the number of messages sent."""
    sent = 0
    round_log: dict[int, dict[int, np.ndarray]] = {}
    for a in agents:
        assert a.outbox is not None
        a.inbox[a.index] = a.outbox
        for j in a.neighbours:
            agents[j].inbox[a.index] = a.outbox
            sent += 1
            if keep_log:
                round_log.setdefault(j, {})[a.index] = a.outbox
    if keep_log:
        log.append(round_log)
    return sent


Engine = Callable[[int, list["Agent"]], list[tuple[LocalSolution, bool, np.ndarray, np.ndarray]]]
"""Solves every agent's local problem of one step: (k, agents) ↦ one result per agent, in
order (what :meth:`Agent.solve` returns)."""


def simulate_dmpc(
    data: DmpcData, x0: np.ndarray, *, steps: int, keep_messages: bool = False, engine: Engine | None = None
) -> DmpcTrajectory:
    """Run Algorithm 2 for ``steps`` steps from ``x0`` (M × n), undisturbed (docs/theory.md §6).

    ``engine`` solves one step's local problems (default: in this process, one after the
    other); :class:`DaskEngine` runs them as task batches on a Dask cluster.  The
    messages and the states stay here: only the step's inputs travel."""
    M, n, N = data.agents, data.n, data.horizon
    X0 = np.asarray(x0, dtype=float).reshape(M, n)
    agents = make_agents(data, X0)
    ops = data.graph
    traj = DmpcTrajectory()
    for a in agents:  # Require: x̂_i(t|0) = A^t x_i0, transmitted once obtained
        a.outbox = open_loop(a.x, data.A, N)
    traj.initial_messages = _broadcast(agents, keep_messages, traj.messages_log)
    scale = float(np.abs(data.g).max())
    for k in range(steps):
        X = np.array([a.x for a in agents])
        traj.states.append(X.copy())
        feas = np.ones(M, dtype=bool)
        fb = np.zeros(M, dtype=bool)
        status, U, C = [], np.zeros((M, data.m)), np.zeros((M, data.m))
        cn, slack, dev, times = np.zeros(M), np.zeros(M), np.zeros(M), np.zeros(M)
        solved = engine(k, agents) if engine is not None else [a.solve(k, data.A) for a in agents]
        for a, (sol, used_fb, _s, own) in zip(agents, solved, strict=True):
            i = a.index
            feas[i] = sol.ok and not used_fb
            fb[i] = used_fb or not sol.ok
            status.append(sol.status)
            if not sol.ok:  # the relaxed problem failed too (solver trouble): u = 0 is admissible
                sol.u[:] = 0.0
                sol.c[:] = 0.0
                x_pl = [a.x]
                for _t in range(N):
                    x_pl.append(data.A @ x_pl[-1])
                sol.x = np.array(x_pl)
            U[i], C[i] = sol.u[0], sol.c[0]
            cn[i] = float(np.linalg.norm(sol.c))
            slack[i] = float((data.g - data.G @ sol.u[0]).min()) / scale
            dev[i] = float(np.linalg.norm(sol.x[:-1] - own[:-1], axis=1).max()) if k > 0 else 0.0
            times[i] = sol.solve_time
            a.plan = sol.x
        for a in agents:  # apply: x_i(k+1) = A x_i + B u_i, then broadcast the plans
            a.x = data.A @ a.x + data.B @ U[a.index]
            a.outbox = a.plan
        msgs = _broadcast(agents, keep_messages, traj.messages_log)
        traj.steps.append(
            DmpcStep(
                k,
                feas,
                fb,
                status,
                U,
                C,
                cn,
                slack,
                dev,
                data.delta.copy(),
                ops.disagreement(X),
                ops.lyapunov(X, data.S2),
                msgs,
                times,
            )
        )
    traj.states.append(np.array([a.x for a in agents]))
    return traj


def simulate_linear_dmpc(data: DmpcData, x0: np.ndarray, *, steps: int) -> dict[str, Any]:
    """The linear protocol u = (L⊗K)x with exact neighbour states (no constraints
    enforced): V = xᵀ(L⊗S2)x and the worst input slack per step (neighbour sums, O(|E|)
    a step)."""
    ops = data.graph
    X = np.asarray(x0, dtype=float).reshape(data.agents, data.n)
    V, slack, umax = [], [], []
    for _ in range(steps):
        U = ops.laplacian_times(X) @ data.K.T
        V.append(ops.lyapunov(X, data.S2))
        slack.append(float((data.g[None, :] - U @ data.G.T).min()))
        umax.append(float(np.abs(U).max()))
        X = X @ data.A.T + U @ data.B.T
    return {"steps": steps, "lyapunov": V, "input_slack": slack, "max_abs_u_per_step": umax}


# ----------------------------------------------------------------- a Dask engine

_WORKER_AGENTS: dict[tuple[int, int], Agent] = {}


def _solve_batch(data: DmpcData, k: int, items: list[tuple[int, np.ndarray, dict[int, np.ndarray]]]) -> list[Any]:
    """On a worker: the local problems of a batch of agents at step k.  Each agent's
    problems are compiled once per worker (cached by the data object and its index)."""
    out = []
    for i, x, inbox in items:
        key = (id(data), i)
        a = _WORKER_AGENTS.get(key)
        if a is None:
            if len(_WORKER_AGENTS) > 200_000:
                _WORKER_AGENTS.clear()
            a = make_agents_subset(data, [i])[0]
            _WORKER_AGENTS[key] = a
        a.x = x
        a.inbox = inbox
        out.append(a.solve(k, data.A))
    return out


def make_agents_subset(data: DmpcData, indices: list[int]) -> list[Agent]:
    """Agents ``indices`` only (their problems compiled once per (degree, Δ), per process)."""
    out = []
    for i in indices:
        nb = data.neighbours[i]
        dlt = float(data.delta[i])
        key_full, key_rel = (len(nb), dlt, True), (len(nb), dlt, False)
        cache = _PROBLEMS.setdefault(id(data), {})
        for key in (key_full, key_rel):
            if key not in cache:
                cache[key] = LocalProblem(data, key[0], key[1], full=key[2])
        out.append(Agent(i, nb, np.zeros(data.n), cache[key_full], cache[key_rel]))
    return out


_PROBLEMS: dict[int, dict[tuple[int, float, bool], LocalProblem]] = {}


class DaskEngine:
    """Algorithm 2's local problems on a Dask cluster: per step, one task per worker
    with its share of the agents (states and received messages), results gathered in
    agent order.  The problem data are scattered once.

    Parameters
    ----------
    address : str
        ``"local"`` (a LocalCluster of ``workers`` processes on this machine) or a
        scheduler address ``tcp://HOST:PORT``.
    workers : int
        Workers of a local cluster (and batches per step).
    """

    def __init__(self, address: str, data: DmpcData, *, workers: int = 2, processes: bool = True) -> None:
        from dask.distributed import Client, LocalCluster

        self._cluster = None
        if address == "local":
            self._cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=processes, dashboard_address=None
            )
            self.client = Client(self._cluster)
        else:
            self.client = Client(address)
        self.batches = max(1, len(self.client.scheduler_info().get("workers", {})) or workers)
        self._data = self.client.scatter(data, broadcast=True)
        self.step_seconds: list[float] = []

    def __call__(self, k: int, agents: list[Agent]) -> list[Any]:
        t0 = time.perf_counter()
        chunks = np.array_split(np.arange(len(agents)), self.batches)
        futures = []
        for chunk in chunks:
            items = []
            for i in chunk.tolist():
                a = agents[i]
                items.append((i, a.x, {j: a.inbox[j] for j in (*a.neighbours, a.index)}))
            if items:
                futures.append(self.client.submit(_solve_batch, self._data, k, items, pure=False))
        out: list[Any] = []
        for part in self.client.gather(futures):
            out.extend(part)
        self.step_seconds.append(time.perf_counter() - t0)
        return out

    def close(self) -> None:
        """Shut the client (and a local cluster) down."""
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()
