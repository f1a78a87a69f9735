"""scenario → analysis → certificates: the one place that decides what a run certifies."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from certify.analysis.agents import (
    certify_consensusable,
    certify_controllable,
    certify_semistable,
    spectral_class,
)
from certify.analysis.gain import certify_cost_bound, certify_gain, certify_lemma5_as_published
from certify.analysis.graph import (
    analyse_graph,
    certify_connected,
    certify_spectrum,
    certify_undirected,
    spectral_enclosure,
)
from certify.certificate import Certificate, Timer, Verdict, verdict_of
from certify.input.scenario import Scenario

__all__ = ["RunResult", "run_certificates"]


@dataclass(frozen=True, slots=True)
class RunResult:
    """The certificates of one scenario and the analysis they came from."""

    scenario: Scenario
    certificates: tuple[Certificate, ...]
    analysis: dict[str, Any]
    gain: Any = None
    tube: Any = None
    dmpc: Any = None

    @property
    def verdict(self) -> Verdict:
        """SPEC §7 verdict."""
        return verdict_of(self.certificates)


def run_certificates(s: Scenario, *, progress: Callable[[str], None] | None = None) -> RunResult:
    """Compute every certificate of a scenario (no simulation, no report)."""
    say = progress or (lambda _msg: None)
    certs: list[Certificate] = []
    L = s.laplacian
    say("graph analysis")
    analysis = analyse_graph(L)
    certs.append(certify_undirected(L))
    with Timer() as t:
        if analysis.connected:
            enc = spectral_enclosure(L, analysis.algebraic_connectivity, analysis.lambda_max)
        else:
            enc = spectral_enclosure(L, 0.0, analysis.lambda_max)
    certs.append(certify_connected(L, analysis, enc))
    certs.append(certify_spectrum(L, analysis, enc, t.seconds))
    say("agent analysis")
    certs.append(certify_controllable(s.A, s.B))
    cls = spectral_class(s.A)
    if s.protocol == "dmpc":
        certs.append(certify_semistable(s.A, required=True))
    certs.append(certify_consensusable(s.A, s.B, enc))
    say("gain certificate")
    gain = certify_gain(s, enc, analysis.algebraic_connectivity, analysis.lambda_max, analysis.eigenvalues)
    certs.append(gain.certificate)
    certs.append(certify_cost_bound(s, gain))
    if s.audit and s.protocol == "tube":
        certs.append(certify_lemma5_as_published(s, gain, analysis.algebraic_connectivity, analysis.lambda_max))
    tube = dmpc = None
    if s.protocol == "tube":
        from certify.tube.certificates import certify_tube

        tube = certify_tube(s, gain, progress=say)
        certs.extend(tube.certificates)
    else:
        from certify.dmpc.certificates import certify_dmpc

        dmpc = certify_dmpc(s, enc, progress=say)
        certs.extend(dmpc.certificates)
    return RunResult(
        s,
        tuple(certs),
        {"graph": analysis.to_json(), "agents": {"spectral_class": cls}},
        gain,
        tube,
        dmpc,
    )
