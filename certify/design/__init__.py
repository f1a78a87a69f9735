"""The design stage: between reading a scenario and certifying it.

``scenario → graph analysis → design → certificates → crosscheck → bundle → report`` (the
design uses the Laplacian's proved spectral enclosure, which graph.spectrum reports).  Reading a
file (:mod:`certify.input.scenario`) validates it and never runs a solver; a scenario
that asks the tool for its gain arrives here as a :class:`~certify.input.scenario.Draft`
and leaves as a complete :class:`~certify.trusted.core.scenario.Scenario` whose canonical form
(stored in the bundle) holds the designed numbers.  The two schemes' searches sit side
by side: :mod:`certify.design.dmpc` designs the distributed scheme's K, S2, β_s and Δ
into the scenario; :mod:`certify.design.tube` holds the tube scheme's Riccati design
and Lyapunov search, which gain.riccati runs and proves (the tube's designed K and P are
that certificate's witness, the scenario keeps Q, R and ε as typed).  Nothing designed
is trusted: the certificates prove or refute it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from certify.input.scenario import Draft
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.scenario import Scenario

if TYPE_CHECKING:
    from certify.analysis.graph import SpectralEnclosure

__all__ = ["design", "designed_from_dict"]


def design(loaded: Scenario | Draft, *, enclosure: SpectralEnclosure | None = None) -> Scenario:
    """The complete scenario: ``loaded`` itself, or its draft with the gain designed.

    Parameters
    ----------
    loaded : Scenario or Draft
        What the reader returned.
    enclosure : SpectralEnclosure, optional
        The Laplacian's proved spectral enclosure, if the caller has proved it already.

    Raises
    ------
    certify.trusted.core.errors.ScenarioError
        When no design is found, naming the section and the reason.
    """
    if isinstance(loaded, Scenario):
        return loaded
    from certify.design.dmpc import design_dmpc
    from certify.input.scenario import scenario_from_dict

    return scenario_from_dict(design_dmpc(loaded, enclosure))


def designed_from_dict(doc: object) -> Scenario:
    """Read a scenario document and design what it asks for (a convenience for callers
    that hold a document, such as grids and generated scenarios)."""

    from certify.input.scenario import read_scenario

    if not isinstance(doc, Mapping):
        raise ScenarioError("scenario", "expected a table (a mapping of sections)")
    return design(read_scenario(doc))
