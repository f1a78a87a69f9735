"""The producers: one function per certificate id, and the run they share.

The catalogue (:mod:`certify.trusted.catalogue`) says which certificates a scenario
carries and in which order; the pipeline walks it and calls, for each line, the producer
registered for its id — the shared ones here (:data:`PRODUCERS`: the graph, the agents,
the gain, the network), the scheme's own in its table (``Scheme.producers``,
:mod:`certify.kinds`).  A producer receives the :class:`Run` (the scenario, the proved
enclosures, the gain, the certificates produced so far, and a memo for the artefacts
several producers need, computed once on first use) and the catalogue line (its
premises), and returns one certificate.  Nothing keeps a second copy of the order.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

from certify.analysis.agents import certify_consensusable, certify_controllable, certify_semistable
from certify.analysis.gain import GainResult, certify_cost_bound, certify_gain, certify_lemma5_as_published
from certify.analysis.graph import (
    GraphAnalysis,
    SpectralEnclosure,
    certify_connected,
    certify_spectrum,
    certify_undirected,
)
from certify.analysis.network import certify_gain_switching, certify_network_scheme
from certify.certificate import Certificate, Status, issue
from certify.trusted.common.uncertainty import lumped_witness
from certify.trusted.core import ids
from certify.trusted.core.claims import Entry
from certify.trusted.core.scenario import Scenario

__all__ = ["Run", "Producer", "PRODUCERS", "Say"]

Say = Callable[[str], None]
T = TypeVar("T")


@dataclass(eq=False)
class Run:
    """What the producers of one run share.

    Attributes
    ----------
    scenario : Scenario
        The complete (designed) scenario.
    say : callable
        Progress messages.
    analysis : GraphAnalysis
        The float analysis of the scenario's graph.
    enclosure : SpectralEnclosure
        The proved enclosure of the graph's nonzero Laplacian eigenvalues.
    spectrum_seconds : float
        What proving it cost (graph.spectrum's time).
    gain_enclosure : SpectralEnclosure
        The interval the gain and the scheme are proved on: the graph's, or with
        ``[network]`` the family's (it contains the graph's).
    gain_lambda2 : float
        The smallest eigenvalue the gain design starts from.
    scheme_title : str
        What the command line and the report call the scheme.
    family : tuple of Certificate
        With ``[network]``: network.connected and network.spectrum, proved before the
        design (the gain is designed on the family's interval); empty without.
    members : callable, optional
        Runs one member's scenario (its canonical JSON) and returns its verdict and
        certificates: network.scheme's unit of work.
    certificates : dict
        The certificates produced so far, by id, settled (a PASS whose premises are not
        PASS is already INCONCLUSIVE).
    """

    scenario: Scenario
    say: Say
    analysis: GraphAnalysis
    enclosure: SpectralEnclosure
    spectrum_seconds: float
    gain_enclosure: SpectralEnclosure
    gain_lambda2: float
    scheme_title: str
    family: tuple[Certificate, ...] = ()
    members: Callable[[str], tuple[str, list[dict[str, Any]]]] | None = None
    certificates: dict[str, Certificate] = field(default_factory=dict)
    _memo: dict[str, Any] = field(default_factory=dict)

    def memo(self, key: str, make: Callable[[], T]) -> T:
        """The artefact ``key``, made on first use and kept for the run."""
        if key not in self._memo:
            self._memo[key] = make()
        value: T = self._memo[key]
        return value

    def has(self, key: str) -> bool:
        """Whether the artefact ``key`` was made."""
        return key in self._memo

    def passed(self, ident: str) -> bool:
        """Whether the certificate ``ident`` was produced and is PASS."""
        c = self.certificates.get(ident)
        return c is not None and c.status is Status.PASS

    def statuses(self) -> dict[str, Status]:
        """The statuses produced so far, by id."""
        return {i: c.status for i, c in self.certificates.items()}

    @property
    def gain(self) -> GainResult:
        """gain.riccati's result (the exact K and P), proved once."""

        def make() -> GainResult:
            self.say("gain certificate")
            a = self.analysis
            return certify_gain(self.scenario, self.gain_enclosure, self.gain_lambda2, a.lambda_max, a.mode_eigenvalues)

        return self.memo("gain", make)


Producer = Callable[[Run, Entry], Certificate]
"""``producer(run, line)``: one certificate, for the catalogue line ``line``."""


def _controllable(run: Run, e: Entry) -> Certificate:
    run.say("agent analysis")
    return certify_controllable(run.scenario.A, run.scenario.B)


def _family(position: int) -> Producer:
    def produce(run: Run, e: Entry) -> Certificate:
        return run.family[position]

    return produce


def _network_scheme(run: Run, e: Entry) -> Certificate:
    assert run.members is not None, "network.scheme needs the member runner"
    s, certs = run.scenario, list(run.certificates.values())
    return certify_network_scheme(s, certs, run.gain.certificate, run.scheme_title, run.members, run.say)


def theorem_h(run: Run, e: Entry) -> Certificate:
    """model.uncertainty (Theorem H, docs/theory.md §15): W̃ from the bounds, PASS when the
    lines it rests on are (``e``'s premises: the pipeline settles it against them)."""
    s = run.scenario
    assert s.uncertainty is not None
    missing = [p for p in e.depends_on if not run.passed(p)]
    info = {"w_tilde": [float(v) for v in s.uncertainty.lumped]}
    if missing:
        return issue(e.id, Status.INCONCLUSIVE, info=info, reason=f"Theorem H needs {', '.join(missing)} PASS")
    return issue(
        e.id,
        Status.PASS,
        method=(
            "Theorem H: |ΔA x + ΔB u + w|_c ≤ ŵ_c + (A_abs x̂)_c + (B_abs û)_c while x ∈ X and u ∈ U, exactly; the "
            "lines it rests on proved for that box"
        ),
        witness=lumped_witness(s),
        info=info,
    )


PRODUCERS: Mapping[str, Producer] = {
    ids.GRAPH_UNDIRECTED: lambda run, e: certify_undirected(run.scenario.graph),
    ids.GRAPH_CONNECTED: lambda run, e: certify_connected(run.scenario.graph),
    ids.GRAPH_SPECTRUM: lambda run, e: certify_spectrum(
        run.scenario.graph, run.analysis, run.enclosure, run.spectrum_seconds
    ),
    ids.NETWORK_CONNECTED: _family(0),
    ids.NETWORK_SPECTRUM: _family(1),
    ids.SYSTEM_CONTROLLABLE: _controllable,
    ids.SYSTEM_SEMISTABLE: lambda run, e: certify_semistable(run.scenario.A),
    ids.SYSTEM_CONSENSUSABLE: lambda run, e: certify_consensusable(run.scenario.A, run.scenario.B, run.enclosure),
    ids.GAIN_RICCATI: lambda run, e: run.gain.certificate,
    ids.GAIN_COST_BOUND: lambda run, e: certify_cost_bound(run.scenario, run.gain),
    ids.GAIN_SWITCHING: lambda run, e: certify_gain_switching(run.gain.certificate, run.certificates[ids.NETWORK_SPECTRUM]),
    ids.GAIN_AS_PUBLISHED: lambda run, e: certify_lemma5_as_published(
        run.scenario, run.gain, run.analysis.algebraic_connectivity, run.analysis.lambda_max
    ),
    ids.NETWORK_SCHEME: _network_scheme,
}
"""The producers every scheme shares (the graph, the agents, the gain, the network)."""
