"""scenario → graph analysis → design → certificates: the one place that decides what a run certifies.

The list of certificates is the scenario's catalogue (:mod:`certify.trusted.catalogue`):
the run walks it and calls the producer registered for each line's id (the applied
extensions' tables, then the scheme's own, then the shared one, :mod:`certify.producers`;
an extension that restates a scheme's line produces it), so it emits exactly those ids, in
that order, with the catalogue's ``required`` flags and premises; the checker derives the
same list on its own.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from certify.analysis.agents import spectral_class
from certify.analysis.graph import SpectralEnclosure, analyse_graph, spectral_enclosure
from certify.analysis.network import certify_network_connected, certify_network_spectrum
from certify.certificate import Certificate, Status, Timer
from certify.design import design
from certify.extensions import features_of
from certify.input.scenario import Draft
from certify.kinds import scheme_of
from certify.producers import PRODUCERS, Run
from certify.results import RunResult
from certify.trusted.catalogue import Entry, catalogue
from certify.trusted.core.exact import format_rational
from certify.trusted.core.scenario import Scenario

__all__ = ["RunResult", "run_certificates", "settle", "conform_to_catalogue"]


def settle(entry: Entry, cert: Certificate, proved: Callable[[str], bool]) -> Certificate:
    """A producer's certificate with its catalogue line's ``required`` flag, premises,
    claim and title; a PASS whose premises are not all PASS (``proved``) becomes
    INCONCLUSIVE (it rests on its theorem's premises, docs/theory.md §14; the checker
    refuses such a PASS too)."""
    if cert.id != entry.id:
        raise AssertionError(f"the producer of {entry.id} returned {cert.id}")
    c = replace(cert, required=entry.required, depends_on=entry.depends_on, statement=entry.statement, title=entry.title)
    unproved = [d for d in entry.depends_on if not proved(d)]
    if c.status is Status.PASS and unproved:  # a PASS rests on its theorem's premises
        c = replace(
            c,
            status=Status.INCONCLUSIVE,
            margin=None,
            exact=False,
            witness={},
            reason=f"its theorem needs {', '.join(unproved)} PASS",
        )
    return c


def conform_to_catalogue(s: Scenario, certs: list[Certificate]) -> tuple[Certificate, ...]:
    """Certificates given in the catalogue's order (a test's edited list) settled as a
    run settles them (:func:`settle`)."""
    out: dict[str, Certificate] = {}
    for c, e in zip(certs, catalogue(s), strict=True):
        out[e.id] = settle(e, c, lambda d: d in out and out[d].status is Status.PASS)
    return tuple(out.values())


def _agents_record(s: Scenario, cls: Any) -> dict[str, Any]:
    """The bundle's analysis of the agents: their spectral class, and for continuous-time
    agents the rounded zero-order-hold model the certificates are about (docs/theory.md §2.7)."""
    out: dict[str, Any] = {"spectral_class": cls}
    if s.discretisation_distance is not None:
        out["discretised"] = {
            "dt": format_rational(s.dt) if s.dt is not None else None,
            "A": [[format_rational(v) for v in r] for r in s.A],
            "B": [[format_rational(v) for v in r] for r in s.B],
            "distance_bound": float(s.discretisation_distance),
            "method": (
                "zero-order hold, exact: Ac is nilpotent, so exp([Ac Bc; 0 0]·dt) is a finite rational series"
                if s.discretisation_distance == 0
                else "zero-order hold, exp([Ac Bc; 0 0]·dt) in Arb balls at 256 bits, rounded to 10⁻³²"
            ),
        }
    return out


def member_certificates(doc_json: str) -> tuple[str, list[dict[str, Any]]]:
    """The verdict and certificates (as JSON) of one member's scenario (its canonical form
    as JSON text): network.scheme's unit of work, module-level so that a spawned worker
    can run it (docs/theory.md §13.4)."""

    from certify.trusted.core.scenario import scenario_from_dict

    r = run_certificates(scenario_from_dict(json.loads(doc_json)))
    return r.verdict.value, [c.to_json() for c in r.certificates]


def run_certificates(loaded: Scenario | Draft, *, progress: Callable[[str], None] | None = None) -> RunResult:
    """Design what the scenario asks for, then produce every certificate of its catalogue
    in order (no simulation, no report).  The graph is analysed first: its proved spectral
    enclosure serves the design stage and graph.spectrum alike (proved once); with
    ``[network]`` the family's connectivity and enclosure are proved before the design
    too, since the gain is designed on the family's interval (docs/theory.md §13)."""
    say = progress or (lambda _msg: None)
    g = loaded.graph
    say(f"graph analysis ({g.agents} agents, {len(g.edges)} edges)")
    analysis = analyse_graph(g)
    say("spectral enclosure of the Laplacian")
    with Timer() as t:
        if analysis.connected:
            enc = spectral_enclosure(g, analysis.algebraic_connectivity, analysis.lambda_max)
        else:
            enc = SpectralEnclosure(None, None, 0.0, 0)
    net = (loaded.placeholder if isinstance(loaded, Draft) else loaded).network
    family: tuple[Certificate, ...] = ()
    gain_enc, gain_lam2 = enc, analysis.algebraic_connectivity
    if net is not None:  # docs/theory.md §13: the gain is designed and proved for every member
        say(f"network: {net.count(g)} members ({net.family.meaning()})")
        conn = certify_network_connected(g, net)
        spec, fam = certify_network_spectrum(g, net, enc, conn.status is Status.PASS and analysis.connected, say)
        family = (conn, spec)
        if fam is not None and fam.lower is not None:
            gain_enc, gain_lam2 = fam, float(spec.info.get("weakest_lambda2", float(fam.lower)))
    if isinstance(loaded, Draft):
        say("design stage: the distributed scheme's gain from Q and R")
    s = design(loaded, enclosure=gain_enc if analysis.connected else None)
    scheme = scheme_of(s)
    run = Run(s, say, analysis, enc, t.seconds, gain_enc, gain_lam2, scheme.title, family, member_certificates)
    # the extensions' first (a line an extension restates is its producer's), then the
    # scheme's own, then the shared ones
    tables = [f.producers().get(scheme.key, {}) for f in features_of(s) if f.producers is not None]
    tables += [scheme.producers(), PRODUCERS]
    for e in catalogue(s):
        produce = next(t[e.id] for t in tables if e.id in t)
        run.certificates[e.id] = settle(e, produce(run, e), run.passed)
    return RunResult(
        s,
        tuple(run.certificates.values()),
        {"graph": analysis.to_json(), "agents": _agents_record(s, spectral_class(s.A))},
        run.gain,
        scheme.artefacts(run),
    )
