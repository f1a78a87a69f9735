"""Many LPs over one growing polyhedron, warm-started: max cᵀx s.t. Hx ≤ h (x free).

A :class:`LPSession` keeps one HiGHS model.  Rows are appended as a search goes on
(:meth:`add_rows`), and each :meth:`maximize` only changes the objective, so the dual
simplex restarts from the previous optimal basis — a handful of pivots instead of a cold
solve.  Results are floats with the basis' tight rows; nothing here proves anything
(:mod:`sets.witness` and the exact checks do).
"""

from __future__ import annotations

from dataclasses import dataclass

import highspy
import numpy as np

from sets._lp import _STATUS, LPStatus, quiet_highs

__all__ = ["LPSession", "SessionResult"]


@dataclass(frozen=True, slots=True)
class SessionResult:
    """The outcome of one maximisation."""

    status: LPStatus
    value: float | None
    x: np.ndarray | None
    duals: np.ndarray | None  # nonnegative multipliers of the rows
    active: tuple[int, ...]  # rows tight in the final basis


class LPSession:
    """max cᵀx over {x ∈ R^dim : Hx ≤ h}, with rows added over time.

    Solved through its dual, min hᵀy s.t. Hᵀy = c, y ≥ 0: ``dim`` equality rows, one
    column per polyhedron row.  Adding a row adds a column (the basis stays feasible) and
    a new objective only changes the right-hand side (dual simplex from the last basis),
    so each solve works with a basis of size ``dim`` however many rows there are —
    several times faster than the primal form on the degenerate polytopes of an
    admissible-set search.  The optimal y are the row multipliers; the equality rows'
    duals are the maximiser x.

    Parameters
    ----------
    dim : int
        Number of variables (all free).
    """

    def __init__(self, dim: int) -> None:
        self.dim = dim
        self.rows = 0
        self._h = quiet_highs()
        self._idx = np.arange(dim, dtype=np.int32)
        zero = np.zeros(dim)
        for _ in range(dim):
            self._h.addRow(0.0, 0.0, 0, np.zeros(0, dtype=np.int32), zero[:0])

    def add_rows(self, H: np.ndarray, h: np.ndarray) -> None:
        """Append the rows H x ≤ h."""
        H = np.atleast_2d(np.asarray(H, dtype=float))
        h = np.asarray(h, dtype=float).ravel()
        if H.shape != (h.size, self.dim) or not (np.all(np.isfinite(H)) and np.all(np.isfinite(h))):
            raise ValueError("add_rows: rows must be finite and match the dimension")
        if h.size == 0:
            return
        cols, rows = np.nonzero(H)  # column j of the dual = row j of H
        start = np.searchsorted(cols, np.arange(h.size)).astype(np.int32)
        self._h.addCols(
            h.size,
            h,
            np.zeros(h.size),
            np.full(h.size, highspy.kHighsInf),
            cols.size,
            start,
            rows.astype(np.int32),
            H[cols, rows],
        )
        self.rows += h.size

    def maximize(self, c: np.ndarray) -> SessionResult:
        """max cᵀx over the current rows (warm-started from the last basis)."""
        c = np.asarray(c, dtype=float).ravel()
        if c.size != self.dim or not np.all(np.isfinite(c)):
            raise ValueError("maximize: the objective must be finite and match the dimension")
        if self.rows == 0:
            return SessionResult(LPStatus.UNBOUNDED, None, None, None, ())
        self._h.changeRowsBounds(self.dim, self._idx, c, c)  # type: ignore[attr-defined]
        self._h.run()
        raw = self._h.getModelStatus()
        if raw == highspy.HighsModelStatus.kInfeasible:  # no y: the primal is unbounded along c
            return SessionResult(LPStatus.UNBOUNDED, None, None, None, ())
        if raw == highspy.HighsModelStatus.kUnbounded:  # the dual is unbounded: the primal is empty
            return SessionResult(LPStatus.INFEASIBLE, None, None, None, ())
        if _STATUS.get(raw) is not LPStatus.OPTIMAL:
            return SessionResult(LPStatus.ERROR, None, None, None, ())
        sol = self._h.getSolution()
        y = np.maximum(np.array(sol.col_value, dtype=float), 0.0)
        x = np.array(sol.row_dual, dtype=float)
        basis = self._h.getBasis()
        active: tuple[int, ...] = ()
        if basis.valid:
            active = tuple(i for i, st in enumerate(basis.col_status) if st == highspy.HighsBasisStatus.kBasic)
        value = float(self._h.getInfo().objective_function_value)
        return SessionResult(LPStatus.OPTIMAL, value, x, y, active)
