"""The one place that solves linear programs: HiGHS through highspy.

Every HiGHS model status is mapped explicitly; anything but OPTIMAL, INFEASIBLE or
UNBOUNDED is ERROR (fail closed).  Results carry the primal point, the row duals (as
nonnegative multipliers of the ≤ rows of a maximisation) and the active rows of the
final basis, from which exact witnesses are rebuilt (see :mod:`sets.witness`).
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from enum import StrEnum

import highspy
import numpy as np

__all__ = ["LPStatus", "LPResult", "maximize"]


class LPStatus(StrEnum):
    """Closed set of LP outcomes."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    ERROR = "error"


_STATUS = {
    highspy.HighsModelStatus.kOptimal: LPStatus.OPTIMAL,
    highspy.HighsModelStatus.kInfeasible: LPStatus.INFEASIBLE,
    highspy.HighsModelStatus.kUnbounded: LPStatus.UNBOUNDED,
}


@dataclass(frozen=True, slots=True)
class LPResult:
    """max cᵀx s.t. Hx ≤ h (x free)."""

    status: LPStatus
    x: np.ndarray | None
    value: float | None
    duals: np.ndarray | None
    active: tuple[int, ...]
    message: str


_SOLVER: highspy.Highs | None = None


def quiet_highs() -> highspy.Highs:
    """A fresh HiGHS instance with its banner and logging kept off our stdout, simplex
    without presolve (so bases refer to the original rows) and tight tolerances: bases
    are rebuilt exactly afterwards, and a basis optimal only to 1e-7 is often infeasible
    over Q when the deciding rows are close."""
    # HiGHS prints a banner from C++ when constructed
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
    h.setOptionValue("output_flag", False)
    h.setOptionValue("log_to_console", False)
    h.setOptionValue("presolve", "off")
    h.setOptionValue("solver", "simplex")
    h.setOptionValue("primal_feasibility_tolerance", 1e-10)
    h.setOptionValue("dual_feasibility_tolerance", 1e-10)
    return h


def _solver() -> highspy.Highs:
    global _SOLVER
    if _SOLVER is None:
        _SOLVER = quiet_highs()
    return _SOLVER


def maximize(c: np.ndarray, H: np.ndarray, h: np.ndarray) -> LPResult:
    """Solve max cᵀx subject to Hx ≤ h with HiGHS (dual simplex, presolve off so that the
    basis refers to the original rows)."""
    c = np.asarray(c, dtype=float).ravel()
    H = np.asarray(H, dtype=float)
    h = np.asarray(h, dtype=float).ravel()
    m, n = H.shape
    if c.size != n or h.size != m:
        raise ValueError(f"maximize: c has {c.size}, H is {m}×{n}, h has {h.size}")
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(H)) and np.all(np.isfinite(h))):
        raise ValueError("maximize: non-finite data")
    inf = highspy.kHighsInf
    lp = highspy.HighsLp()
    lp.num_col_ = n
    lp.num_row_ = m
    lp.col_cost_ = -c
    lp.col_lower_ = np.full(n, -inf)
    lp.col_upper_ = np.full(n, inf)
    lp.row_lower_ = np.full(m, -inf)
    lp.row_upper_ = h
    rows, cols = np.nonzero(H)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    start = np.zeros(m + 1, dtype=np.int32)
    np.add.at(start, rows + 1, 1)
    lp.a_matrix_.start_ = np.cumsum(start).astype(np.int32)
    lp.a_matrix_.index_ = cols.astype(np.int32)
    lp.a_matrix_.value_ = H[rows, cols]
    solver = _solver()
    solver.clearModel()
    solver.setOptionValue("presolve", "off")
    solver.setOptionValue("solver", "simplex")
    solver.passModel(lp)
    solver.run()
    raw = solver.getModelStatus()
    status = _STATUS.get(raw, LPStatus.ERROR)
    message = solver.modelStatusToString(raw)
    if status is not LPStatus.OPTIMAL:
        return LPResult(status, None, None, None, (), message)
    sol = solver.getSolution()
    basis = solver.getBasis()
    x = np.array(sol.col_value, dtype=float)
    duals = np.maximum(-np.array(sol.row_dual, dtype=float), 0.0)
    active: tuple[int, ...] = ()
    if basis.valid:
        active = tuple(
            i
            for i, s in enumerate(basis.row_status)
            if s in (highspy.HighsBasisStatus.kUpper, highspy.HighsBasisStatus.kLower)
        )
    return LPResult(status, x, float(c @ x), duals, active, message)
