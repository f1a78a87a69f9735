"""scenario → graph analysis → design → certificates: the one place that decides what a run certifies.

The list of certificates is the scenario's catalogue (:mod:`certify.trusted.catalogue`):
the run emits exactly those ids, in that order, with the catalogue's ``required`` flags
and premises, and the checker derives the same list on its own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

from certify.analysis.agents import (
    certify_consensusable,
    certify_controllable,
    certify_semistable,
    spectral_class,
)
from certify.analysis.gain import certify_cost_bound, certify_gain, certify_lemma5_as_published
from certify.analysis.graph import (
    SpectralEnclosure,
    analyse_graph,
    certify_connected,
    certify_spectrum,
    certify_undirected,
    spectral_enclosure,
)
from certify.certificate import Certificate, Timer
from certify.design import design
from certify.input.scenario import Draft
from certify.results import RunResult
from certify.trusted.catalogue import catalogue
from certify.trusted.core.scenario import Scenario

if TYPE_CHECKING:
    pass

__all__ = ["RunResult", "run_certificates", "conform_to_catalogue"]


def conform_to_catalogue(s: Scenario, certs: list[Certificate]) -> tuple[Certificate, ...]:
    """The certificates with the catalogue's ``required`` flags, premises and statements.

    Raises
    ------
    AssertionError
        If the producers did not emit exactly the catalogue's ids in its order (a bug:
        the checker would refuse such a bundle).
    """
    entries = catalogue(s)
    got = [c.id for c in certs]
    want = [e.id for e in entries]
    if got != want:
        raise AssertionError(f"the certificates {got} differ from the catalogue {want}")
    return tuple(
        replace(c, required=e.required, depends_on=e.depends_on, statement=e.statement, title=e.title)
        for c, e in zip(certs, entries, strict=True)
    )


def run_certificates(loaded: Scenario | Draft, *, progress: Callable[[str], None] | None = None) -> RunResult:
    """Design what the scenario asks for, then compute every certificate (no simulation,
    no report).  The graph is analysed first: its proved spectral enclosure serves the
    design stage and graph.spectrum alike (proved once)."""
    say = progress or (lambda _msg: None)
    certs: list[Certificate] = []
    g = loaded.graph
    say(f"graph analysis ({g.agents} agents, {len(g.edges)} edges)")
    analysis = analyse_graph(g)
    say("spectral enclosure of the Laplacian")
    with Timer() as t:
        if analysis.connected:
            enc = spectral_enclosure(g, analysis.algebraic_connectivity, analysis.lambda_max)
        else:
            enc = SpectralEnclosure(None, None, 0.0, 0)
    if isinstance(loaded, Draft):
        say("design stage: the distributed scheme's gain from Q and R")
    s = design(loaded, enclosure=enc if analysis.connected else None)
    certs.append(certify_undirected(g))
    certs.append(certify_connected(g))
    certs.append(certify_spectrum(g, analysis, enc, t.seconds))
    say("agent analysis")
    listed = {e.id for e in catalogue(s)}
    certs.append(certify_controllable(s.A, s.B))
    cls = spectral_class(s.A)
    if "system.semistable" in listed:
        certs.append(certify_semistable(s.A))
    certs.append(certify_consensusable(s.A, s.B, enc))
    say("gain certificate")
    gain = certify_gain(s, enc, analysis.algebraic_connectivity, analysis.lambda_max, analysis.mode_eigenvalues)
    certs.append(gain.certificate)
    certs.append(certify_cost_bound(s, gain))
    if "gain.as_published" in listed:
        certs.append(certify_lemma5_as_published(s, gain, analysis.algebraic_connectivity, analysis.lambda_max))
    from certify.kinds import scheme_of

    artefacts = scheme_of(s).certify(s, gain, enc, say)
    certs.extend(artefacts.certificates)
    return RunResult(
        s,
        conform_to_catalogue(s, certs),
        {"graph": analysis.to_json(), "agents": {"spectral_class": cls}},
        gain,
        artefacts,
    )
