"""The corrected distributed scheme (docs/theory.md §6.5), simulated agent by agent.

Every agent i keeps its state x_i, its stretch of the reference r_i(k..k+N) and the
reference inputs ν_i(k..k+N−1).  A step:

1. each agent solves its local problem: minimise Σ_t ‖x_i(t) − r_i(t)‖² + ‖u_i(t) − ν_i(t)‖²
   over u_i(k..k+N−1) ∈ U, with x_i(k+N|k) = r_i(k+N) (one compiled cvxpy problem for
   every agent, its data as Parameters; Clarabel);
2. it applies u_i(k|k);
3. one broadcast round: every agent sends r_i(k+N) to its neighbours (2|E| messages) and,
   from what it receives, computes ν_i(k+N) = K·Σ_j(r_i(k+N) − r_j(k+N)) and
   r_i(k+N+1) = A r_i(k+N) + B ν_i(k+N).

Nothing global is formed: the disagreement diagnostics are edge sums, O(|E|).  An
infeasible local problem is recorded and the agent applies the reference input clipped
into U (a simulation that reports one while dmpc.recursive_feasibility is PASS is a
soundness alarm).  Floats only; simulations cross-check certificates and never certify.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from protocols.control import StepControl
from protocols.tube_mpc import series

__all__ = [
    "TubeData",
    "CorrectedData",
    "TrackingProblem",
    "DirectTracking",
    "TubeTracking",
    "CorrectedTrajectory",
    "simulate_corrected",
]

Disturbance = Callable[[int, np.ndarray, np.ndarray], np.ndarray]
"""(step k, states X (M × n), tube errors x_i − z_i (M × n)) ↦ disturbances (M × n)."""


@dataclass(frozen=True)
class TubeData:
    """The local tube of the disturbed scheme (docs/theory.md §6.8), in floats.

    ``K_e`` (m × n) the ancillary gain; ``E`` (n × s·n) = (1 − α)⁻¹[I, Φ_e, …, Φ_eˢ⁻¹], so
    that Z = {Eω : ω_i ∈ W}; ``F``, ``f`` the rows of W; ``g`` the true input bounds (the
    local problems use the tightened ones, :attr:`CorrectedData.g`)."""

    K_e: np.ndarray
    E: np.ndarray
    F: np.ndarray
    f: np.ndarray
    g: np.ndarray

    @property
    def terms(self) -> int:
        return self.E.shape[1] // self.E.shape[0]

    @classmethod
    def of(
        cls,
        A: np.ndarray,
        B: np.ndarray,
        K_e: np.ndarray,
        steps: int,
        alpha: float,
        F: np.ndarray,
        f: np.ndarray,
        g: np.ndarray,
    ) -> TubeData:
        """The tube Z = (1 − α)⁻¹⊕_(t<s)Φ_eᵗW of a proved (K_e, s, α): E from the powers of
        Φ_e = A + BK_e."""
        Phi = A + B @ K_e
        powers = [np.eye(A.shape[0])]
        for _ in range(steps - 1):
            powers.append(Phi @ powers[-1])
        return cls(K_e, np.hstack(powers) / (1.0 - alpha), F, f, g)


@dataclass(frozen=True)
class CorrectedData:
    """Float data of the corrected scheme."""

    A: np.ndarray
    B: np.ndarray
    K: np.ndarray
    S2: np.ndarray
    G: np.ndarray
    g: np.ndarray
    horizon: int
    neighbours: tuple[tuple[int, ...], ...]
    edges: tuple[tuple[int, int], ...]
    rho: np.ndarray | None = None  # the local tube |x_i − r_i| ≤ ρ per state (with a relative state bound)
    tube: TubeData | None = None  # disturbed agents: g holds the tightened bounds ḡ

    @property
    def agents(self) -> int:
        return len(self.neighbours)

    @classmethod
    def from_scenario(cls, s: Any) -> CorrectedData:
        """From a validated ``variant = "corrected"`` scenario."""
        from protocols.dmpc import float_matrices

        m = float_matrices(s)
        return cls(
            m["A"],
            m["B"],
            m["K"],
            m["S2"],
            m["G"],
            m["g"],
            horizon=s.horizon,
            neighbours=tuple(s.graph.neighbours(i) for i in range(s.agents)),
            edges=tuple(s.graph.edges),
            rho=None if getattr(s, "rho", None) is None else np.array([float(v) for v in s.rho]),
        )


class TrackingProblem:
    """Agent i's local problem; the same compiled problem serves every agent."""

    def __init__(self, data: CorrectedData) -> None:
        import cvxpy as cp

        N, n, m = data.horizon, data.A.shape[0], data.B.shape[1]
        self.x0 = cp.Parameter(n)
        self.r = cp.Parameter((N + 1, n))
        self.nu = cp.Parameter((N, m))
        self.u = cp.Variable((N, m))
        x = cp.Variable((N + 1, n))
        cons = [x[0] == self.x0, x[N] == self.r[N]]
        cons += [x[t + 1] == data.A @ x[t] + data.B @ self.u[t] for t in range(N)]
        cons += [data.G @ self.u[t] <= data.g for t in range(N)]
        if data.rho is not None:  # the local tube around the reference (docs/theory.md §6.6)
            cons += [cp.abs(x[t] - self.r[t]) <= data.rho for t in range(N + 1)]
        cost = cp.sum_squares(x[:N] - self.r[:N]) + cp.sum_squares(self.u - self.nu)
        self.problem = cp.Problem(cp.Minimize(cost), cons)

    def solve(self, x0: np.ndarray, r: np.ndarray, nu: np.ndarray) -> tuple[str, np.ndarray | None, float, float]:
        """(status, inputs or None, optimal cost, seconds)."""
        import cvxpy as cp

        self.x0.value, self.r.value, self.nu.value = x0, r, nu
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.problem.solve(solver=cp.CLARABEL, warm_start=False)
        except (cp.SolverError, ValueError) as exc:
            return f"error: {exc}"[:80], None, float("nan"), time.perf_counter() - t0
        dt = time.perf_counter() - t0
        st = str(self.problem.status)
        if st != cp.OPTIMAL or self.u.value is None:
            return st, None, float("nan"), dt
        return st, np.asarray(self.u.value), float(self.problem.value), dt


class DirectTracking:
    """:class:`TrackingProblem` with the states eliminated, posed directly for Clarabel
    (≈ 1 ms a solve instead of ≈ 8 ms through cvxpy's canonicalisation; tested to give the
    same plans).  x = P_x·x(0) + P_u·u, so the problem is a QP in u alone: the cost
    ‖P_u' u + P_x' x(0) − r'‖² + ‖u − ν‖² over t < N, the inputs G u(t) ≤ (1 − margin)·g and
    the terminal equality x(N) = r(N).  Any status other than solved or infeasible hands
    the solve to the cvxpy formulation (margin 0 only)."""

    def __init__(self, data: CorrectedData, margin: float = 0.0) -> None:
        import scipy.sparse as sp

        from protocols.dmpc import clarabel_solve

        self._solve = clarabel_solve
        N, n, m = data.horizon, data.A.shape[0], data.B.shape[1]
        self.data, self.N, self.n, self.m, self.margin = data, N, n, m, margin
        powers = [np.eye(n)]
        for _ in range(N):
            powers.append(data.A @ powers[-1])
        self.Px = np.vstack(powers)  # x(t) = A^t x(0) + Σ_τ A^(t−1−τ) B u(τ)
        Pu = np.zeros(((N + 1) * n, N * m))
        for t in range(1, N + 1):
            for tau in range(t):
                Pu[t * n : (t + 1) * n, tau * m : (tau + 1) * m] = powers[t - 1 - tau] @ data.B
        self.Pu, self.Pt, self.PuN = Pu, Pu[: N * n], Pu[N * n :]
        self.P = sp.csc_matrix(sp.triu(2.0 * (self.Pt.T @ self.Pt + np.eye(N * m))))
        rows = [self.PuN, np.kron(np.eye(N), data.G)]
        if data.rho is not None:  # the local tube for t = 1..N: ±(x(t) − r(t)) ≤ ρ
            rows += [Pu[n:], -Pu[n:]]
        self.A = sp.csc_matrix(np.vstack(rows))
        self.b_ineq = np.tile((1.0 - margin) * data.g, N)
        self._fallback: TrackingProblem | None = None

    def solve(self, x0: np.ndarray, r: np.ndarray, nu: np.ndarray) -> tuple[str, np.ndarray | None, float, float]:
        """As :meth:`TrackingProblem.solve`: (status, inputs or None, optimal cost, seconds)."""
        import clarabel

        N, n = self.N, self.n
        t0 = time.perf_counter()
        free = self.Px @ x0
        q = 2.0 * (self.Pt.T @ (free[: N * n] - r[:N].ravel()) - nu.ravel())
        b = np.concatenate([r[N] - free[N * n :], self.b_ineq])
        ineq = self.b_ineq.size
        rho = self.data.rho
        if rho is not None:
            tube = np.tile((1.0 - self.margin) * rho, N)
            if np.any(np.abs(x0 - r[0]) > (1.0 - self.margin) * rho):
                return "infeasible", None, float("nan"), time.perf_counter() - t0  # x(0) is outside the tube
            off = r[1:].ravel() - free[n:]
            b = np.concatenate([b, tube + off, tube - off])
            ineq += 2 * tube.size
        cones = [clarabel.ZeroConeT(n), clarabel.NonnegativeConeT(ineq)]
        status, z = self._solve(self.P, q, self.A, b, cones)
        if status not in ("optimal", "infeasible") and self.margin == 0.0:
            if self._fallback is None:
                self._fallback = TrackingProblem(self.data)
            return self._fallback.solve(x0, r, nu)
        dt = time.perf_counter() - t0
        if z is None:
            return status, None, float("nan"), dt
        x = free + self.Pu @ z
        cost = float(np.sum((x[: N * n] - r[:N].ravel()) ** 2) + np.sum((z - nu.ravel()) ** 2))
        return status, z.reshape(N, self.m), cost, dt


@dataclass
class TubeTracking:
    """Agent i's problem Pʷ_i(k) of docs/theory.md §6.8, posed directly for Clarabel: the
    nominal start z(0) = x(0) − e with e = Eω, ω_i ∈ W (so x(0) − z(0) ∈ Z), nominal
    inputs v(t) with Gv ≤ ḡ, z(N) = r(N).  The variables are (v, e, ω): the cost sees v and
    e only (z = P_x(x(0) − e) + P_u v), ω enters sparse linear rows, so the solve stays
    small whatever the number s of terms of Z."""

    def __init__(self, data: CorrectedData, margin: float = 0.0) -> None:
        import scipy.sparse as sp

        from protocols.dmpc import clarabel_solve

        assert data.tube is not None
        self._solve = clarabel_solve
        self.margin = margin
        self.last_omega: np.ndarray | None = None
        """ω of the last solve (s × n): x(0) − z(0) = Eω, every ω_t ∈ W."""
        tube = data.tube
        N, n, m = data.horizon, data.A.shape[0], data.B.shape[1]
        s = tube.terms
        self.data, self.N, self.n, self.m, self.s = data, N, n, m, s
        base = DirectTracking(data)
        self.Px, self.Pu = base.Px, base.Pu
        Mt = np.hstack([base.Pt, -base.Px[: N * n]])  # (v, e) ↦ nominal states at t < N
        sel = np.hstack([np.eye(N * m), np.zeros((N * m, n))])
        self.Mt, self.sel = Mt, sel
        H = 2.0 * (Mt.T @ Mt + sel.T @ sel)
        self.P = sp.csc_matrix(sp.triu(sp.block_diag([sp.csc_matrix(H), sp.eye(s * n) * 1e-9])))
        AN = base.Px[N * n :]
        G = data.G
        rows = [
            sp.hstack([sp.csc_matrix(base.PuN), sp.csc_matrix(-AN), sp.csc_matrix((n, s * n))]),  # z(N) = r(N)
            sp.hstack([sp.csc_matrix((n, N * m)), sp.eye(n), sp.csc_matrix(-tube.E)]),  # e = Eω
            sp.hstack([sp.kron(sp.eye(N), sp.csc_matrix(G)), sp.csc_matrix((N * G.shape[0], n + s * n))]),
            sp.hstack([sp.csc_matrix((s * tube.F.shape[0], N * m + n)), sp.kron(sp.eye(s), sp.csc_matrix(tube.F))]),
        ]
        if data.rho is not None:  # the nominal tube ±(z(t) − r(t)) ≤ ρ − ẑ, t = 0..N (Theorem R_w,s)
            Z = sp.csc_matrix(np.hstack([base.Pu, -base.Px, np.zeros(((N + 1) * n, s * n))]))
            rows += [Z, -Z]
        self.A = sp.csc_matrix(sp.vstack(rows))
        self.b_ineq = (1.0 - margin) * np.concatenate([np.tile(data.g, N), np.tile(tube.f, s)])
        self.tube_rows = 0 if data.rho is None else 2 * (N + 1) * n

    def solve(
        self, x0: np.ndarray, r: np.ndarray, nu: np.ndarray
    ) -> tuple[str, np.ndarray | None, np.ndarray | None, float, float]:
        """(status, nominal inputs or None, nominal start or None, optimal cost, seconds)."""
        import clarabel

        N, n, m, s = self.N, self.n, self.m, self.s
        t0 = time.perf_counter()
        free = self.Px @ x0
        c = free[: N * n] - r[:N].ravel()
        q = np.concatenate([2.0 * (self.Mt.T @ c - self.sel.T @ nu.ravel()), np.zeros(s * n)])
        b = np.concatenate([r[N] - free[N * n :], np.zeros(n), self.b_ineq])
        if self.tube_rows:
            assert self.data.rho is not None
            rad = (1.0 - self.margin) * np.tile(self.data.rho, N + 1)
            off = r.ravel() - free
            b = np.concatenate([b, rad + off, rad - off])
        cones = [clarabel.ZeroConeT(2 * n), clarabel.NonnegativeConeT(self.b_ineq.size + self.tube_rows)]
        status, y = self._solve(self.P, q, self.A, b, cones)
        dt = time.perf_counter() - t0
        if y is None:
            return status, None, None, float("nan"), dt
        v, e = y[: N * m], y[N * m : N * m + n]
        self.last_omega = y[N * m + n :].reshape(s, n)
        ve = y[: N * m + n]
        cost = float(np.sum((self.Mt @ ve + c) ** 2) + np.sum((v - nu.ravel()) ** 2))
        return status, v.reshape(N, m), x0 - e, cost, dt


@dataclass
class CorrectedTrajectory:
    """A simulated run; ``states[k]`` is x(k) (M × n)."""

    states: list[np.ndarray] = field(default_factory=list)
    inputs: list[np.ndarray] = field(default_factory=list)
    feasible: list[np.ndarray] = field(default_factory=list)
    status: list[list[str]] = field(default_factory=list)
    tracking: list[np.ndarray] = field(default_factory=list)  # ‖x_i(k) − r_i(k)‖² per agent
    cost: list[np.ndarray] = field(default_factory=list)  # optimal local costs J_i*(k)
    input_slack: list[np.ndarray] = field(default_factory=list)
    disagreement: list[float] = field(default_factory=list)
    lyapunov: list[float] = field(default_factory=list)
    messages: list[int] = field(default_factory=list)
    solve_time: list[float] = field(default_factory=list)
    reference_spread: list[float] = field(default_factory=list)  # max_(i,j) ‖r_i(k) − r_j(k)‖∞
    tube_error: list[float] = field(default_factory=list)  # max_i ‖x_i(k) − z_i*(k|k)‖∞ (disturbed runs)

    def summary(self) -> dict[str, Any]:
        """Cross-check summary (the keys the thesis' variant reports, where they apply)."""
        k = len(self.inputs)
        if not k:
            return {"steps": 0}
        return {
            "steps": k,
            "infeasible_steps": [t for t in range(k) if not self.feasible[t].all()],
            "infeasible_agent_steps": int(sum(int((~f).sum()) for f in self.feasible)),
            "fallback_agent_steps": int(sum(int((~f).sum()) for f in self.feasible)),
            "min_input_slack": float(min(s.min() for s in self.input_slack)),
            "max_abs_u": float(max(np.abs(u).max() for u in self.inputs)),
            "messages_per_step": int(self.messages[-1]),
            "initial_messages": 0,
            "mean_solve_ms_per_agent": float(1000 * np.mean(self.solve_time)),
            "disagreement": self.disagreement,
            "lyapunov": self.lyapunov,
            "max_abs_u_per_step": [float(np.abs(u).max()) for u in self.inputs],
            "max_tracking_per_step": [float(t.max()) for t in self.tracking],
            "final_disagreement": self.disagreement[-1],
            "states": series(self.states),
            "inputs": series(self.inputs),
            "messages": self.messages,
            "feasible": series([f.astype(float) for f in self.feasible]),
            "reference_spread": self.reference_spread,
            **({"max_tube_error": float(max(self.tube_error))} if self.tube_error else {}),
        }


def _diagnostics(data: CorrectedData, X: np.ndarray) -> tuple[float, float]:
    """‖Πx‖₂ and V(x) = xᵀ(L⊗S2)x, by edge sums (no Mn × Mn matrix)."""
    from protocols.dmpc import graph_ops

    ops = graph_ops(data.neighbours)
    return ops.disagreement(X), ops.lyapunov(X, data.S2)


def simulate_corrected(
    data: CorrectedData,
    x0: np.ndarray,
    r: np.ndarray,
    nu: np.ndarray,
    *,
    steps: int,
    control: StepControl | None = None,
    neighbours_at: Callable[[int, np.ndarray], Sequence[Sequence[int]]] | None = None,
    disturbance: Disturbance | None = None,
    fleet: Callable[[int, np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> CorrectedTrajectory:
    """Run the corrected scheme for ``steps`` steps.

    ``r`` (M × (N+1) × n) and ``nu`` (M × N × m) are every agent's reference stretch at
    k = 0, as the certificate computed them (exactly, then rounded to floats).
    ``neighbours_at(k, ends)``: the neighbour lists of the network at step k (a failure
    schedule; ``ends`` the M × n reference points r_i(k+N) about to be extended, for an
    adversary); each reference extension then uses the links up when it is computed.
    With a local tube (``data.tube``, disturbed agents) every agent solves Pʷ_i(k) instead,
    applies u_i = v_i(k|k) + K_e(x_i − z_i(k|k)) and is disturbed by ``disturbance`` (the
    tracking error recorded is then the nominal one, ‖z_i*(k|k) − r_i(k)‖²).  ``fleet(k, X,
    U)``: the agents' model errors (Theorem H, :mod:`protocols.fleets`), added to the step."""
    M, N = data.agents, data.horizon
    X = np.array(x0, dtype=float).reshape(M, -1)
    R = [np.array(r[i], dtype=float) for i in range(M)]
    NU = [np.array(nu[i], dtype=float) for i in range(M)]
    tube = data.tube
    prob = DirectTracking(data)
    tprob = TubeTracking(data) if tube is not None else None
    g_true = data.g if tube is None else tube.g
    traj = CorrectedTrajectory()
    scale = float(np.abs(g_true).max())
    for k in range(steps):
        if control is not None and not control.proceed(k, steps):
            break
        traj.states.append(X.copy())
        dis, V = _diagnostics(data, X)
        traj.disagreement.append(dis)
        traj.lyapunov.append(V)
        ends = np.array([R[i][0] for i in range(M)])
        traj.reference_spread.append(float((ends.max(axis=0) - ends.min(axis=0)).max()))
        U = np.zeros((M, data.B.shape[1]))
        errs = np.zeros_like(X)
        feas = np.ones(M, dtype=bool)
        stat, track, cost, times = [], np.zeros(M), np.full(M, np.nan), []
        for i in range(M):
            track[i] = float(np.sum((X[i] - R[i][0]) ** 2))
            z0 = None
            if tprob is not None:
                st, u, z0, J, dt = tprob.solve(X[i], R[i], NU[i])
            else:
                st, u, J, dt = prob.solve(X[i], R[i], NU[i])
            times.append(dt)
            stat.append(st)
            if u is None:
                feas[i] = False
                lo, hi = _box(replace(data, g=g_true))
                U[i] = np.clip(NU[i][0], lo, hi) if lo is not None else 0.0
            else:
                U[i] = u[0]
                cost[i] = J
                if z0 is not None and tube is not None:  # the tube's feedback on the nominal start
                    errs[i] = X[i] - z0
                    U[i] = u[0] + tube.K_e @ errs[i]
                    track[i] = float(np.sum((z0 - R[i][0]) ** 2))
        traj.inputs.append(U)
        traj.feasible.append(feas)
        traj.status.append(stat)
        traj.tracking.append(track)
        traj.cost.append(cost)
        traj.input_slack.append(np.array([float((g_true - data.G @ U[i]).min()) / scale for i in range(M)]))
        traj.solve_time.append(float(np.mean(times)))
        if tube is not None:
            traj.tube_error.append(float(np.abs(errs).max()))
        Xk = X
        X = X @ data.A.T + U @ data.B.T
        if fleet is not None:
            X = X + fleet(k, Xk, U)
        if disturbance is not None:
            X = X + disturbance(k, X, errs)
        # one broadcast round: r_j(k+N) to every neighbour, then the next reference point
        nbrs = data.neighbours if neighbours_at is None else neighbours_at(k, np.array([R[i][N] for i in range(M)]))
        inbox = [[R[j][N] for j in nbrs[i]] for i in range(M)]
        new_R, new_NU = [], []
        for i in range(M):
            z = len(inbox[i]) * R[i][N] - (np.sum(inbox[i], axis=0) if inbox[i] else 0.0)
            nu_N = data.K @ z
            r_next = data.A @ R[i][N] + data.B @ nu_N
            new_R.append(np.vstack([R[i][1:], r_next]))
            new_NU.append(np.vstack([NU[i][1:], nu_N]))
        R, NU = new_R, new_NU
        traj.messages.append(sum(len(v) for v in nbrs))
    traj.states.append(X.copy())
    return traj


def _box(data: CorrectedData) -> tuple[np.ndarray | None, np.ndarray | None]:
    m = data.B.shape[1]
    G = data.G
    if G.shape[0] == 2 * m and np.array_equal(G[:m], np.eye(m)) and np.array_equal(G[m:], -np.eye(m)):
        return -data.g[m:], data.g[:m]
    return None, None
