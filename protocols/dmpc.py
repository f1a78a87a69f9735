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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from protocols.control import StepControl
from protocols.tube_mpc import series

__all__ = [
    "DmpcData",
    "GraphOps",
    "graph_ops",
    "LocalProblem",
    "DirectProblem",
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


def clarabel_solve(P: Any, q: np.ndarray, A: Any, b: np.ndarray, cones: list[Any]) -> tuple[str, np.ndarray | None]:
    """One fresh Clarabel solve (no warm start, one thread): ("optimal", x) when Solved,
    ("infeasible", None) when primal infeasible, (other status, None) otherwise."""
    import clarabel

    st = clarabel.DefaultSettings()
    st.verbose = False
    st.max_threads = 1
    try:
        sol = clarabel.DefaultSolver(P, q, A, b, cones, st).solve()
    except Exception as exc:  # noqa: BLE001 - any failure is reported as a status
        return f"solver error: {exc}", None
    if sol.status == clarabel.SolverStatus.Solved:
        return "optimal", np.asarray(sol.x)
    if sol.status == clarabel.SolverStatus.PrimalInfeasible:
        return "infeasible", None
    return str(sol.status), None


class DirectProblem:
    """P_i (3.10) for one degree d and deviation bound Δ with the plan eliminated, posed
    directly for Clarabel: the same problem as :class:`LocalProblem` (tested), an order of
    magnitude cheaper a solve, because cvxpy's canonicalisation (≈ 7 ms) is skipped.

    x and u are affine in (x(0), ŝ, c): x = X·[x(0); ŝ(0..N−1); c], u = U·[…], with
    x⁺ = (A + dBK)x − BKŝ + Bc and u = dKx − Kŝ + c.  The quadratic terminal constraint
    and phase 1's squared deviations are rotated second-order cones
    ‖v‖² ≤ w ⇔ ‖(2√ρ·v, w − ρ)‖ ≤ w + ρ, ρ the constraint's scale.  Any status other than
    solved or infeasible hands the solve to the cvxpy :class:`LocalProblem` (compiled on
    first need), so a solver hiccup is never reported as infeasibility.
    """

    def __init__(self, data: DmpcData, degree: int, delta: float, *, full: bool = True) -> None:
        import scipy.sparse as sp

        self.data, self.degree, self.delta, self.full = data, degree, delta, full
        N, n, m = data.horizon, data.n, data.m
        BK = data.B @ data.K
        Phi = data.A + degree * BK
        cols = n + N * n + N * m
        Xt = np.zeros((n, cols))
        Xt[:, :n] = np.eye(n)
        X, U = [Xt], []
        for t in range(N):
            Es = np.zeros((n, cols))
            Es[:, n + t * n : n + (t + 1) * n] = np.eye(n)
            Ec = np.zeros((m, cols))
            Ec[:, n + N * n + t * m : n + N * n + (t + 1) * m] = np.eye(m)
            U.append(degree * data.K @ Xt - data.K @ Es + Ec)
            Xt = Phi @ Xt - BK @ Es + data.B @ Ec
            X.append(Xt)
        self.X, self.U = np.vstack(X), np.vstack(U)
        self.nc = nc = N * m
        self.Xc, self.Uc = self.X[:, -nc:], self.U[:, -nc:]
        self.Gb = np.kron(np.eye(N), data.G)
        self.GUc = self.Gb @ self.Uc
        self.gt = np.tile(data.g, N)
        w, V = np.linalg.eigh(data.S2)  # d·xᵀS2x = ‖root·x‖² (eigh: S2 may be singular)
        self.root = np.sqrt(degree) * (np.sqrt(np.clip(w, 0.0, None))[:, None] * V.T)
        self.cap = data.beta2_over_M
        self._P = sp.csc_matrix(2.0 * np.eye(nc))
        self._sp = sp
        self._fallback: LocalProblem | None = None

    def _affine(self, x0: np.ndarray, s_hat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = np.concatenate([np.asarray(x0, dtype=float), np.asarray(s_hat, dtype=float)[: self.data.horizon].ravel()])
        k = w.size
        return self.X[:, :k] @ w, self.U[:, :k] @ w

    def _terminal_rows(self, s_hat_N: np.ndarray, xN: np.ndarray, cap: float, extra: np.ndarray) -> tuple[Any, Any]:
        """Rows of ‖root·x(N)‖² ≤ cap + hᵀx(N) (+ extra·z), h = S2ŝ(N), as s = b − A z."""
        n, N = self.data.n, self.data.horizon
        h = self.data.S2 @ s_hat_N
        rho, k = self.cap, 2.0 * np.sqrt(self.cap)
        XN = self.Xc[N * n :]
        w_lin = np.concatenate([h @ XN, extra])
        w_off = cap + float(h @ xN)
        pad = np.zeros((n, extra.size))
        A = np.vstack([-w_lin[None, :], -k * np.hstack([self.root @ XN, pad]), -w_lin[None, :]])
        b = np.concatenate([[w_off + rho], k * (self.root @ xN), [w_off - rho]])
        return A, b

    def solve(self, x0: np.ndarray, s_hat: np.ndarray, x_hat: np.ndarray | None = None, *, mu: float = 0.0) -> LocalSolution:
        """As :meth:`LocalProblem.solve`."""
        import clarabel

        data, N, n, m, nc = self.data, self.data.horizon, self.data.n, self.data.m, self.nc
        t0 = time.perf_counter()
        xa, ua = self._affine(x0, s_hat)
        shrink = 1.0 - mu
        rows, rhs = [self.GUc], [self.gt * shrink - self.Gb @ ua]
        cones: list[Any] = [clarabel.NonnegativeConeT(self.gt.size)]
        status = ""
        if self.full:
            assert x_hat is not None
            xh = np.asarray(x_hat, dtype=float)
            if np.linalg.norm(xa[:n] - xh[0]) > self.delta * shrink:  # t = 0 does not depend on c
                status = "infeasible"
            for t in range(1, N):  # ‖x(t) − x̂(t)‖ ≤ Δ(1 − μ)
                rows.append(np.vstack([np.zeros((1, nc)), -self.Xc[t * n : (t + 1) * n]]))
                rhs.append(np.concatenate([[self.delta * shrink], xa[t * n : (t + 1) * n] - xh[t]]))
                cones.append(clarabel.SecondOrderConeT(n + 1))
            A_t, b_t = self._terminal_rows(np.asarray(s_hat, dtype=float)[N], xa[N * n :], self.cap * shrink, np.zeros(0))
            rows.append(A_t)
            rhs.append(b_t)
            cones.append(clarabel.SecondOrderConeT(n + 2))
        z = None
        if not status:
            A = self._sp.csc_matrix(np.vstack(rows))
            status, z = clarabel_solve(self._P, np.zeros(nc), A, np.concatenate(rhs), cones)
        if status not in ("optimal", "infeasible"):  # solver trouble: the cvxpy formulation decides
            if self._fallback is None:
                self._fallback = LocalProblem(data, self.degree, self.delta, full=self.full)
            return self._fallback.solve(x0, s_hat, x_hat, mu=mu)
        elapsed = time.perf_counter() - t0
        if z is None:
            return LocalSolution(False, status, np.zeros((N, m)), np.zeros((N + 1, n)), np.zeros((N, m)), elapsed)
        return LocalSolution(
            True, status, z.reshape(N, m), (xa + self.Xc @ z).reshape(N + 1, n), (ua + self.Uc @ z).reshape(N, m), elapsed
        )

    def phase1(self, x0: np.ndarray, s_hat: np.ndarray, x_hat: np.ndarray) -> tuple[float, np.ndarray] | None:
        """Phase 1 of P_i (as :class:`Phase1Problem`, without its duals): (σ*, c) minimising
        σ ≥ −1 with every constraint relaxed by σ times its scale (inputs g, squared
        deviations Δ² at t = 1..N−1, terminal β_s²/M), or ``None`` unless solved."""
        import clarabel

        N, n, nc = self.data.horizon, self.data.n, self.nc
        xa, ua = self._affine(x0, s_hat)
        xh = np.asarray(x_hat, dtype=float)
        d2, kd = self.delta**2, 2.0 * self.delta
        sig = np.eye(1, nc + 1, nc)
        rows = [np.hstack([self.GUc, -self.gt[:, None]]), -sig]  # G u − g(1 + σ) ≤ 0; σ ≥ −1
        rhs = [self.gt - self.Gb @ ua, np.ones(1)]
        cones: list[Any] = [clarabel.NonnegativeConeT(self.gt.size + 1)]
        for t in range(1, N):  # ‖x(t) − x̂(t)‖² ≤ Δ²(1 + σ), ρ = Δ²
            v_lin = np.hstack([self.Xc[t * n : (t + 1) * n], np.zeros((n, 1))])
            rows += [-d2 * sig, -kd * v_lin, -d2 * sig]
            rhs.append(np.concatenate([[2 * d2], kd * (xa[t * n : (t + 1) * n] - xh[t]), [0.0]]))
            cones.append(clarabel.SecondOrderConeT(n + 2))
        A_t, b_t = self._terminal_rows(np.asarray(s_hat, dtype=float)[N], xa[N * n :], self.cap, np.array([self.cap]))
        rows.append(A_t)
        rhs.append(b_t)
        cones.append(clarabel.SecondOrderConeT(n + 2))
        q = np.zeros(nc + 1)
        q[nc] = 1.0
        P = self._sp.csc_matrix((nc + 1, nc + 1))
        status, z = clarabel_solve(P, q, self._sp.csc_matrix(np.vstack(rows)), np.concatenate(rhs), cones)
        if z is None:
            return None
        return float(z[nc]), z[:nc].reshape(N, self.data.m)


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
    problem: DirectProblem
    relaxed: DirectProblem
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
    cache: dict[tuple[int, float, bool], DirectProblem] = {}

    def problem(d: int, delta: float, full: bool) -> DirectProblem:
        key = (d, delta, full)
        if key not in cache:
            cache[key] = DirectProblem(data, d, delta, full=full)
        return cache[key]

    agents = []
    for i, nb in enumerate(data.neighbours):
        dlt = float(data.delta[i])
        agents.append(Agent(i, nb, np.array(x0[i], dtype=float), problem(len(nb), dlt, True), problem(len(nb), dlt, False)))
    return agents


def _rewire(data: DmpcData, agents: list[Agent], nbrs: Sequence[Sequence[int]]) -> None:
    """Give each agent the neighbours ``nbrs`` (a member of a failure schedule) and the
    local problems of its degree there (compiled once per (degree, Δ), cached)."""
    for a in agents:
        _rewire_one(data, a, tuple(nbrs[a.index]))


def _rewire_one(data: DmpcData, a: Agent, nb: tuple[int, ...]) -> None:
    if nb == a.neighbours:
        return
    cache = _PROBLEMS.setdefault(id(data), {})
    a.neighbours = nb
    dlt = float(data.delta[a.index])
    for key in ((len(nb), dlt, True), (len(nb), dlt, False)):
        if key not in cache:
            cache[key] = DirectProblem(data, key[0], key[1], full=key[2])
    a.problem, a.relaxed = cache[(len(nb), dlt, True)], cache[(len(nb), dlt, False)]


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
    data: DmpcData,
    x0: np.ndarray,
    *,
    steps: int,
    keep_messages: bool = False,
    engine: Engine | None = None,
    control: StepControl | None = None,
    neighbours_at: Callable[[int, np.ndarray], Sequence[Sequence[int]]] | None = None,
) -> DmpcTrajectory:
    """Run Algorithm 2 for ``steps`` steps from ``x0`` (M × n), undisturbed (docs/theory.md §6).

    ``engine`` solves one step's local problems (default: in this process, one after the
    other); :class:`DaskEngine` runs them as task batches on a Dask cluster.  The
    messages and the states stay here: only the step's inputs travel.
    ``neighbours_at(k, X)``: the neighbour lists of the network at step k (a failure
    schedule; ``X`` the M × n states x(k), for an adversary; the Dask engine ships each
    step's lists with the batch): the plans broadcast before step k travel over its links,
    and each agent's local problem is the one of its degree then."""
    M, n, N = data.agents, data.n, data.horizon
    X0 = np.asarray(x0, dtype=float).reshape(M, n)
    agents = make_agents(data, X0)
    ops = data.graph
    traj = DmpcTrajectory()
    if neighbours_at is not None:
        _rewire(data, agents, neighbours_at(0, X0))
    for a in agents:  # Require: x̂_i(t|0) = A^t x_i0, transmitted once obtained
        a.outbox = open_loop(a.x, data.A, N)
    traj.initial_messages = _broadcast(agents, keep_messages, traj.messages_log)
    scale = float(np.abs(data.g).max())
    for k in range(steps):
        if control is not None and not control.proceed(k, steps):
            break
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
        if neighbours_at is not None:  # over the links of step k + 1
            _rewire(data, agents, neighbours_at(k + 1, np.array([a.x for a in agents])))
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

BATCHES_PER_WORKER = 1
"""Task batches per worker and step: more than one evens out agents whose solves cost more."""

_WORKER_AGENTS: dict[tuple[int, int], Agent] = {}


def _solve_batch(
    data: DmpcData,
    k: int,
    indices: np.ndarray,
    X: np.ndarray,
    senders: np.ndarray,
    plans: np.ndarray,
    flat: np.ndarray | None = None,
    ptr: np.ndarray | None = None,
) -> tuple[Any, ...]:
    """On a worker: the local problems of a batch of agents at step k.

    The batch travels as a few arrays (the agents, their states, and every plan their
    inboxes need, each once), not as thousands of small ones: Dask sends each array as a
    frame, so packing is what makes a step cheap to ship.  Each agent's problems are
    built once per worker (cached by the data object and its index).  Returns the
    results packed the same way (see :meth:`DaskEngine.__call__`)."""
    t0 = time.perf_counter()
    row = {int(j): r for r, j in enumerate(senders.tolist())}
    N, n, m = data.horizon, data.n, data.m
    K = len(indices)
    ok, fb = np.zeros(K, dtype=bool), np.zeros(K, dtype=bool)
    status: list[str] = []
    c, x, u = np.zeros((K, N, m)), np.zeros((K, N + 1, n)), np.zeros((K, N, m))
    own, times = np.zeros((K, N + 1, n)), np.zeros(K)
    for b, i in enumerate(indices.tolist()):
        key = (id(data), i)
        a = _WORKER_AGENTS.get(key)
        if a is None:
            if len(_WORKER_AGENTS) > 200_000:
                _WORKER_AGENTS.clear()
            a = make_agents_subset(data, [i])[0]
            _WORKER_AGENTS[key] = a
        if flat is not None and ptr is not None:  # this step's neighbours (a failure schedule)
            _rewire_one(data, a, tuple(int(j) for j in flat[ptr[b] : ptr[b + 1]]))
        a.x = X[b]
        a.inbox = {j: plans[row[j]] for j in (*a.neighbours, i)}
        sol, used, _s_hat, mine = a.solve(k, data.A)
        ok[b], fb[b] = sol.ok, used
        status.append(sol.status)
        c[b], x[b], u[b], own[b], times[b] = sol.c, sol.x, sol.u, mine, sol.solve_time
    return ok, fb, status, c, x, u, own, times, time.perf_counter() - t0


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
                cache[key] = DirectProblem(data, key[0], key[1], full=key[2])
        out.append(Agent(i, nb, np.zeros(data.n), cache[key_full], cache[key_rel]))
    return out


_PROBLEMS: dict[int, dict[tuple[int, float, bool], DirectProblem]] = {}


def pack_batch(agents: list[Agent], chunk: np.ndarray) -> tuple[np.ndarray, ...]:
    """A batch for :func:`_solve_batch`: the agents, their states, the senders whose plans
    their inboxes hold, and those plans, each once (a sender's message sits in every
    receiver's inbox and in its own: the same array); and the agents' current neighbours
    (flat, with offsets), which a failure schedule changes from step to step."""
    senders = np.unique(np.concatenate([np.array([*agents[i].neighbours, i]) for i in chunk.tolist()]))
    plans = np.stack([agents[j].inbox[j] for j in senders.tolist()])
    X = np.array([agents[i].x for i in chunk.tolist()])
    lists = [agents[i].neighbours for i in chunk.tolist()]
    flat = np.fromiter((j for nb in lists for j in nb), dtype=np.int64, count=sum(len(nb) for nb in lists))
    ptr = np.cumsum([0, *(len(nb) for nb in lists)]).astype(np.int64)
    return chunk, X, senders, plans, flat, ptr


def unpack_results(parts: list[tuple[Any, ...]]) -> list[Any]:
    """The batches' packed results as one :data:`Engine` result list, in agent order."""
    out: list[Any] = []
    for ok, fb, status, c, x, u, own, times, _seconds in parts:
        for b in range(len(ok)):
            sol = LocalSolution(bool(ok[b]), status[b], c[b], x[b], u[b], float(times[b]))
            out.append((sol, bool(fb[b]), np.zeros(0), own[b]))
    return out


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
            import dask

            # the workers' sampling profiler (every 10 ms) and GIL monitor (every 1 ms) cost
            # CPU that a machine with as many workers as cores does not have spare
            with dask.config.set(
                {"distributed.worker.profile.enabled": False, "distributed.admin.system-monitor.gil.enabled": False}
            ):
                self._cluster = LocalCluster(
                    n_workers=workers, threads_per_worker=1, processes=processes, dashboard_address=None
                )
            self.client = Client(self._cluster)
        else:
            self.client = Client(address)
        self._workers = sorted(self.client.scheduler_info().get("workers", {}))
        self.batches = BATCHES_PER_WORKER * max(1, len(self._workers) or workers)
        self._data = self.client.scatter(data, broadcast=True)
        self.step_seconds: list[float] = []  # per step: the engine's wall time
        self.worker_seconds: list[float] = []  # per step: the slowest batch's compute time

    def __call__(self, k: int, agents: list[Agent]) -> list[Any]:
        t0 = time.perf_counter()
        chunks = [c for c in np.array_split(np.arange(len(agents)), self.batches) if c.size]
        # batch b on worker b mod W: the scheduler need not place (or steal) anything
        futures = [
            self.client.submit(
                _solve_batch,
                self._data,
                k,
                *pack_batch(agents, chunk),
                pure=False,
                workers=[self._workers[b % len(self._workers)]] if self._workers else None,
                allow_other_workers=True,
            )
            for b, chunk in enumerate(chunks)
        ]
        parts = self.client.gather(futures)
        self.worker_seconds.append(max(p[-1] for p in parts))
        self.step_seconds.append(time.perf_counter() - t0)
        return unpack_results(parts)

    def close(self) -> None:
        """Shut the client (and a local cluster) down."""
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()
