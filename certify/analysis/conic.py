"""One way to run a float conic search (cvxpy + Clarabel) for the producers.

Only a status of ``optimal`` is ever used: the callers rationalise the solution and the
exact checks decide; anything else (an inaccurate status, a solver error) ends as
INCONCLUSIVE with the status as its reason.
"""

from __future__ import annotations

import warnings
from typing import Any

__all__ = ["solve_conic"]


def solve_conic(prob: Any) -> str:
    """Solve a cvxpy problem with Clarabel, quietly; the status, or ``"solver error: …"``."""
    import cvxpy as cp

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prob.solve(solver=cp.CLARABEL, warm_start=False)  # a solve depends on its data only
    except (cp.error.SolverError, ValueError) as exc:
        return f"solver error: {str(exc)[:120]}"
    return str(prob.status)
