"""scenario → graph analysis → design → certificates: the one place that decides what a run certifies.

The list of certificates is the scenario's catalogue (:mod:`certify.trusted.catalogue`):
the run emits exactly those ids, in that order, with the catalogue's ``required`` flags
and premises, and the checker derives the same list on its own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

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
from certify.certificate import Certificate, Status, Timer
from certify.design import design
from certify.input.scenario import Draft
from certify.results import RunResult
from certify.trusted.catalogue import catalogue
from certify.trusted.core.scenario import Scenario

if TYPE_CHECKING:
    pass

__all__ = ["RunResult", "run_certificates", "conform_to_catalogue"]


def conform_to_catalogue(s: Scenario, certs: list[Certificate]) -> tuple[Certificate, ...]:
    """The certificates with the catalogue's ``required`` flags, premises and statements; a
    PASS whose premises are not all PASS becomes INCONCLUSIVE (it rests on its theorem's
    premises, docs/theory.md §14; the checker refuses such a PASS too).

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
    out: list[Certificate] = []
    status: dict[str, Status] = {}
    for c, e in zip(certs, entries, strict=True):
        c = replace(c, required=e.required, depends_on=e.depends_on, statement=e.statement, title=e.title)
        unproved = [d for d in e.depends_on if status.get(d) is not Status.PASS]
        if c.status is Status.PASS and unproved:  # a PASS rests on its theorem's premises
            c = replace(
                c,
                status=Status.INCONCLUSIVE,
                margin=None,
                exact=False,
                witness={},
                reason=f"its theorem needs {', '.join(unproved)} PASS",
            )
        status[c.id] = c.status
        out.append(c)
    return tuple(out)


def _agents_record(s: Scenario, cls: Any) -> dict[str, Any]:
    """The bundle's analysis of the agents: their spectral class, and for continuous-time
    agents the rounded zero-order-hold model the certificates are about (docs/theory.md §2.7)."""
    out: dict[str, Any] = {"spectral_class": cls}
    if s.discretisation_distance is not None:
        from certify.trusted.core.exact import format_rational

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
    import json

    from certify.trusted.core.scenario import scenario_from_dict

    r = run_certificates(scenario_from_dict(json.loads(doc_json)))
    return r.verdict.value, [c.to_json() for c in r.certificates]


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
    net = (loaded.placeholder if isinstance(loaded, Draft) else loaded).network
    net_certs: list[Certificate] = []
    gain_enc, gain_lam2 = enc, analysis.algebraic_connectivity
    if net is not None:  # docs/theory.md §13: the gain is designed and proved for every member
        from certify.analysis.network import certify_network_connected, certify_network_spectrum

        say(f"network: {net.count(g)} members ({net.family.meaning()})")
        conn = certify_network_connected(g, net)
        spec, fam = certify_network_spectrum(g, net, enc, conn.status is Status.PASS and analysis.connected, say)
        net_certs = [conn, spec]
        if fam is not None and fam.lower is not None:
            gain_enc, gain_lam2 = fam, float(spec.info.get("weakest_lambda2", float(fam.lower)))
    if isinstance(loaded, Draft):
        say("design stage: the distributed scheme's gain from Q and R")
    s = design(loaded, enclosure=gain_enc if analysis.connected else None)
    certs.append(certify_undirected(g))
    certs.append(certify_connected(g))
    certs.append(certify_spectrum(g, analysis, enc, t.seconds))
    certs.extend(net_certs)
    say("agent analysis")
    listed = {e.id for e in catalogue(s)}
    certs.append(certify_controllable(s.A, s.B))
    cls = spectral_class(s.A)
    if "system.semistable" in listed:
        certs.append(certify_semistable(s.A))
    certs.append(certify_consensusable(s.A, s.B, enc))
    say("gain certificate")
    gain = certify_gain(s, gain_enc, gain_lam2, analysis.lambda_max, analysis.mode_eigenvalues)
    certs.append(gain.certificate)
    certs.append(certify_cost_bound(s, gain))
    if net is not None:
        from certify.analysis.network import certify_gain_switching

        certs.append(certify_gain_switching(gain.certificate, net_certs[1]))
    if "gain.as_published" in listed:
        certs.append(certify_lemma5_as_published(s, gain, analysis.algebraic_connectivity, analysis.lambda_max))
    from certify.kinds import scheme_of

    scheme = scheme_of(s)
    # with [network], the scheme is proved on the family's interval (it contains the graph's)
    artefacts = scheme.certify(s, gain, gain_enc, say)
    if net is None:
        certs.extend(artefacts.certificates)
    else:  # the family's lines go after the scheme's own, before its audit findings
        from certify.analysis.network import certify_network_scheme
        from certify.trusted.core.network import MODES
        from certify.trusted.kinds import scheme_of as rules_of

        rules = rules_of(s)
        audit = {e.id for e in rules.audit_after} if s.audit else set()
        certs += [c for c in artefacts.certificates if c.id not in audit]
        if not MODES[net.switching].members_certify and rules.switching:
            assert scheme.switching is not None, f"{scheme.key} lists a switching theorem but has no producer for it"
            certs += scheme.switching(s, certs)
        else:
            certs.append(certify_network_scheme(s, certs, gain.certificate, scheme.title, member_certificates, say))
        certs += [c for c in artefacts.certificates if c.id in audit]
    return RunResult(
        s,
        conform_to_catalogue(s, certs),
        {"graph": analysis.to_json(), "agents": _agents_record(s, cls)},
        gain,
        artefacts,
    )
