"""What every scheme rests on: the graph's spectral enclosure (exact inertia or Rump's
verified floating-point criterion), the agents and the consensus gain, and the checker's
rules for them.  Imports the core only."""
