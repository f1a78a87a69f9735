"""The scenario forms: what a scenario of each scheme and variant reads.

A *form* says which fields a scheme or variant accepts, requires and refuses; the reader
(:mod:`certify.trusted.core.scenario`) asks the form of the document it reads and never
compares a protocol or variant name.  It is the reader's part of the registry of kinds:
the keys are the registries' keys (:mod:`certify.trusted.kinds` for the checker,
:mod:`certify.kinds` for the producers; a test keeps the three equal), and it sits below
every room because reading comes first.

Adding a variant is one :class:`Form` here (plus its records in the two registries).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from certify.trusted.core.errors import ScenarioError

__all__ = ["Form", "FORMS", "PROTOCOLS", "AUDITS", "form_of", "form_named"]


_ABSOLUTE_NOT_YET = (
    "absolute state bounds are not certified by this scheme: the agreed trajectory is not steered by "
    "the consensus law (docs/theory.md §5.7); bound the relative states (relative_inf) instead"
)


@dataclass(frozen=True, slots=True)
class Form:
    """The fields one scheme or variant reads.

    Attributes
    ----------
    key : str
        The registry key (``"tube"``, ``"dmpc-thesis"``, ``"dmpc-corrected"``).
    protocol, variant : str
        The scenario's ``protocol`` and ``dmpc.variant`` values that select it.
    disturbed : bool
        The scheme is robust to a disturbance: ``bounds.w_*`` is required and the
        simulations draw disturbance families; otherwise both are refused, unless
    disturbance_optional : bool
        a disturbance bound may be given: with one, the scheme is certified for disturbed
        agents (the corrected variant's local tubes, docs/theory.md §6.8) and the
        simulations draw the families; without one, it is undisturbed.
    terminal_choice : bool
        ``mpc.terminal`` chooses the terminal-set kind (the distributed schemes have
        their own terminal sets and refuse the key).
    weighted_graph : bool
        Weighted graphs are accepted (the distributed local problems use plain sums).
    weights_required : bool
        ``design.Q`` and ``design.R`` are always given (the tube designs its gain from
        them); otherwise they are optional and, without ``design.K``, ask for a design.
    gain_given : bool
        A complete scenario gives the gain ``design.K`` (``epsilon`` is not accepted).
    section : str or None
        The scheme's own section (``[dmpc]``), or None when it has none.
    required : tuple of str
        The keys the section must give.
    refused : mapping
        The keys the section must not give, each with the reason said to the user.
    reference : bool
        The variant tracks a reference trajectory (it reads ``theta`` and
        ``reference_start``); otherwise it reads a deviation bound ``delta``.
    relative_states : str
        Empty when the scheme certifies bounds on neighbours' relative states
        (``bounds.relative_*``); otherwise why they are refused.
    absolute_states : str
        Likewise for bounds on each agent's state (``bounds.x_*``).
    """

    key: str
    protocol: str
    variant: str
    disturbed: bool
    terminal_choice: bool
    weighted_graph: bool
    weights_required: bool
    gain_given: bool
    section: str | None = None
    required: tuple[str, ...] = ()
    refused: Mapping[str, str] = field(default_factory=dict)
    reference: bool = False
    relative_states: str = ""
    absolute_states: str = _ABSOLUTE_NOT_YET
    disturbance_optional: bool = False


FORMS: tuple[Form, ...] = (
    Form(
        key="tube",
        protocol="tube",
        variant="thesis",
        disturbed=True,
        terminal_choice=True,
        weighted_graph=True,
        weights_required=True,
        gain_given=False,
        absolute_states="",
    ),
    Form(
        key="dmpc-thesis",
        protocol="dmpc",
        variant="thesis",
        disturbed=False,
        terminal_choice=False,
        weighted_graph=False,
        weights_required=False,
        gain_given=True,
        section="dmpc",
        relative_states=(
            "the thesis' variant cannot certify state bounds (it has no reference to bound the relative "
            'states by); use [dmpc] variant = "corrected" (docs/theory.md §6.6)'
        ),
        absolute_states=(
            "the thesis' variant cannot certify state bounds (it has no reference to bound the states by); use "
            '[dmpc] variant = "corrected" (docs/theory.md §6.7)'
        ),
        required=("S2", "beta_s", "delta"),
        refused={
            "theta": 'only for variant = "corrected" (it scales the reference trajectory)',
            "rho": 'only for variant = "corrected" (the radius of its local tubes around the reference)',
            "reference_start": 'only for variant = "corrected" (the thesis\' variant has no reference)',
            "K_local": 'only for variant = "corrected" with a disturbance bound (the gain of its local tubes)',
        },
    ),
    Form(
        key="dmpc-corrected",
        protocol="dmpc",
        variant="corrected",
        disturbed=False,
        terminal_choice=False,
        weighted_graph=False,
        weights_required=False,
        gain_given=True,
        section="dmpc",
        required=("S2", "beta_s"),
        refused={"delta": 'variant = "corrected" has no deviation bound (its local problems track a reference); remove it'},
        reference=True,
        absolute_states="",
        disturbance_optional=True,
    ),
)
"""Every form, the default variant of each protocol first."""

PROTOCOLS: tuple[str, ...] = tuple(dict.fromkeys(f.protocol for f in FORMS))
"""The protocol names, in order; the first is the default."""

AUDITS: Mapping[str, bool] = {"none": False, "thesis": True}
"""The ``audit`` values and whether each audits the published design."""


def _quoted(names: tuple[str, ...]) -> str:
    return " or ".join(f'"{n}"' for n in names)


def form_of(doc: Mapping[str, Any]) -> Form:
    """The form a scenario document selects by ``protocol`` and its section's ``variant``.

    Raises
    ------
    ScenarioError
        for an unknown protocol or variant, or a scheme section given to a protocol that
        has none.
    """
    protocol = doc.get("protocol", PROTOCOLS[0])
    mine = [f for f in FORMS if f.protocol == protocol]
    if not mine:
        raise ScenarioError("protocol", f"expected {_quoted(PROTOCOLS)}, got {str(protocol)[:60]!r}")
    section = mine[0].section
    if section is None:
        return mine[0]
    sec = doc.get(section)
    variant = sec.get("variant", mine[0].variant) if isinstance(sec, Mapping) else mine[0].variant
    for f in mine:
        if f.variant == variant:
            return f
    names = ", ".join(f.variant for f in mine)
    raise ScenarioError(f"{section}.variant", f"expected one of {names}, got {str(variant)[:40]!r}")


def form_named(protocol: str, variant: str | None = None) -> Form:
    """The form of ``protocol`` and ``variant`` (its default variant when None).

    Raises
    ------
    ScenarioError
        as :func:`form_of`.
    """
    doc: dict[str, Any] = {"protocol": protocol}
    first = next((f for f in FORMS if f.protocol == protocol), None)
    if first is not None and first.section is not None and variant is not None:
        doc[first.section] = {"variant": variant}
    return form_of(doc)
