"""The registry of extensions, producer side: what a feature that adds certificates brings
to the run, the simulations and the report.

Each record here has the key of one record of :mod:`certify.trusted.extensions` (which
says where the feature's lines go, their premises, scope, claims and checker rules).  It
may bring

- its producers, per scheme key (``producers()``, imported on first use): the pipeline
  asks the applied extensions' tables, then the scheme's own, then the shared one (an
  extension produces the lines it adds and those it restates, as the disturbance does the
  corrected variant's feasibility and convergence lines);
- a check of every simulated run (``check_run``): what the run used of the feature's
  bound and, when a certificate claims the run, the soundness alarm;
- the report's lines (``report_rows``: a summary key and what it measures) and its
  per-step figure (``use_key``: the summary key of the share of the bound each step used).

An extension whose producers stay in a scheme's table (the relative bound's, which the
tube's terminal search shares; the network's) has a record with nothing in it but its key.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING, Any

import numpy as np

from certify.certificate import Certificate, Status
from certify.results import Contradiction
from certify.trusted.core import ids
from certify.trusted.core.scenario import Scenario
from certify.trusted.extensions import EXTENSIONS

if TYPE_CHECKING:
    from certify.producers import Producer

__all__ = ["Feature", "FEATURES", "features_of", "check_runs", "RUN_TOLERANCE"]

RUN_TOLERANCE = 1e-6
"""Relative slack below which a simulated state counts as outside a bound (as inputs do)."""

RunCheck = Callable[[Scenario, list[np.ndarray], Mapping[str, Certificate], dict[str, Any], list[Contradiction], str], None]


@dataclass(frozen=True, slots=True)
class Feature:
    """One extension, as the producers, the simulations and the report know it.

    Attributes
    ----------
    key : str
        The trusted registry's key.
    producers : callable, optional
        ``producers()``: per scheme key, the producers of the lines it adds there.
    check_run : callable, optional
        ``check_run(s, states, claims, summary, alarms, family)``: records in a run's
        ``summary`` what the run (``states``: agent × state arrays per step) used of the
        bound, and appends to ``alarms`` a contradiction when a certificate among
        ``claims`` (those that claim this run, by id) is PASS yet the run breaks it.
    report_rows : tuple of (str, str)
        Summary keys the report turns into a line each, with what they measure.
    use_key : str
        The summary key of the share of its bound each step used (the report draws it
        against 1); empty when it has none.
    """

    key: str
    producers: Callable[[], Mapping[str, Mapping[str, Producer]]] | None = None
    check_run: RunCheck | None = None
    report_rows: tuple[tuple[str, str], ...] = ()
    use_key: str = ""


# ---------------------------------------------------------------- the relative state bound


def _relative_measures(s: Scenario, states: list[np.ndarray]) -> tuple[list[float], float]:
    """In one pass over the steps: per step the largest H_r(x_i − x_j)/h_r over the
    constrained pairs and rows (1 is the bound), and the smallest slack h_r − H_r(x_i − x_j)
    over every step; for every pair, max_(i,j) H_r(x_i − x_j) = max_i H_rx_i − min_j H_rx_j,
    in O(M)."""
    assert s.relative is not None
    H = np.array([[float(v) for v in r] for r in s.relative.H])
    h = np.array([float(v) for v in s.relative.h])
    pairs = None if s.relative.pairs == "all" else np.array(s.state_pairs)
    use, worst = [], float("inf")
    for X in states:
        Y = X @ H.T  # agent × row
        spread = (Y.max(axis=0) - Y.min(axis=0))[None, :] if pairs is None else Y[pairs[:, 0]] - Y[pairs[:, 1]]
        use.append(float((spread / h[None, :]).max()))
        worst = min(worst, float((h[None, :] - spread).min()))
    return use, worst


def _relative_run(
    s: Scenario,
    states: list[np.ndarray],
    claims: Mapping[str, Certificate],
    summ: dict[str, Any],
    out: list[Contradiction],
    family: str,
) -> None:
    """The share of the relative bound each step used (``relative_use``), the smallest slack
    (``min_state_slack``, unless the simulator recorded its own per-step value: the tube's
    QP rows), and the alarm when dmpc.state_bounds claims the run (Theorems Rₛ, R′ₛ; a PASS
    rests on its premises, so it is PASS only with them) and the run leaves the bound.  The
    tube's alarm is raised step by step by its simulation, against its QP's rows."""
    summ["relative_use"], slack = _relative_measures(s, states)
    summ.setdefault("min_state_slack", slack)
    claim = claims.get(ids.DMPC_STATE_BOUNDS)
    if claim is not None and claim.status is Status.PASS and slack < -RUN_TOLERANCE:
        out.append(Contradiction(family, None, claim.id, f"a relative state bound is off by {-slack:.3g}"))


# ---------------------------------------------------------------- the absolute state bound


def _absolute_producers() -> Mapping[str, Mapping[str, Producer]]:
    from certify.dmpc.absolute import PRODUCERS as CORRECTED
    from certify.tube.absolute import PRODUCERS as TUBE

    return {"tube": TUBE, "dmpc-corrected": CORRECTED}


def _absolute_run(
    s: Scenario,
    states: list[np.ndarray],
    claims: Mapping[str, Certificate],
    summ: dict[str, Any],
    out: list[Contradiction],
    family: str,
) -> None:
    """Per step the largest H_a x_i/h_a over the agents and rows (``absolute_use``; 1 is the
    bound), the smallest slack h_a − H_a x_i (``min_absolute_slack``), and the alarm when
    tube.absolute_states or dmpc.absolute_states claims the run and it leaves the bound."""
    assert s.absolute is not None
    Ha = np.array([[float(v) for v in r] for r in s.absolute.H])
    ha = np.array([float(v) for v in s.absolute.h])
    summ["absolute_use"] = [float(((X @ Ha.T) / ha[None, :]).max()) for X in states]
    slack = min(float((ha[None, :] - X @ Ha.T).min()) for X in states)
    summ["min_absolute_slack"] = slack
    claim = next((claims[i] for i in (ids.TUBE_ABSOLUTE_STATES, ids.DMPC_ABSOLUTE_STATES) if i in claims), None)
    if claim is not None and claim.status is Status.PASS and slack < -RUN_TOLERANCE * float(np.abs(ha).max()):
        out.append(Contradiction(family, None, claim.id, f"an absolute state bound is off by {-slack:.3g}"))


# ---------------------------------------------------------------- the disturbance (corrected scheme)


def _disturbance_producers() -> Mapping[str, Mapping[str, Producer]]:
    from certify.dmpc.disturbance import PRODUCERS

    return {"dmpc-corrected": PRODUCERS}


def _disturbance_run(
    s: Scenario,
    states: list[np.ndarray],
    claims: Mapping[str, Certificate],
    summ: dict[str, Any],
    out: list[Contradiction],
    family: str,
) -> None:
    """Per step the largest ‖x_i − x_j‖∞ over every pair (max − min per state, O(M)) against
    Theorem R_w's bound at that step, ζ + 2√J̄ + the reference's own spread (the simulator
    records it as ``reference_spread``): ``tube_use`` (1 is the bound), and the alarm when
    dmpc.convergence claims the run and it leaves the bound."""
    spread = [float((X.max(axis=0) - X.min(axis=0)).max()) for X in states]
    summ["max_disagreement_inf"] = max(spread)
    claim = claims.get(ids.DMPC_CONVERGENCE)
    ref = summ.get("reference_spread")
    if claim is None or claim.status is not Status.PASS or not ref:
        return
    zeta = float(Fraction(claim.witness["zeta"]))
    root = max(float(Fraction(v)) for v in claim.witness["J"]) ** 0.5
    bound = [zeta + 2 * root + r for r in ref]
    summ["tube_use"] = [d / b if b > 0 else 0.0 for d, b in zip(spread, bound, strict=False)]
    summ["ultimate_bound"] = zeta
    over = next((k for k, (d, b) in enumerate(zip(spread, bound, strict=False)) if d > b * (1 + RUN_TOLERANCE)), None)
    if over is not None:
        out.append(
            Contradiction(
                family,
                over,
                claim.id,
                f"max ‖x_i − x_j‖∞ = {spread[over]:.4g} exceeds ζ + 2√J̄ + the reference's spread = {bound[over]:.4g}",
            )
        )


# ---------------------------------------------------------------- model error (Theorem H)


def _uncertainty_producers() -> Mapping[str, Mapping[str, Producer]]:
    from certify.producers import theorem_h

    return {"tube": {ids.MODEL_UNCERTAINTY: theorem_h}, "dmpc-corrected": {ids.MODEL_UNCERTAINTY: theorem_h}}


FEATURES: dict[str, Feature] = {
    f.key: f
    for f in (
        Feature(
            "relative_states",
            check_run=_relative_run,
            report_rows=(("min_state_slack", "relative"),),
            use_key="relative_use",
        ),
        Feature(
            "absolute_states",
            producers=_absolute_producers,
            check_run=_absolute_run,
            report_rows=(("min_absolute_slack", "absolute"),),
            use_key="absolute_use",
        ),
        Feature("network"),
        Feature("disturbance", producers=_disturbance_producers, check_run=_disturbance_run),
        Feature("uncertainty", producers=_uncertainty_producers),
    )
}
"""Every extension's producer side, by the trusted registry's key (a test keeps the keys equal)."""


def features_of(s: Scenario) -> tuple[Feature, ...]:
    """The producer side of the extensions a scenario has, in the registry's order."""
    return tuple(FEATURES[x.key] for x in EXTENSIONS.values() if x.applies(s))


def check_runs(
    s: Scenario,
    states: list[np.ndarray],
    claims: Mapping[str, Certificate],
    summ: dict[str, Any],
    out: list[Contradiction],
    family: str,
) -> None:
    """Every applied extension's check of one simulated run (see :attr:`Feature.check_run`)."""
    if not states:
        return
    for f in features_of(s):
        if f.check_run is not None:
            f.check_run(s, states, claims, summ, out, family)
