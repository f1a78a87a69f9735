"""The certificate catalogue: which certificates a scenario must carry.

The list of certificate ids, their order, which are required for the verdict and what
each depends on follow from the scenario alone (its scheme and ``audit``), never from
a bundle.  ``certify run`` emits exactly this list; ``certify check`` derives it again and
fails a bundle with a missing, unknown, duplicated, reordered or re-flagged certificate,
and recomputes the verdict with these flags.

Verdict rule: CERTIFIED iff every required certificate is PASS; NOT CERTIFIED if some
required certificate is FAIL; otherwise INCONCLUSIVE.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import replace

from certify.trusted.core import ids
from certify.trusted.core.claims import Claim, Entry
from certify.trusted.core.claims import claim as scheme_claim
from certify.trusted.core.scenario import Scenario
from certify.trusted.extensions import applied, extension_claim, insert_lines, scope_words
from certify.trusted.kinds import scheme_of

__all__ = ["Claim", "Entry", "catalogue", "claim", "verdict_from"]


_GRAPH = (
    Entry(ids.GRAPH_UNDIRECTED, True),
    Entry(ids.GRAPH_CONNECTED, True, (ids.GRAPH_UNDIRECTED,)),
    Entry(ids.GRAPH_SPECTRUM, True, (ids.GRAPH_CONNECTED,)),
)


def catalogue(s: Scenario) -> tuple[Entry, ...]:
    """The ordered catalogue of a scenario: the graph and agent facts, the gain, then its
    scheme's own lines (:mod:`certify.trusted.kinds`) with its extensions' lines
    (:mod:`certify.trusted.extensions`), audit findings around them.

    The required flags are exactly the premises of the scheme's theorem.  The corrected
    distributed variant rests on Theorem R (docs/theory.md §6.5), which needs the graph
    facts, dmpc.mode_decrease, dmpc.terminal_admissible, dmpc.reference and
    dmpc.initial_feasibility, and neither controllability, nor semi-stability of A, nor
    the tube's Riccati gain and cost bound: those are information there.
    """
    k = scheme_of(s)
    extensions = applied(s)
    own = list(k.entries)
    for ext in extensions:
        lines = ext.lines.get(k.key)
        if lines is not None:
            own = insert_lines(own, lines)
    out: list[Entry] = [*_GRAPH, Entry(ids.SYSTEM_CONTROLLABLE, k.gain_required)]
    if k.semistable is not None:
        out.append(Entry(ids.SYSTEM_SEMISTABLE, k.semistable))
    out += [
        Entry(ids.SYSTEM_CONSENSUSABLE, False, (ids.GRAPH_SPECTRUM,)),
        Entry(ids.GAIN_RICCATI, k.gain_required, (ids.GRAPH_SPECTRUM, ids.SYSTEM_CONTROLLABLE)),
        Entry(ids.GAIN_COST_BOUND, k.gain_required, (ids.GAIN_RICCATI,)),
    ]
    if s.audit:
        out += k.audit_before
    out += own
    if s.audit:
        out += k.audit_after
    for ext in extensions:
        if ext.arrange is not None:
            out = ext.arrange(s, k, out)
    return tuple(replace(e, statement=(c := claim(s, e.id)).statement + scope_words(e.scope), title=c.title) for e in out)


def claim(s: Scenario | None, ident: str) -> Claim:
    """The title and claim of certificate ``ident`` for scenario ``s`` (``None``: what any
    scenario claims): an extension's line's from its record, a scheme's own from the one
    table (:mod:`certify.trusted.core.claims`)."""
    return extension_claim(ident, s) or scheme_claim(s, ident)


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
