"""Initial feasibility of the tube scheme's Problem 2: a float plan, checked exactly.

The float problem is sparse (states as variables, x_{t+1} = Φx_t + (I⊗B)c_t, one row per
input bound), solved with Clarabel through cvxpy at the disagreement part Πx0 (the
constraints only see it).  Its bounds are shrunk by a small margin so that rounding the
plan to short rationals keeps it feasible; the rational plan is then simulated exactly
from x0 (:mod:`certify.trusted.tube.plan`) and kept only if every input bound and the
terminal condition hold exactly.  For a polytopic terminal set an infeasible problem
gets a Farkas certificate from the exact LP (small problems only).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Protocol

import numpy as np

from certify.analysis.conic import solve_conic
from certify.analysis.graph import sparse_laplacian
from certify.trusted.core.exact import Matrix, rationalise
from certify.trusted.core.scenario import Scenario
from certify.trusted.tube.plan import input_slack, simulate_plan
from certify.trusted.tube.states import state_rows, state_slack

__all__ = ["Plan", "TerminalForm", "find_plan", "closest_terminal_state", "float_state_rows", "MARGINS"]

MARGINS = (1e-3, 1e-6, 3e-2)
SPARSE_MEAN_AGENTS = 64
"""Relative shrinking of the bounds tried by the float search, in order."""


@dataclass(frozen=True)
class Plan:
    """An exactly admissible rational plan c[t][i] and its smallest input slack."""

    c: list[list[tuple[Fraction, ...]]]
    slack: Fraction
    status: str


class TerminalForm(Protocol):
    """What the plan search needs of a terminal-set kind (:class:`certify.tube.terminals.TerminalKind`)."""

    def holds(self, s: Scenario, x_N: list[tuple[Fraction, ...]], data: dict[str, Any]) -> bool: ...

    def qp_constraint(self, s: Scenario, X_N: Any, mean_N: Any, data: dict[str, Any], mu: float) -> Any: ...


def _input_problem(s: Scenario, K: Matrix, bounds: Callable[[int], list[Fraction]], mu: float) -> tuple[Any, Any, list[Any]]:
    """The float variables X (disagreement states, t = 0..N) and C (corrections) of
    Problem 2 at Πx0, with its dynamics and its input rows, the bounds shrunk by
    ``mu``·max|ū_t| (no terminal constraint)."""
    import cvxpy as cp
    import scipy.sparse as sp

    M, n, m, N = s.agents, s.n, s.m, s.horizon
    Phi, LK, Bbig = _sparse_model(s, K)
    G = sp.kron(sp.identity(M), np.array(s.u_H, dtype=float)).tocsr()
    x0 = np.array([float(v) for row in s.x0 for v in row])
    x0d = x0 - np.tile(x0.reshape(M, n).mean(axis=0), M)
    X = cp.Variable((N + 1, M * n))
    C = cp.Variable((N, M * m))
    cons = [X[0] == x0d]
    for t in range(N):
        ub = np.array([float(v) for v in bounds(t)])
        cons.append(X[t + 1] == Phi @ X[t] + Bbig @ C[t])
        cons.append(G @ (LK @ X[t] + C[t]) <= ub - mu * np.abs(ub).max())
    return X, C, cons


def float_state_rows(s: Scenario) -> tuple[Any, np.ndarray]:
    """The relative state rows E⊗H as a sparse float matrix over the stacked states, and
    their bounds h_r (one per pair and row of H, in :func:`state_rows` order)."""
    import scipy.sparse as sp

    assert s.relative is not None
    rows = state_rows(s)
    n = s.n
    data, ri, ci = [], [], []
    for k, (i, j, r) in enumerate(rows):
        for c in range(n):
            v = float(s.relative.H[r][c])
            if v:
                data += [v, -v]
                ri += [k, k]
                ci += [i * n + c, j * n + c]
    EH = sp.csr_matrix((data, (ri, ci)), shape=(len(rows), s.agents * n))
    return EH, np.array([float(s.relative.h[r]) for _i, _j, r in rows])


def _state_rows(s: Scenario, X: Any, tau: list[list[Fraction]], mu: float) -> list[Any]:
    """Problem 2's relative state rows, (E⊗H)x(t) ≤ 1⊗h − τ_t for t = 0..N−1, the bounds
    shrunk by ``mu``·max h (X holds the disagreement states; the rows see only them)."""
    assert s.relative is not None
    EH, h = float_state_rows(s)
    cut = mu * float(max(s.relative.h))
    return [EH @ X[t] <= h - np.array([float(v) for v in tau[t]]) - cut for t in range(s.horizon)]


def _entry(v: float, digits: int) -> Fraction:
    """A plan entry rounded to ``digits`` significant digits; below 10⁻⁶⁰ it is 0, so that
    every entry fits the checker's format limit (the plan is checked exactly either way)."""
    return Fraction(0) if abs(v) < 1e-60 else rationalise(v, digits=digits)


def _sparse_model(s: Scenario, K: Matrix) -> tuple[Any, Any, Any]:
    import scipy.sparse as sp

    g = s.graph
    L = sparse_laplacian(g).tocsr()
    A = np.array(s.A, dtype=float)
    B = np.array(s.B, dtype=float)
    Kf = np.array(K, dtype=float)
    eye = sp.identity(g.agents, format="csr")
    Phi = sp.kron(eye, A) + sp.kron(L, B @ Kf)
    LK = sp.kron(L, Kf)
    Bbig = sp.kron(eye, B)
    return Phi.tocsr(), LK.tocsr(), Bbig.tocsr()


def find_plan(
    s: Scenario,
    K: Matrix,
    bounds: Callable[[int], list[Fraction]],
    terminal: dict[str, Any],
    kind: TerminalForm,
    *,
    progress: Callable[[str], None] | None = None,
    state_tau: list[list[Fraction]] | None = None,
) -> Plan | str:
    """An exactly admissible plan, or why none was found (``state_tau``: the tightening of a
    relative state bound, whose rows the plan then keeps for t = 0..N−1)."""
    import cvxpy as cp

    say = progress or (lambda _m: None)
    M, n, m, N = s.agents, s.n, s.m, s.horizon
    # the linear protocol itself (c = 0) first: when it is admissible no search is needed, and
    # the centralised QP, whose KKT factor fills in on expander graphs, is never built
    zero = [[tuple(Fraction(0) for _ in range(m)) for _ in range(M)] for _ in range(N)]

    def states_ok(xs: Any) -> bool:
        return state_tau is None or state_slack(s, xs, state_tau) >= 0

    xs, us = simulate_plan(s, K, zero)
    slack = input_slack(s, us, bounds)
    if slack >= 0 and states_ok(xs) and kind.holds(s, xs[N], terminal):
        return Plan(zero, slack, "the linear protocol (c = 0) is admissible")
    last = "not solved"
    for mu in MARGINS:
        X, C, cons = _input_problem(s, K, bounds, mu)
        if state_tau is not None:
            cons += _state_rows(s, X, state_tau, mu)
        # beyond a few dozen agents the mean at N is its own variable, so that x − 1⊗mean is
        # sparse (the mean written inside every row couples all M agents in each of them and
        # the KKT factor fills in); small problems keep the direct form, which Clarabel
        # solves more accurately
        mean_expr = cp.sum(cp.reshape(X[N], (M, n), order="C"), axis=0) / M
        if M > SPARSE_MEAN_AGENTS:
            mean_N = cp.Variable(n)
            cons.append(mean_N == mean_expr)
        else:
            mean_N = mean_expr
        cons.append(kind.qp_constraint(s, X[N], mean_N, terminal, mu))
        prob = cp.Problem(cp.Minimize(cp.sum_squares(C)), cons)
        say(f"initial feasibility: Problem 2 ({N}·{M * m} corrections, margin {mu:g})")
        last = solve_conic(prob)
        if last.startswith("solver error"):
            continue
        if prob.status != cp.OPTIMAL or C.value is None:
            if prob.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE) and mu <= min(MARGINS):
                break  # infeasible with the least shrinking: a larger one cannot help
            continue  # infeasible with shrunk bounds says nothing of the exact problem
        cf = np.asarray(C.value)
        for digits in (12, 15):
            c = [[tuple(_entry(float(v), digits) for v in cf[t, i * m : (i + 1) * m]) for i in range(M)] for t in range(N)]
            xs, us = simulate_plan(s, K, c)
            slack = input_slack(s, us, bounds)
            if slack >= 0 and states_ok(xs) and kind.holds(s, xs[N], terminal):
                return Plan(c, slack, last)
    return f"no exactly admissible plan was found (Clarabel: {last})"


def closest_terminal_state(
    s: Scenario, K: Matrix, bounds: Callable[[int], list[Fraction]], P: Matrix
) -> tuple[Any, float] | None:
    """The float minimiser d* of V(d(N)) = Σ_i d_iᵀPd_i over the input constraints of
    Problem 2 (no terminal constraint), and V(d*): when V(d*) > α no plan reaches the
    ellipsoid, and w = (I⊗P)d*, the gradient's direction there, separates them (the
    search; the refutation is proved exactly elsewhere).  None on solver trouble."""
    import cvxpy as cp

    M, n, N = s.agents, s.n, s.horizon
    X, _C, cons = _input_problem(s, K, bounds, 0.0)
    dev = cp.reshape(X[N], (M, n), order="C")
    dev = dev - cp.vstack([cp.sum(dev, axis=0) / M] * M)
    Pf = np.array([[float(v) for v in r] for r in P])
    R = np.linalg.cholesky((Pf + Pf.T) / 2)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(dev @ R)), cons)
    if solve_conic(prob) != cp.OPTIMAL or X.value is None:
        return None
    d = np.asarray(X.value[N]).reshape(M, n)
    d = d - d.mean(axis=0)
    return d, float(np.einsum("ia,ab,ib->", d, Pf, d))
