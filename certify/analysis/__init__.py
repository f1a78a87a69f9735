"""Analysis of the graph, the agents and the consensus gain (float search, exact proof)."""
