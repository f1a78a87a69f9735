"""The records a run produces, typed and frozen (read by the cross-checks, the bundle and
the report; built by :mod:`certify.pipeline`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from certify.certificate import Certificate, Verdict, verdict_of
from certify.trusted.core.scenario import Scenario

if TYPE_CHECKING:
    from certify.analysis.gain import GainResult
    from certify.dmpc.certificates import DmpcResult
    from certify.tube.certificates import TubeResult

__all__ = ["RunResult"]


@dataclass(frozen=True, slots=True)
class RunResult:
    """The certificates of one scenario and the analysis they came from.

    Attributes
    ----------
    scenario : Scenario
        The complete (designed) scenario.
    certificates : tuple of Certificate
        In the catalogue's order, with its flags, premises and claims.
    analysis : dict
        The float graph and agent analysis the bundle records.
    gain : GainResult
        gain.riccati and the exact K, P and enclosure later certificates used.
    artefacts : TubeResult or DmpcResult
        What the scheme's producers built (exact models, terminal set, plans) for the
        simulations and the report.
    """

    scenario: Scenario
    certificates: tuple[Certificate, ...]
    analysis: dict[str, Any]
    gain: GainResult | None = None
    artefacts: TubeResult | DmpcResult | None = None

    @property
    def verdict(self) -> Verdict:
        """CERTIFIED iff every required certificate is PASS, NOT CERTIFIED if one FAILs."""
        return verdict_of(self.certificates)

    @property
    def tube(self) -> TubeResult | None:
        """The tube scheme's artefacts (None for the distributed scheme)."""
        from certify.tube.certificates import TubeResult

        return self.artefacts if isinstance(self.artefacts, TubeResult) else None

    @property
    def dmpc(self) -> DmpcResult | None:
        """The distributed scheme's artefacts (None for the tube scheme)."""
        from certify.dmpc.certificates import DmpcResult

        return self.artefacts if isinstance(self.artefacts, DmpcResult) else None
