"""Simulation of the linear protocol and of Algorithm 1 (thesis Chapter 2; docs/theory.md §5, §8).

Simulation only: nothing here certifies.  The MPC problem (Problem 2) is built once with
cvxpy Parameters (the measured state) and re-solved with Clarabel at every step.  An
infeasible or failed solve is recorded, never hidden; the documented fallback is the
candidate of the recursive-feasibility argument — the previous plan shifted by one step
with a zero appended — or c = 0 when there is no previous plan.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from protocols.control import StepControl

BOUND_TOLERANCE = 1e-6
"""Relative margin within which a simulated value still counts as inside a certified bound
(solver tolerances are ~1e-8 to 1e-9)."""

__all__ = [
    "series",
    "TerminalConstraint",
    "PolytopeTerminal",
    "EllipsoidTerminal",
    "BOUND_TOLERANCE",
    "TubeProblemData",
    "StepRecord",
    "Trajectory",
    "TubeMPC",
    "simulate",
    "simulate_linear",
]


class TerminalConstraint:
    """The terminal constraint x(N|k) ∈ X_f in Problem 2: one per terminal-set kind.

    A kind gives the constraint it adds to the QP (:meth:`constraints`, on the cvxpy
    expression of x(N|k)) and the same test on a float state (:meth:`holds`); the
    simulator asks only these two."""

    def constraints(self, x: Any, agents: int, n: int) -> list[Any]:
        """cvxpy constraints on the predicted terminal state ``x`` (stacked, Mn)."""
        raise NotImplementedError

    def holds(self, x: np.ndarray, agents: int, n: int) -> bool:
        """Whether the float state ``x`` lies in X_f."""
        raise NotImplementedError


@dataclass(frozen=True)
class PolytopeTerminal(TerminalConstraint):
    """X_f = {x : F T x ≤ f} with T the map to disagreement coordinates."""

    F: np.ndarray
    f: np.ndarray
    T: np.ndarray

    def constraints(self, x: Any, agents: int, n: int) -> list[Any]:
        return [self.F @ (self.T @ x) <= self.f]

    def holds(self, x: np.ndarray, agents: int, n: int) -> bool:
        return bool(np.all(self.F @ (self.T @ x) <= self.f))


@dataclass(frozen=True)
class EllipsoidTerminal(TerminalConstraint):
    """X_f = {x : (Πx)ᵀ(I⊗P)(Πx) ≤ α}, Π the projection on the disagreement subspace."""

    P: np.ndarray
    alpha: float

    def constraints(self, x: Any, agents: int, n: int) -> list[Any]:
        # one second-order cone: ‖(I⊗R)ᵀΠx‖ ≤ √α with P = RRᵀ
        import cvxpy as cp
        import scipy.sparse as sp

        R = np.linalg.cholesky((self.P + self.P.T) / 2)
        mean = sp.kron(np.ones((1, agents)) / agents, np.eye(n), format="csr")  # x ↦ x̄
        spread = sp.kron(np.ones((agents, 1)), np.eye(n), format="csr")  # x̄ ↦ 1⊗x̄
        dev = x - spread @ (mean @ x)  # Πx without an Mn × Mn matrix
        return [cp.norm(sp.kron(sp.identity(agents), R.T, format="csr") @ dev) <= np.sqrt(self.alpha)]

    def holds(self, x: np.ndarray, agents: int, n: int) -> bool:
        X = x.reshape(agents, n)
        dev = X - X.mean(axis=0)  # Πx, agent by agent
        return float(np.einsum("ia,ab,ib->", dev, self.P, dev)) <= self.alpha


@dataclass(frozen=True)
class TubeProblemData:
    """Float data of Problem 2 (from the exact model).  Φ, I⊗B, L⊗K and the stacked input
    rows are scipy sparse matrices (O(|E|) entries; dense ones also work)."""

    Phi: Any  # Mn × Mn, I⊗A + L⊗BK
    Bbig: Any  # Mn × Mm, I ⊗ B
    LK: Any  # Mm × Mn, L ⊗ K
    G: Any  # rows of U (stacked over agents)
    g: np.ndarray
    tightened: np.ndarray  # (N+1) × rows: g − σ_t
    terminal: TerminalConstraint  # the terminal set's kind and data
    horizon: int
    agents: int
    n: int
    state_rows: Any = None  # (E⊗H): the relative state rows of the constrained pairs, or None
    state_bounds: np.ndarray | None = None  # (N+1) × rows: h − τ_t (row t = 0 is the bound itself)


@dataclass
class StepRecord:
    """One closed-loop step."""

    feasible: bool
    status: str
    u: np.ndarray
    c: np.ndarray
    input_slack: float  # min_r (g_r − G_r u), negative = a bound is violated
    disagreement: float  # max_{a,b} ‖x_a − x_b‖∞ before the step
    solve_time: float
    state_slack: float | None = None  # min over the relative state rows of h − (E⊗H)x, before the step


@dataclass
class Trajectory:
    """A simulated run."""

    family: str
    states: list[np.ndarray] = field(default_factory=list)
    steps: list[StepRecord] = field(default_factory=list)

    def summary(self, bound: float | None) -> dict[str, object]:
        """Per-family cross-check summary (docs/theory.md §8)."""
        k = len(self.steps)
        tail = self.steps[int(0.8 * k) :] if k else []
        dis = [s.disagreement for s in self.steps]
        worst = min(self.steps, key=lambda s: s.input_slack) if self.steps else None
        return {
            "family": self.family,
            "steps": k,
            "infeasible_steps": [i for i, s in enumerate(self.steps) if not s.feasible],
            "min_input_slack": float(worst.input_slack) if worst else None,
            "max_abs_u": float(max(np.abs(s.u).max() for s in self.steps)) if self.steps else None,
            "final_c_norm": float(np.linalg.norm(self.steps[-1].c)) if self.steps else None,
            "min_state_slack": (
                float(min(s.state_slack for s in self.steps if s.state_slack is not None))
                if any(s.state_slack is not None for s in self.steps)
                else None
            ),
            "tail_disagreement": float(max(s.disagreement for s in tail)) if tail else None,
            "disagreement_bound": bound,
            # a tight bound is attained by vertex/adversarial disturbances; the QP solver's c is
            # ~1e-9 rather than 0, which adds ~1e-9/(1 − ρ): compare with a 1e-6 relative margin
            "tail_within_bound": (bound is None) or all(s.disagreement <= bound * (1 + BOUND_TOLERANCE) for s in tail),
            "mean_solve_ms": float(1000 * np.mean([s.solve_time for s in self.steps])) if self.steps else None,
            "disagreement": [float(v) for v in dis],
            "c_norm": [float(np.linalg.norm(s.c)) for s in self.steps],
            "max_abs_u_per_step": [float(np.abs(s.u).max()) for s in self.steps],
            "states": series(self.states),
            "inputs": series([s.u for s in self.steps]),
        }


SERIES_LIMIT = 20000
"""Most floats a per-step series may hold in a bundle (larger runs keep only summaries)."""


def series(arrays: list[np.ndarray], limit: int = SERIES_LIMIT) -> list[list[float]] | None:
    """Per-step vectors, rounded to 6 significant digits, for reports; ``None`` if too large."""
    if not arrays or sum(int(np.size(a)) for a in arrays) > limit:
        return None
    return [[float(f"{v:.6g}") for v in np.ravel(a)] for a in arrays]


def _disagreement(x: np.ndarray, agents: int, n: int) -> float:
    X = x.reshape(agents, n)
    return float((X.max(axis=0) - X.min(axis=0)).max())


class TubeMPC:
    """Problem 2 as a parametrised cvxpy problem, built once."""

    def __init__(self, d: TubeProblemData) -> None:
        import cvxpy as cp

        self.d = d
        N, Mm = d.horizon, d.Bbig.shape[1]
        self.x0 = cp.Parameter(d.Phi.shape[0])
        self.c = cp.Variable((N, Mm))
        cons = []
        x = self.x0
        for t in range(N):
            u = d.LK @ x + self.c[t]
            cons.append(d.G @ u <= d.tightened[t])
            if d.state_rows is not None and d.state_bounds is not None:
                cons.append(d.state_rows @ x <= d.state_bounds[t])
            x = d.Phi @ x + d.Bbig @ self.c[t]
        cons += d.terminal.constraints(x, d.agents, d.n)
        self.problem = cp.Problem(cp.Minimize(cp.sum_squares(self.c)), cons)
        self._cp = cp

    def zero_is_feasible(self, x: np.ndarray) -> bool:
        """Whether c = 0 (the linear protocol over the horizon) meets every constraint of
        Problem 2 from x.  The cost is ‖c‖², so then c = 0 is the unique optimum and no
        solve is needed: on big graphs the QP's cone couples every agent (a dense KKT
        factor: 230 s a step at M = 100, N = 40), while this is N matrix-vector products."""
        d = self.d
        for t in range(d.horizon):
            if np.any(d.G @ (d.LK @ x) > d.tightened[t]):
                return False
            if d.state_rows is not None and d.state_bounds is not None and np.any(d.state_rows @ x > d.state_bounds[t]):
                return False
            x = d.Phi @ x
        return d.terminal.holds(x, d.agents, d.n)

    def solve(self, x: np.ndarray) -> tuple[np.ndarray | None, str, float]:
        """Optimal c-sequence (N × Mm) or None, the status, and Clarabel's solve time."""
        if self.zero_is_feasible(x):
            return np.zeros((self.d.horizon, self.d.Bbig.shape[1])), "optimal", 0.0
        self.x0.value = x
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.problem.solve(solver=self._cp.CLARABEL)
        except self._cp.error.SolverError as exc:
            return None, f"solver error: {exc}", 0.0
        status = str(self.problem.status)
        st = self.problem.solver_stats.solve_time or 0.0
        if status != self._cp.OPTIMAL or self.c.value is None:
            return None, status, st
        return np.asarray(self.c.value), status, st


def simulate(
    d: TubeProblemData,
    x0: np.ndarray,
    disturbance: object,
    *,
    steps: int,
    family: str,
    mpc: TubeMPC | None = None,
    control: StepControl | None = None,
    plant_at: Callable[[int, np.ndarray, np.ndarray], tuple[Any, Any]] | None = None,
    fleet: Callable[[int, np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> Trajectory:
    """Algorithm 1 in closed loop with x⁺ = Φx + (I⊗B)c + w (``control``: progress, and a
    stop before any step, keeping the steps run).

    ``plant_at(k, Πx, c)``: the (Φ_σ, L_σ⊗K) of the network at step k (a failure schedule):
    the controller plans with the scenario's graph, the feedback and the plant run on the
    links that are up, u = (L_σ⊗K)x + c and x⁺ = Φ_σx + (I⊗B)c + w.

    ``fleet(k, X, U)``: the agents' model errors ΔA_i x_i + ΔB_i u_i (M × n; Theorem H,
    :mod:`protocols.fleets`), added to the step: the plant runs the true models, the
    controller the nominal one."""
    mpc = mpc or TubeMPC(d)
    traj = Trajectory(family)
    x = np.array(x0, dtype=float)
    dev = _project(d, x)  # the disagreement part, propagated on its own: ΠΦ = ΦΠ
    prev: np.ndarray | None = None
    for k in range(steps):
        if control is not None and not control.proceed(k, steps):
            break
        traj.states.append(x.copy())
        t0 = time.perf_counter()
        # Problem 2 depends on x only through Πx ((L⊗K) and T vanish on the consensus
        # subspace); solving it at Πx avoids cancelling a large agreed part (unstable A)
        plan, status, _st = mpc.solve(dev)
        elapsed = time.perf_counter() - t0
        feasible = plan is not None
        if plan is None:
            plan = (
                np.vstack([prev[1:], np.zeros((1, prev.shape[1]))])
                if prev is not None
                else np.zeros((d.horizon, d.Bbig.shape[1]))
            )
        c = plan[0]
        Phi, LK = (d.Phi, d.LK) if plant_at is None else plant_at(k, dev, c)
        u = LK @ dev + c
        slack = float((d.g - d.G @ u).min())
        traj.steps.append(
            StepRecord(feasible, status, u, c, slack, _disagreement(dev, d.agents, d.n), elapsed, _state_slack(d, dev))
        )
        w = disturbance(k, dev)  # type: ignore[operator]  # the rows it reads vanish on C
        if fleet is not None:
            w = w + fleet(k, x.reshape(d.agents, d.n), u.reshape(d.agents, -1)).ravel()
        x = Phi @ x + d.Bbig @ c + w
        # projected again every step: a rounding error along the consensus subspace would
        # otherwise grow with an unstable A (2.47^88 · 1e-17 ≈ 1e17 was seen) and swamp Πx
        dev = _project(d, Phi @ dev + d.Bbig @ c + w)
        prev = plan
    return traj


def _state_slack(d: TubeProblemData, x: np.ndarray) -> float | None:
    """min over the relative state rows of h − (E⊗H)x (the untightened bound), or None."""
    if d.state_rows is None or d.state_bounds is None:
        return None
    return float((d.state_bounds[0] - d.state_rows @ x).min())


def _project(d: TubeProblemData, x: np.ndarray) -> np.ndarray:
    """Πx = ((I − 11ᵀ/M) ⊗ I_n)x: every agent's deviation from the average (no Mn × Mn
    matrix)."""
    X = np.asarray(x).reshape(d.agents, d.n)
    return (X - X.mean(axis=0)).reshape(-1)


def simulate_linear(d: TubeProblemData, x0: np.ndarray, disturbance: object, *, steps: int, family: str) -> Trajectory:
    """The linear protocol u = (L⊗K)x (no constraints enforced), for comparison."""
    traj = Trajectory(family)
    x = np.array(x0, dtype=float)
    dev = _project(d, x)
    for k in range(steps):
        traj.states.append(x.copy())
        u = d.LK @ dev
        c = np.zeros(d.Bbig.shape[1])
        traj.steps.append(
            StepRecord(
                True,
                "linear",
                u,
                c,
                float((d.g - d.G @ u).min()),
                _disagreement(dev, d.agents, d.n),
                0.0,
                _state_slack(d, dev),
            )
        )
        w = disturbance(k, dev)  # type: ignore[operator]  # the rows it reads vanish on C
        x = d.Phi @ x + w
        dev = _project(d, d.Phi @ dev + w)  # re-projected every step (see simulate)
    return traj
