"""Simulation cross-checks (docs/theory.md §8): run the protocols against the certificates.

A simulation is evidence, never proof.  A trajectory that contradicts a PASS — an
infeasible step while recursive and initial feasibility are PASS, or an input outside U —
is a soundness alarm: it is reported with the offending step and ``certify run`` exits 4.

A room per scheme, as the producers and the checker have: :mod:`.tube` (Algorithm 1),
:mod:`.dmpc` (the thesis' Algorithm 2 and the corrected variant), :mod:`.network` (the
linear protocol under a ``[network]``'s failure schedules), and :mod:`.common` (the
tolerances and the state-bound checks they share).  Each returns a
:class:`~certify.results.Crosscheck` whose runs are typed
(:class:`~certify.results.FamilyRun`).
"""

from certify.crosscheck.common import INPUT_TOLERANCE, LYAPUNOV_TOLERANCE
from certify.crosscheck.dmpc import corrected_crosscheck, dmpc_crosscheck
from certify.crosscheck.network import SCHEDULES, MemberSchedule, network_crosscheck
from certify.crosscheck.tube import problem_data, tube_crosscheck
from certify.results import Contradiction, Crosscheck, FamilyRun

__all__ = [
    "Contradiction",
    "Crosscheck",
    "FamilyRun",
    "corrected_crosscheck",
    "tube_crosscheck",
    "dmpc_crosscheck",
    "network_crosscheck",
    "problem_data",
    "MemberSchedule",
    "SCHEDULES",
    "INPUT_TOLERANCE",
    "LYAPUNOV_TOLERANCE",
]
