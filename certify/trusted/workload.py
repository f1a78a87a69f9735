"""Workload limits: a valid scenario that the exact methods could not finish is refused.

One definition for both sides: ``certify run`` checks a scenario it reads, and
``certify check`` the scenario stored in a bundle, before any work is done.
"""

from __future__ import annotations

from certify.trusted.core.scenario import Scenario
from certify.trusted.kinds import scheme_of

__all__ = ["check_workload"]


def check_workload(s: Scenario) -> Scenario:
    """Refuse a valid scenario that the exact methods could not finish (estimated from
    its sizes before anything is allocated), by its scheme's limits.  ``certify run``
    applies it to what it reads and ``certify check`` to a bundle's scenario, before any
    work: a bundle whose scenario was edited beyond a limit and resealed is refused, not
    computed.

    Raises
    ------
    ScenarioError
        naming the field whose size breaks a limit.
    """
    scheme_of(s).workload(s)
    return s
