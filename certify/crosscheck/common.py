"""What every scheme's simulations share: the tolerances that separate an alarm from
rounding, stopping, and the state-bound checks of a trajectory."""

from __future__ import annotations

from typing import Any

import numpy as np

from certify.results import FamilyRun
from certify.trusted.tube.model import mat_to_rows

LYAPUNOV_TOLERANCE = 1e-9


"""Relative increase of V = xᵀ(L⊗S2)x in one step that counts as an increase (float
rounding of a strictly decreasing V is ~1e-15 relative)."""


INPUT_TOLERANCE = 1e-6


"""Relative slack below which a simulated input counts as outside U (solver tolerance is
~1e-8, so anything beyond 1e-6 of the bound cannot be numerical noise)."""


def floats(m: Any) -> np.ndarray:
    return np.array(mat_to_rows(m), dtype=float)


def step_control(say: Any, stop: Any, label: str) -> Any:
    from protocols.control import StepControl

    return StepControl(stop=stop or (lambda: False), say=say, label=label)


def stopped(summ: dict[str, Any], ran: int, steps: int) -> None:
    """Record in a family's summary that the user stopped it after ``ran`` of ``steps``."""
    if ran < steps:
        summ["stopped_at"] = ran
        summ["requested_steps"] = steps


def state_use(s: Any, states: list[np.ndarray]) -> dict[str, list[float]]:
    """Per step, how much of the relative state bound the simulation uses: max over the
    constrained pairs and rows of H_r(x_i − x_j)/h_r (``relative_use``); 1 is the bound
    itself (``states``: agent × state arrays).  An extension's own bound is recorded by its
    run check (:func:`certify.extensions.check_runs`)."""
    out: dict[str, list[float]] = {}
    if s.relative is not None:
        H = np.array([[float(v) for v in r] for r in s.relative.H])
        h = np.array([float(v) for v in s.relative.h])
        use = []
        for X in states:
            Y = X @ H.T  # agent × row
            if s.relative.pairs == "all":
                use.append(float(((Y.max(axis=0) - Y.min(axis=0)) / h).max()))
            else:
                pairs = np.array(s.state_pairs)
                use.append(float(((Y[pairs[:, 0]] - Y[pairs[:, 1]]) / h[None, :]).max()))
        out["relative_use"] = use
    return out


def relative_slack(s: Any, states: list[np.ndarray]) -> float:
    """min over the steps, the constrained pairs and the rows of h_r − H_r(x_i − x_j); for
    every pair, max_(i,j) H_r(x_i − x_j) = max_i H_rx_i − min_j H_rx_j, in O(M)."""
    H = np.array([[float(v) for v in r] for r in s.relative.H])
    h = np.array([float(v) for v in s.relative.h])
    worst = float("inf")
    if s.relative.pairs == "all":
        for X in states:
            Y = X @ H.T  # agent × row
            worst = min(worst, float((h - (Y.max(axis=0) - Y.min(axis=0))).min()))
        return worst
    pairs = np.array(s.state_pairs)
    for X in states:
        D = X[pairs[:, 0]] - X[pairs[:, 1]]  # one row per pair
        worst = min(worst, float((h[None, :] - D @ H.T).min()))
    return worst


def dense_laplacian(g: Any) -> np.ndarray:
    """A member's Laplacian as a dense float matrix (the families searched are small)."""
    L = np.zeros((g.agents, g.agents))
    for i, row in enumerate(g.laplacian_rows()):
        for j, v in row.items():
            L[i, j] = float(v)
    return L


def runs(families: dict[str, dict[str, Any]]) -> dict[str, FamilyRun]:
    """The simulators' summaries as typed records (the bundle keeps each summary whole)."""
    return {name: FamilyRun.of(summ) for name, summ in families.items()}
