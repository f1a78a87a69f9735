"""Certificates of a network that changes (docs/theory.md §13): network.connected,
network.spectrum, gain.switching and network.scheme.

Floats place the proofs (each member's λ2, to choose one λ_lo below all of them); every
PASS and FAIL rests on :mod:`certify.trusted.core.network` and the exact spectral proofs
that ``certify check`` runs again.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from fractions import Fraction
from functools import partial
from typing import Any

import numpy as np

from certify.analysis.graph import SpectralEnclosure, lambda2_estimate, simplest_between, sparse_laplacian
from certify.certificate import Certificate, Status, issue
from certify.trusted.catalogue import catalogue
from certify.trusted.common.members import PARALLEL_MEMBER_WORK, chunks, prove_lower
from certify.trusted.core import ids
from certify.trusted.core.exact import format_rational
from certify.trusted.core.graph import DENSE_LIMIT, Graph
from certify.trusted.core.limits import MAX_EXACT_SPECTRUM_AGENTS
from certify.trusted.core.network import (
    MAX_SCHEME_MEMBERS,
    MODES,
    Network,
    fiedler_lower,
    member_document,
    member_proof_budget,
)
from certify.trusted.core.pool import default_workers, map_spawned, spawned
from certify.trusted.core.scenario import Scenario

__all__ = ["certify_network_connected", "certify_network_spectrum", "certify_gain_switching", "certify_network_scheme"]

_HISTOGRAM = 2000
"""Most member λ2 values kept for the report's histogram."""


def certify_network_connected(g: Graph, net: Network) -> Certificate:
    """Every member connected: for failures = k, κ(G) > k (Menger), FAIL carrying a cut of
    ≤ k edges; for a list of topologies, each member by breadth-first search, FAIL naming a
    disconnected member and one of its components."""
    t0 = time.perf_counter()
    fam = net.family
    ok, witness = fam.connected(g)
    info: dict[str, Any] = {"members": net.count(g), **fam.facts(g)}
    if ok:
        return issue(ids.NETWORK_CONNECTED, Status.PASS, t0, method=fam.method, witness=witness, info=info)
    why = fam.why_disconnected(g, witness)
    return issue(ids.NETWORK_CONNECTED, Status.FAIL, t0, method=fam.method, witness=witness, info=info, reason=why)


def _member_lambda2(h: Graph) -> float:
    """A member's λ2 in floats (only to choose λ_lo, which is then proved)."""
    if h.agents <= MAX_EXACT_SPECTRUM_AGENTS:
        L = np.zeros((h.agents, h.agents))
        for i, row in enumerate(h.laplacian_rows()):
            for j, v in row.items():
                L[i, j] = float(v)
        return float(np.linalg.eigvalsh(L)[1])
    return lambda2_estimate(h)


def _lambda2_chunk(job: tuple[Graph, Any, list[tuple[int, ...]]]) -> list[float]:
    """The float λ2 of each member of a chunk (module-level: a spawned worker runs it).
    A member that is the scenario's graph less some links is the base graph's float
    Laplacian with those entries rewritten (the same matrix :func:`_member_lambda2`
    builds, without rebuilding the graph)."""
    g, fam, labels = job
    removed = [fam.removed(g, label) for label in labels]
    if g.agents > MAX_EXACT_SPECTRUM_AGENTS or any(r is None for r in removed):
        return [_member_lambda2(fam.graph(g, label)) for label in labels]
    base = np.zeros((g.agents, g.agents))
    for i, row in enumerate(g.laplacian_rows()):
        for j, v in row.items():
            base[i, j] = float(v)
    out = []
    for links in removed:
        assert links is not None
        L = base.copy()
        lost: dict[int, Fraction] = {}
        for e in links:
            a, b = g.edges[e]
            L[a, b] = L[b, a] = 0.0
            lost[a] = lost.get(a, Fraction(0)) + g.weight(e)
            lost[b] = lost.get(b, Fraction(0)) + g.weight(e)
        for i, w in lost.items():
            L[i, i] = float(g.degrees[i] - w)
        out.append(float(np.linalg.eigvalsh(L)[1]))
    return out


def _secular_lambda2(g: Graph, fam: Any, labels: list[tuple[int, ...]]) -> list[float] | None:
    """Every member's float λ2 at once when each lost at most one link and the graph is of
    dense size: from L_G = VΛVᵀ, the member without link e = (a, b) of weight w has λ2 =
    min(λ2(G), the root in (0, λ2(G)) of 1 − w·Σ_{i≥2} z_i²/(λ_i − μ)), z = Vᵀ(e_a − e_b)
    (interlacing; bisection, all links together).  None when the case does not apply."""
    removed = [fam.removed(g, label) for label in labels]
    if g.agents > DENSE_LIMIT or any(r is None or len(r) > 1 for r in removed):
        return None
    L = sparse_laplacian(g).toarray()
    lam, V = np.linalg.eigh(L)
    links = sorted({r[0] for r in removed if r})
    if not links:
        return [float(lam[1])] * len(labels)
    a = np.array([g.edges[e][0] for e in links])
    b = np.array([g.edges[e][1] for e in links])
    w = np.array([float(g.weight(e)) for e in links])
    Z2 = (V[a, 1:] - V[b, 1:]) ** 2  # links × (M − 1)
    lo, hi = np.zeros(len(links)), np.full(len(links), lam[1])
    for _ in range(64):
        mid = (lo + hi) / 2
        with np.errstate(divide="ignore", invalid="ignore"):
            f = 1.0 - w * np.sum(Z2 / (lam[None, 1:] - mid[:, None]), axis=1)
        pos = f > 0  # left of the root: the root is above mid
        lo, hi = np.where(pos, mid, lo), np.where(pos, hi, mid)
    root = dict(zip(links, lo.tolist(), strict=True))
    return [root[r[0]] if r else float(lam[1]) for r in removed]


def certify_network_spectrum(
    g: Graph, net: Network, base: SpectralEnclosure, connected: bool, say: Any = None
) -> tuple[Certificate, SpectralEnclosure | None]:
    """[λ_lo, λ_hi] for every member: λ_hi from the members' cover graph (the base graph
    for failures: deletion lowers the spectrum), λ_lo proved member by member, or Fiedler's
    bound beyond the member budget (member_proof_budget).
    Returns the certificate and the family's enclosure (None when not proved)."""
    t0 = time.perf_counter()
    say = say or (lambda _m: None)
    ident = ids.NETWORK_SPECTRUM
    if not connected:
        why = "a member is disconnected (network.connected FAIL): λ2 = 0"
        return issue(ident, Status.FAIL, t0, witness={}, reason=why), None
    if base.lower is None or base.upper is None:
        return issue(ident, Status.INCONCLUSIVE, t0, reason="the base graph's enclosure is not proved"), None
    count = net.count(g)
    fam = net.family
    info: dict[str, Any] = {"members": count}
    method = "inertia" if g.agents <= MAX_EXACT_SPECTRUM_AGENTS else "tree"
    upper = _cover_upper(fam.cover(g), g, base)
    if upper is None:
        return issue(ident, Status.INCONCLUSIVE, t0, reason="λM of the members' cover graph is not proved"), None
    lam2: list[float] = []
    budget = member_proof_budget(g.agents, fam.downdates)
    if count <= budget:
        say(f"network: λ2 of {count} members")
        worst: float | None = None
        worst_label: tuple[int, ...] = ()
        labels = list(fam.labels(g))
        w = default_workers() if count * g.agents > PARALLEL_MEMBER_WORK else 1
        jobs = [(g, fam, part) for part in chunks(labels, w)]
        secular = _secular_lambda2(g, fam, labels) if g.agents > MAX_EXACT_SPECTRUM_AGENTS else None
        lam2 = secular or [
            v for part in map_spawned(_lambda2_chunk, jobs, workers=w, say=say, what="member λ2 (chunks)") for v in part
        ]
        for label, v in zip(labels, lam2, strict=True):
            if worst is None or v < worst:
                worst, worst_label = v, label
        assert worst is not None
        info.update(
            weakest_member=fam.describe(g, worst_label),
            weakest_lambda2=worst,
            lambda2=lam2[:_HISTOGRAM],
        )
        for rel in (1e-6, 1e-4, 1e-2):
            lo = simplest_between(Fraction(worst) * (1 - 2 * Fraction(rel)), Fraction(worst) * (1 - Fraction(rel)))
            say(f"network: proving λ_lo = {float(lo):.6g} below λ2 of every member")
            if lo > 0 and prove_lower(g, fam, lo, method, say) is None:
                how = (
                    f"λ_lo proved below λ2 of each of the {count} members ({method}); λ_hi ≥ λM of the members' cover "
                    "graph, which bounds every member's (L_cover − L_member ⪰ 0)"
                )
                return _spectrum_pass(lo, upper, {"lower": "members", "lower_method": method}, how, rel, info, t0, g.agents)
    kappa = fam.fiedler_connectivity(g)
    if kappa is not None:
        lo = fiedler_lower(kappa, g.agents)
        if lo > 0:
            if lam2:
                info["fiedler_looseness"] = float(lo) / min(lam2)
            info["members_edge_connectivity_at_least"] = kappa
            how = (
                f"Fiedler's bound λ2 ≥ 2κ(1 − cos(π/M)) with κ ≥ κ(G) − k = {kappa} for every "
                "member, rounded down exactly; λ_hi ≥ λM of the base graph"
            )
            return _spectrum_pass(lo, upper, {"lower": "fiedler"}, how, 0.0, info, t0, g.agents)
    return (
        issue(
            ident,
            Status.INCONCLUSIVE,
            t0,
            info=info,
            reason=(
                f"{count} members are more than the {budget} proved one by one, or a member's proof failed, and "
                "Fiedler's bound needs an unweighted graph"
            ),
        ),
        None,
    )


def _cover_upper(cover: Graph, g: Graph, base: SpectralEnclosure) -> tuple[Fraction, str] | None:
    """λ_hi ≥ λM of the cover graph, and its method: the base graph's own when the cover is
    the base graph (every member a subgraph), else proved for the cover."""
    if cover == g:
        assert base.upper is not None
        return base.upper, base.upper_method
    from certify.analysis.graph import analyse_graph, spectral_enclosure

    a = analyse_graph(cover)
    enc = spectral_enclosure(cover, a.algebraic_connectivity, a.lambda_max)
    return None if enc.upper is None else (enc.upper, enc.upper_method)


def _spectrum_pass(
    lo: Fraction,
    upper: tuple[Fraction, str],
    how_lo: dict[str, str],
    how: str,
    rel: float,
    info: dict[str, Any],
    t0: float,
    agents: int,
) -> tuple[Certificate, SpectralEnclosure]:
    """network.spectrum's PASS and the family's enclosure.  The enclosure's lower method is
    how the gain's witness proves λ_lo below the base graph's λ2 (it lies below it: the
    base graph is a member): exact inertia up to MAX_EXACT_SPECTRUM_AGENTS, Rump's above;
    its upper end (λ_hi ≥ λM of the cover graph) bounds the base graph's λM as well."""
    hi, hi_method = upper
    method = how_lo.get("lower_method") or ("inertia" if agents <= MAX_EXACT_SPECTRUM_AGENTS else "tree")
    enc = SpectralEnclosure(lo, hi, rel, 1, method, hi_method)
    witness = {"lambda_lo": format_rational(lo), **how_lo, "lambda_hi": format_rational(hi), "upper_method": hi_method}
    cert = issue(ids.NETWORK_SPECTRUM, Status.PASS, t0, margin=float(lo / hi), method=how, witness=witness, info=info)
    return cert, enc


def certify_gain_switching(gain: Certificate, spectrum: Certificate) -> Certificate:
    """Theorem N: gain.riccati on an interval containing network.spectrum's makes
    V = xᵀ((I − 11ᵀ/M)⊗P)x common to every member."""
    t0 = time.perf_counter()
    ident = ids.GAIN_SWITCHING
    if gain.status is not Status.PASS or spectrum.status is not Status.PASS:
        return issue(ident, Status.INCONCLUSIVE, t0, reason="needs gain.riccati and network.spectrum PASS")
    lo_g, hi_g = Fraction(gain.witness["lambda_lo"]), Fraction(gain.witness["lambda_hi"])
    lo_n, hi_n = Fraction(spectrum.witness["lambda_lo"]), Fraction(spectrum.witness["lambda_hi"])
    if not (lo_g <= lo_n and hi_n <= hi_g):
        return issue(
            ident,
            Status.INCONCLUSIVE,
            t0,
            reason=f"the gain is proved on [{float(lo_g):.6g}, {float(hi_g):.6g}], not on the family's "
            f"[{float(lo_n):.6g}, {float(hi_n):.6g}]",
        )
    return issue(
        ident,
        Status.PASS,
        t0,
        method=(
            "Theorem N (docs/theory.md §13.3): M(λ) ≺ 0 on the gain's interval ⊇ every member's nonzero spectrum, so "
            "V = xᵀ((I − 11ᵀ/M)⊗P)x decreases for every member and any switching"
        ),
        witness={},
    )


def certify_network_scheme(
    s: Scenario,
    certs: Sequence[Certificate],
    gain: Certificate,
    scheme_title: str,
    run: Callable[[str], tuple[str, list[dict[str, Any]]]],
    say: Any = None,
) -> Certificate:
    """The scheme's claim for the whole family (docs/theory.md §13.4): with static switching
    and at most MAX_SCHEME_MEMBERS members, every member certified in full with the one
    deployed gain (PASS), or a member NOT CERTIFIED (FAIL, its certificates the witness);
    otherwise INCONCLUSIVE with the reason.  ``certs``: the base graph's certificates so
    far; ``run``: the pipeline on one member's scenario (canonical JSON text) → its verdict
    and certificates (JSON); module-level, since a large family runs its members on
    spawned processes (in the family's order, stopping at the first NOT CERTIFIED)."""
    t0 = time.perf_counter()
    say = say or (lambda _m: None)
    ident = ids.NETWORK_SCHEME
    net = s.network
    assert net is not None
    mode = MODES[net.switching]
    done = partial(issue, ident, started=t0)
    if not mode.members_certify:
        return done(
            Status.INCONCLUSIVE,
            reason=(
                f"{scheme_title}'s certificates are proved for the scenario's graph; under switching = "
                f'"{net.switching}" ({mode.meaning}) no member\'s certificates carry over to a run that meets several, '
                "and this release proves no scheme under switching (docs/theory.md §13.4)"
            ),
        )
    count = net.count(s.graph)
    if count > MAX_SCHEME_MEMBERS:
        return done(
            Status.INCONCLUSIVE,
            reason=f"{count} members are more than the {MAX_SCHEME_MEMBERS} certified one by one by this release",
        )
    required = {e.id for e in catalogue(s) if e.required and e.id != ident}
    base_open = [c.id for c in certs if c.id in required and c.status is not Status.PASS]
    if gain.status is not Status.PASS:
        return done(Status.INCONCLUSIVE, reason="needs gain.riccati PASS (the one gain every member deploys)")
    K, P = gain.witness["K"], gain.witness["P"]
    entries: list[dict[str, Any]] = []
    open_members: list[str] = []
    fam = net.family
    labels = list(fam.labels(s.graph))[1:]  # the scenario's own graph: its certificates are this bundle's
    docs = [json.dumps(member_document(s.canonical, fam, s.graph, lab, K, P)) for lab in labels]
    base_seconds = sum(c.elapsed for c in certs)
    w = default_workers() if len(labels) * base_seconds > PARALLEL_SCHEME_SECONDS else 1
    say(f"network: {len(labels)} other members" + (f" on {w} processes" if w > 1 else ""))
    for label, (verdict, got) in zip(labels, spawned(run, docs, workers=w), strict=False):
        shown = fam.describe(s.graph, label)
        say(f"network: member {shown}: {verdict}")
        # the evidence only: timings and float information would make the witness differ run to run
        stored = [{**c, "elapsed": 0.0, "info": {}} for c in got]
        entry = {"member": fam.name(s.graph, label), "verdict": verdict, "certificates": stored}
        if verdict == "NOT CERTIFIED":
            return done(
                Status.FAIL,
                method="the member's own certificates, with the deployed gain, re-derived by certify check",
                witness={"members": [entry]},
                reason=f"{shown}, {scheme_title} is NOT CERTIFIED: that member may be the one met",
            )
        if verdict != "CERTIFIED":
            open_members.append(shown)
        entries.append(entry)
    if base_open or open_members:
        return done(
            Status.INCONCLUSIVE,
            reason=(
                "not every member is certified: "
                + (f"the scenario's own graph ({', '.join(base_open[:3])} not PASS)" if base_open else "")
                + ("; " if base_open and open_members else "")
                + (f"members {', '.join(open_members[:3])} INCONCLUSIVE" if open_members else "")
            ),
        )
    return done(
        Status.PASS,
        method=(
            f"each of the {count - 1} other members certified in full with the deployed gain (its own "
            "certificates, re-derived by certify check), and the scenario's own graph by this bundle; the claim is for "
            "a member that holds from k = 0, run with its own sets (docs/theory.md §13.4)"
        ),
        witness={"members": entries},
        info={"members": count},
    )


PARALLEL_SCHEME_SECONDS = 5.0
"""Members × the base graph's certificate seconds above which network.scheme certifies
the members on spawned processes (each worker starts a fresh interpreter: seconds)."""
