"""Networks that change (docs/theory.md §13): the family of graphs a scenario's ``[network]``
allows, and the exact facts about it that the certificates rest on.

Two kinds of family, one interface (:class:`Failures`, :class:`Topologies`): a member is
named by a *label* (a tuple of integers) and rebuilt by anyone from the scenario alone.
The family of ``failures = k`` is every graph (V, E \\ F) with F ⊆ E and |F| ≤ k, enumerated
in one fixed order (|F| = 0, 1, …, k; each size in lexicographic order of edge indices),
labelled by F.  The family of ``topologies = [...]`` is the scenario's graph followed by the
graphs listed, labelled by their position (0: the scenario's graph).
"""

from __future__ import annotations

import copy
import math
from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from itertools import combinations
from typing import Any

from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.exact import format_rational, solve
from certify.trusted.core.graph import Graph

__all__ = [
    "Family",
    "Failures",
    "Topologies",
    "MAX_TOPOLOGIES",
    "MAX_TOPOLOGY_WORK",
    "MODES",
    "SWITCHING",
    "Switching",
    "MAX_MEMBER_PROOFS",
    "MEMBER_PROOF_WORK",
    "DOWNDATE_PROOF_WORK",
    "member_proof_budget",
    "MAX_SCHEME_MEMBERS",
    "member_document",
    "PI_LOWER",
    "Network",
    "read_network",
    "member_count",
    "members",
    "member_graph",
    "edge_connectivity",
    "minimum_cut",
    "cut_disconnects",
    "fiedler_lower",
    "input_quadratics",
    "common_level_sq",
]


@dataclass(frozen=True, slots=True)
class Switching:
    """How the members are met, and what that asks of the certificates.

    Attributes
    ----------
    key : str
        The ``switching`` value.
    meaning : str
        Said in the report.
    members_certify : bool
        Whether certifying the scheme on every member, one by one, certifies the family
        (true when a run meets one member only).
    """

    key: str
    meaning: str
    members_certify: bool


MODES: dict[str, Switching] = {
    m.key: m
    for m in (
        Switching("static", "one unknown member for the whole run (a failed link stays down)", True),
        Switching("arbitrary", "any member at any step (links fail and recover)", False),
    )
}
"""Every switching mode, the default first."""

SWITCHING = tuple(MODES)

MAX_MEMBER_PROOFS = 10_000
"""Largest family whose spectral enclosure is proved member by member (above: Fiedler's
bound), on graphs of at most MEMBER_PROOF_WORK / MAX_MEMBER_PROOFS agents; see
:func:`member_proof_budget`."""

MEMBER_PROOF_WORK = 2 * 10**6
"""Members × agents proved one by one at most, each factored on its own (a list of
topologies), and never fewer than 2000 members."""

DOWNDATE_PROOF_WORK = 2 * 10**7
"""Members × agents proved at most when every member is the scenario's graph less some
links (failures = k): each member is then a downdate of one factorisation (§13.2,
Proposition 13.2a; 1500 members of 1000 agents: about 3 s in one process)."""


def member_proof_budget(agents: int, downdate: bool = False) -> int:
    """The most members proved one by one on a graph of ``agents`` agents:
    min(MAX_MEMBER_PROOFS, max(2000, WORK // agents)), WORK being DOWNDATE_PROOF_WORK for
    a family of downdates and MEMBER_PROOF_WORK otherwise."""
    work = DOWNDATE_PROOF_WORK if downdate else MEMBER_PROOF_WORK
    return min(MAX_MEMBER_PROOFS, max(2000, work // max(agents, 1)))


PI_LOWER = Fraction(314159, 100000)
"""A rational lower bound of π."""

_KEYS = ("failures", "switching", "topologies")

MAX_TOPOLOGIES = 1999
"""Most graphs a ``topologies`` list may give (each member's λ2 is proved on its own)."""

MAX_TOPOLOGY_WORK = 10**6
"""Most agents over the graphs a ``topologies`` list gives (listed graphs × agents): each is
generated, stored and proved on its own (1000 graphs of 1000 agents take about a minute)."""

Label = tuple[int, ...]
"""A member's name within its family (see the module docstring)."""


def _links(g: Graph, failed: Sequence[int]) -> list[list[int]]:
    return [[g.edges[e][0] + 1, g.edges[e][1] + 1] for e in failed]


@dataclass(frozen=True, slots=True)
class Failures:
    """Every graph with at most ``k`` links of the scenario's graph down."""

    k: int
    key = "failures"
    downdates = True
    """Every member is the scenario's graph less some links (:meth:`removed`)."""

    def count(self, g: Graph) -> int:
        """Σ_{i≤k} C(|E|, i) (computed, never enumerated)."""
        return member_count(g, self.k)

    def labels(self, g: Graph) -> Iterator[Label]:
        """The failed edge indices of every member, the scenario's graph (none) first."""
        return members(g, self.k)

    def graph(self, g: Graph, label: Label) -> Graph:
        return member_graph(g, label)

    def cover(self, g: Graph) -> Graph:
        """A graph whose Laplacian dominates every member's: the scenario's own (§13.2)."""
        return g

    def removed(self, g: Graph, label: Label) -> tuple[int, ...] | None:
        """The links whose removal from the scenario's graph gives the member (the
        downdate of §13.2): its label."""
        return label

    def largest_row_sq(self, g: Graph) -> Fraction:
        """max over members and agents of ‖l_i‖² = d_i² + Σ_j w_ij²: the scenario's graph's,
        since removing a link lowers both sums (§13.5)."""
        return max(g.row_norm_sq(i) for i in range(g.agents))

    def fiedler_connectivity(self, g: Graph) -> int | None:
        """An edge connectivity every member has, for Fiedler's bound: κ(G) − k (§13.2)."""
        return edge_connectivity(g) - self.k if g.is_unweighted else None

    def name(self, g: Graph, label: Label) -> Any:
        """The bundle's name of a member: its failed links (1-based pairs)."""
        return _links(g, label)

    def describe(self, g: Graph, label: Label) -> str:
        return f"without {self.name(g, label)}" if label else "the scenario's graph"

    def slug(self, g: Graph, label: Label) -> str:
        return "without_" + "_".join(f"{a}-{b}" for a, b in self.name(g, label))

    def parse(self, g: Graph, raw: Any) -> Label:
        """The label of a bundle's name, or ValueError: links of the graph, each once, at
        most k, in the family's order."""
        if not isinstance(raw, list) or not all(isinstance(p, list) and len(p) == 2 for p in raw):
            raise ValueError("a member's links are malformed")
        index = {e: i for i, e in enumerate(g.edges)}
        out = []
        for pair in raw:
            if not all(isinstance(v, int) and not isinstance(v, bool) for v in pair):
                raise ValueError("a member's link is not a pair of agents")
            a, b = sorted(v - 1 for v in pair)
            if (a, b) not in index:
                raise ValueError(f"[{a + 1}, {b + 1}] is not a link of the graph")
            out.append(index[(a, b)])
        if len(set(out)) != len(out) or len(out) > self.k:
            raise ValueError(f"a member lists a link twice or more than {self.k} links")
        return tuple(sorted(out))

    def draw(self, g: Graph, rng: Any, p: float) -> Label:
        """A random member: each link down with probability p, at most k of them (the
        first k of a random order)."""
        down = [e for e in range(len(g.edges)) if rng.random() < p]
        return tuple(sorted(rng.permutation(down)[: self.k].tolist())) if down else ()

    def connected(self, g: Graph) -> tuple[bool, dict[str, Any]]:
        """(every member connected, the witness): κ(G) > k with k + 1 disjoint paths, else
        a cut of at most k links (§13.1)."""
        if edge_connectivity(g, cap=self.k + 1) > self.k:
            return True, {"disjoint_paths": self.k + 1}
        return False, {"cut": _links(g, minimum_cut(g))}

    def check_connected(self, g: Graph, witness: Any) -> str:
        """The checker's proof of a PASS witness (ValueError when it fails)."""
        if witness != {"disjoint_paths": self.k + 1}:
            raise ValueError(f"the witness must be {{'disjoint_paths': {self.k + 1}}}")
        if edge_connectivity(g, cap=self.k + 1) <= self.k:
            raise ValueError(f"κ(G) ≤ {self.k}: some {self.k} links disconnect the graph")
        return f"k + 1 = {self.k + 1} edge-disjoint paths join agent 1 to every agent: no {self.k} failures disconnect it"

    def check_disconnected(self, g: Graph, witness: Any) -> str:
        """The checker's proof of a FAIL witness: the cut's links, removed, disconnect G."""
        raw = witness.get("cut") if isinstance(witness, dict) else None
        if not isinstance(raw, list) or not 1 <= len(raw) <= self.k:
            raise ValueError(f"the cut must list 1 to {self.k} links")
        cut = self.parse(g, raw)
        if not cut_disconnects(g, cut):
            raise ValueError("removing the cut leaves the graph connected")
        return f"removing the {len(cut)} link(s) of the cut disconnects the graph: that member has λ2 = 0"

    def canonical(self) -> dict[str, Any]:
        return {"failures": self.k}

    method = "exact edge connectivity: edge-disjoint paths from agent 1 to every agent by unit-capacity augmenting paths"

    def facts(self, g: Graph) -> dict[str, Any]:
        """What the report says of the family's connectivity (information)."""
        return {"failures": self.k, "edge_connectivity_at_least": edge_connectivity(g, cap=self.k + 1)}

    def why_disconnected(self, g: Graph, witness: dict[str, Any]) -> str:
        return (
            f"{len(witness['cut'])} link(s) {witness['cut'][:6]} disconnect the graph, and {self.meaning()} allows them "
            "all down: that member has agents that never hear the others"
        )

    def meaning(self) -> str:
        return f"at most {self.k} link(s) of the graph down"


@dataclass(frozen=True, slots=True)
class Topologies:
    """The scenario's graph and the ``graphs`` listed (same agents, each distinct)."""

    graphs: tuple[Graph, ...]
    key = "topologies"
    downdates = False

    def count(self, g: Graph) -> int:
        return 1 + len(self.graphs)

    def labels(self, g: Graph) -> Iterator[Label]:
        return ((i,) for i in range(self.count(g)))

    def graph(self, g: Graph, label: Label) -> Graph:
        return g if label == (0,) else self.graphs[label[0] - 1]

    def cover(self, g: Graph) -> Graph:
        """The union of the members, each link with its largest weight: L_cover − L_member
        is a sum of w·b bᵀ with w ≥ 0, so its spectrum bounds every member's (§13.2)."""
        best: dict[tuple[int, int], Fraction] = {}
        for h in (g, *self.graphs):
            for e, pair in enumerate(h.edges):
                best[pair] = max(best.get(pair, Fraction(0)), h.weight(e))
        edges = tuple(sorted(best))
        weights = tuple(best[e] for e in edges)
        return Graph(g.agents, edges, None if all(w == 1 for w in weights) else weights)

    def largest_row_sq(self, g: Graph) -> Fraction:
        return max(h.row_norm_sq(i) for h in (g, *self.graphs) for i in range(g.agents))

    def removed(self, g: Graph, label: Label) -> tuple[int, ...] | None:
        """None: a listed graph is proved on its own, not as a downdate."""
        return None

    def fiedler_connectivity(self, g: Graph) -> int | None:
        return None  # every member is proved on its own (at most MAX_TOPOLOGIES + 1)

    def name(self, g: Graph, label: Label) -> Any:
        """The bundle's name of a member: its position (0: the scenario's graph, i: the
        i-th of ``topologies``)."""
        return label[0]

    def describe(self, g: Graph, label: Label) -> str:
        return "the scenario's graph" if label == (0,) else f"topologies[{label[0] - 1}]"

    def slug(self, g: Graph, label: Label) -> str:
        return f"topology_{label[0]}"

    def parse(self, g: Graph, raw: Any) -> Label:
        if isinstance(raw, bool) or not isinstance(raw, int) or not 0 <= raw < self.count(g):
            raise ValueError(f"a member's position must be an integer in [0, {self.count(g) - 1}]")
        return (raw,)

    def draw(self, g: Graph, rng: Any, p: float) -> Label:
        """A random member: the scenario's graph with probability 1 − p, else one of the
        listed graphs, uniformly."""
        return (int(rng.integers(1, self.count(g))),) if rng.random() < p else (0,)

    def connected(self, g: Graph) -> tuple[bool, dict[str, Any]]:
        """(every member connected, the witness): the count, else a disconnected member
        and one of its components."""
        for label in self.labels(g):
            h = self.graph(g, label)
            if not h.is_connected:
                return False, {"member": label[0], "part": [i + 1 for i in h.components[0]]}
        return True, {"connected_members": self.count(g)}

    def check_connected(self, g: Graph, witness: Any) -> str:
        if witness != {"connected_members": self.count(g)}:
            raise ValueError(f"the witness must be {{'connected_members': {self.count(g)}}}")
        bad = [lab[0] for lab in self.labels(g) if not self.graph(g, lab).is_connected]
        if bad:
            raise ValueError(f"member {bad[0]} is disconnected")
        return f"each of the {self.count(g)} members is connected (breadth-first search)"

    def check_disconnected(self, g: Graph, witness: Any) -> str:
        if not isinstance(witness, dict) or set(witness) != {"member", "part"}:
            raise ValueError("the witness must name a member and a part of its agents")
        label = self.parse(g, witness["member"])
        part = witness["part"]
        if not isinstance(part, list) or not all(isinstance(v, int) and not isinstance(v, bool) for v in part):
            raise ValueError("the part must list agents")
        if not self.graph(g, label).separates([v - 1 for v in part]):
            raise ValueError("no link of the member leaves the part, or it is not a proper part")
        return f"{self.describe(g, label)} has no link from agents {part[:6]} to the others: λ2 = 0"

    def canonical(self) -> dict[str, Any]:
        return {"topologies": [h.to_canonical() for h in self.graphs]}

    method = "breadth-first search of every member"

    def facts(self, g: Graph) -> dict[str, Any]:
        return {"topologies": len(self.graphs)}

    def why_disconnected(self, g: Graph, witness: dict[str, Any]) -> str:
        shown = self.describe(g, self.parse(g, witness["member"]))
        return f"{shown} is disconnected: agents {witness['part'][:6]} never hear the others"

    def meaning(self) -> str:
        return f"the scenario's graph or one of the {len(self.graphs)} listed"


Family = Failures | Topologies
"""A family of graphs, by its kind."""


@dataclass(frozen=True, slots=True)
class Network:
    """A validated ``[network]``: the family of member graphs, met as ``switching`` says."""

    family: Family
    switching: str

    def count(self, g: Graph) -> int:
        """The number of members (computed, never enumerated)."""
        return self.family.count(g)


def read_network(doc: Mapping[str, Any], g: Graph, read_graph: Any = None) -> tuple[Network | None, dict[str, Any]]:
    """The ``[network]`` section (None without one) and its canonical form.

    ``read_graph`` reads one entry of ``topologies`` (a table of edges, as ``[graph]``) into
    a Graph, raising ScenarioError with a field under ``graph``.

    Raises
    ------
    ScenarioError
        naming the field: an unknown key, both or neither of failures and topologies,
        failures not an integer in [0, |E| − 1], a topology with other agents, equal to
        another member, or more than MAX_TOPOLOGIES of them, an unknown switching mode.
    """
    sec = doc.get("network")
    if sec is None:
        return None, {}
    if not isinstance(sec, Mapping):
        raise ScenarioError("network", "expected a table")
    for key in sec:
        if key not in _KEYS:
            raise ScenarioError(f"network.{str(key)[:40]}", f"unknown key (expected one of {', '.join(_KEYS)})")
    given = [k for k in ("failures", "topologies") if k in sec]
    if len(given) != 1:
        raise ScenarioError(
            "network.failures" if not given else "network.topologies",
            "give exactly one of failures = k (every set of at most k links of [graph] down) and topologies = [...] "
            "(the graphs allowed besides [graph])" + (" (got both)" if len(given) == 2 else " (missing)"),
        )
    mode = sec.get("switching", "static")
    if mode not in SWITCHING:
        raise ScenarioError("network.switching", f"expected one of {', '.join(SWITCHING)}, got {str(mode)[:40]!r}")
    family: Family
    if given[0] == "failures":
        k = sec["failures"]
        if isinstance(k, bool) or not isinstance(k, int):
            raise ScenarioError("network.failures", f"expected an integer written as digits, got {str(k)[:40]!r}")
        if not 0 <= k < len(g.edges):
            raise ScenarioError(
                "network.failures",
                f"must lie in [0, {len(g.edges) - 1}]: the graph has {len(g.edges)} links, and with all of them down no "
                "agent hears another",
            )
        family = Failures(int(k))
    else:
        family = Topologies(_read_topologies(sec["topologies"], g, read_graph))
    return Network(family, str(mode)), {**family.canonical(), "switching": str(mode)}


def _read_topologies(raw: Any, g: Graph, read_graph: Any) -> tuple[Graph, ...]:
    where = "network.topologies"
    if not isinstance(raw, list) or not raw:
        raise ScenarioError(where, "expected a non-empty list of graphs ({edges = [[i, j], ...]} or {family = ...})")
    if len(raw) > MAX_TOPOLOGIES:
        raise ScenarioError(where, f"lists {len(raw)} graphs; at most {MAX_TOPOLOGIES} are accepted")
    if len(raw) * g.agents > MAX_TOPOLOGY_WORK:
        raise ScenarioError(
            where, f"{len(raw)} graphs of {g.agents} agents are more than the {MAX_TOPOLOGY_WORK} agents accepted in all"
        )
    seen: dict[Any, str] = {(g.edges, g.weights): "[graph]"}
    out = []
    for i, entry in enumerate(raw):
        at = f"{where}[{i}]"
        if not isinstance(entry, Mapping):
            raise ScenarioError(at, "expected a table of edges (as [graph])")
        if read_graph is None:
            raise ScenarioError(at, "no reader for a graph")
        try:
            h = read_graph(entry)
        except ScenarioError as exc:
            raise ScenarioError(at + exc.field.removeprefix("graph"), exc.message) from None
        if h.agents != g.agents:
            raise ScenarioError(f"{at}.agents", f"has {h.agents} agents; the scenario's graph has {g.agents}")
        key = (h.edges, h.weights)
        if key in seen:
            raise ScenarioError(at, f"is the same graph as {seen[key]}: each member is listed once")
        seen[key] = f"{where}[{i}]"
        out.append(h)
    return tuple(out)


MAX_SCHEME_MEMBERS = 64
"""Largest family whose members are each certified in full (network.scheme, static)."""


def member_document(canonical: Mapping[str, Any], family: Family, g: Graph, label: Label, K: Any, P: Any) -> dict[str, Any]:
    """The scenario of one member: the base scenario's canonical form with the member's
    graph, the base's constrained pairs (a relative bound over ``"edges"`` becomes the list
    of the base graph's edges), no ``[network]``, and a gain the tool would design (``epsilon``) pinned to the
    base's K and P (as rational strings), since one gain is deployed whichever member
    occurs."""
    doc = copy.deepcopy(dict(canonical))
    doc.pop("network", None)
    h = family.graph(g, label)
    graph: dict[str, Any] = {"agents": h.agents, "edges": [[a + 1, b + 1] for a, b in h.edges]}
    if h.weights is not None:
        graph["weights"] = [format_rational(w) for w in h.weights]
    doc["graph"] = graph
    bounds = doc.get("bounds", {})
    if any(k.startswith("relative_") for k in bounds) and "relative_pairs" not in bounds:
        # the constrained pairs are the scenario's, not the member's links (§13.4): a pair
        # whose link failed is still a pair of neighbouring vehicles
        bounds["relative_pairs"] = [[a + 1, b + 1] for a, b in sorted(g.edges)]
    design = doc.get("design", {})
    if "epsilon" in design:
        doc["design"] = {"Q": design["Q"], "R": design["R"], "K": K, "P": P}
    doc["name"] = f"{doc.get('name', 'scenario')}.{family.slug(g, label)}"[:100]
    return doc


def member_count(g: Graph, k: int) -> int:
    """Σ_{i≤k} C(|E|, i)."""
    return sum(math.comb(len(g.edges), i) for i in range(k + 1))


def members(g: Graph, k: int) -> Iterator[tuple[int, ...]]:
    """The failed edge indices of every member, in the family's order."""
    for size in range(k + 1):
        yield from combinations(range(len(g.edges)), size)


def member_graph(g: Graph, failed: Sequence[int]) -> Graph:
    """The graph with the edges ``failed`` (indices) removed, weights kept."""
    drop = set(failed)
    keep = [e for e in range(len(g.edges)) if e not in drop]
    weights = None if g.weights is None else tuple(g.weights[e] for e in keep)
    return Graph(g.agents, tuple(g.edges[e] for e in keep), weights)


def _neighbours(g: Graph) -> list[list[tuple[int, int]]]:
    """(neighbour, edge index) lists."""
    adj: list[list[tuple[int, int]]] = [[] for _ in range(g.agents)]
    for e, (a, b) in enumerate(g.edges):
        adj[a].append((b, e))
        adj[b].append((a, e))
    return adj


def _max_flow(adj: list[list[tuple[int, int]]], s: int, t: int, cap: int) -> tuple[int, set[int]]:
    """Edge-disjoint paths from s to t (unit capacities on undirected edges), at most ``cap``;
    and the agents reachable from s in the final residual graph."""
    flow: dict[tuple[int, int], int] = {}  # flow on (edge, direction): +1 from the lower end
    paths = 0

    def residual(a: int, b: int, e: int) -> int:
        f = flow.get((e, 0), 0)
        # orientation: direction 0 is a → b when a < b
        used = f if a < b else -f
        return 1 - used

    reach: set[int] = {s}
    while paths < cap:
        prev: dict[int, tuple[int, int]] = {s: (-1, -1)}
        queue = deque([s])
        while queue and t not in prev:
            a = queue.popleft()
            for b, e in adj[a]:
                if b not in prev and residual(a, b, e) > 0:
                    prev[b] = (a, e)
                    queue.append(b)
        if t not in prev:
            reach = set(prev)
            break
        v = t
        while v != s:
            a, e = prev[v]
            flow[(e, 0)] = flow.get((e, 0), 0) + (1 if a < v else -1)
            v = a
        paths += 1
    else:
        reach = set()
    return paths, reach


def edge_connectivity(g: Graph, cap: int | None = None) -> int:
    """κ(G), the least number of edges whose removal disconnects G (0 when disconnected),
    as min over v of the edge-disjoint paths from agent 1 to v (Menger), each search
    stopped at ``cap`` (then the result is min(κ, cap))."""
    if g.agents < 2:
        return 0
    adj = _neighbours(g)
    best = min(len(a) for a in adj) if cap is None else min(cap, min(len(a) for a in adj))
    for v in range(1, g.agents):
        got, _reach = _max_flow(adj, 0, v, best)
        best = min(best, got)
        if best == 0:
            break
    return best


def minimum_cut(g: Graph) -> tuple[int, ...]:
    """The edge indices of a cut of κ(G) edges (the edges leaving the agents reachable from
    agent 1 in the residual graph of a maximum flow to the agent that attains κ)."""
    adj = _neighbours(g)
    kappa = edge_connectivity(g)
    for v in range(1, g.agents):
        got, reach = _max_flow(adj, 0, v, kappa + 1)
        if got == kappa:
            return tuple(sorted(e for e, (a, b) in enumerate(g.edges) if (a in reach) != (b in reach)))
    return ()


def cut_disconnects(g: Graph, cut: Sequence[int]) -> bool:
    """Whether removing the edges ``cut`` leaves some agent unreachable from agent 1."""
    return not member_graph(g, cut).is_connected


def input_quadratics(K: Any, S2: Any, G: Any) -> list[Fraction]:
    """q_r = (G_rK)S2⁻¹(G_rK)ᵀ for every row G_r of the input set (S2 nonsingular)."""

    n = len(S2)
    out = []
    for row in G:
        k = [sum((row[a] * K[a][b] for a in range(len(K))), Fraction(0)) for b in range(n)]
        y = solve(S2, tuple((v,) for v in k))
        out.append(sum((k[b] * y[b][0] for b in range(n)), Fraction(0)))
    return out


def common_level_sq(K: Any, S2: Any, G: Any, g: Sequence[Fraction], row_sq: Fraction) -> Fraction | None:
    """The largest β_c² with every reference input in U on {xᵀ((I − 11ᵀ/M)⊗S2)x ≤ β_c²} for
    every member whose Laplacian rows have ‖l_i‖² ≤ ``row_sq`` (docs/theory.md §13.5):
    min over the rows with q_r > 0 of g_r²/(row_sq·q_r); None when every q_r = 0."""
    q = input_quadratics(K, S2, G)
    ratios = [g[r] ** 2 / (row_sq * qr) for r, qr in enumerate(q) if qr > 0]
    return min(ratios) if ratios else None


def fiedler_lower(kappa: int, agents: int) -> Fraction:
    """A rational lower bound of 2κ(1 − cos(π/M)), Fiedler's bound on λ2 of an unweighted
    graph with edge connectivity κ (docs/theory.md §13.2): 2κ(x²/2 − x⁴/24), x = π_lo/M."""
    if kappa <= 0 or agents < 2:
        return Fraction(0)
    x = PI_LOWER / agents
    return 2 * kappa * (x * x / 2 - x**4 / 24)
