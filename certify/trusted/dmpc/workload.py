"""The distributed scheme's workload limits (applied by ``certify run`` and ``certify check``)."""

from __future__ import annotations

from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.limits import MAX_LOCAL_VARIABLES, MAX_REFERENCE_DIGITS
from certify.trusted.core.scenario import Scenario
from certify.trusted.dmpc.corrected import reference_digits

__all__ = ["check_local_problems", "check_corrected"]


def check_local_problems(s: Scenario) -> None:
    """Refuse local problems larger than their exact KKT check handles.

    Raises
    ------
    ScenarioError
        naming ``mpc.horizon``.
    """
    if s.horizon * s.m > MAX_LOCAL_VARIABLES:
        raise ScenarioError(
            "mpc.horizon",
            f"N·m = {s.horizon * s.m} variables in each local problem; "
            f"its exact KKT check handles at most {MAX_LOCAL_VARIABLES}",
        )


def check_corrected(s: Scenario) -> None:
    """The corrected variant: the local problems, and the size of its exact reference.

    Raises
    ------
    ScenarioError
        naming ``mpc.horizon``.
    """
    check_local_problems(s)
    if reference_digits(s) > MAX_REFERENCE_DIGITS:
        raise ScenarioError(
            "mpc.horizon",
            f"the corrected scheme's exact reference for {s.agents} agents over N = {s.horizon} steps would hold about "
            f"{reference_digits(s):.3g} digits; at most {MAX_REFERENCE_DIGITS:.3g} are handled (a shorter horizon, "
            "fewer agents or shorter decimals in A, B and K)",
        )
