"""The members' λ2 proofs of network.spectrum (docs/theory.md §13.2), for the producer
and the checker alike: each member independently, on spawned processes when the work is
large, with the answer a single process gives."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from certify.trusted.common import rump
from certify.trusted.common.downdate import prepare
from certify.trusted.core.graph import Graph
from certify.trusted.core.network import Family, Label
from certify.trusted.core.pool import default_workers, map_spawned
from certify.trusted.core.proofs import lambda2_exceeds

__all__ = ["PARALLEL_MEMBER_WORK", "PARALLEL_DOWNDATE_WORK", "chunks", "prove_lower_chunk", "prove_lower"]

PARALLEL_MEMBER_WORK = 200_000
"""Members × agents above which the members' proofs run on spawned processes, when each
member is factored on its own."""

PARALLEL_DOWNDATE_WORK = 10**7
"""The same for a family of downdates, whose members cost a few vectors each (below this,
the spawn and the per-worker factorisation cost more than they save: measured 0.90× at
1500 members of 1000 agents)."""


def chunks(labels: list[Label], workers: int) -> list[list[Label]]:
    """The labels in about 4·workers consecutive chunks (order kept)."""
    size = max(1, -(-len(labels) // (4 * max(workers, 1))))
    return [labels[i : i + size] for i in range(0, len(labels), size)]


def prove_lower_chunk(job: tuple[Graph, Family, list[Label], Fraction, str]) -> Label | None:
    """λ_lo below λ2 of each member of a chunk (``method`` "inertia" or "tree", §13.2):
    None when every proof holds, else the first member whose proof fails.  Module-level, so
    that a spawned worker can run it (:func:`certify.trusted.core.pool.map_spawned`).

    A member that is the scenario's graph less some links is first tried as a downdate of
    the graph, factored once (:mod:`certify.trusted.common.downdate`, Proposition 13.2a);
    a member that test does not prove is proved on its own by ``method``, so the answer is
    the one the members' own proofs give."""
    g, fam, labels, lo, method = job
    removed = [fam.removed(g, label) for label in labels]
    several = any(r is not None and len(r) > 1 for r in removed)
    dd = prepare(g, lo, method, keep=several) if any(r for r in removed) else None
    for label, links in zip(labels, removed, strict=True):
        if dd is not None and links is not None and dd.proves(links):
            continue
        h = fam.graph(g, label)
        ok = lambda2_exceeds(h, lo) if method == "inertia" else rump.lambda2_above(h, lo, "tree", 0)[0]
        if not ok:
            return label
    return None


def prove_lower(g: Graph, fam: Family, lo: Fraction, method: str, say: Any = None) -> Label | None:
    """:func:`prove_lower_chunk` over every member, on spawned processes when the work is
    large (members × agents above PARALLEL_MEMBER_WORK, or PARALLEL_DOWNDATE_WORK): None, or a member whose proof fails."""
    labels = list(fam.labels(g))
    work = PARALLEL_DOWNDATE_WORK if fam.downdates else PARALLEL_MEMBER_WORK
    w = default_workers() if len(labels) * g.agents > work else 1
    jobs = [(g, fam, part, lo, method) for part in chunks(labels, w)]
    bad = map_spawned(prove_lower_chunk, jobs, workers=w, say=say, what="member proofs (chunks)")
    return next((b for b in bad if b is not None), None)
