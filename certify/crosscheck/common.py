"""What every scheme's simulations share: the tolerances that separate an alarm from
rounding, stopping, and the state-bound checks of a trajectory."""

from __future__ import annotations

from typing import Any

import numpy as np

from certify.results import FamilyRun
from certify.trusted.core.polytope import vertices
from certify.trusted.tube.model import mat_to_rows
from protocols.fleets import model_fleet, random_fleet, switching_fleet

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


def fleet_for(s: Any, family: str) -> Any:
    """The true models a run of ``family`` simulates (Theorem H, docs/theory.md §15): None
    without ``[uncertainty]``; a heterogeneous fleet's own models; else a random fleet
    inside the bounds, and for the adversarial family the error switching to the pushing
    vertex at every step."""
    u = s.uncertainty
    if u is None:
        return None
    A_abs, B_abs = np.array(u.A_abs, dtype=float), np.array(u.B_abs, dtype=float)
    if u.models:
        A, B = np.array(s.A, dtype=float), np.array(s.B, dtype=float)
        return model_fleet(A, B, [(np.array(a, dtype=float), np.array(b, dtype=float)) for a, b in u.models])
    if family.startswith("adversarial"):
        return switching_fleet(A_abs, B_abs)
    return random_fleet(A_abs, B_abs, s.agents, s.seed)


def true_w_vertices(s: Any) -> np.ndarray | None:
    """With ``[uncertainty]`` the vertices of the W the scenario gave (the scheme certifies
    with the lumped box W̃; the runs draw from W and add the model error), one zero vertex
    when it gave none; None without ``[uncertainty]``."""
    u = s.uncertainty
    if u is None:
        return None
    if u.w_H is None or u.w_h is None:
        return np.zeros((1, s.n))
    return np.array([[float(v) for v in p] for p in vertices(u.w_H, u.w_h)])
