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

from certify.trusted.core.claims import Claim, Entry, claim, statement
from certify.trusted.core.network import MODES
from certify.trusted.core.scenario import Scenario
from certify.trusted.kinds import SchemeRules, scheme_of

__all__ = ["Claim", "Entry", "catalogue", "claim", "statement", "verdict_from"]


_GRAPH = (
    Entry("graph.undirected", True),
    Entry("graph.connected", True, ("graph.undirected",)),
    Entry("graph.spectrum", True, ("graph.connected",)),
)


def catalogue(s: Scenario) -> tuple[Entry, ...]:
    """The ordered catalogue of a scenario: the graph and agent facts, the gain, then its
    scheme's own lines (:mod:`certify.trusted.kinds`), audit findings around them.

    The required flags are exactly the premises of the scheme's theorem.  The corrected
    distributed variant rests on Theorem R (docs/theory.md §6.5), which needs the graph
    facts, dmpc.mode_decrease, dmpc.terminal_admissible, dmpc.reference and
    dmpc.initial_feasibility, and neither controllability, nor semi-stability of A, nor
    the tube's Riccati gain and cost bound: those are information there.
    """
    k = scheme_of(s)
    net = s.network
    out: list[Entry] = [*_GRAPH]
    if net is not None:  # docs/theory.md §13
        out += [
            Entry("network.connected", True, ("graph.connected",)),
            Entry("network.spectrum", True, ("network.connected",)),
        ]
    out.append(Entry("system.controllable", k.gain_required))
    if k.semistable is not None:
        out.append(Entry("system.semistable", k.semistable))
    out += [
        Entry("system.consensusable", False, ("graph.spectrum",)),
        Entry("gain.riccati", k.gain_required, ("graph.spectrum", "system.controllable")),
        Entry("gain.cost_bound", k.gain_required, ("gain.riccati",)),
    ]
    if net is not None:
        # information: the linear protocol's common Lyapunov function (Theorem N); the schemes'
        # claims for the family rest on their own lines (network.scheme, a switching theorem)
        out.append(Entry("gain.switching", False, ("gain.riccati", "network.spectrum")))
    if s.audit:
        out += k.audit_before
    out += _with_absolute(s, _with_states(s, k.entries, k.states, k.states_before, k.state_premises), k)
    if net is not None:  # the family's claim: members one by one, a switching theorem, or undecided
        if not MODES[net.switching].members_certify and k.switching:
            out += k.switching
        else:
            out.append(Entry("network.scheme", True, ("network.connected", "network.spectrum")))
    if s.audit:
        out += k.audit_after
    if net is not None:
        premises = k.switching[0].depends_on if k.switching else ()
        out = _scoped(
            out,
            members_certify=MODES[net.switching].members_certify,
            switched_lines=k.switched_lines,
            switch_premises=premises,
        )
    return tuple(replace(e, statement=(c := claim(s, e.id)).statement + _SCOPE_WORDS[e.scope], title=c.title) for e in out)


_SCOPE_WORDS = {
    "": "",
    "agents": "",
    "graph": " [for the scenario's graph, every link up]",
    "graph-only": " [for the scenario's graph only: not claimed under switching]",
    "members": " [for every member of the family]",
    "switching": " [under every switching sequence among the members]",
}
"""What each scope adds to a claim under ``[network]``: the claim text says which graph or
family it is for (docs/theory.md §13.7)."""

_AGENT_LINES = ("system.",)
_FAMILY_LINES = ("network.", "gain.riccati")
_SWITCHED_LINES = ("gain.switching", "tube.switching", "dmpc.switching")


def _scoped(
    entries: list[Entry], *, members_certify: bool, switched_lines: tuple[str, ...], switch_premises: tuple[str, ...]
) -> list[Entry]:
    """The lines of a ``[network]`` scenario with their scope (docs/theory.md §13.7).

    Facts of the agents hold whatever the links; network.* and the gain (proved on the
    family's interval) hold for every member; the switching theorems and the lines that rest
    on them (``switched_lines``, whose premises become the switching theorem's,
    ``switch_premises``: Theorems R′ₛ and R′ₐ rest on Theorem R′, not on Theorem R) for every
    switching sequence.  The other lines are proved
    for the scenario's graph.  With a static family that graph is a member and
    network.scheme proves every member's lines in full, so they stay required.  Under
    arbitrary switching a line about the scenario's graph's closed loop (its feasibility
    over time, its disagreement bound, its cost) is not a claim about the deployed network:
    it is kept as information, and the switching theorem's line carries the claim."""
    out = []
    for e in entries:
        if e.id.startswith(_AGENT_LINES):
            scope = "agents"
        elif e.id.startswith(_FAMILY_LINES):
            scope = "members"
        elif not members_certify and e.id in switched_lines:
            out.append(replace(e, scope="switching", depends_on=switch_premises))
            continue
        elif e.id.startswith(_SWITCHED_LINES):
            scope = "switching"
        elif members_certify or e.id not in _CLOSED_LOOP_LINES:
            scope = "graph"
        else:
            out.append(replace(e, required=False, scope="graph-only"))
            continue
        out.append(replace(e, scope=scope))
    return out


_CLOSED_LOOP_LINES = frozenset(
    {
        "gain.cost_bound",
        "tube.recursive_feasibility",
        "tube.disagreement_bound",
        "tube.absolute_states",
        "dmpc.recursive_feasibility",
        "dmpc.convergence",
    }
)
"""Lines whose claim is about the scenario's graph's closed loop over time: under arbitrary
switching they are not claims about the deployed network (the switching theorem's is)."""


def _with_states(
    s: Scenario,
    entries: tuple[Entry, ...],
    states: tuple[Entry, ...],
    before: str,
    premises: Mapping[str, tuple[str, ...]],
) -> list[Entry]:
    """The scheme's lines, with the state-bound lines and premises when the scenario has a
    relative state bound (Theorem S, docs/theory.md §5.6)."""
    if s.rel_H is None:
        return list(entries)
    out: list[Entry] = []
    for e in entries:
        if e.id == before:
            out += states
        extra = premises.get(e.id, ())
        out.append(replace(e, depends_on=(*e.depends_on, *extra)) if extra else e)
    return out


def _with_absolute(s: Scenario, entries: list[Entry], k: SchemeRules) -> list[Entry]:
    """The scheme's lines with the absolute state bound's, when the scenario has one."""
    if s.abs_H is None:
        return entries
    out: list[Entry] = []
    for e in entries:
        if e.id == k.absolute_before:
            out += k.absolute
        out.append(e)
    return out if k.absolute_before else out + list(k.absolute)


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
