"""The registry of kinds, trusted side: each scheme and variant is one record.

A record says what a scenario of that kind must carry and how it is checked: its part of
the catalogue (ids, premises, which are required: exactly the premises of the theorem it
rests on), the checker's rules for its certificates and its workload limits.  The
catalogue, the workload check and the checker ask :func:`scheme_of`; nothing else in the
trusted base compares a protocol or variant name.  The producer side has its own
registry (:mod:`certify.kinds`) with the same keys.

Adding a variant is one record here, one there, its rules module and its docs section.
A feature that adds lines to the schemes (a state bound, a network family) is an
extension (:mod:`certify.trusted.extensions`), not a field here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from certify.trusted.core.claims import Entry
from certify.trusted.core.rules import Rule
from certify.trusted.core.scenario import Scenario
from certify.trusted.dmpc.rules import CORRECTED_RULES, THESIS_RULES
from certify.trusted.dmpc.workload import check_corrected, check_local_problems
from certify.trusted.tube.rules import RULES as TUBE_RULES
from certify.trusted.tube.workload import check_tube

__all__ = ["SchemeRules", "SCHEMES", "scheme_of"]


@dataclass(frozen=True, slots=True)
class SchemeRules:
    """One scheme or variant, as the trusted base knows it.

    Attributes
    ----------
    key : str
        The registry key (``"tube"``, ``"dmpc-thesis"``, ``"dmpc-corrected"``), shared
        with the producers' registry.
    theorem : str
        The result whose premises are the required certificates (docs/theory.md).
    semistable : bool or None
        Whether system.semistable is required; None when the scheme does not list it.
    gain_required : bool
        Whether system.controllable, gain.riccati and gain.cost_bound are required.
    entries : tuple of Entry
        The scheme's own catalogue lines, in order.
    audit_before, audit_after : tuple of Entry
        Audit findings listed before and after them when ``audit = "thesis"``.
    rules : mapping
        The checker's rule for each of the scheme's certificate ids.
    workload : callable
        Raises :class:`~certify.trusted.core.errors.ScenarioError` for a valid
        scenario the exact methods could not finish.
    earlier_flags : str
        What to tell the owner of a bundle whose required flags an earlier release wrote.
    """

    key: str
    theorem: str
    semistable: bool | None
    gain_required: bool
    entries: tuple[Entry, ...]
    audit_before: tuple[Entry, ...]
    audit_after: tuple[Entry, ...]
    rules: Mapping[str, Rule]
    workload: Callable[[Scenario], None]
    earlier_flags: str = ""


TUBE = SchemeRules(
    key="tube",
    theorem="Theorem 2 (recursive feasibility and the disagreement bound, docs/theory.md §5)",
    semistable=None,
    gain_required=True,
    entries=(
        Entry("tube.tightened_inputs", True, ("gain.riccati",)),
        Entry("tube.terminal_constraints", True, ("tube.tightened_inputs",)),
        Entry("tube.terminal_invariance", True, ("tube.terminal_constraints",)),
        Entry("tube.terminal_nonempty", True, ("tube.terminal_constraints",)),
        Entry("tube.initial_feasibility", True, ("tube.tightened_inputs", "tube.terminal_constraints")),
        Entry(
            "tube.recursive_feasibility",
            True,
            ("tube.tightened_inputs", "tube.terminal_constraints", "tube.terminal_invariance"),
        ),
        Entry("tube.disagreement_bound", True, ("tube.recursive_feasibility", "tube.initial_feasibility")),
        Entry("tube.consensus_mode", False),
    ),
    audit_before=(Entry("gain.as_published", False),),
    audit_after=(Entry("tube.terminal.as_published", False, ("gain.riccati",)),),
    rules=TUBE_RULES,
    workload=check_tube,
)

_DMPC_SHARED = (
    Entry("dmpc.s2_lyapunov", False),
    Entry("dmpc.mode_decrease", True, ("graph.spectrum",)),
    Entry("dmpc.terminal_admissible", True),
    Entry("dmpc.inverse_optimality", False, ("graph.spectrum",)),
)
_DMPC_AUDIT = (Entry("dmpc.terminal_set.as_published", False),)

DMPC_THESIS = SchemeRules(
    key="dmpc-thesis",
    theorem="the thesis' Algorithm 2 (its recursive feasibility is not proved: docs/theory.md §9.9)",
    semistable=True,
    gain_required=True,
    entries=(
        *_DMPC_SHARED,
        Entry("dmpc.tightened_inputs", True),
        Entry("dmpc.initial_feasibility", True, ("system.semistable",)),
        Entry("dmpc.recursive_feasibility", True, ("dmpc.tightened_inputs", "dmpc.initial_feasibility")),
    ),
    audit_before=(),
    audit_after=_DMPC_AUDIT,
    rules=THESIS_RULES,
    workload=check_local_problems,
)

DMPC_CORRECTED = SchemeRules(
    key="dmpc-corrected",
    theorem="Theorem R (docs/theory.md §6.5)",
    semistable=False,
    gain_required=False,
    entries=(
        *_DMPC_SHARED,
        Entry("dmpc.reference", True),
        Entry("dmpc.initial_feasibility", True),
        Entry(
            "dmpc.recursive_feasibility",
            True,
            ("dmpc.mode_decrease", "dmpc.terminal_admissible", "dmpc.reference"),
        ),
        Entry("dmpc.convergence", True, ("dmpc.recursive_feasibility", "dmpc.initial_feasibility")),
    ),
    audit_before=(),
    audit_after=_DMPC_AUDIT,
    rules=CORRECTED_RULES,
    workload=check_corrected,
    earlier_flags=(
        " (the corrected variant now requires exactly Theorem R's premises, docs/theory.md §6.5; a "
        "bundle written by an earlier mascert needs a new run: certify run scenario.toml)"
    ),
)

SCHEMES: dict[str, SchemeRules] = {r.key: r for r in (TUBE, DMPC_THESIS, DMPC_CORRECTED)}
"""Every scheme and variant, by key."""


def scheme_key(s: Scenario) -> str:
    """The registry key of a scenario's scheme (the one place a protocol and a variant
    name are read together)."""
    return "tube" if s.protocol == "tube" else f"dmpc-{s.variant}"


def scheme_of(s: Scenario) -> SchemeRules:
    """The registered scheme of a validated scenario."""
    return SCHEMES[scheme_key(s)]
