"""The records a run produces, typed and frozen (read by the cross-checks, the bundle and
the report; built by :mod:`certify.pipeline`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from certify.certificate import Certificate, Verdict, verdict_of
from certify.trusted.core.scenario import Scenario

if TYPE_CHECKING:
    from certify.analysis.gain import GainResult
    from certify.dmpc.certificates import DmpcResult
    from certify.tube.certificates import TubeResult

__all__ = ["RunResult", "Crosscheck", "Contradiction", "FamilyRun"]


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


@dataclass(frozen=True, slots=True)
class Contradiction:
    """A simulated fact that contradicts a PASS: a soundness alarm (exit 4).

    Attributes
    ----------
    family : str
        The simulation it was seen in (a disturbance family, or ``"linear from x0"``).
    step : int or None
        The step, when one step shows it.
    claim : str
        The id of the certificate it contradicts.
    detail : str
        What was seen.
    """

    family: str
    step: int | None
    claim: str
    detail: str

    def as_json(self) -> dict[str, Any]:
        """The bundle's form."""
        return {"family": self.family, "step": self.step, "claim": self.claim, "detail": self.detail}


@dataclass(frozen=True, slots=True)
class FamilyRun:
    """One simulated family (a disturbance family, or a switching schedule): what the
    command line and the tests read, typed, and the whole summary the bundle stores.

    Attributes
    ----------
    steps : int
        Steps simulated.
    infeasible_steps : tuple of int
        Steps at which a problem was infeasible.
    max_abs_u : float
        The largest input component seen.
    disagreement : tuple of float
        The disagreement per step (the scheme's measure, :attr:`Scheme.disagreement`).
    tail_disagreement : float or None
        Its largest value over the last fifth of the run.
    disagreement_bound : float or None
        The certified bound the run is held to, when a certificate claims one.
    claimed_by : str or None
        The certificate whose claim the run is evidence for, when it is not the scheme's
        own (a switching theorem); None when the run is information (:attr:`information`).
    information : str or None
        Why no certificate claims this run (it is then information only).
    members_met : int or None
        Under switching: how many members of the family the run met.
    stopped_at : int or None
        The step the user stopped it at (of ``requested_steps``).
    notes : tuple of str
        Scheme-specific figures, in words, for the command line.
    data : mapping
        The summary as the bundle stores it.
    """

    steps: int
    infeasible_steps: tuple[int, ...]
    max_abs_u: float
    disagreement: tuple[float, ...]
    tail_disagreement: float | None
    disagreement_bound: float | None
    claimed_by: str | None
    information: str | None
    members_met: int | None
    stopped_at: int | None
    notes: tuple[str, ...]
    data: Mapping[str, Any]

    @classmethod
    def of(cls, summary: Mapping[str, Any]) -> FamilyRun:
        """The typed record of a simulator's summary (the bundle's form)."""
        d = summary
        notes = []
        if "fallback_agent_steps" in d:
            notes.append(f"fallbacks {d['fallback_agent_steps']}")
        if "max_deviation_ratio" in d:
            notes.append(f"max dev/Δ {d['max_deviation_ratio']:.3g}")
        if "max_tracking_per_step" in d:  # with a local tube the tracked state is the nominal z
            which = "z" if "max_tube_error" in d else "x"
            notes.append(f"max ‖{which}−r‖² {max(d['max_tracking_per_step']):.3g}")
        if "max_tube_error" in d:
            notes.append(f"max ‖x−z‖∞ {d['max_tube_error']:.3g}")
        if "messages_per_step" in d:
            notes.append(f"messages/step {d['messages_per_step']}")
        return cls(
            steps=int(d["steps"]),
            infeasible_steps=tuple(d.get("infeasible_steps", ())),
            max_abs_u=float(d["max_abs_u"]),
            disagreement=tuple(d.get("disagreement", ())),
            tail_disagreement=d.get("tail_disagreement"),
            disagreement_bound=d.get("disagreement_bound"),
            claimed_by=d.get("claimed_by"),
            information=d.get("information"),
            members_met=d.get("members_met"),
            stopped_at=d.get("stopped_at"),
            notes=tuple(notes),
            data=dict(d),
        )

    @property
    def requested_steps(self) -> int:
        """The steps asked for (more than :attr:`steps` when stopped)."""
        return int(self.data.get("requested_steps", self.steps))


@dataclass(frozen=True, slots=True)
class Crosscheck:
    """The simulations of one run.

    Attributes
    ----------
    ran : bool
        Whether they ran; if not, ``reason`` says why.
    reason : str
    protocol : str
        The simulated protocol and its fallback, in words.
    families : mapping
        Each simulation, typed (:class:`FamilyRun`; its ``data`` is the bundle's summary).
    linear_protocol : mapping
        The linear protocol's summary.
    contradictions : tuple of Contradiction
    not_run : mapping
        Families the user stopped before they started, each with the reason.
    network : mapping
        With ``[network]``: the linear protocol under failure schedules of the family.
    """

    ran: bool
    reason: str = ""
    protocol: str = ""
    families: Mapping[str, FamilyRun] = field(default_factory=dict)
    linear_protocol: Mapping[str, Any] = field(default_factory=dict)
    contradictions: tuple[Contradiction, ...] = ()
    not_run: Mapping[str, str] = field(default_factory=dict)
    network: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def skipped(cls, reason: str) -> Crosscheck:
        """Simulations that did not run, and why."""
        return cls(ran=False, reason=reason)

    def as_json(self) -> dict[str, Any]:
        """The bundle's ``crosscheck`` object."""
        if not self.ran:
            return {"ran": False, "reason": self.reason}
        out: dict[str, Any] = {
            "ran": True,
            "protocol": self.protocol,
            "families": {k: dict(v.data) for k, v in self.families.items()},
            "linear_protocol": dict(self.linear_protocol),
            "contradictions": [c.as_json() for c in self.contradictions],
        }
        if self.not_run:
            out["not_run"] = dict(self.not_run)
        if self.network:
            out["network"] = dict(self.network)
        return out
