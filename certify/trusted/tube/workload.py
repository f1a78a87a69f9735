"""The tube scheme's workload limits (applied by ``certify run`` and ``certify check``)."""

from __future__ import annotations

from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.limits import (
    MAX_EXACT_TIGHTENING_STATES,
    MAX_TUBE_PROBLEM_ENTRIES,
    MAX_TUBE_STATES,
    MAX_TUBE_STATES_ELLIPSOID,
)
from certify.trusted.core.scenario import Scenario

__all__ = ["check_tube"]


def check_tube(s: Scenario) -> None:
    """Refuse a tube scenario whose states or initial problem exceed what the exact
    certificates handle (the ellipsoid terminal set reaches further).

    Raises
    ------
    ScenarioError
        naming the field whose size breaks a limit.
    """
    if s.terminal == "ellipsoid":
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
    else:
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
