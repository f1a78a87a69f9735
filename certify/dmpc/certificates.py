"""Certificates of the distributed MPC scheme (thesis Chapter 3, Algorithm 2; docs/theory.md §6).

Floats search (the local problems at k = 0 and k = 1, least-squares R); every PASS
rests on exact rational arithmetic in :mod:`certify.trusted.dmpc.model`.  Local checks are
computed once per distinct (degree, Ω_i = Σ_{j∈N_i} Δ_j): agents are identical, so a
1000-agent cycle costs what a 5-agent cycle does (initial feasibility, which depends on
each agent's initial state, is the exception and is per agent).

The thesis' recursive-feasibility proof (Theorem 3) does not hold (docs/theory.md §9.8–§9.10,
docs/dmpc.md), so dmpc.recursive_feasibility is INCONCLUSIVE unless a proved condition is
verified; this version has none, and says so.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from functools import cache
from typing import Any

import numpy as np

from certify.analysis.graph import SpectralEnclosure
from certify.certificate import Certificate, Status, issue, maker
from certify.dmpc.search import k0_optimum, null_space
from certify.producers import Producer, Run
from certify.trusted.core import ids
from certify.trusted.core.claims import Entry
from certify.trusted.core.exact import (
    Matrix,
    definiteness_counterexample,
    format_rational,
    inertia,
    is_symmetric,
    ldl,
    matmul,
    matvec,
    neg,
    quad_form,
    rationalise,
    scale,
    solve,
    sub,
    transpose,
)
from certify.trusted.core.margins import search_margin
from certify.trusted.core.pool import map_agents
from certify.trusted.core.proofs import is_negative_definite, is_positive_definite
from certify.trusted.core.scenario import Scenario
from certify.trusted.dmpc.corrected import Reference, reference
from certify.trusted.dmpc.model import (
    LocalData,
    admissibility_margin,
    beta_max_sq,
    cases,
    decrease_matrix_on_d,
    k0_local,
    k1_local,
    lagrangian_minimum,
    local_slack,
    lyapunov_defect,
    mode_matrix,
    mode_slack_holds,
    plan,
    sqrt_lower,
    tightening_margins,
)

__all__ = [
    "DmpcResult",
    "THESIS_PRODUCERS",
    "CORRECTED_PRODUCERS",
    "thesis_artefacts",
    "corrected_artefacts",
    "run_reference",
    "MAX_REFUTATION_DIM",
    "K1_MARGIN",
]

MAX_REFUTATION_DIM = 240
"""Largest (M−1)·n for which a failed endpoint check is refuted on D exactly."""

K1_MARGIN = 1e-6
"""Relative margin μ the k = 1 search shrinks every bound by, so that the rationalised
solution satisfies the exact constraints."""


def _fmt(q: Fraction) -> str:
    return format_rational(q)


def _fvec(v: Any) -> list[str]:
    return [_fmt(x) for x in v]


def _f(m: Any) -> np.ndarray:
    return np.array([[float(v) for v in r] for r in m], dtype=float)


@dataclass(frozen=True, slots=True)
class DmpcResult:
    """The exact artefacts of the dmpc certificates that the cross-checks and reports use."""

    k0_plans: list[list[tuple[Fraction, ...]]] | None
    beta_max_sq: Fraction | None


def _min_eig(m: Matrix) -> float:
    return float(np.linalg.eigvalsh(_f(m)).min())


# ----------------------------------------------------------------- dmpc.s2_lyapunov


def certify_s2_lyapunov(s: Scenario) -> Certificate:
    """S2 ≻ 0 and S2 − AᵀS2A ⪰ 0 (information: the design rule of the thesis' [38])."""
    assert s.S2 is not None
    method = "exact LDLᵀ inertia of S2 and of S2 − AᵀS2A"
    done = maker(ids.DMPC_S2_LYAPUNOV, method=method)
    D = lyapunov_defect(s.A, s.S2)
    if not is_positive_definite(s.S2):
        v = definiteness_counterexample(s.S2)
        assert v is not None
        return done(
            Status.FAIL,
            witness={"refutation": "S2_not_pd", "x": _fvec(v)},
            reason=f"S2 is not positive definite: xᵀS2x = {float(quad_form(s.S2, v)):.3g} ≤ 0 for the witness x",
        )

    _pos, negs, _zero = inertia(D)
    if negs == 0:
        return done(Status.PASS)
    vec = _strictly_negative_direction(D)
    if vec is None:
        return done(
            Status.INCONCLUSIVE,
            reason="S2 − AᵀS2A has a negative pivot but no rational witness vector was found",
        )
    val = quad_form(D, vec)
    return done(
        Status.FAIL,
        witness={"refutation": "lyapunov_negative", "x": _fvec(vec)},
        reason=(
            f"S2 − AᵀS2A has a negative eigenvalue ({_min_eig(D):.3g}): xᵀ(S2 − AᵀS2A)x = {float(val):.3g} < 0 for the "
            "witness x.  Information only: the safety claims rest on dmpc.mode_decrease and S2 ≻ 0, not on this"
            + (" (S2 is given to 3 decimals, and the defect is of that rounding's size)" if _rounding_size(s, D) else "")
        ),
    )


def _rounding_size(s: Scenario, D: Matrix) -> bool:
    """Whether S2's entries have at most 3 decimals (as the thesis prints them) and the
    defect of S2 − AᵀS2A is no larger than rounding them could cause: a change of at most
    5·10⁻⁴ an entry moves an eigenvalue of S2 − AᵀS2A by at most n·5·10⁻⁴·(1 + ‖A‖²)."""
    assert s.S2 is not None
    if any(1000 % v.denominator for row in s.S2 for v in row):
        return False
    n = len(s.A)
    norm_a = max(sum(abs(v) for v in row) for row in s.A)  # ‖A‖_∞ ≥ the spectral norm/√n
    return -_min_eig(D) <= n * 5e-4 * (1 + n * float(norm_a) ** 2)


def _strictly_negative_direction(D: Matrix) -> tuple[Fraction, ...] | None:
    """A rational x with xᵀDx < 0 (D symmetric with a negative eigenvalue): the float
    eigenvector, rationalised, re-checked exactly; then the LDLᵀ pivot direction."""
    _w, V = np.linalg.eigh(_f(D))
    for digits in (12, 16, 20):
        x = tuple(rationalise(float(v), digits=digits) for v in V[:, 0])
        if quad_form(D, x) < 0:
            return x

    f = ldl(D)
    for idx, vals in f.blocks:
        if len(idx) == 1 and vals < 0:
            y = {idx[0]: Fraction(1)}
            x = f.solve_lt(y)
            if quad_form(D, x) < 0:
                return tuple(x)
    return None


# ----------------------------------------------------------------- dmpc.mode_decrease


def certify_mode_decrease(s: Scenario, enc: SpectralEnclosure) -> Certificate:
    """F(λ) ≺ 0 at λ_lo and λ_hi (matrix-convex, so on the interval), S2 ≻ 0."""
    assert s.S2 is not None and s.K is not None
    ident = ids.DMPC_MODE_DECREASE
    method = "exact LDLᵀ at the endpoints (F is matrix-convex in λ when S2 ⪰ 0)"
    done = maker(ident, method=method)
    if enc.lower is None or enc.upper is None:
        return done(
            Status.INCONCLUSIVE,
            reason="no proved spectral enclosure [λ_lo, λ_hi]",
        )
    lo, hi = enc.lower, enc.upper
    wit = enc.witness()
    if not is_positive_definite(s.S2):
        v = definiteness_counterexample(s.S2)
        assert v is not None
        return done(
            Status.FAIL,
            witness={**wit, "refutation": "S2_not_pd", "x": _fvec(v)},
            reason="S2 is not positive definite",
        )
    F_lo, F_hi = mode_matrix(s.A, s.B, s.K, s.S2, lo), mode_matrix(s.A, s.B, s.K, s.S2, hi)
    estimate = min([_min_eig(s.S2)] + [-float(np.linalg.eigvalsh(_f(F)).max()) for F in (F_lo, F_hi)])
    info: dict[str, Any] = {"endpoint_max_eig": [float(np.linalg.eigvalsh(_f(F)).max()) for F in (F_lo, F_hi)]}
    if is_negative_definite(F_lo) and is_negative_definite(F_hi):
        K, S2 = s.K, s.S2
        m = search_margin(lambda x: mode_slack_holds(s.A, s.B, K, S2, lo, hi, x), estimate)
        return done(Status.PASS, margin=None if m is None else float(m), witness=wit, info=info)
    dim = (s.agents - 1) * s.n
    if dim > MAX_REFUTATION_DIM:
        return done(
            Status.INCONCLUSIVE,
            witness=wit,
            info=info,
            reason=f"an endpoint check fails; the exact refutation on D is limited to (M−1)n ≤ {MAX_REFUTATION_DIM}",
        )
    Dm = decrease_matrix_on_d(s.A, s.B, s.K, s.S2, s.graph.dense())
    z = definiteness_counterexample(neg(Dm))
    if z is None:  # V does decrease on D; only the enclosure is too loose
        return done(
            Status.INCONCLUSIVE,
            witness=wit,
            info=info,
            reason="an endpoint check fails, but V decreases on D: the enclosure [λ_lo, λ_hi] is too loose",
        )
    gain = float(quad_form(Dm, z))
    return done(
        Status.FAIL,
        method=method + "; refuted on D",
        witness={**wit, "refutation": "increase_on_D", "z": _fvec(z)},
        info=info,
        reason=(
            f"V does not decrease along the linear protocol: x = (V⊗I)z ∈ D with V(Φx) − V(x) = {gain:.3g} ≥ 0 "
            "(exact witness z)" + (" — docs/theory.md §9.6: K(1,5) = −2.443 as printed" if s.audit else "")
        ),
    )


# ----------------------------------------------------------------- dmpc.terminal_admissible


def certify_terminal_admissible(s: Scenario) -> tuple[Certificate, Fraction | None]:
    """β_s²·d_i·q_r ≤ g_r² for every degree and input row (docs/theory.md §6); largest β_s."""
    assert s.S2 is not None and s.K is not None and s.beta_s is not None
    ident = ids.DMPC_TERMINAL_ADMISSIBLE
    method = "exact: the maximum of row r of u_i over Ω is β_s·√(L_ii·q_r)"
    done = maker(ident, method=method)
    if not is_positive_definite(s.S2):
        v = definiteness_counterexample(s.S2)
        assert v is not None
        return done(
            Status.FAIL,
            witness={"refutation": "S2_not_pd", "x": _fvec(v)},
            reason="S2 is not positive definite, so Ω is not bounded on D",
        ), None
    q, dmax, bmax2 = beta_max_sq(s)
    degs = sorted({int(d) for d in s.graph.degrees})
    beta2 = s.beta_s * s.beta_s
    ratios = [(s.u_h[r] ** 2 / (dmax * qr), r) for r, qr in enumerate(q) if qr > 0]
    bmax_txt = "unbounded (K = 0)" if bmax2 is None else f"β_max² = {_fmt(bmax2)} (β_max ≈ {float(sqrt_lower(bmax2)):.6g})"
    margin = admissibility_margin(bmax2, s.beta_s)
    wit: dict[str, Any] = {"q": _fvec(q), "degree_max": dmax, "beta_max_sq": None if bmax2 is None else _fmt(bmax2)}
    info = {"beta_max": None if bmax2 is None else float(sqrt_lower(bmax2)), "beta_s": float(s.beta_s), "degrees": degs}
    if bmax2 is None or beta2 <= bmax2:
        return done(Status.PASS, margin=margin, method=method + f"; {bmax_txt}", witness=wit, info=info), bmax2
    # counterexample: agent i of largest degree, x = α·(e_i ⊗ S2⁻¹k_r) with α²·d·q_r ≤ β², α·d·q_r > g_r
    _, r = min(ratios)
    i = next(a for a in range(s.agents) if s.graph.degree(a) == dmax)
    lo, hi = s.u_h[r] / (dmax * q[r]), sqrt_lower(beta2 / (dmax * q[r]))
    alpha = (lo + hi) / 2 if hi > lo else hi
    assert alpha * alpha * dmax * q[r] <= beta2 and alpha * dmax * q[r] > s.u_h[r]
    return done(
        Status.FAIL,
        margin=margin,
        info=info,
        witness={**wit, "refutation": "point_in_omega", "agent": i + 1, "row": r + 1, "alpha": _fmt(alpha)},
        reason=(
            f"β_s = {float(s.beta_s):g} is too large: {bmax_txt}.  Counterexample: x with x_i = α·S2⁻¹(G_rK)ᵀ "
            f"at agent {i + 1} "
            f"(α = {float(alpha):.4g}), zero elsewhere, lies in Ω and gives input row {r + 1} the value "
            f"{float(alpha * dmax * q[r]):.4g} > {float(s.u_h[r]):g}" + (" — docs/theory.md §9.7" if s.audit else "")
        ),
    ), bmax2


# ----------------------------------------------------------------- dmpc.inverse_optimality


def certify_inverse_optimality(s: Scenario, enc: SpectralEnclosure) -> Certificate:
    """K = −R⁻¹BᵀS2A for a symmetric R ≻ λM·BᵀS2B (information)."""
    assert s.S2 is not None and s.K is not None
    ident = ids.DMPC_INVERSE_OPTIMALITY
    Gm = matmul(matmul(transpose(s.B), s.S2), s.A)  # BᵀS2A, m × n
    H = matmul(matmul(transpose(s.B), s.S2), s.B)
    Kf, Gf, Hf = _f(s.K), _f(Gm), _f(H)
    R_ls = -Gf @ np.linalg.pinv(Kf)
    resid = float(np.linalg.norm(R_ls @ Kf + Gf)) / max(float(np.linalg.norm(Gf)), 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):  # BᵀS2B may have zero entries (S2 = 0, say)
        ratio = np.where(Hf != 0, R_ls / np.where(Hf != 0, Hf, 1.0), np.nan)
    shown = [[float(v) if np.isfinite(v) else None for v in row] for row in ratio]
    info = {"R_least_squares": R_ls.tolist(), "relative_residual": resid, "R_over_BtS2B": shown}
    rounded = [[None if v is None else round(v, 3) for v in r] for r in shown]
    method = "exact linear algebra: RK = −BᵀS2A is solvable iff BᵀS2A vanishes on ker K"
    done = maker(ident, method=method, info=info)
    for y in null_space(s.K):
        gy = matvec(Gm, y)
        if any(v != 0 for v in gy):
            return done(
                Status.FAIL,
                witness={"refutation": "kernel_vector", "y": _fvec(y)},
                reason=(
                    f"no R satisfies RK = −BᵀS2A exactly: the witness y has Ky = 0 but BᵀS2Ay ≠ 0.  The least-squares R "
                    f"has relative residual {resid:.2g} and R ≈ {rounded} "
                    "∘ BᵀS2B (entrywise; None where BᵀS2B is 0)"
                ),
            )
    # consistent: R = −BᵀS2A·Kᵀ(KKᵀ)⁻¹ is the solution (unique when K has full row rank)

    KKt = matmul(s.K, transpose(s.K))
    try:
        R = transpose(solve(KKt, transpose(neg(matmul(Gm, transpose(s.K))))))
    except (ValueError, ZeroDivisionError):
        return done(
            Status.INCONCLUSIVE,
            reason="K does not have full row rank; R is not unique",
        )
    if not is_symmetric(R):
        return done(
            Status.FAIL,
            witness={"refutation": "R_not_symmetric", "R": [_fvec(r) for r in R]},
            reason="the unique R with RK = −BᵀS2A is not symmetric",
        )
    if enc.upper is not None and is_positive_definite(sub(R, scale(enc.upper, H))):
        return done(
            Status.PASS,
            witness={"R": [_fvec(r) for r in R], "lambda_hi": _fmt(enc.upper)},
        )
    return done(
        Status.INCONCLUSIVE,
        reason="R is exact and symmetric but R − λ_hi·BᵀS2B ≻ 0 is not proved",
    )


# ----------------------------------------------------------------- dmpc.tightened_inputs


def certify_tightened_inputs(s: Scenario) -> Certificate:
    """U_i ⊖ (d_iK·R_t ⊕ K·W_i) keeps 0 inside, per distinct (d_i, Ω_i), t = 0..N−2."""
    assert s.K is not None
    ident = ids.DMPC_TIGHTENED_INPUTS
    method = (
        "exact: squared Euclidean norms, rational upper bounds of their square roots; one computation per distinct "
        "(d_i, Ω_i); deviations through A + d_iBK and neighbour error Σ_{j∈N_i}Δ_j (docs/theory.md §9.8)"
    )
    done = maker(ident, method=method)
    cs = cases(s)
    per_case = []
    figure: list[dict[str, Any]] = []
    worst: tuple[Fraction, int, int, int] | None = None
    refuted = None
    for c in cs:
        low = tightening_margins(s.A, s.B, s.K, s.u_H, s.u_h, c.degree, c.omega, s.horizon)
        m_case = min(v for row in low for v in row)
        per_case.append({"degree": c.degree, "omega": _fmt(c.omega), "agents": len(c.agents), "min_margin": _fmt(m_case)})
        figure.append({"degree": c.degree, "agents": len(c.agents), "bounds": [[float(v) for v in row] for row in low]})
        t_r = min(((v, t, r) for t, row in enumerate(low) for r, v in enumerate(row)))
        if worst is None or t_r[0] < worst[0]:
            worst = (t_r[0], t_r[1], t_r[2], c.degree)
        if m_case <= 0:
            up = tightening_margins(s.A, s.B, s.K, s.u_H, s.u_h, c.degree, c.omega, s.horizon, upper=True)
            if any(v <= 0 for row in up for v in row):
                refuted = c
    assert worst is not None
    info = {"printed_formula_margin": _printed_margin(s), "cases": len(cs), "bounds_by_case": figure}
    margin = float(worst[0])
    where = f"degree {worst[3]}, t = {worst[1]}, row {worst[2] + 1}"
    if worst[0] > 0:
        status, reason = Status.PASS, ""
    elif refuted is not None:
        status = Status.FAIL
        reason = f"the tightening exhausts the input bound ({where}; proved with lower bounds of the norms)"
    else:
        status, reason = Status.INCONCLUSIVE, f"the margin at {where} is within the square-root rounding of zero"
    return done(
        status,
        margin=None if status is Status.INCONCLUSIVE else margin,
        witness={"cases": per_case},
        info=info,
        reason=reason,
    )


def _printed_margin(s: Scenario) -> float:
    """The same margin with the thesis' printed formula (A + BK, neighbour error d_iΔ_i,
    no factor d_i): for the record only; once per distinct (d_i, Δ_i)."""
    assert s.K is not None and s.delta is not None
    A, B, K, G, g = _f(s.A), _f(s.B), _f(s.K), _f(s.u_H), np.array([float(v) for v in s.u_h])
    BK, Acl = B @ K, A + B @ K
    best = np.inf
    for d, delta in {(int(s.graph.degree(i)), float(s.delta[i])) for i in range(s.agents)}:
        om = d * delta
        P = np.eye(len(A))
        acc = np.linalg.norm(G @ K, axis=1) * om
        for _t in range(max(s.horizon - 1, 1)):
            best = min(best, float((g - acc).min()))
            acc = acc + np.linalg.norm(G @ K @ P @ BK, axis=1) * om
            P = Acl @ P
    return best


# ----------------------------------------------------------------- dmpc.initial_feasibility


def certify_initial_feasibility(
    s: Scenario, say: Callable[[str], None] | None = None
) -> tuple[Certificate, list[list[tuple[Fraction, ...]]] | None]:
    """Every P_i at k = 0 (exact optimum by KKT) and at k = 1 (exactly feasible point)."""
    say = say or (lambda _m: None)
    from protocols.dmpc import DirectProblem, DmpcData, LocalProblem

    ident = ids.DMPC_INITIAL_FEASIBILITY
    method = (
        "float Clarabel search; exact KKT (active set, multipliers ≥ 0) at k = 0; at k = 1 the phase-1 point of largest "
        "uniform relative slack, rationalised and checked exactly (margin: that slack, smallest over the agents)"
    )
    done = maker(ident, method=method)

    def undecided(why: str, **kw: Any) -> tuple[Certificate, None]:
        return done(Status.INCONCLUSIVE, reason=why, **kw), None

    assert s.S2 is not None
    if not is_positive_definite(s.S2):
        return undecided("S2 is not positive definite: the terminal constraint (3.10g) is not convex")
    data = DmpcData.from_scenario(s)
    from protocols.dmpc import Phase1Problem

    # one compiled problem per (degree, Δ) class, built on first use (in each worker)
    @cache
    def phase1_problem(d: int, delta: Fraction) -> Phase1Problem:
        return Phase1Problem(data, d, float(delta))

    @cache
    def prob(d: int, delta: Fraction, full: bool) -> LocalProblem:
        return LocalProblem(data, d, float(delta), full=full)

    @cache
    def direct(d: int, delta: Fraction, full: bool) -> DirectProblem:
        return DirectProblem(data, d, float(delta), full=full)

    def task0(i: int) -> tuple[Any, ...]:
        ld = k0_local(s, i)
        x0, sh = _fl(ld.x0), np.array([_fl(v) for v in ld.s_hat])
        guess = direct(ld.degree, ld.delta, False).solve(x0, sh)  # Clarabel directly
        opt = k0_optimum(s, ld, guess.u.tolist()) if guess.ok else None
        if opt is None:  # the cvxpy formulation
            sol = prob(ld.degree, ld.delta, False).solve(x0, sh)
            if not sol.ok:
                return ("undecided", f"the initialisation problem of agent {i + 1} was not solved ({sol.status})")
            opt = k0_optimum(s, ld, sol.u.tolist())
        if opt is None:
            return ("undecided", f"agent {i + 1}: the active set of the k = 0 solution does not verify exactly (KKT)")
        cs, kkt = opt
        xs, _us = plan(s, ld, cs)
        return ("ok", xs, {"c": [_fvec(c) for c in cs], "active": kkt["active_set"], "multipliers": kkt["multipliers"]})

    plans: list[list[tuple[Fraction, ...]]] = []
    w0: list[Any] = []
    for out in map_agents(task0, s.agents, say=say, what="dmpc: local problems at k = 0"):
        if out[0] != "ok":
            return undecided(out[1])
        plans.append(out[1])
        w0.append(out[2])

    def task1(i: int) -> tuple[Any, ...]:
        ld = k1_local(s, plans, i)
        found = None
        status = ""
        assert ld.x_hat is not None
        quick = direct(ld.degree, ld.delta, True).phase1(
            _fl(ld.x0), *(np.array([_fl(v) for v in w]) for w in (ld.s_hat, ld.x_hat))
        )
        if quick is not None and quick[0] < 0:  # the most robust point: largest uniform slack
            found = _exact_point(s, ld, quick[1])
            status = f"phase 1: σ* = {quick[0]:.3g}"
        if found is not None:
            return ("ok", [_fvec(c) for c in found[0]], float(found[1]))
        ph = phase1(s, ld, phase1_problem(ld.degree, ld.delta))  # through cvxpy, with the duals
        if ph is not None and ph.sigma < 0:
            found = _exact_point(s, ld, ph.c)
            status = f"phase 1: σ* = {ph.sigma:.3g}"
        for mu in (K1_MARGIN, 0.0) if found is None else ():
            assert ld.x_hat is not None
            pb = prob(ld.degree, ld.delta, True)  # the fallback search: the problem itself, bounds shrunk by μ
            sol = pb.solve(_fl(ld.x0), np.array([_fl(v) for v in ld.s_hat]), np.array([_fl(v) for v in ld.x_hat]), mu=mu)
            status = sol.status
            found = _exact_point(s, ld, sol.c) if sol.ok else None
            if found:
                break
        if found is not None:
            return ("ok", [_fvec(c) for c in found[0]], float(found[1]))
        if ph is not None and ph.sigma > 0:
            low = lagrangian_minimum(s, ld, ph.lam, ph.mu, ph.nu)
            if low is not None and low > 0:
                return ("refuted", ph, low)
        return ("undecided", status)

    w1: list[Any] = []
    slacks: list[float] = []
    for i, out in enumerate(map_agents(task1, s.agents, say=say, what="dmpc: local problems at k = 1")):
        if out[0] == "refuted":
            ph, low = out[1], out[2]
            return done(
                Status.FAIL,
                method=method + "; infeasibility by weak duality",
                margin=-float(low),
                witness={
                    "k0": w0,
                    "refutation": "lagrangian",
                    "agent": i + 1,
                    "lambda": [_fvec(r) for r in ph.lam],
                    "mu": _fvec(ph.mu),
                    "nu": _fmt(ph.nu),
                },
                reason=(
                    f"P_{i + 1} at k = 1 is infeasible: with the exact k = 0 plans, the Lagrangian with the witness "
                    f"multipliers (all ≥ 0) is ≥ {float(low):.3g} > 0 for every c-sequence (weak duality, exact)"
                ),
            ), plans
        if out[0] == "undecided":
            return undecided(
                f"P_{i + 1} at k = 1: no exactly feasible c-sequence was found (Clarabel: {out[1]}); an exact refutation "
                "of the quadratic constraints is not implemented, so infeasibility is not claimed",
                info={"agent": i + 1},
            )
        w1.append(out[1])
        slacks.append(out[2])
    return (
        done(
            Status.PASS,
            margin=min(slacks),
            method=method,
            witness={"k0": w0, "k1": w1},
            info={"k1_min_relative_slack": min(slacks)},
        ),
        plans,
    )


@dataclass(frozen=True, slots=True)
class Phase1:
    """The phase-1 optimum of one local problem: σ* and its point and duals (floats,
    duals rationalised and clipped at 0)."""

    sigma: float
    c: np.ndarray
    lam: list[list[Fraction]]
    mu: list[Fraction]
    nu: Fraction


def phase1(s: Scenario, ld: LocalData, problem: Any) -> Phase1 | None:
    """Phase 1 of P_i (:class:`protocols.dmpc.Phase1Problem`, built once per degree and Δ):
    minimise σ with every constraint relaxed by σ times its scale (inputs g_r, squared
    deviations Δ², terminal β_s²/M).

    σ* < 0: the point satisfies every constraint with relative slack −σ* (the largest
    uniform slack, which does not depend on how the agents are labelled); σ* > 0: P_i is
    infeasible, and the duals, normalised, give a Lagrangian ℓ ≥ σ* > 0, handed to the
    exact :func:`lagrangian_minimum`.  This function only searches.
    """
    assert ld.x_hat is not None
    out = problem.solve(_fl(ld.x0), np.array([_fl(v) for v in ld.s_hat]), np.array([_fl(v) for v in ld.x_hat]))
    if out is None:
        return None

    def q(v: float) -> Fraction:
        return max(rationalise(float(v), digits=12), Fraction(0))

    lam = [[q(v) for v in row] for row in np.atleast_2d(out["lam"])]
    return Phase1(out["sigma"], out["c"], lam, [Fraction(0)] + [q(v) for v in out["mu"]], q(out["nu"]))


def _exact_point(s: Scenario, ld: LocalData, c: np.ndarray) -> tuple[list[tuple[Fraction, ...]], Fraction] | None:
    """The float c-sequence rationalised (12, then 15 digits) if it satisfies P_i exactly,
    with its smallest relative slack."""
    for digits in (12, 15):
        cs = [tuple(rationalise(float(v), digits=digits) for v in row) for row in c]
        bad, slack = local_slack(s, ld, cs)
        if not bad:
            return cs, slack
    return None


def _fl(v: Any) -> np.ndarray:
    return np.array([float(x) for x in v], dtype=float)


# ----------------------------------------------------------------- recursive feasibility, audit


def certify_recursive(s: Scenario) -> Certificate:
    """INCONCLUSIVE: no proved condition is checked in this version (docs/theory.md §6, §9.9)."""
    return issue(
        ids.DMPC_RECURSIVE_FEASIBILITY,
        Status.INCONCLUSIVE,
        exact=False,
        method="none: no sufficient condition is proved (docs/dmpc.md)",
        reason=(
            "the thesis' proof (Theorem 3) does not hold: P_i has no tightened constraints and the Pontryagin differences "
            "run the wrong way (docs/theory.md §9.9); the deviation propagation and neighbour error are misprinted "
            "(§9.8); the local terminal set does not bound the input at the appended step (§9.10).  No sufficient "
            "condition is proved in mascert (docs/dmpc.md), so the claim is neither proved nor refuted; "
            'simulations are evidence only.  For a certificate, use [dmpc] variant = "corrected" (reference tracking '
            "with a terminal equality, whose recursive feasibility is Theorem R, docs/theory.md §6.5)"
        ),
    )


def certify_terminal_set_as_published(s: Scenario) -> Certificate:
    """docs/theory.md §9.10: x_i = 0 always lies in X_i^f, yet its linear input is unbounded."""
    assert s.K is not None and s.beta_s is not None
    ident = ids.DMPC_TERMINAL_SET_AS_PUBLISHED
    done = maker(ident)
    nb = [s.graph.neighbours(a) for a in range(s.agents)]
    i = next(a for a in range(len(nb)) if nb[a])
    j = nb[i][0]
    r, row = max(enumerate(s.u_H), key=lambda p: sum(abs(v) for v in p[1]))
    kr = tuple(sum((row[a] * s.K[a][b] for a in range(s.m)), Fraction(0)) for b in range(s.n))  # (G_rK)ᵀ
    nrm = sum((v * v for v in kr), Fraction(0))
    if nrm == 0:
        return done(
            Status.INCONCLUSIVE,
            reason="G_rK = 0 for the chosen row: no counterexample constructed",
        )
    alpha = 2 * s.u_h[r] / nrm
    xhat_j = tuple(-alpha * v for v in kr)
    return done(
        Status.FAIL,
        method="exact counterexample",
        witness={"agent": i + 1, "neighbour": j + 1, "row": r + 1, "x_hat_j": _fvec(xhat_j)},
        reason=(
            f"docs/theory.md §9.10: x_{i + 1} = 0 satisfies the terminal constraint (0 ≤ β_s²/M) whatever the neighbours "
            f"predict, but with x̂_{j + 1}(k+N) = the witness and the other neighbours at 0, input row {r + 1} of the linear "
            f"protocol is {float(2 * s.u_h[r]):g} = 2·g_{r + 1}"
        ),
    )


# ----------------------------------------------------------------- the producers


def _admissible(run: Run) -> tuple[Certificate, Fraction | None]:
    return run.memo("dmpc.admissible", lambda: certify_terminal_admissible(run.scenario))


def _s2(run: Run, e: Entry) -> Certificate:
    run.say("dmpc: S2, modes, terminal admissibility")
    return certify_s2_lyapunov(run.scenario)


def run_reference(run: Run) -> Reference:

    def make() -> Reference:
        run.say("dmpc: the reference trajectory (exact)")
        return reference(run.scenario)

    return run.memo(ids.DMPC_REFERENCE, make)


Plans = list[list[tuple[Fraction, ...]]] | None


def _initial_thesis(run: Run) -> tuple[Certificate, Plans]:
    def make() -> tuple[Certificate, Plans]:
        run.say("dmpc: local problems at k = 0 and k = 1")
        return certify_initial_feasibility(run.scenario, run.say)

    return run.memo("dmpc.initial", make)


def _initial_corrected(run: Run) -> tuple[Certificate, Plans]:
    from certify.dmpc.corrected import certify_initial_corrected

    def make() -> tuple[Certificate, Plans]:
        ref = run_reference(run)
        run.say("dmpc: local problems at k = 0 (reach the reference)")
        return certify_initial_corrected(run.scenario, ref, run.say)

    return run.memo("dmpc.initial", make)


def _tightened(run: Run, e: Entry) -> Certificate:
    run.say("dmpc: tightened local input sets")
    return certify_tightened_inputs(run.scenario)


def _recursive_corrected(run: Run, e: Entry) -> Certificate:
    from certify.dmpc.corrected import certify_recursive_corrected

    return certify_recursive_corrected(run.statuses())


def _state_bounds(run: Run, e: Entry) -> Certificate:
    from certify.dmpc.corrected import certify_state_bounds

    return certify_state_bounds(run.scenario, run_reference(run), run.passed(ids.DMPC_MODE_DECREASE))


def _convergence(run: Run, e: Entry) -> Certificate:
    from certify.dmpc.corrected import certify_convergence

    init, plans = _initial_corrected(run)
    return certify_convergence(run.statuses(), init, plans)


def _switching(run: Run, e: Entry) -> Certificate:
    from certify.dmpc.switching import certify_switching_corrected

    return certify_switching_corrected(run.scenario, list(run.certificates.values()))


def _reference_line(run: Run, e: Entry) -> Certificate:
    from certify.dmpc.corrected import certify_reference

    return certify_reference(run.scenario, run_reference(run))


_SHARED: dict[str, Producer] = {
    ids.DMPC_S2_LYAPUNOV: _s2,
    ids.DMPC_MODE_DECREASE: lambda run, e: certify_mode_decrease(run.scenario, run.gain_enclosure),
    ids.DMPC_TERMINAL_ADMISSIBLE: lambda run, e: _admissible(run)[0],
    ids.DMPC_INVERSE_OPTIMALITY: lambda run, e: certify_inverse_optimality(run.scenario, run.gain_enclosure),
    ids.DMPC_TERMINAL_SET_AS_PUBLISHED: lambda run, e: certify_terminal_set_as_published(run.scenario),
}

THESIS_PRODUCERS: dict[str, Producer] = {
    **_SHARED,
    ids.DMPC_TIGHTENED_INPUTS: _tightened,
    ids.DMPC_INITIAL_FEASIBILITY: lambda run, e: _initial_thesis(run)[0],
    ids.DMPC_RECURSIVE_FEASIBILITY: lambda run, e: certify_recursive(run.scenario),
}
"""The thesis' variant's producers, by id (docs/theory.md §6)."""

CORRECTED_PRODUCERS: dict[str, Producer] = {
    **_SHARED,
    ids.DMPC_REFERENCE: _reference_line,
    ids.DMPC_INITIAL_FEASIBILITY: lambda run, e: _initial_corrected(run)[0],
    ids.DMPC_RECURSIVE_FEASIBILITY: _recursive_corrected,
    ids.DMPC_STATE_BOUNDS: _state_bounds,
    ids.DMPC_CONVERGENCE: _convergence,
    ids.DMPC_SWITCHING: _switching,
}
"""The corrected variant's producers, by id (Theorem R, docs/theory.md §6.5): its own
lines and those of the extensions that keep their producers here (the relative state
bound, Theorem R′; the absolute bound's is in :mod:`certify.dmpc.absolute`)."""


def thesis_artefacts(run: Run) -> DmpcResult:
    """What the thesis' variant's producers built, for the simulations and the report."""
    return DmpcResult(_initial_thesis(run)[1], _admissible(run)[1])


def corrected_artefacts(run: Run) -> DmpcResult:
    """What the corrected variant's producers built, for the simulations and the report."""
    return DmpcResult(_initial_corrected(run)[1], _admissible(run)[1])
