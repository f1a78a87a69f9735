"""The communication graph, held sparsely with exact weights.

A graph is a list of undirected edges {i, j} (0-based, i < j, no self loops, each edge
once) with positive rational weights w_ij (1 when not given).  Its Laplacian is
L = D − W: L_ii = d_i = Σ_j w_ij and L_ij = −w_ij.  Nothing here builds an M × M object
unless asked to (:meth:`Graph.dense`), so a cycle of 10⁵ agents costs O(M).

Facts used by the certificates (all exact, O(|E|)):

- L is symmetric with zero row sums and non-positive off-diagonal entries by
  construction (graph.undirected).
- For positive weights, λ2(L) > 0 if and only if the graph is connected (the kernel of
  L is spanned by the indicator vectors of the connected components, since
  xᵀLx = Σ_{ij∈E} w_ij(x_i − x_j)²).  So graph.connected is decided by a breadth-first
  search, and a component with no edge to the rest is its refutation.
- ‖L_j‖² = d_j² + Σ_{i∈N_j} w_ij² (the squared Euclidean norm of row j).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property
from typing import Any

from certify.trusted.core.exact import Matrix, format_rational

__all__ = ["Graph", "DENSE_LIMIT"]

DENSE_LIMIT = 3000
"""Largest graph :meth:`Graph.dense` builds (a dense exact Laplacian is O(M²))."""


@dataclass(frozen=True)
class Graph:
    """An undirected weighted graph on ``agents`` nodes.

    Parameters
    ----------
    agents : int
        Number of nodes M.
    edges : tuple of (int, int)
        0-based pairs with i < j, sorted, each once.
    weights : tuple of Fraction or None
        Positive weights, one per edge; ``None`` means every weight is 1.

    Examples
    --------
    >>> g = Graph(3, ((0, 1), (1, 2)))
    >>> [g.degree(i) for i in range(3)], g.is_connected
    ([Fraction(1, 1), Fraction(2, 1), Fraction(1, 1)], True)
    """

    agents: int
    edges: tuple[tuple[int, int], ...]
    weights: tuple[Fraction, ...] | None = None

    def __post_init__(self) -> None:
        if self.weights is not None and len(self.weights) != len(self.edges):
            raise ValueError("one weight per edge is needed")

    def weight(self, k: int) -> Fraction:
        """The weight of edge k."""
        return Fraction(1) if self.weights is None else self.weights[k]

    @property
    def is_unweighted(self) -> bool:
        """True when every weight is 1."""
        return self.weights is None or all(w == 1 for w in self.weights)

    @cached_property
    def adjacency(self) -> tuple[tuple[tuple[int, Fraction], ...], ...]:
        """For each node, its (neighbour, weight) pairs in increasing neighbour order."""
        adj: list[list[tuple[int, Fraction]]] = [[] for _ in range(self.agents)]
        for k, (i, j) in enumerate(self.edges):
            w = self.weight(k)
            adj[i].append((j, w))
            adj[j].append((i, w))
        return tuple(tuple(sorted(a)) for a in adj)

    def neighbours(self, i: int) -> tuple[int, ...]:
        """N_i (0-based)."""
        return tuple(j for j, _ in self.adjacency[i])

    @cached_property
    def degrees(self) -> tuple[Fraction, ...]:
        """d_i = L_ii = Σ_j w_ij."""
        return tuple(sum((w for _, w in a), Fraction(0)) for a in self.adjacency)

    def degree(self, i: int) -> Fraction:
        """d_i = L_ii."""
        return self.degrees[i]

    def row_norm_sq(self, i: int) -> Fraction:
        """‖L_i‖² = d_i² + Σ_j w_ij²."""
        return self.degrees[i] ** 2 + sum((w * w for _, w in self.adjacency[i]), Fraction(0))

    @cached_property
    def components(self) -> tuple[tuple[int, ...], ...]:
        """The connected components (sorted node tuples, sorted by their first node)."""
        seen = [False] * self.agents
        out: list[tuple[int, ...]] = []
        for start in range(self.agents):
            if seen[start]:
                continue
            seen[start] = True
            comp = [start]
            queue = deque([start])
            while queue:
                a = queue.popleft()
                for b, _ in self.adjacency[a]:
                    if not seen[b]:
                        seen[b] = True
                        comp.append(b)
                        queue.append(b)
            out.append(tuple(sorted(comp)))
        return tuple(out)

    @property
    def is_connected(self) -> bool:
        """One component (equivalently λ2 > 0)."""
        return len(self.components) == 1

    def separates(self, part: Sequence[int]) -> bool:
        """True iff ``part`` is a nonempty proper subset of the nodes with no edge to the
        rest: then 1_S − (|S|/M)·1 is a nonzero kernel vector of L orthogonal to 1, so
        λ2 = 0."""
        s = set(part)
        if not s or len(s) >= self.agents or not all(0 <= i < self.agents for i in s):
            return False
        return all((i in s) == (j in s) for i, j in self.edges)

    def laplacian_rows(self, shift: Fraction | int = 0, sign: int = 1) -> list[dict[int, Fraction]]:
        """Rows of ``sign·L − shift·I`` as sparse dicts (zeros dropped)."""
        out: list[dict[int, Fraction]] = []
        for i, a in enumerate(self.adjacency):
            row = {j: -sign * w for j, w in a}
            d = sign * self.degrees[i] - shift
            if d != 0:
                row[i] = d
            out.append(row)
        return out

    def dense(self) -> Matrix:
        """The Laplacian as a dense exact matrix (small graphs only).

        Raises
        ------
        ValueError
            If the graph has more than :data:`DENSE_LIMIT` nodes.
        """
        if self.agents > DENSE_LIMIT:
            raise ValueError(f"a dense Laplacian of {self.agents} agents is not built (limit {DENSE_LIMIT})")
        zero = Fraction(0)
        rows = [[zero] * self.agents for _ in range(self.agents)]
        for i, r in enumerate(self.laplacian_rows()):
            for j, v in r.items():
                rows[i][j] = v
        return tuple(tuple(r) for r in rows)

    def to_canonical(self) -> dict[str, Any]:
        """The bundle form: 1-based edges, and weights as exact strings when not all 1."""
        out: dict[str, Any] = {"agents": self.agents, "edges": [[i + 1, j + 1] for i, j in self.edges]}
        if not self.is_unweighted:
            out["weights"] = [format_rational(self.weight(k)) for k in range(len(self.edges))]
        return out

    def relabelled(self, perm: Sequence[int]) -> Graph:
        """The same graph with node i renamed perm[i]."""
        pairs = []
        for k, (i, j) in enumerate(self.edges):
            a, b = perm[i], perm[j]
            pairs.append(((min(a, b), max(a, b)), self.weight(k)))
        pairs.sort()
        return Graph(
            self.agents,
            tuple(p for p, _ in pairs),
            None if self.weights is None else tuple(w for _, w in pairs),
        )
