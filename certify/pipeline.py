"""scenario → analysis → certificates: the one place that decides what a run certifies."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from certify.agents import (
    certify_consensusable,
    certify_controllable,
    certify_semistable,
    spectral_class,
)
from certify.certificate import Certificate, Status, Timer, Verdict, verdict_of
from certify.gain import certify_cost_bound, certify_gain, certify_lemma5_as_published
from certify.graph import (
    analyse_graph,
    certify_connected,
    certify_spectrum,
    certify_undirected,
    spectral_enclosure,
)
from certify.scenario import Scenario

__all__ = ["RunResult", "run_certificates", "PENDING_DMPC"]

PENDING_DMPC = (
    ("dmpc.s2_lyapunov", "S2 ≻ 0 and S2 − AᵀS2A ⪰ 0"),
    ("dmpc.mode_decrease", "(A + λBK)ᵀS2(A + λBK) − S2 ≺ 0 on [λ_lo, λ_hi]"),
    ("dmpc.terminal_admissible", "β_s²·L_ii·k_lᵀS2⁻¹k_l ≤ ū_l² for every agent i and input row l"),
    ("dmpc.inverse_optimality", "K = −R⁻¹BᵀS2A for some R ≻ λM·BᵀS2B"),
    ("dmpc.tightened_inputs", "the tightened local input sets keep 0 in their interior"),
    ("dmpc.initial_feasibility", "every local problem P_i is feasible at k = 0 and k = 1"),
    ("dmpc.recursive_feasibility", "Algorithm 2 stays feasible"),
)
"""SPEC §6 checks that this version does not decide yet (reported INCONCLUSIVE)."""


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


def _pending(ident: str, statement: str) -> Certificate:
    return Certificate(
        id=ident,
        title=ident,
        statement=statement,
        status=Status.INCONCLUSIVE,
        exact=False,
        method="not decided",
        reason="not implemented yet in this version of mascert; the claim is neither proved nor refuted",
    )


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
        from certify.tube import certify_tube

        tube = certify_tube(s, gain, progress=say)
        certs.extend(tube.certificates)
    else:
        from certify.dmpc import certify_dmpc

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
