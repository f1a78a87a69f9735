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

from certify.trusted.core import ids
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
        Entry(ids.TUBE_TIGHTENED_INPUTS, True, (ids.GAIN_RICCATI,)),
        Entry(ids.TUBE_TERMINAL_CONSTRAINTS, True, (ids.TUBE_TIGHTENED_INPUTS,)),
        Entry(ids.TUBE_TERMINAL_INVARIANCE, True, (ids.TUBE_TERMINAL_CONSTRAINTS,)),
        Entry(ids.TUBE_TERMINAL_NONEMPTY, True, (ids.TUBE_TERMINAL_CONSTRAINTS,)),
        Entry(ids.TUBE_INITIAL_FEASIBILITY, True, (ids.TUBE_TIGHTENED_INPUTS, ids.TUBE_TERMINAL_CONSTRAINTS)),
        Entry(
            ids.TUBE_RECURSIVE_FEASIBILITY,
            True,
            (ids.TUBE_TIGHTENED_INPUTS, ids.TUBE_TERMINAL_CONSTRAINTS, ids.TUBE_TERMINAL_INVARIANCE),
        ),
        Entry(ids.TUBE_DISAGREEMENT_BOUND, True, (ids.TUBE_RECURSIVE_FEASIBILITY, ids.TUBE_INITIAL_FEASIBILITY)),
        Entry(ids.TUBE_CONSENSUS_MODE, False),
    ),
    audit_before=(Entry(ids.GAIN_AS_PUBLISHED, False),),
    audit_after=(Entry(ids.TUBE_TERMINAL_AS_PUBLISHED, False, (ids.GAIN_RICCATI,)),),
    rules=TUBE_RULES,
    workload=check_tube,
)

_DMPC_SHARED = (
    Entry(ids.DMPC_S2_LYAPUNOV, False),
    Entry(ids.DMPC_MODE_DECREASE, True, (ids.GRAPH_SPECTRUM,)),
    Entry(ids.DMPC_TERMINAL_ADMISSIBLE, True),
    Entry(ids.DMPC_INVERSE_OPTIMALITY, False, (ids.GRAPH_SPECTRUM,)),
)
_DMPC_AUDIT = (Entry(ids.DMPC_TERMINAL_SET_AS_PUBLISHED, False),)

DMPC_THESIS = SchemeRules(
    key="dmpc-thesis",
    theorem="the thesis' Algorithm 2 (its recursive feasibility is not proved: docs/theory.md §9.9)",
    semistable=True,
    gain_required=True,
    entries=(
        *_DMPC_SHARED,
        Entry(ids.DMPC_TIGHTENED_INPUTS, True),
        Entry(ids.DMPC_INITIAL_FEASIBILITY, True, (ids.SYSTEM_SEMISTABLE,)),
        Entry(ids.DMPC_RECURSIVE_FEASIBILITY, True, (ids.DMPC_TIGHTENED_INPUTS, ids.DMPC_INITIAL_FEASIBILITY)),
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
        Entry(ids.DMPC_REFERENCE, True),
        Entry(ids.DMPC_INITIAL_FEASIBILITY, True),
        Entry(
            ids.DMPC_RECURSIVE_FEASIBILITY,
            True,
            (ids.DMPC_MODE_DECREASE, ids.DMPC_TERMINAL_ADMISSIBLE, ids.DMPC_REFERENCE),
        ),
        Entry(ids.DMPC_CONVERGENCE, True, (ids.DMPC_RECURSIVE_FEASIBILITY, ids.DMPC_INITIAL_FEASIBILITY)),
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
