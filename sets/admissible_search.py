"""A float search for admissible sets that keeps the evidence an exact proof needs.

For x⁺ = Φx and output rows C, the admissible set of a constraint sequence b_0, b_1, …
is O_t = {x : C Φ^j x ≤ b_j, j = 0..t}.  The Gilbert–Tan iteration adds the rows of step
j that are not implied by the rows kept so far, and stops at the first step none of
whose rows cut (Gilbert & Tan, IEEE TAC 36, 1991).  Here every LP is a float LP
(:class:`sets.session.LPSession`, warm-started), rows are normalised to unit ∞-norm, and
for every row the search records *why* the next step's row for the same output is
satisfied — it was kept (its index) or it was implied (the LP's float multipliers).
Those records are the candidate dual witnesses of an exact invariance proof: they are
never trusted, only re-checked exactly with a residual bound (:mod:`certify.trusted.lp`).

The search proves nothing; a stop reached early, a tolerance, a wrong multiplier only
make the later exact proof fail.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from sets._lp import LPStatus
from sets.session import LPSession

__all__ = ["Implied", "SearchedSet", "admissible_search", "POOL"]

POOL = 400
"""Most LP maximisers kept as known points of the set."""


@dataclass(frozen=True, slots=True)
class Implied:
    """How a normalised row v (with bound b) is satisfied on the kept rows:
    v ≈ Σ_k y_k F_k with y ≥ 0 (kept row k alone: y = {k: 1})."""

    y: dict[int, float]


@dataclass
class SearchedSet:
    """The kept rows (normalised) and the evidence for the exact proof.

    Attributes
    ----------
    F, f : ndarray
        Kept rows (unit ∞-norm) and their bounds.
    step, output : list of int
        For each kept row, the step j and output row r it came from.
    scale : list of float
        The ∞-norm each kept row was divided by.
    index : int
        The last step with a kept row (the set is O_index).
    stopped : str
        ``"redundant"`` (step index + 1 added nothing: the set is invariant under the
        sequence), ``"empty"`` (a bound became ≤ 0 at step ``index + 1``) or
        ``"max_steps"``.
    successor : dict
        For kept row i of step j, how the row of step j + 1 for the same output is
        implied, and the ratio λ of their scales (C Φ^{j+1} = λ·scale_i·v_succ).
    first : dict
        For output r, how its step-0 row is implied, and its scale.
    """

    F: np.ndarray
    f: np.ndarray
    step: list[int]
    output: list[int]
    scale: list[float]
    index: int
    stopped: str
    successor: dict[int, tuple[Implied, float]] = field(default_factory=dict)
    first: dict[int, tuple[Implied, float]] = field(default_factory=dict)
    lps: int = 0


def _sparse(duals: np.ndarray) -> dict[int, float]:
    top = float(duals.max()) if duals.size else 0.0
    return {int(i): float(duals[i]) for i in np.flatnonzero(duals > 1e-14 * max(top, 1.0))}


def admissible_search(
    Phi: np.ndarray,
    C: np.ndarray,
    bounds: Callable[[int], np.ndarray],
    *,
    max_steps: int = 500,
    tol: float = 1e-9,
    progress: Callable[[int, int], None] | None = None,
) -> SearchedSet:
    """Gilbert–Tan in floats with recorded evidence (see the module docstring).

    Parameters
    ----------
    Phi : (d, d) array
    C : (p, d) array
        Output rows; step j's rows are C Φ^j.
    bounds : callable
        j ↦ the (p,) bounds of step j (a float estimate; may shrink with j).
    tol : float
        A row counts as implied when its LP maximum is at most its bound − tol (rows
        are normalised, so tol is relative to the row).
    """
    d = Phi.shape[0]
    p = C.shape[0]
    session = LPSession(d)
    rows: list[np.ndarray] = []
    rhs: list[float] = []
    step_of: list[int] = []
    out_of: list[int] = []
    scale_of: list[float] = []
    kept: dict[tuple[int, int], int] = {}
    implied: dict[tuple[int, int], tuple[Implied, float]] = {}
    R = np.array(C, dtype=float)
    lps = 0
    # points known to lie in the current set (LP maximisers): a row that one of them
    # violates cuts, and is kept without an LP
    pool = np.zeros((0, d))
    index, stopped = -1, "max_steps"
    for j in range(max_steps + 2):
        b = np.asarray(bounds(j), dtype=float)
        if j > 0 and float(b.min()) <= 0:
            index, stopped = j - 1, "empty"
            break
        added = 0
        for r in range(p):
            v = R[r]
            nrm = float(np.abs(v).max())
            if nrm == 0.0:
                implied[(j, r)] = (Implied({}), 0.0)
                continue
            vn, bn = v / nrm, float(b[r]) / nrm
            cuts = pool.shape[0] > 0 and float((pool @ vn).max()) > bn + tol
            if session.rows and not cuts:
                res = session.maximize(vn)
                lps += 1
                if res.status is LPStatus.OPTIMAL and res.value is not None and res.value <= bn - tol:
                    assert res.duals is not None
                    implied[(j, r)] = (Implied(_sparse(res.duals)), nrm)
                    continue
                if res.x is not None and float(vn @ res.x) > 0:
                    # the maximiser violates only the new row: pulled back towards 0 onto
                    # it, it is a point of the new set, deep in the direction of v
                    back = res.x * (bn / float(vn @ res.x)) * (1 - 1e-9)
                    pool = np.vstack([pool[-(POOL - 1) :], back[None, :]]) if pool.size else back[None, :]
            session.add_rows(vn[None, :], np.array([bn]))
            if pool.shape[0]:
                pool = pool[pool @ vn <= bn + tol]
            kept[(j, r)] = len(rows)
            implied[(j, r)] = (Implied({len(rows): 1.0}), nrm)
            rows.append(vn)
            rhs.append(bn)
            step_of.append(j)
            out_of.append(r)
            scale_of.append(nrm)
            added += 1
        if progress:
            progress(j, len(rows))
        if j > 0 and added == 0:
            index, stopped = j - 1, "redundant"
            break
        R = R @ Phi
    out = SearchedSet(
        F=np.array(rows).reshape(len(rows), d),
        f=np.array(rhs),
        step=step_of,
        output=out_of,
        scale=scale_of,
        index=index if index >= 0 else max(step_of, default=0),
        stopped=stopped,
        lps=lps,
    )
    for i, (j, r) in enumerate(zip(step_of, out_of, strict=True)):
        nxt = implied.get((j + 1, r))
        if nxt is not None:
            how, s_next = nxt
            out.successor[i] = (how, s_next / scale_of[i])
    for r in range(p):
        if (0, r) in implied:
            out.first[r] = implied[(0, r)]
    return out
