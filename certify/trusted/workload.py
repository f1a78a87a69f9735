"""Workload limits: a valid scenario that the exact methods could not finish is refused.

One definition for both sides: ``certify run`` checks a scenario it reads, and
``certify check`` the scenario stored in a bundle, before any work is done.
"""

from __future__ import annotations

from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.limits import (
    MAX_EXACT_TIGHTENING_STATES,
    MAX_LOCAL_VARIABLES,
    MAX_REFERENCE_DIGITS,
    MAX_TUBE_PROBLEM_ENTRIES,
    MAX_TUBE_STATES,
    MAX_TUBE_STATES_ELLIPSOID,
)
from certify.trusted.core.scenario import Scenario
from certify.trusted.dmpc.corrected import reference_digits

__all__ = ["check_workload"]


def check_workload(s: Scenario) -> Scenario:
    """Refuse a valid scenario that the exact methods could not finish (estimated from
    its sizes before anything is allocated).  ``certify run`` applies it to what it
    reads and ``certify check`` to a bundle's scenario, before any work: a bundle whose
    scenario was edited beyond a limit and resealed is refused, not computed.

    Raises
    ------
    ScenarioError
        naming the field whose size breaks a limit.
    """
    if s.protocol == "tube" and s.terminal == "ellipsoid":
        if s.agents * s.n > MAX_TUBE_STATES_ELLIPSOID:
            raise ScenarioError(
                "graph",
                f'protocol = "tube" with {s.agents} agents of state dimension {s.n} has {s.agents * s.n} states; '
                f'with terminal = "ellipsoid" the certificates handle at most {MAX_TUBE_STATES_ELLIPSOID}',
            )
        if s.agents * s.n > MAX_EXACT_TIGHTENING_STATES:
            from certify.trusted.core.polytope import is_box
            from certify.trusted.tube.tightening_float import not_applicable

            assert s.w_H is not None and s.w_h is not None
            why = not_applicable(s, len(s.u_H), s.horizon, box=is_box(s.w_H, s.w_h) is not None)
            if why is not None:
                raise ScenarioError(
                    "graph",
                    f"{s.agents * s.n} states are beyond the exact tightening ({MAX_EXACT_TIGHTENING_STATES}), and its "
                    f"rigorous float bounds do not apply: {why}",
                )
    elif s.protocol == "tube":
        if s.agents * s.n > MAX_TUBE_STATES:
            raise ScenarioError(
                "graph",
                f'protocol = "tube" with {s.agents} agents of state dimension {s.n} has {s.agents * s.n} states; '
                f"the exact tube certificates handle at most {MAX_TUBE_STATES} "
                f'(terminal = "ellipsoid" handles up to {MAX_TUBE_STATES_ELLIPSOID})',
            )
        entries = (s.horizon * s.agents * len(s.u_H)) * (s.horizon * s.agents * s.m)
        if entries > MAX_TUBE_PROBLEM_ENTRIES:
            raise ScenarioError(
                "mpc.horizon",
                f"N = {s.horizon} makes the exact initial problem {entries} entries "
                f"(N·M·rows × N·M·m); at most {MAX_TUBE_PROBLEM_ENTRIES} are handled",
            )
    elif s.horizon * s.m > MAX_LOCAL_VARIABLES:
        raise ScenarioError(
            "mpc.horizon",
            f"N·m = {s.horizon * s.m} variables in each local problem; "
            f"its exact KKT check handles at most {MAX_LOCAL_VARIABLES}",
        )
    if s.protocol == "dmpc" and s.variant == "corrected" and reference_digits(s) > MAX_REFERENCE_DIGITS:
        raise ScenarioError(
            "mpc.horizon",
            f"the corrected scheme's exact reference for {s.agents} agents over N = {s.horizon} steps would hold about "
            f"{reference_digits(s):.3g} digits; at most {MAX_REFERENCE_DIGITS:.3g} are handled (a shorter horizon, "
            "fewer agents or shorter decimals in A, B and K)",
        )
    return s
