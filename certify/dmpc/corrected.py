"""Certificates of the corrected distributed scheme (docs/theory.md §6.5, docs/dmpc.md).

Each agent tracks its piece of one reference trajectory, the linear protocol run from
r(0) = 1⊗x̄ + θ·(x(0) − 1⊗x̄), and its local problem ends with the terminal equality
x_i(k+N|k) = r_i(k+N).  Theorem R of docs/theory.md §6.5 turns three exact facts into
recursive feasibility and convergence: the linear protocol's inputs stay in U inside Ω
(dmpc.mode_decrease, dmpc.terminal_admissible), r(0) lies in Ω (dmpc.reference), and every
local problem at k = 0 has a plan (dmpc.initial_feasibility).  Floats search the plans;
every PASS and FAIL rests on :mod:`certify.trusted.dmpc.corrected`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from functools import cache, partial
from typing import Any

import numpy as np

from certify.certificate import Certificate, Status, issue, start_fail
from certify.trusted.core import ids
from certify.trusted.core.exact import format_rational, rationalise
from certify.trusted.core.pool import map_agents
from certify.trusted.core.scenario import Scenario
from certify.trusted.core.spread import spread_margin, spread_rows
from certify.trusted.dmpc.corrected import (
    Reference,
    corrected_plan,
    correction_map,
    farkas_gap,
    plan_check,
)
from certify.trusted.dmpc.switching import spread_premise, switched
from protocols.dmpc_corrected import CorrectedData, DirectTracking

__all__ = [
    "PLAN_MARGIN",
    "certify_reference",
    "certify_initial_corrected",
    "certify_recursive_corrected",
    "certify_convergence",
    "LocalPlan",
]

PLAN_MARGIN = 1e-6
"""Relative margin by which the float search shrinks the input bounds, so that the rounded
and terminally corrected plan still satisfies the exact ones."""

THEOREM = "Theorem R (docs/theory.md §6.5)"


def _fmt(q: Fraction) -> str:
    return format_rational(q)


def certify_reference(s: Scenario, ref: Reference) -> Certificate:
    """V(r(0)) = θ²·V(x(0)) ≤ β_s², decided exactly."""
    assert s.beta_s is not None and s.theta is not None
    t0 = time.perf_counter()
    ident = ids.DMPC_REFERENCE
    b2 = s.beta_s * s.beta_s
    margin = float(1 - ref.V0 / b2)
    status = Status.PASS if b2 >= ref.V0 else Status.FAIL
    return issue(
        ident,
        status,
        t0,
        margin=margin,
        method="exact: V(r(0)) = Σ_(i,j)∈E (r_i − r_j)ᵀS2(r_i − r_j)",
        witness={"V0": _fmt(ref.V0), "theta": _fmt(s.theta)},
        info={"theta": float(s.theta), "V0": float(ref.V0), "beta_s_sq": float(b2)},
        reason=""
        if status is Status.PASS
        else f"θ = {float(s.theta):g} puts r(0) outside Ω: V(r(0)) = {float(ref.V0):.6g} > β_s² = {float(b2):.6g}",
    )


# ----------------------------------------------------------------- dmpc.state_bounds


def certify_state_bounds(s: Scenario, ref: Reference, decreasing: bool) -> Certificate:
    """Theorem Rₛ's condition (docs/theory.md §6.6): with the local tube ρ, every
    constrained pair keeps H_r(x_i − x_j) ≤ h_r, decided exactly from V(r(0)); it rests
    on dmpc.mode_decrease (``decreasing``: S2 ≻ 0 and V(r(k)) ≤ V(r(0)))."""

    assert s.relative is not None and s.rho is not None and s.S2 is not None
    t0 = time.perf_counter()
    ident = ids.DMPC_STATE_BOUNDS
    refuted = start_fail(ident, s, "relative", t0)  # by x(0) itself
    if refuted is not None:
        return refuted
    if not decreasing:
        return issue(ident, Status.INCONCLUSIVE, t0, reason="needs dmpc.mode_decrease PASS (S2 ≻ 0 and V decreasing)")
    V0, R = spread_premise(s, ref.V0)
    rows = spread_rows(s.relative.H, s.S2, V0, R) if R is not None else None
    if R is None or rows is None:
        return issue(
            ident, Status.INCONCLUSIVE, t0, reason="S2 is not positive definite: the reference's spread is not bounded by V"
        )
    got = spread_margin(s.relative.H, s.relative.h, rows, s.rho)
    method = (
        "exact: with s_r = h_r − 2|H_r|·ρ, s_r ≥ 0 and s_r² ≥ V(r(0))·R̄·H_rS2⁻¹H_rᵀ for every row, R̄ ≥ the "
        + (
            "effective resistance of an edge (1/w)"
            if s.relative.pairs == "edges"
            else "path resistance of each listed pair"
            if isinstance(s.relative.pairs, tuple)
            else "graph distance of any pair (2·ecc)"
        )
        + f", over {s.pairs_label}"
    )
    if switched(s):
        method = (
            "Theorem R′ₛ (docs/theory.md §13.5), exact: with s_r = h_r − 2|H_r|·ρ, s_r ≥ 0 and s_r² ≥ "
            "V_c(r(0))·2·H_rS2⁻¹H_rᵀ for every row, under any switching among the members (with dmpc.switching's premises)"
        )
    info = {"rho": [float(v) for v in s.rho], "resistance_bound": float(R)}
    if got is None:
        return issue(
            ident,
            Status.INCONCLUSIVE,
            t0,
            method=method,
            info=info,
            reason=(
                "the reference's spread bound plus the local tubes exceed a relative state bound: a smaller θ (a start "
                "nearer agreement), a smaller radius rho, or a looser bound"
            ),
        )
    margin, worst = got
    return issue(
        ident,
        Status.PASS,
        t0,
        margin=float(margin),
        method=method,
        witness={"resistance_bound": _fmt(R)},
        info={**info, "binding_row": worst + 1},
    )


# ----------------------------------------------------------------- dmpc.initial_feasibility


class _Search:
    """One compiled float problem per scenario: agent i's tracking problem (with shrunk
    bounds) and the phase-1 distance problem, both with the agent's data as Parameters."""

    def __init__(self, s: Scenario) -> None:
        import cvxpy as cp

        N, n, m = s.horizon, s.n, s.m
        A = np.array([[float(v) for v in r] for r in s.A])
        B = np.array([[float(v) for v in r] for r in s.B])
        G = np.array([[float(v) for v in r] for r in s.u_H])
        g = np.array([float(v) for v in s.u_h])
        self.x0 = cp.Parameter(n)
        self.r = cp.Parameter((N + 1, n))
        self.nu = cp.Parameter((N, m))
        u = cp.Variable((N, m))
        x = cp.Variable((N + 1, n))
        dyn = [x[0] == self.x0] + [x[t + 1] == A @ x[t] + B @ u[t] for t in range(N)]
        box = [G @ u[t] <= (1 - PLAN_MARGIN) * g for t in range(N)]
        if s.rho is not None:  # the local tube, shrunk like the input bounds (docs/theory.md §6.6)
            rho = np.array([float(v) for v in s.rho])
            box += [cp.abs(x[t] - self.r[t]) <= (1 - PLAN_MARGIN) * rho for t in range(N + 1)]
        cost = cp.sum_squares(x[:N] - self.r[:N]) + cp.sum_squares(u - self.nu)
        self.track = cp.Problem(cp.Minimize(cost), dyn + box + [x[N] == self.r[N]])
        self.dist = cp.Problem(cp.Minimize(cp.sum_squares(x[N] - self.r[N])), dyn + [G @ u[t] <= g for t in range(N)])
        self.u, self.x = u, x

    def set(self, s: Scenario, ref: Reference, i: int) -> None:
        self.x0.value = np.array([float(v) for v in s.x0[i]])
        self.r.value = np.array(ref.r.floats(i, 0, s.horizon + 1))
        self.nu.value = np.array(ref.nu.floats(i, 0, s.horizon))

    def plan(self) -> np.ndarray | None:
        from certify.analysis.conic import solve_conic

        status = solve_conic(self.track)
        if status != "optimal" or self.u.value is None:
            return None
        return np.asarray(self.u.value)

    def residual(self) -> np.ndarray | None:
        from certify.analysis.conic import solve_conic

        status = solve_conic(self.dist)
        if status not in ("optimal", "optimal_inaccurate") or self.x.value is None:
            return None
        r = np.asarray(self.r.value)
        return np.asarray(r[-1] - self.x.value[-1])


@dataclass(frozen=True, slots=True)
class LocalPlan:
    """One agent's initial plan as the search leaves it: not ``solved`` (no float plan:
    refute it), ``broken`` (the rounded and corrected plan fails the named bounds
    exactly), or exact (``rounded`` as stored, ``exact`` after the correction, its
    smallest relative input ``slack`` and its ``cost``)."""

    solved: bool
    broken: str = ""
    rounded: list[list[str]] | None = None
    exact: list[tuple[Fraction, ...]] | None = None
    slack: Fraction | None = None
    cost: Fraction | None = None
    start: list[list[str]] | None = None
    """ω of a nominal start moved into x_i(0) ⊕ (−Z) (disturbed agents), when not x_i(0)."""


def certify_initial_corrected(
    s: Scenario,
    ref: Reference,
    say: Callable[[str], None] | None = None,
    rescue: Callable[[int], LocalPlan] | None = None,
) -> tuple[Certificate, list[list[tuple[Fraction, ...]]] | None]:
    """Every agent's local problem at k = 0 has an exact plan, or one is refuted exactly.
    ``rescue(i)``: another try for an agent whose plan from x_i(0) fails (disturbed agents:
    a nominal start moved inside the tube, docs/theory.md §6.8)."""
    t0 = time.perf_counter()
    ident = ids.DMPC_INITIAL_FEASIBILITY
    method = (
        "float Clarabel search with bounds shrunk by 1e-6, rounded to 12 digits, corrected by the least-norm "
        "δ = Cᵀ(CCᵀ)⁻¹e so that x_i(N) = r_i(N) exactly, then every bound checked exactly (margin: the smallest "
        "relative input slack); refutation: y with yᵀ(r_i(N) − A^N x_i0) > Σ_t h_U(Bᵀ(Aᵀ)^(N−1−t)y)"
    )

    def done(status: Status, **kw: Any) -> Certificate:
        return issue(ident, status, t0, method=method, **kw)

    W = correction_map(s)
    if W is None:
        return done(
            Status.INCONCLUSIVE,
            reason=(
                "[A^(N−1)B … B] does not have full row rank, so no state is reachable from every start in N steps and "
                "a rounded plan cannot be corrected to meet x_i(N) = r_i(N) exactly; a longer horizon may help"
            ),
        ), None
    fast = DirectTracking(CorrectedData.from_scenario(s), PLAN_MARGIN)
    search = cache(partial(_Search, s))  # compiled only if the direct search fails

    def task(i: int) -> LocalPlan:
        _status, uf, _cost, _dt = fast.solve(
            np.array([float(v) for v in s.x0[i]]),
            np.array(ref.r.floats(i, 0, s.horizon + 1)),
            np.array(ref.nu.floats(i, 0, s.horizon)),
        )
        if uf is None:  # Clarabel directly failed: the cvxpy formulation
            search().set(s, ref, i)
            uf = search().plan()
        if uf is None:
            return LocalPlan(solved=False) if rescue is None else rescue(i)
        u_rat = [tuple(rationalise(float(v), digits=12) for v in row) for row in uf]
        u = corrected_plan(s, ref, i, u_rat, W)
        bad, slack, cost = plan_check(s, ref, i, u)
        if bad:
            return LocalPlan(solved=True, broken=", ".join(bad[:3])) if rescue is None else rescue(i)
        return LocalPlan(True, "", [[_fmt(v) for v in row] for row in u_rat], u, slack, cost)

    plans: list[list[tuple[Fraction, ...]]] = []
    starts: list[list[Any]] = []
    rounded: list[list[list[str]]] = []
    slacks: list[Fraction] = []
    costs: list[Fraction] = []
    for i, out in enumerate(map_agents(task, s.agents, say=say, what="dmpc: initial plans")):
        if not out.solved:
            return _refute(s, ref, i, search(), done), None
        if out.broken:
            return done(
                Status.INCONCLUSIVE, reason=f"agent {i + 1}: the rounded and corrected plan breaks {out.broken}"
            ), None
        assert out.rounded is not None and out.exact is not None and out.slack is not None and out.cost is not None
        rounded.append(out.rounded)
        plans.append(out.exact)
        if out.start is not None:
            starts.append([i + 1, out.start])
        slacks.append(out.slack)
        costs.append(out.cost)
    margin = min(slacks)
    witness: dict[str, Any] = {"plans": rounded, "J": [_fmt(c) for c in costs]}
    info: dict[str, Any] = {"J_max": float(max(costs)), "slack_min": float(margin)}
    if starts:
        witness["starts"] = starts
        info["moved_starts"] = len(starts)
    return done(Status.PASS, margin=float(margin), witness=witness, info=info), plans


def _refute(s: Scenario, ref: Reference, i: int, search: _Search, done: Callable[..., Certificate]) -> Certificate:
    search.set(s, ref, i)  # here, in this process: the failed search may have run in a worker
    res = search.residual()
    if res is None or not np.all(np.isfinite(res)) or float(np.linalg.norm(res)) == 0.0:
        return done(
            Status.INCONCLUSIVE,
            reason=f"agent {i + 1}: the float search found no plan, and the distance problem gave no refutation",
        )
    y = tuple(rationalise(float(v) / float(np.abs(res).max()), digits=12) for v in res)
    gap = farkas_gap(s, ref, i, y)
    if gap is None:
        return done(
            Status.INCONCLUSIVE,
            reason=(f"agent {i + 1}: the float search found no plan; an exact refutation is built for box input sets only"),
        )
    if gap <= 0:
        return done(
            Status.INCONCLUSIVE,
            reason=f"agent {i + 1}: the float search found no plan, but the rounded Farkas vector does not refute one",
        )
    return done(
        Status.FAIL,
        margin=float(-gap),
        witness={"refutation": "farkas", "agent": i + 1, "y": [_fmt(v) for v in y]},
        reason=(
            f"agent {i + 1} cannot reach r_{i + 1}(N) in N = {s.horizon} steps with inputs in U: along y the reachable "
            f"set ends {float(gap):.4g} short (exact). What helps: a longer horizon; or a larger θ, which starts "
            "the reference closer to x(0) (θ = 1 starts it at x(0)) but needs V(r(0)) = θ²V(x(0)) ≤ β_s², so a larger "
            "β_s; or initial states closer to agreement"
        ),
    )


# ----------------------------------------------------------------- recursive feasibility, convergence

_PREMISES = (ids.DMPC_MODE_DECREASE, ids.DMPC_TERMINAL_ADMISSIBLE, ids.DMPC_REFERENCE)


def certify_recursive_corrected(statuses: dict[str, Status]) -> Certificate:
    """PASS through Theorem R when its three premises are PASS."""
    t0 = time.perf_counter()
    ident = ids.DMPC_RECURSIVE_FEASIBILITY
    missing = [p for p in _PREMISES if statuses.get(p) is not Status.PASS]
    done = partial(issue, ident, started=t0)
    if missing:
        return done(Status.INCONCLUSIVE, method=THEOREM, reason=f"{THEOREM} needs {', '.join(missing)} PASS")
    return done(
        Status.PASS,
        method=f"{THEOREM}: the shifted plan with the reference input appended",
        witness={"theorem": "R", "premises": list(_PREMISES)},
    )


def certify_convergence(
    statuses: dict[str, Status], init: Certificate, plans: list[list[tuple[Fraction, ...]]] | None
) -> Certificate:
    """Consensus on A^k x̄, with ‖x_i(k) − r_i(k)‖² ≤ J_i for every k."""
    t0 = time.perf_counter()
    ident = ids.DMPC_CONVERGENCE
    deps = (ids.DMPC_RECURSIVE_FEASIBILITY, ids.DMPC_INITIAL_FEASIBILITY)
    missing = [p for p in deps if statuses.get(p) is not Status.PASS]
    done = partial(issue, ident, started=t0)
    if missing or plans is None:
        return done(Status.INCONCLUSIVE, reason=f"{THEOREM} needs {', '.join(missing)} PASS")
    J = init.witness["J"]
    return done(
        Status.PASS,
        method=f"{THEOREM}: the optimal cost J_i*(k) decreases by at least ‖x_i(k) − r_i(k)‖² each step",
        witness={"J": J},
        info={"J_max": max(float(Fraction(v)) for v in J), "sqrt_J_max": max(float(Fraction(v)) for v in J) ** 0.5},
    )
