"""A float search for admissible sets that keeps the evidence an exact proof needs.

For x⁺ = Φx and output rows C, the admissible set of a constraint sequence b_0, b_1, …
is O_t = {x : C Φ^j x ≤ b_j, j = 0..t}.  The Gilbert–Tan iteration adds the rows of step
j and stops at the first step none of whose rows cut (Gilbert & Tan, IEEE TAC 36, 1991).
Deciding that a step is *not* final takes one cutting row, and a known point of the set
that violates a row shows it cuts without any LP; so LPs are spent almost only on the
final step, whose rows all need one (their multipliers are the evidence).  Here every LP is a float LP
(:class:`sets.session.LPSession`, warm-started), rows are normalised to unit ∞-norm, and
for every row the search records *why* the next step's row for the same output is
satisfied — it was kept (its index) or it was implied (the LP's float multipliers).
Those records are the candidate dual witnesses of an exact invariance proof: they are
never trusted, only re-checked exactly with a residual bound (:mod:`certify.trusted.core.lp`).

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
    cut: tuple[np.ndarray, int, int] | None = None
    """A float point of the set before the last kept step that violates one of that step's
    rows (the point, the step, the output row): the evidence that the step is needed,
    which an exact proof of minimality can pull inside and re-check."""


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
    implied: dict[tuple[int, int], tuple[Implied, float]] = {}
    R = np.array(C, dtype=float)
    lps = 0
    # points known to lie in the current set (LP maximisers pulled back onto the row
    # they violated): a row one of them violates cuts, and needs no LP
    pool = np.zeros((0, d))
    index, stopped = -1, "max_steps"
    cut: tuple[np.ndarray, int, int] | None = None

    def keep(j: int, r: int, vn: np.ndarray, bn: float, nrm: float) -> None:
        nonlocal pool
        session.add_rows(vn[None, :], np.array([bn]))
        if pool.shape[0]:
            pool = pool[pool @ vn <= bn + tol]
        implied[(j, r)] = (Implied({len(rows): 1.0}), nrm)
        rows.append(vn)
        rhs.append(bn)
        step_of.append(j)
        out_of.append(r)
        scale_of.append(nrm)

    for j in range(max_steps + 2):
        b = np.asarray(bounds(j), dtype=float)
        if j > 0 and float(b.min()) <= 0:
            index, stopped = j - 1, "empty"
            break
        norms = np.abs(R).max(axis=1)
        live = [r for r in range(p) if norms[r] > 0.0]
        for r in range(p):
            if norms[r] == 0.0:
                implied[(j, r)] = (Implied({}), 0.0)
        V = R[live] / norms[live, None]
        bn = b[live] / norms[live]
        # the step is final only if every row is implied; one row that cuts settles that
        # it is not, and then the step's rows are kept without LPs (a redundant row
        # costs the later LPs a little, an LP per row costs far more)
        cuts = bool(pool.shape[0]) and bool(((pool @ V.T).max(axis=0) > bn + tol).any())
        if cuts:  # the most violating known point, for the minimality proof
            excess = pool @ V.T - bn[None, :]
            ci, ck = np.unravel_index(int(np.argmax(excess)), excess.shape)
            cut = (pool[int(ci)].copy(), j, live[int(ck)])
        proved: dict[int, Implied] = {}
        if not cuts and session.rows:
            slack = bn - ((pool @ V.T).max(axis=0) if pool.shape[0] else np.zeros(len(live)))
            for k in np.argsort(slack):
                res = session.maximize(V[k])
                lps += 1
                if res.status is LPStatus.OPTIMAL and res.value is not None and res.value <= bn[k] - tol:
                    assert res.duals is not None
                    proved[int(k)] = Implied(_sparse(res.duals))
                    continue
                cuts = True
                if res.x is not None and res.value is not None and res.value > bn[k] + tol:
                    cut = (np.array(res.x, dtype=float), j, live[int(k)])
                if res.x is not None and float(V[k] @ res.x) > 0:
                    back = res.x * (bn[k] / float(V[k] @ res.x)) * (1 - 1e-9)
                    pool = np.vstack([pool[-(POOL - 1) :], back[None, :]]) if pool.size else back[None, :]
                break
        elif not session.rows:
            cuts = True
        if not cuts:
            for k, how in proved.items():
                implied[(j, live[k])] = (how, float(norms[live[k]]))
            index, stopped = j - 1, "redundant"
            if progress:
                progress(j, len(rows))
            break
        for k, r in enumerate(live):
            if k in proved:
                implied[(j, r)] = (proved[k], float(norms[r]))
            else:
                keep(j, r, V[k], float(bn[k]), float(norms[r]))
        if progress:
            progress(j, len(rows))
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
    final = index if index >= 0 else max(step_of, default=0)
    out.cut = cut if cut is not None and cut[1] == final else None
    for i, (j, r) in enumerate(zip(step_of, out_of, strict=True)):
        nxt = implied.get((j + 1, r))
        if nxt is not None:
            how, s_next = nxt
            out.successor[i] = (how, s_next / scale_of[i])
    for r in range(p):
        if (0, r) in implied:
            out.first[r] = implied[(0, r)]
    return out
