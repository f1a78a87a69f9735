"""The certificate catalogue: which certificates a scenario must carry.

The list of certificate ids, their order, which are required for the verdict and what
each depends on follow from the scenario alone (its protocol and ``audit``), never from
a bundle.  ``certify run`` emits exactly this list; ``certify check`` derives it again and
fails a bundle with a missing, unknown, duplicated, reordered or re-flagged certificate,
and recomputes the verdict with these flags.

Verdict rule: CERTIFIED iff every required certificate is PASS; NOT CERTIFIED if some
required certificate is FAIL; otherwise INCONCLUSIVE.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from certify.trusted.scenario import Scenario

__all__ = ["Entry", "catalogue", "verdict_from"]


@dataclass(frozen=True, slots=True)
class Entry:
    """One catalogue line: an id, whether the verdict needs it PASS, and its premises."""

    id: str
    required: bool
    depends_on: tuple[str, ...] = ()


_GAIN = (
    Entry("graph.undirected", True),
    Entry("graph.connected", True, ("graph.undirected",)),
    Entry("graph.spectrum", True, ("graph.connected",)),
    Entry("system.controllable", True),
)
_TUBE = (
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
)
_DMPC = (
    Entry("dmpc.s2_lyapunov", False),
    Entry("dmpc.mode_decrease", True, ("graph.spectrum",)),
    Entry("dmpc.terminal_admissible", True),
    Entry("dmpc.inverse_optimality", False, ("graph.spectrum",)),
    Entry("dmpc.tightened_inputs", True),
    Entry("dmpc.initial_feasibility", True, ("system.semistable",)),
    Entry("dmpc.recursive_feasibility", True, ("dmpc.tightened_inputs", "dmpc.initial_feasibility")),
)
_DMPC_CORRECTED = (
    Entry("dmpc.s2_lyapunov", False),
    Entry("dmpc.mode_decrease", True, ("graph.spectrum",)),
    Entry("dmpc.terminal_admissible", True),
    Entry("dmpc.inverse_optimality", False, ("graph.spectrum",)),
    Entry("dmpc.reference", True),
    Entry("dmpc.initial_feasibility", True),
    Entry(
        "dmpc.recursive_feasibility",
        True,
        ("dmpc.mode_decrease", "dmpc.terminal_admissible", "dmpc.reference"),
    ),
    Entry("dmpc.convergence", True, ("dmpc.recursive_feasibility", "dmpc.initial_feasibility")),
)


def catalogue(s: Scenario) -> tuple[Entry, ...]:
    """The ordered catalogue of a scenario.

    The required flags are exactly the premises of the scheme's theorem.  The corrected
    distributed variant rests on Theorem R (docs/theory.md §6.5), which needs the graph
    facts, dmpc.mode_decrease, dmpc.terminal_admissible, dmpc.reference and
    dmpc.initial_feasibility, and neither controllability, nor semi-stability of A, nor
    the tube's Riccati gain and cost bound: those are information there.
    """
    theorem_r = s.protocol == "dmpc" and s.variant == "corrected"
    out: list[Entry] = [e if e.id != "system.controllable" else Entry(e.id, not theorem_r) for e in _GAIN]
    if s.protocol == "dmpc":
        out.append(Entry("system.semistable", not theorem_r))
    out += [
        Entry("system.consensusable", False, ("graph.spectrum",)),
        Entry("gain.riccati", not theorem_r, ("graph.spectrum", "system.controllable")),
        Entry("gain.cost_bound", not theorem_r, ("gain.riccati",)),
    ]
    if s.protocol == "tube":
        if s.audit:
            out.append(Entry("gain.as_published", False))
        out += _TUBE
        if s.audit:
            out.append(Entry("tube.terminal.as_published", False, ("gain.riccati",)))
    else:
        out += _DMPC_CORRECTED if theorem_r else _DMPC
        if s.audit:
            out.append(Entry("dmpc.terminal_set.as_published", False))
    return tuple(out)


def verdict_from(entries: Iterable[Entry], statuses: Mapping[str, str]) -> str:
    """The verdict from the catalogue's required flags and the certificates' statuses."""
    req = [statuses.get(e.id, "INCONCLUSIVE") for e in entries if e.required]
    if not req:
        return "INCONCLUSIVE"
    if "FAIL" in req:
        return "NOT CERTIFIED"
    if all(v == "PASS" for v in req):
        return "CERTIFIED"
    return "INCONCLUSIVE"
