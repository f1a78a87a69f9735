"""The members' λ2 proofs of network.spectrum (docs/theory.md §13.2), for the producer
and the checker alike: each member independently, on spawned processes when the work is
large, with the answer a single process gives."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from certify.trusted.common import rump
from certify.trusted.core.graph import Graph
from certify.trusted.core.network import Family, Label
from certify.trusted.core.pool import default_workers, map_spawned
from certify.trusted.core.proofs import lambda2_exceeds

__all__ = ["PARALLEL_MEMBER_WORK", "chunks", "prove_lower_chunk", "prove_lower"]

PARALLEL_MEMBER_WORK = 200_000
"""Members × agents above which the members' proofs run on spawned processes."""


def chunks(labels: list[Label], workers: int) -> list[list[Label]]:
    """The labels in about 4·workers consecutive chunks (order kept)."""
    size = max(1, -(-len(labels) // (4 * max(workers, 1))))
    return [labels[i : i + size] for i in range(0, len(labels), size)]


def prove_lower_chunk(job: tuple[Graph, Family, list[Label], Fraction, str]) -> Label | None:
    """λ_lo below λ2 of each member of a chunk (``method`` "inertia" or "tree", §13.2):
    None when every proof holds, else the first member whose proof fails.  Module-level, so
    that a spawned worker can run it (:func:`certify.trusted.core.pool.map_spawned`)."""
    g, fam, labels, lo, method = job
    for label in labels:
        h = fam.graph(g, label)
        ok = lambda2_exceeds(h, lo) if method == "inertia" else rump.lambda2_above(h, lo, "tree", 0)[0]
        if not ok:
            return label
    return None


def prove_lower(g: Graph, fam: Family, lo: Fraction, method: str, say: Any = None) -> Label | None:
    """:func:`prove_lower_chunk` over every member, on spawned processes when the work is
    large (members × agents > PARALLEL_MEMBER_WORK): None, or a member whose proof fails."""
    labels = list(fam.labels(g))
    w = default_workers() if len(labels) * g.agents > PARALLEL_MEMBER_WORK else 1
    jobs = [(g, fam, part, lo, method) for part in chunks(labels, w)]
    bad = map_spawned(prove_lower_chunk, jobs, workers=w, say=say, what="member proofs (chunks)")
    return next((b for b in bad if b is not None), None)
