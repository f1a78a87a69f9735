"""Shared Hypothesis strategies for the tests (small exact matrices and graphs)."""

from fractions import Fraction

import networkx as nx
from hypothesis import strategies as st

from certify.trusted.core.exact import Matrix, from_rows

small_q = st.builds(Fraction, st.integers(-6, 6), st.integers(1, 4))


@st.composite
def symmetric_matrices(draw, max_n=6):
    n = draw(st.integers(1, max_n))
    entries = [[Fraction(0)] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            v = draw(small_q) if draw(st.booleans()) else Fraction(0)
            entries[i][j] = entries[j][i] = v
    return from_rows(entries)


@st.composite
def matrices(draw, rows, cols):
    return from_rows([[draw(small_q) for _ in range(cols)] for _ in range(rows)])


@st.composite
def connected_graphs(draw, min_agents=2, max_agents=8):
    m = draw(st.integers(min_agents, max_agents))
    kind = draw(st.sampled_from(["path", "cycle", "star", "complete", "tree+edges"]))
    if kind == "path" or (kind == "cycle" and m < 3):
        g = nx.path_graph(m)
    elif kind == "cycle":
        g = nx.cycle_graph(m)
    elif kind == "star":
        g = nx.star_graph(m - 1)
    elif kind == "complete":
        g = nx.complete_graph(m)
    else:
        g = nx.Graph()
        g.add_nodes_from(range(m))
        for v in range(1, m):
            g.add_edge(v, draw(st.integers(0, v - 1)))
        extra = draw(st.lists(st.tuples(st.integers(0, m - 1), st.integers(0, m - 1)), max_size=m))
        g.add_edges_from((a, b) for a, b in extra if a != b)
    return g


def laplacian_of(g) -> Matrix:
    lap = nx.laplacian_matrix(g, nodelist=sorted(g.nodes)).toarray()
    return from_rows([[int(v) for v in r] for r in lap])


def graph_of(g):
    """The trusted sparse Graph of a networkx graph (nodes relabelled 0..M−1 in sorted order)."""
    from certify.trusted.core.graph import Graph

    idx = {v: i for i, v in enumerate(sorted(g.nodes))}
    edges = sorted((min(idx[a], idx[b]), max(idx[a], idx[b])) for a, b in g.edges)
    return Graph(len(idx), tuple(edges))
