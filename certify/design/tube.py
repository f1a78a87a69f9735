"""The tube scheme's gain search (docs/theory.md §4.2–§4.3): float design, proved elsewhere.

Two searches, both in floating point and neither a proof: :func:`design_gain` solves the
modified Riccati equation for K and P from Q, R and ε (a scenario's ``[design]``), and
:func:`lyapunov_lmi` finds a Lyapunov matrix P for a given K.  The certificate
gain.riccati (:mod:`certify.analysis.gain`) rationalises what they return and proves it
exactly, or says why not.  The distributed scheme's designer sits beside this one, in
:mod:`certify.design.dmpc`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certify.analysis.conic import solve_conic

__all__ = ["GainDesign", "design_gain", "lyapunov_lmi", "ROBUST_TRACE"]


@dataclass(frozen=True, slots=True)
class GainDesign:
    """A float design of the modified Riccati equation (docs/theory.md §4)."""

    P: np.ndarray
    K: np.ndarray
    c: float
    gamma: float
    iterations: int
    residual: float


def design_gain(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    epsilon: float,
    lam2: float,
    lam_max: float,
    *,
    max_iter: int = 20_000,
) -> GainDesign:
    """Solve AᵀPA − P + λM Q − γ AᵀPB(R + BᵀPB)⁻¹BᵀPA + εI = 0 by Riccati iteration and
    return P and K = −c(R + BᵀPB)⁻¹BᵀPA with c = 2/(λ2 + λM), γ = 4λ2λM/(λ2 + λM)².

    With γ = 1 (λ2 = λM) this is the standard DARE with weight λM Q + εI.

    Raises
    ------
    ArithmeticError
        If the iteration diverges or does not converge (no stabilising solution found).

    Examples
    --------
    >>> A = np.array([[0., 1.], [-1., 0.]]); B = np.array([[.5], [.5]])
    >>> d = design_gain(A, B, np.diag([2., 1.]), np.eye(1), 1e-3, 0.5858, 3.4142)
    >>> X = A.T @ d.P @ B @ np.linalg.solve(np.eye(1) + B.T @ d.P @ B, B.T @ d.P @ A)
    >>> res = A.T @ d.P @ A - d.P + 3.4142 * np.diag([2., 1.]) - d.gamma * X + 1e-3 * np.eye(2)
    >>> bool(np.abs(res).max() < 1e-9 * np.abs(d.P).max())
    True
    """
    n = A.shape[0]
    c = 2.0 / (lam2 + lam_max)
    gamma = 4.0 * lam2 * lam_max / (lam2 + lam_max) ** 2
    W = lam_max * Q + epsilon * np.eye(n)
    P, it = _policy_iteration(A, B, W, R, gamma)
    if P is None:
        P, it = _riccati_iteration(A, B, W, R, gamma, max_iter)
    S = R + B.T @ P @ B
    K = -c * np.linalg.solve(S, B.T @ P @ A)
    X = A.T @ P @ B @ np.linalg.solve(S, B.T @ P @ A)
    res = A.T @ P @ A - P + lam_max * Q - gamma * X + epsilon * np.eye(n)
    return GainDesign(P, K, c, gamma, it, float(np.abs(res).max()))


def _mare_operator(P: np.ndarray, A: np.ndarray, B: np.ndarray, W: np.ndarray, R: np.ndarray, gamma: float) -> np.ndarray:
    S = R + B.T @ P @ B
    X = A.T @ P @ B @ np.linalg.solve(S, B.T @ P @ A)
    out = A.T @ P @ A - gamma * X + W
    return np.asarray((out + out.T) / 2)


def _riccati_iteration(
    A: np.ndarray, B: np.ndarray, W: np.ndarray, R: np.ndarray, gamma: float, max_iter: int
) -> tuple[np.ndarray, int]:
    """P ← AᵀPA − γAᵀPB(R + BᵀPB)⁻¹BᵀPA + W from P = W (monotone; slow when γ is small)."""
    P = W.copy()
    for it in range(1, max_iter + 1):
        P_next = _mare_operator(P, A, B, W, R, gamma)
        if not np.all(np.isfinite(P_next)) or np.abs(P_next).max() > 1e14:
            raise ArithmeticError("the modified Riccati iteration diverged: no stabilising solution for this γ")
        step = np.abs(P_next - P).max()
        P = P_next
        if step <= 1e-15 * max(1.0, np.abs(P).max()):
            return P, it
    raise ArithmeticError(f"the modified Riccati iteration did not converge in {max_iter} steps")


def _policy_iteration(
    A: np.ndarray, B: np.ndarray, W: np.ndarray, R: np.ndarray, gamma: float, *, max_iter: int = 60
) -> tuple[np.ndarray | None, int]:
    """Newton-type policy iteration for the modified equation.

    With G = (R + BᵀPB)⁻¹BᵀPA the equation reads
    P = (1 − γ)AᵀPA + γ[(A − BG)ᵀP(A − BG) + GᵀRG] + W, linear in P for fixed G (a Stein
    equation, solved through its n²×n² Kronecker form).  Start from the DARE gain; give up
    (return None) when the Stein operator is not contractive.
    """
    import scipy.linalg

    n = A.shape[0]
    try:
        P0 = scipy.linalg.solve_discrete_are(A, B, W, R)
    except (ValueError, np.linalg.LinAlgError):
        return None, 0
    G = np.linalg.solve(R + B.T @ P0 @ B, B.T @ P0 @ A)
    eye = np.eye(n * n)
    P_prev = None
    for it in range(1, max_iter + 1):
        Ak = A - B @ G
        T = (1 - gamma) * np.kron(A.T, A.T) + gamma * np.kron(Ak.T, Ak.T)
        if max(abs(np.linalg.eigvals(T))) >= 1:
            return None, it
        C = W + gamma * G.T @ R @ G
        P = np.linalg.solve(eye - T, C.reshape(-1)).reshape(n, n)
        P = (P + P.T) / 2
        G = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        if P_prev is not None and np.abs(P - P_prev).max() <= 1e-14 * max(1.0, np.abs(P).max()):
            return P, it
        P_prev = P
    return (P if P_prev is not None else None), max_iter


def lyapunov_lmi(
    A: np.ndarray,
    B: np.ndarray,
    K: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    lams: tuple[float, float],
) -> tuple[list[np.ndarray] | None, str]:
    """Find P ≻ 0 with M(λ) ≺ 0 at both endpoints (linear in P for fixed K), by cvxpy
    with Clarabel.  Two solves: the smallest trace τ* of P (the tightest cost bound), then,
    among the P with trace P ≤ ROBUST_TRACE·τ*, the one with the largest margin t in
    M(λ) ⪯ −tI — the first alone sits on the boundary (margins of 10⁻⁷, which say nothing
    of robustness), the second buys a margin a user can read for at most twice the cost
    bound.  Returns (the candidates, robust first, or None; the first solve's status); the
    first solve must end ``optimal``.
    """
    import cvxpy as cp

    n = A.shape[0]
    scale = max(1.0, float(np.abs(Q).max()), float(np.abs(K.T @ R @ K).max()) * max(lams) ** 2)
    delta = 1e-7 * scale
    P = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    # with Q = R = 0 the inequality is homogeneous in P: any multiple of a solution is one,
    # so P is normalised by P ⪰ I (else the smallest trace shrinks P, and every margin, to δ)
    homogeneous = not np.any(Q) and not np.any(R)
    cons = [P >> (1.0 if homogeneous else delta) * np.eye(n)]
    exprs = []
    for lam in lams:
        F = A + lam * B @ K
        expr = F.T @ P @ F - P + lam * Q + lam**2 * (K.T @ R @ K)
        exprs.append((expr + expr.T) / 2)
    prob = cp.Problem(cp.Minimize(cp.trace(P)), cons + [e << -delta * np.eye(n) for e in exprs])
    status = solve_conic(prob)
    if status != cp.OPTIMAL or P.value is None:
        return None, status
    tight = np.asarray(P.value)
    tau = float(np.trace(tight))
    robust = cp.Problem(
        cp.Maximize(t), cons + [e << -t * np.eye(n) for e in exprs] + [cp.trace(P) <= ROBUST_TRACE * tau, t >= delta]
    )
    # an inaccurate status is acceptable here: this P is only a candidate, proved exactly
    # (or rejected) by the caller, and the tight P stays the fallback
    if solve_conic(robust) in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and P.value is not None:
        return [np.asarray(P.value), tight], status
    return [tight], status


ROBUST_TRACE = 2.0
"""The LMI's P may cost up to this factor of the smallest trace, for a robust margin."""
