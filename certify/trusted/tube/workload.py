"""The tube scheme's workload limits (applied by ``certify run`` and ``certify check``)."""

from __future__ import annotations

from certify.trusted.core.scenario import Scenario
from certify.trusted.tube.states import check_state_workload
from certify.trusted.tube.terminals import terminal_workload

__all__ = ["check_tube"]


def check_tube(s: Scenario) -> None:
    """Refuse a tube scenario whose states or initial problem exceed what the exact
    certificates handle (the ellipsoid terminal set reaches further).

    Raises
    ------
    ScenarioError
        naming the field whose size breaks a limit.
    """
    terminal_workload(s)
    check_state_workload(s)
