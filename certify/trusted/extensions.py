"""The registry of extensions, trusted side: each feature that adds certificates is one record.

A scheme (:mod:`certify.trusted.kinds`) is the theorem a scenario rests on; an extension
is a feature a scenario may add to it — a relative state bound, an absolute state bound,
a family of networks — with its own theorem.  Like a reduction in cvxpy, which says
whether it ``accepts`` a problem and what it ``apply``s, an :class:`Extension` says

- which scenarios it applies to (:attr:`Extension.applies`) and the scenario fields it
  reads (:attr:`Extension.fields`);
- for each scheme, the catalogue lines it contributes, where they go and which of the
  scheme's lines they add premises to (:class:`Lines`);
- the checker's rules for those lines (:attr:`Extension.rules`);
- how it rearranges the whole catalogue, when it does more than add lines
  (:attr:`Extension.arrange`: the network's facts, the family's claim and the scope of
  every line, docs/theory.md §13.7).

The catalogue and the checker ask :func:`applied`; nothing else in the trusted base asks
whether a scenario has a state bound or a network.  The producers have their own table
(each scheme's ``producers``, keyed by the same ids).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

from certify.trusted.common.uncertainty import UNCERTAINTY_RULES
from certify.trusted.core import ids
from certify.trusted.core.claims import Claim, Entry
from certify.trusted.core.network import MODES
from certify.trusted.core.rules import Rule
from certify.trusted.core.scenario import Scenario
from certify.trusted.dmpc.absolute import CORRECTED_ABSOLUTE_RULES
from certify.trusted.dmpc.disturbance import DISTURBANCE_RULES, disturbed
from certify.trusted.dmpc.rules import CORRECTED_STATE_RULES, CORRECTED_SWITCHING_RULES
from certify.trusted.kinds import SchemeRules
from certify.trusted.tube.absolute import ABSOLUTE_RULES
from certify.trusted.tube.rules import STATE_RULES, SWITCHING_RULES

__all__ = [
    "Lines",
    "Extension",
    "EXTENSIONS",
    "applied",
    "insert_lines",
    "extension_claim",
    "scope_words",
    "overriding_rule",
]


@dataclass(frozen=True, slots=True)
class Lines:
    """What an extension adds to one scheme's own catalogue lines.

    Attributes
    ----------
    entries : tuple of Entry
        The lines, in order.
    before : str
        The scheme's line they are inserted before; empty: after the scheme's own lines.
    premises : mapping
        The scheme's lines whose premises the extension extends, with what it adds (a
        relative state bound makes the tube's feasibility rest on its tightening too).
    switching : tuple of str
        What the scheme's switching theorem (its lines in ``SWITCHED``) also rests on
        when the extension applies (the disturbance: the local tube, Theorem R′_w); the
        lines that rest on the theorem keep its own premises, which rest on these.
    """

    entries: tuple[Entry, ...]
    before: str = ""
    premises: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    switching: tuple[str, ...] = ()


def insert_lines(entries: list[Entry], lines: Lines) -> list[Entry]:
    """The scheme's lines with an extension's inserted and its premises added."""
    out: list[Entry] = []
    placed = False
    for e in entries:
        if e.id == lines.before:
            out += lines.entries
            placed = True
        extra = lines.premises.get(e.id, ())
        out.append(replace(e, depends_on=(*e.depends_on, *extra)) if extra else e)
    return out if placed else out + list(lines.entries)


Arrange = Callable[[Scenario, SchemeRules, list[Entry]], list[Entry]]


@dataclass(frozen=True, slots=True)
class Extension:
    """One feature that adds certificates, as the trusted base knows it.

    Attributes
    ----------
    key : str
        The registry key, shared with the producers' table and the report's sections.
    theorem : str
        The results its lines rest on (docs/theory.md).
    fields : tuple of str
        The scenario fields that switch it on (``section.key``), for the docs and tests.
    applies : callable
        ``applies(s)``: whether a validated scenario has the feature.
    lines : mapping
        Per scheme key, the lines it adds to that scheme (:class:`Lines`); a scheme not
        listed gets none (the reader refuses the feature there, saying why).
    rules : mapping
        The checker's rule for each id it contributes.
    claims : mapping
        The title and claim of each id it contributes (the bundle must carry exactly
        these; :mod:`certify.trusted.core.claims` holds the schemes' own).
    arrange : callable, optional
        ``arrange(s, scheme, catalogue)``: the whole catalogue rearranged, for a
        feature that places lines outside the scheme's own or changes their scope.
    restates : mapping
        The scheme's lines whose claim the feature changes when it applies, with their
        new title and claim (the disturbance's: convergence to a tube, not to the
        reference); their rules, in ``rules``, then take the scheme's place.
    """

    key: str
    theorem: str
    fields: tuple[str, ...]
    applies: Callable[[Scenario], bool]
    lines: Mapping[str, Lines]
    rules: Mapping[str, Rule]
    claims: Mapping[str, Claim]
    arrange: Arrange | None = None
    restates: Mapping[str, Claim] = field(default_factory=dict)


# ---------------------------------------------------------------- the network family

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

_AGENT_LINES = ("system.", ids.DMPC_LOCAL_TUBE)
_FAMILY_LINES = ("network.", ids.GAIN_RICCATI)
_SWITCHED_LINES = (ids.GAIN_SWITCHING, ids.TUBE_SWITCHING, ids.DMPC_SWITCHING)

_CLOSED_LOOP_LINES = frozenset(
    {
        ids.GAIN_COST_BOUND,
        ids.TUBE_RECURSIVE_FEASIBILITY,
        ids.TUBE_DISAGREEMENT_BOUND,
        ids.TUBE_ABSOLUTE_STATES,
        ids.DMPC_RECURSIVE_FEASIBILITY,
        ids.DMPC_CONVERGENCE,
    }
)
"""Lines whose claim is about the scenario's graph's closed loop over time: under arbitrary
switching they are not claims about the deployed network (the switching theorem's is)."""


@dataclass(frozen=True, slots=True)
class Switched:
    """A scheme's theorem under switching (docs/theory.md §13.5, §13.6).

    Attributes
    ----------
    entries : tuple of Entry
        Its lines: they take network.scheme's place when the members do not certify the
        family one by one.
    lines : tuple of str
        The scheme's (or its extensions') lines that rest on it under arbitrary switching.
    """

    entries: tuple[Entry, ...]
    lines: tuple[str, ...] = ()


SWITCHED: dict[str, Switched] = {
    "tube": Switched(
        (
            Entry(
                ids.TUBE_SWITCHING, True, (ids.TUBE_TERMINAL_CONSTRAINTS, ids.TUBE_TERMINAL_INVARIANCE, ids.NETWORK_SPECTRUM)
            ),
        )
    ),
    "dmpc-corrected": Switched(
        (Entry(ids.DMPC_SWITCHING, True, (ids.DMPC_MODE_DECREASE, ids.NETWORK_SPECTRUM, ids.DMPC_INITIAL_FEASIBILITY)),),
        (ids.DMPC_STATE_BOUNDS, ids.DMPC_ABSOLUTE_STATES),  # Theorems R′ₛ and R′ₐ (§13.5)
    ),
}
"""Each scheme's switching theorem, by scheme key (a scheme not listed has none: under
switching its family claim, network.scheme, is INCONCLUSIVE)."""

_FACTS = (
    Entry(ids.NETWORK_CONNECTED, True, (ids.GRAPH_CONNECTED,)),
    Entry(ids.NETWORK_SPECTRUM, True, (ids.NETWORK_CONNECTED,)),
)
_GAIN_FACT = Entry(ids.GAIN_SWITCHING, False, (ids.GAIN_RICCATI, ids.NETWORK_SPECTRUM))
_FAMILY_CLAIM = Entry(ids.NETWORK_SCHEME, True, (ids.NETWORK_CONNECTED, ids.NETWORK_SPECTRUM))


def _arrange_network(s: Scenario, scheme: SchemeRules, entries: list[Entry]) -> list[Entry]:
    """The catalogue of a ``[network]`` scenario (docs/theory.md §13): the family's facts
    after the graph's, the linear protocol's common Lyapunov function after the gain's
    lines (information: Theorem N), the family's claim after the scheme's own lines (the
    members one by one, a switching theorem, or undecided), then every line's scope."""
    assert s.network is not None
    members = MODES[s.network.switching].members_certify
    sw = SWITCHED.get(scheme.key)
    premises = sw.entries[0].depends_on if sw is not None else ()  # of the lines that rest on the theorem
    also = tuple(p for x in applied(s) if (lines := x.lines.get(scheme.key)) is not None for p in lines.switching)
    if sw is not None and also:
        sw = replace(sw, entries=tuple(replace(e, depends_on=(*e.depends_on, *also)) for e in sw.entries))
    claim = sw.entries if sw is not None and not members else (_FAMILY_CLAIM,)
    last = {e.id for e in scheme.audit_after}
    out: list[Entry] = []
    placed = False
    for e in entries:
        if not placed and e.id in last:
            out += claim  # the audit findings after the scheme's lines stay last
            placed = True
        out.append(e)
        if e.id == ids.GRAPH_SPECTRUM:
            out += _FACTS
        elif e.id == ids.GAIN_COST_BOUND:
            out.append(_GAIN_FACT)
    if not placed:
        out += claim
    return _scoped(out, members_certify=members, switched=sw.lines if sw is not None else (), premises=premises)


def _scoped(
    entries: list[Entry], *, members_certify: bool, switched: tuple[str, ...], premises: tuple[str, ...]
) -> list[Entry]:
    """The lines of a ``[network]`` scenario with their scope (docs/theory.md §13.7).

    Facts of the agents hold whatever the links; network.* and the gain (proved on the
    family's interval) hold for every member; the switching theorems and the lines that rest
    on them (``switched``, whose premises become the switching theorem's, ``premises``:
    Theorems R′ₛ and R′ₐ rest on Theorem R′, not on Theorem R) for every switching
    sequence.  The other lines are proved for the scenario's graph.  With a static family
    that graph is a member and network.scheme proves every member's lines in full, so
    they stay required.  Under arbitrary switching a line about the scenario's graph's
    closed loop (its feasibility over time, its disagreement bound, its cost) is not a
    claim about the deployed network: it is kept as information, and the switching
    theorem's line carries the claim."""
    out = []
    for e in entries:
        if e.id.startswith(_AGENT_LINES):
            scope = "agents"
        elif e.id.startswith(_FAMILY_LINES):
            scope = "members"
        elif not members_certify and e.id in switched:
            out.append(replace(e, scope="switching", depends_on=premises))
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


def scope_words(scope: str) -> str:
    """What a line's scope adds to its claim (empty without ``[network]``)."""
    return _SCOPE_WORDS[scope]


# ---------------------------------------------------------------- the registry

_RELATIVE = Extension(
    key="relative_states",
    theorem="Theorem S (tube, docs/theory.md §5.6), Theorem Rₛ (corrected, §6.6)",
    fields=("bounds.relative_inf", "bounds.relative_H", "bounds.relative_h", "bounds.relative_pairs"),
    applies=lambda s: s.relative is not None,
    lines={
        "tube": Lines(
            (
                Entry(ids.TUBE_TIGHTENED_STATES, True, (ids.GAIN_RICCATI,)),
                Entry(ids.TUBE_TERMINAL_STATES, True, (ids.TUBE_TIGHTENED_STATES, ids.TUBE_TERMINAL_CONSTRAINTS)),
            ),
            before=ids.TUBE_INITIAL_FEASIBILITY,
            premises={
                ids.TUBE_INITIAL_FEASIBILITY: (ids.TUBE_TIGHTENED_STATES, ids.TUBE_TERMINAL_STATES),
                ids.TUBE_RECURSIVE_FEASIBILITY: (ids.TUBE_TIGHTENED_STATES, ids.TUBE_TERMINAL_STATES),
            },
        ),
        # Theorem Rₛ: Theorem R's premises and the initial plans, i.e. recursive and initial
        # feasibility (under arbitrary switching, dmpc.switching's: the network swaps them)
        "dmpc-corrected": Lines(
            (Entry(ids.DMPC_STATE_BOUNDS, True, (ids.DMPC_RECURSIVE_FEASIBILITY, ids.DMPC_INITIAL_FEASIBILITY)),),
            before=ids.DMPC_CONVERGENCE,
        ),
    },
    rules={**STATE_RULES, **CORRECTED_STATE_RULES},
    claims={
        ids.TUBE_TIGHTENED_STATES: Claim(
            "Tightened relative state sets",
            "X_t = X_rel ⊖ R_t has 0 in its interior for t = 0..N: every constrained pair keeps room (Theorem S)",
        ),
        ids.TUBE_TERMINAL_STATES: Claim(
            "Terminal set inside the state bounds", "X_f ⊆ X_N: condition (iii) of Theorem S for every constrained pair"
        ),
        ids.DMPC_STATE_BOUNDS: Claim(
            "Relative state bounds (Theorem Rₛ)",
            "H_r(x_i(k) − x_j(k)) ≤ h_r for every constrained pair and k: the reference's spread in Ω plus the local tubes",
        ),
    },
)

_ABSOLUTE = Extension(
    key="absolute_states",
    theorem="the absolute bounds of docs/theory.md §5.7 (tube) and Theorem Rₐ (corrected, §6.7)",
    fields=("bounds.x_inf", "bounds.x_H", "bounds.x_h"),
    applies=lambda s: s.absolute is not None,
    lines={
        "tube": Lines(
            (Entry(ids.TUBE_ABSOLUTE_STATES, True, (ids.TUBE_RECURSIVE_FEASIBILITY, ids.TUBE_INITIAL_FEASIBILITY)),),
            before=ids.TUBE_CONSENSUS_MODE,
        ),
        "dmpc-corrected": Lines(
            (Entry(ids.DMPC_ABSOLUTE_STATES, True, (ids.DMPC_RECURSIVE_FEASIBILITY, ids.DMPC_INITIAL_FEASIBILITY)),),
        ),
    },
    rules={**ABSOLUTE_RULES, **CORRECTED_ABSOLUTE_RULES},
    claims={
        ids.TUBE_ABSOLUTE_STATES: Claim(
            "Absolute state bounds",
            "H_a x_i(k) ≤ h_a for every agent and every k ≥ 0 (the agreed trajectory and the deviations from it)",
        ),
        ids.DMPC_ABSOLUTE_STATES: Claim(
            "Absolute state bounds (Theorem Rₐ)",
            (
                "H_a x_i(k) ≤ h_a for every agent and k ≥ 0: the reference's mean A^k m₀, its deviation in Ω and the"
                " tracking error"
            ),
        ),
    },
)

_NETWORK = Extension(
    key="network",
    theorem="Theorems N, R′, R′ₛ, R′ₐ and T′ and the cover-graph Lemma (docs/theory.md §13)",
    fields=("network.failures", "network.topologies", "network.switching"),
    applies=lambda s: s.network is not None,
    lines={},
    rules={**SWITCHING_RULES, **CORRECTED_SWITCHING_RULES},
    claims={
        ids.NETWORK_CONNECTED: Claim(
            "Every member of the network is connected", "κ(G) > k: no k failed links disconnect the agents"
        ),
        ids.NETWORK_SPECTRUM: Claim(
            "One spectral enclosure for every member", "0 < λ_lo < λ2 and λM ≤ λ_hi for every member of the family"
        ),
        ids.GAIN_SWITCHING: Claim(
            "A Lyapunov function common to every member (Theorem N)",
            "V = xᵀ((I − 11ᵀ/M)⊗P)x decreases along the linear protocol for every member, under any switching",
        ),
        ids.DMPC_SWITCHING: Claim(
            "The corrected scheme under any switching (Theorem R′)",
            (
                "under any switching among the members every Pᶜ_i(k) stays feasible, every input lies in U and the agents"
                " reach consensus on A^k x̄"
            ),
        ),
        ids.TUBE_SWITCHING: Claim(
            "The tube scheme under any switching (Theorem T′)",
            (
                "under any switching among the members, from the start inside the common ellipsoid, Problem 2's optimum is"
                " c = 0 at every step, every input lies in U, the disagreement stays in the ellipsoid and"
                " limsup_k max_{a,b} ‖x_a(k) − x_b(k)‖∞ ≤ β′ = max_i √(2(P⁻¹)_ii)·σ_W/(1 − ρ)"
            ),
        ),
        ids.NETWORK_SCHEME: Claim(
            "The scheme under the network's failures",
            (
                "every member of the family is certified in full with the deployed gain (its own certificates PASS,"
                " re-checked): whichever member occurs, the scheme's claims hold for it, with that member's own numbers"
            ),
        ),
    },
    arrange=_arrange_network,
)

_DISTURBANCE = Extension(
    key="disturbance",
    theorem="Theorem R_w (corrected, docs/theory.md §6.8)",
    fields=("bounds.w_inf", "bounds.w_H", "bounds.w_h", "dmpc.K_local"),
    applies=disturbed,
    lines={
        # Theorem R_w: (d) the local tube, and (b_w), the initial plans and the feasibility
        # over Ū = U ⊖ K_eZ, so they rest on the tube's proof of ḡ
        "dmpc-corrected": Lines(
            (Entry(ids.DMPC_LOCAL_TUBE, True, ()),),
            before=ids.DMPC_TERMINAL_ADMISSIBLE,
            premises={
                ids.DMPC_TERMINAL_ADMISSIBLE: (ids.DMPC_LOCAL_TUBE,),
                ids.DMPC_INITIAL_FEASIBILITY: (ids.DMPC_LOCAL_TUBE,),
                ids.DMPC_RECURSIVE_FEASIBILITY: (ids.DMPC_LOCAL_TUBE,),
                ids.DMPC_CONVERGENCE: (ids.DMPC_LOCAL_TUBE,),
            },
            switching=(ids.DMPC_LOCAL_TUBE,),
        ),
    },
    rules=DISTURBANCE_RULES,
    claims={
        ids.DMPC_LOCAL_TUBE: Claim(
            "Local tubes around the reference",
            (
                "Φ_e = A + BK_e with Z = (1 − α)⁻¹⊕_(i<s)Φ_eⁱW: Φ_eˢW ⊆ αW, α < 1, so Φ_eZ ⊕ W ⊆ Z; and the tightened "
                "input set {Gv ≤ ḡ} ⊆ U ⊖ K_eZ has 0 in its interior"
            ),
        ),
    },
    restates={
        ids.DMPC_TERMINAL_ADMISSIBLE: Claim(
            "Inputs of the linear protocol inside Ω, with room for the tube",
            "β_s²·L_ii·(G_rK)S2⁻¹(G_rK)ᵀ ≤ ḡ_r² for every agent i and input row r: u = (L⊗K)x ∈ U ⊖ K_eZ for every x ∈ Ω",
        ),
        ids.DMPC_INITIAL_FEASIBILITY: Claim(
            "Initial feasibility (the reference is reachable inside the tube)",
            (
                "for every agent i there are v_i(0..N−1) with Gv ≤ ḡ and z_i(N) = r_i(N) exactly from the nominal start "
                "z_i(0) = x_i(0)"
            ),
        ),
        ids.DMPC_RECURSIVE_FEASIBILITY: Claim(
            "Recursive feasibility of the corrected scheme under every disturbance",
            "if every local problem is feasible at k, every local problem is feasible at k + 1 for every w(k) ∈ Wᴹ",
        ),
        ids.DMPC_STATE_BOUNDS: Claim(
            "Relative state bounds under every disturbance (Theorem R_w,s)",
            (
                "H_r(x_i(k) − x_j(k)) ≤ h_r for every constrained pair, k and disturbance in W: the reference's spread in"
                " Ω plus the local tubes ρ, which hold Z (reach ẑ ≤ ρ) around the nominal tube ρ − ẑ"
            ),
        ),
        ids.DMPC_ABSOLUTE_STATES: Claim(
            "Absolute state bounds under every disturbance (Theorem R_w,a)",
            (
                "H_a x_i(k) ≤ h_a for every agent, k ≥ 0 and disturbance in W: the reference's mean A^k m₀, its deviation"
                " in Ω and the tracking error h_Z(aᵀ) + ‖a‖√J̄ (or |a|·ρ)"
            ),
        ),
        ids.DMPC_SWITCHING: Claim(
            "The corrected scheme under any switching, with disturbed agents (Theorem R′_w)",
            (
                "under any switching among the members and every disturbance in W, every Pʷ_i(k) stays feasible, every "
                "input lies in U, x_i(k) − r_i(k) ∈ Z ⊕ {‖e‖₂ ≤ √J_i} and limsup_k max_(i,j) ‖x_i(k) − x_j(k)‖∞ ≤ ζ"
            ),
        ),
        ids.DMPC_CONVERGENCE: Claim(
            "Convergence to a neighbourhood of consensus",
            (
                "for every disturbance sequence in W, every input lies in U, x_i(k) − r_i(k) ∈ Z ⊕ {‖e‖₂ ≤ √J_i} for "
                "every k and agent, the nominal tracking error tends to 0, and limsup_k max_(i,j) ‖x_i(k) − x_j(k)‖∞ ≤ ζ"
            ),
        ),
    },
)

_H_PREMISES = {
    "tube": ((ids.TUBE_INITIAL_FEASIBILITY, ids.TUBE_RECURSIVE_FEASIBILITY), ids.TUBE_ABSOLUTE_STATES),
    "dmpc-corrected": ((ids.DMPC_INITIAL_FEASIBILITY, ids.DMPC_RECURSIVE_FEASIBILITY), ids.DMPC_ABSOLUTE_STATES),
}
"""Theorem H's premises per scheme: the feasibility lines (inputs in U), and the absolute
state bound (states in X) when the error in A enters."""


def _arrange_uncertainty(s: Scenario, scheme: SchemeRules, entries: list[Entry]) -> list[Entry]:
    """model.uncertainty closes the catalogue, resting on Theorem H's premises."""
    assert s.uncertainty is not None
    feasibility, states = _H_PREMISES[scheme.key]
    premises = (*feasibility, states) if s.uncertainty.needs_states else feasibility
    return [*entries, Entry(ids.MODEL_UNCERTAINTY, True, premises)]


_UNCERTAINTY = Extension(
    key="uncertainty",
    theorem="Theorem H (docs/theory.md §15)",
    fields=("uncertainty.A_abs", "uncertainty.B_abs", "uncertainty.A_rel", "uncertainty.B_rel", "uncertainty.scale"),
    applies=lambda s: s.uncertainty is not None,
    lines={},
    rules=UNCERTAINTY_RULES,
    claims={
        ids.MODEL_UNCERTAINTY: Claim(
            "Every agent model within the bounds (Theorem H)",
            (
                "for every fleet with |A_i(k) − A| ≤ A_abs and |B_i(k) − B| ≤ B_abs entrywise (per agent, changing in time)"
                " and every disturbance in W, the model error and the disturbance lie in the box W̃ the certificates"
                " were proved for, so their claims hold for the fleet"
            ),
        ),
    },
    arrange=_arrange_uncertainty,
)

EXTENSIONS: dict[str, Extension] = {e.key: e for e in (_RELATIVE, _ABSOLUTE, _NETWORK, _DISTURBANCE, _UNCERTAINTY)}
"""Every extension, by key, in the order the catalogue applies them."""


def extension_claim(ident: str, s: Scenario | None = None) -> Claim | None:
    """The claim of a line an extension contributes, or of a scheme's line that an
    extension applied to ``s`` restates (None for a scheme's own line as it stands)."""
    if s is not None:
        got = next((x.restates[ident] for x in applied(s) if ident in x.restates), None)
        if got is not None:
            return got
    return next((x.claims[ident] for x in EXTENSIONS.values() if ident in x.claims), None)


def applied(s: Scenario) -> tuple[Extension, ...]:
    """The extensions a validated scenario has, in the registry's order."""
    return tuple(e for e in EXTENSIONS.values() if e.applies(s))


def overriding_rule(s: Scenario, ident: str) -> Rule | None:
    """The rule of an extension applied to ``s`` that takes the place of the scheme's for
    a line it restates (None: the scheme's rule stands)."""
    return next((x.rules[ident] for x in applied(s) if ident in x.restates), None)
