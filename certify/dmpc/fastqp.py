"""The initial-feasibility searches of the distributed scheme, posed directly for Clarabel.

:func:`certify.dmpc.certificates.certify_initial_feasibility` needs two float searches per
agent: the initialisation problem at k = 0 (a QP over the c-sequence) and phase 1 of P_i at
k = 1 (σ* and a point of largest uniform slack).  Through cvxpy each costs 8–11 ms, almost
all of it canonicalisation; here the plan is eliminated once per degree class with the
float image of the exact plan map (x and u affine in x(0), ŝ and c), so a solve is only the
construction of one small Clarabel problem (≈ 1 ms).

Nothing here certifies: the answers are guesses that the exact checks accept or reject.
When a search fails (a status other than ``Solved``, a failed factorisation) the caller
falls back to the cvxpy formulation in :mod:`protocols.dmpc`, which also gives the duals a
refutation needs.  Every solve builds a fresh solver (no warm start), so an agent's answer
depends on its own data only.
"""

from __future__ import annotations

from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp

from certify.trusted.dmpc_model import plan_map
from certify.trusted.scenario import Scenario

__all__ = ["FastLocal"]


def _settings() -> Any:
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.max_threads = 1
    return st


class FastLocal:
    """The two searches for one degree class d and deviation bound Δ.

    Parameters
    ----------
    s : Scenario
        A validated dmpc scenario of the thesis' variant (K, S2 ≻ 0, β_s given).
    degree, delta : int, float
        The class: the number of neighbours and the agent's Δ_i.
    """

    def __init__(self, s: Scenario, degree: int, delta: float) -> None:
        assert s.K is not None and s.S2 is not None and s.beta_s is not None
        N, n, m = s.horizon, s.n, s.m
        self.N, self.n, self.m = N, n, m
        P = plan_map(s, degree)
        F = np.array([float(v) for v in P.entries()], dtype=float).reshape(P.nrows(), P.ncols())
        nx, nc = (N + 1) * n, N * m
        self.X, self.U = F[:nx], F[nx:]  # rows x(0..N), u(0..N−1); columns [x0; ŝ(0..N−1); c]
        self.nc = nc
        G = np.array([[float(v) for v in r] for r in s.u_H])
        self.g = np.array([float(v) for v in s.u_h])
        self.Gb = np.kron(np.eye(N), G)  # rows (t, r)
        self.GUc = self.Gb @ self.U[:, -nc:]
        self.gt = np.tile(self.g, N)
        self.degree, self.delta = degree, delta
        self.S2 = np.array([[float(v) for v in r] for r in s.S2])
        self.cap = float(s.beta_s * s.beta_s / s.agents)
        self.root = np.sqrt(degree) * np.linalg.cholesky(self.S2).T  # d·xᵀS2x = ‖root·x‖²
        self._build()

    def _affine(self, x0: np.ndarray, s_hat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = np.concatenate([x0, s_hat[: self.N].ravel()])
        k = w.size
        return self.X[:, :k] @ w, self.U[:, :k] @ w

    def k0(self, x0: np.ndarray, s_hat: np.ndarray) -> np.ndarray | None:
        """The initialisation problem min ‖c‖² s.t. G u(t) ≤ g: the inputs u (N × m) of its
        float optimum, or ``None``."""
        _xa, ua = self._affine(x0, s_hat)
        b = self.gt - self.Gb @ ua
        sol = _solve(self._k0_P, np.zeros(self.nc), self._k0_A, b, [clarabel.NonnegativeConeT(b.size)])
        if sol is None:
            return None
        return (ua + self.U[:, -self.nc :] @ sol).reshape(self.N, self.m)

    def phase1(self, x0: np.ndarray, s_hat: np.ndarray, x_hat: np.ndarray) -> tuple[float, np.ndarray] | None:
        """Phase 1 of P_i at k = 1: (σ*, c) minimising σ ≥ −1 with every constraint relaxed
        by σ times its scale (inputs g, squared deviations Δ² at t = 1..N−1, terminal
        β_s²/M), or ``None``.

        A quadratic constraint ‖v‖² ≤ w is the rotated cone ‖(2√ρ·v, w − ρ)‖ ≤ w + ρ, with
        ρ the constraint's scale (Δ², β_s²/M) so that the cone is well conditioned; the
        variables are z = (c, σ) and every row is Clarabel's s = b − A z."""
        N, n, nc = self.N, self.n, self.nc
        xa, ua = self._affine(x0, s_hat)
        d2, cap = self.delta**2, self.cap
        kd, kc = 2.0 * np.sqrt(d2), 2.0 * np.sqrt(cap)
        rhs = [self.gt - self.Gb @ ua, np.ones(1)]  # inputs G u − g(1 + σ) ≤ 0; σ ≥ −1
        for t in range(1, N):  # ‖x(t) − x̂(t)‖² ≤ Δ²(1 + σ)
            rhs.append(np.concatenate([[2 * d2], kd * (xa[t * n : (t + 1) * n] - x_hat[t]), [0.0]]))
        h = self.S2 @ s_hat[N]  # d·x(N)ᵀS2x(N) − x(N)ᵀS2ŝ(N) ≤ cap(1 + σ)
        xN = xa[N * n :]
        w_off = cap + float(h @ xN)
        rhs.append(np.concatenate([[w_off + cap], kc * (self.root @ xN), [w_off - cap]]))
        w_lin = np.concatenate([h @ self.X[N * n :, -nc:], [cap]])
        A = np.vstack([self._p1_A, -w_lin[None, :], self._p1_term, -w_lin[None, :]])
        q = np.zeros(nc + 1)
        q[nc] = 1.0
        sol = _solve(self._p1_P, q, sp.csc_matrix(A), np.concatenate(rhs), self._p1_cones)
        if sol is None:
            return None
        return float(sol[nc]), sol[:nc].reshape(N, self.m)

    def _build(self) -> None:
        """The data that do not depend on the agent's values, once per class."""
        N, n, nc = self.N, self.n, self.nc
        Xc = self.X[:, -nc:]
        self._k0_P = sp.csc_matrix(2.0 * np.eye(nc))
        self._k0_A = sp.csc_matrix(self.GUc)
        d2, cap = self.delta**2, self.cap
        kd, kc = 2.0 * np.sqrt(d2), 2.0 * np.sqrt(cap)
        sig = np.eye(1, nc + 1, nc)
        blocks = [np.hstack([self.GUc, -self.gt[:, None]]), -sig]
        cones: list[Any] = [clarabel.NonnegativeConeT(self.gt.size + 1)]
        for t in range(1, N):
            v_lin = np.hstack([Xc[t * n : (t + 1) * n], np.zeros((n, 1))])
            blocks += [-d2 * sig, -kd * v_lin, -d2 * sig]
            cones.append(clarabel.SecondOrderConeT(n + 2))
        self._p1_A = np.vstack(blocks)
        self._p1_term = -kc * np.hstack([self.root @ Xc[N * n :], np.zeros((n, 1))])
        cones.append(clarabel.SecondOrderConeT(n + 2))
        self._p1_cones = cones
        self._p1_P = sp.csc_matrix((nc + 1, nc + 1))


def _solve(P: Any, q: np.ndarray, A: Any, b: np.ndarray, cones: list[Any]) -> np.ndarray | None:
    """Clarabel's primal solution, or ``None`` unless the status is ``Solved``."""
    try:
        sol = clarabel.DefaultSolver(P, q, A, b, cones, _settings()).solve()
    except Exception:  # noqa: BLE001 - any solver failure is only a failed search
        return None
    if sol.status != clarabel.SolverStatus.Solved:
        return None
    return np.asarray(sol.x)


class FastTracking:
    """The corrected scheme's initial tracking problem of one agent, posed for Clarabel.

    min Σ_{t<N} ‖x(t) − r(t)‖² + ‖u(t) − ν(t)‖² over u, subject to G u(t) ≤ (1 − margin)·g
    and x(N) = r(N), with x = P_x x(0) + P_u u eliminated by the float image of the exact
    predictor (the same for every agent).  Returns the float inputs, or ``None`` when the
    status is not ``Solved`` (the caller then searches with cvxpy, which also finds the
    closest reachable point a refutation needs).
    """

    def __init__(self, s: Scenario, margin: float) -> None:
        from certify.trusted.dmpc_corrected import predictor

        N, n, m = s.horizon, s.n, s.m
        self.N, self.n, self.m = N, n, m
        P, _GN = predictor(s)
        F = np.array([float(v) for v in P.entries()], dtype=float).reshape(P.nrows(), P.ncols())
        self.Px, Pu = F[:, :n], F[:, n:]
        Pt, self.PuN = Pu[: N * n], Pu[N * n :]
        self.Pt = Pt
        nu = N * m
        self.P = sp.csc_matrix(sp.triu(2.0 * (Pt.T @ Pt + np.eye(nu))))
        G = np.array([[float(v) for v in r] for r in s.u_H])
        g = np.array([float(v) for v in s.u_h])
        self.A = sp.csc_matrix(np.vstack([self.PuN, np.kron(np.eye(N), G)]))
        self.b_ineq = np.tile((1.0 - margin) * g, N)
        self.cones = [clarabel.ZeroConeT(n), clarabel.NonnegativeConeT(self.b_ineq.size)]

    def plan(self, x0: np.ndarray, r: np.ndarray, nu: np.ndarray) -> np.ndarray | None:
        """Agent i's float inputs (N × m) from x_i(0), r_i(0..N) ((N+1) × n) and ν_i(0..N−1)."""
        N, n = self.N, self.n
        free = self.Px @ x0
        q = 2.0 * (self.Pt.T @ (free[: N * n] - r[:N].ravel()) - nu.ravel())
        b = np.concatenate([r[N] - free[N * n :], self.b_ineq])
        sol = _solve(self.P, q, self.A, b, self.cones)
        return None if sol is None else sol.reshape(N, self.m)
