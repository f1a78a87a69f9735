"""Every certificate id, named once.

The catalogue, the checker's rules, the producers, the cross-checks and the report use
these names; an id written as a bare string elsewhere is a typo waiting to happen (a
test keeps this list equal to the ids the catalogue can emit).
"""

from __future__ import annotations

__all__ = [
    "GRAPH_CONNECTED",
    "GRAPH_SPECTRUM",
    "GRAPH_UNDIRECTED",
    "NETWORK_CONNECTED",
    "NETWORK_SCHEME",
    "NETWORK_SPECTRUM",
    "SYSTEM_CONSENSUSABLE",
    "SYSTEM_CONTROLLABLE",
    "SYSTEM_SEMISTABLE",
    "GAIN_AS_PUBLISHED",
    "GAIN_COST_BOUND",
    "GAIN_RICCATI",
    "GAIN_SWITCHING",
    "TUBE_ABSOLUTE_STATES",
    "TUBE_CONSENSUS_MODE",
    "TUBE_DISAGREEMENT_BOUND",
    "TUBE_INITIAL_FEASIBILITY",
    "TUBE_RECURSIVE_FEASIBILITY",
    "TUBE_SWITCHING",
    "TUBE_TERMINAL_AS_PUBLISHED",
    "TUBE_TERMINAL_CONSTRAINTS",
    "TUBE_TERMINAL_INVARIANCE",
    "TUBE_TERMINAL_NONEMPTY",
    "TUBE_TERMINAL_STATES",
    "TUBE_TIGHTENED_INPUTS",
    "TUBE_TIGHTENED_STATES",
    "DMPC_ABSOLUTE_STATES",
    "DMPC_CONVERGENCE",
    "DMPC_INITIAL_FEASIBILITY",
    "DMPC_INVERSE_OPTIMALITY",
    "DMPC_LOCAL_TUBE",
    "DMPC_MODE_DECREASE",
    "DMPC_RECURSIVE_FEASIBILITY",
    "DMPC_REFERENCE",
    "DMPC_S2_LYAPUNOV",
    "DMPC_STATE_BOUNDS",
    "DMPC_SWITCHING",
    "DMPC_TERMINAL_ADMISSIBLE",
    "DMPC_TERMINAL_SET_AS_PUBLISHED",
    "DMPC_TIGHTENED_INPUTS",
    "MODEL_UNCERTAINTY",
    "ALL",
]


# graph
GRAPH_CONNECTED = "graph.connected"
GRAPH_SPECTRUM = "graph.spectrum"
GRAPH_UNDIRECTED = "graph.undirected"

# network
NETWORK_CONNECTED = "network.connected"
NETWORK_SCHEME = "network.scheme"
NETWORK_SPECTRUM = "network.spectrum"

# system
SYSTEM_CONSENSUSABLE = "system.consensusable"
SYSTEM_CONTROLLABLE = "system.controllable"
SYSTEM_SEMISTABLE = "system.semistable"

# gain
GAIN_AS_PUBLISHED = "gain.as_published"
GAIN_COST_BOUND = "gain.cost_bound"
GAIN_RICCATI = "gain.riccati"
GAIN_SWITCHING = "gain.switching"

# tube
TUBE_ABSOLUTE_STATES = "tube.absolute_states"
TUBE_CONSENSUS_MODE = "tube.consensus_mode"
TUBE_DISAGREEMENT_BOUND = "tube.disagreement_bound"
TUBE_INITIAL_FEASIBILITY = "tube.initial_feasibility"
TUBE_RECURSIVE_FEASIBILITY = "tube.recursive_feasibility"
TUBE_SWITCHING = "tube.switching"
TUBE_TERMINAL_AS_PUBLISHED = "tube.terminal.as_published"
TUBE_TERMINAL_CONSTRAINTS = "tube.terminal_constraints"
TUBE_TERMINAL_INVARIANCE = "tube.terminal_invariance"
TUBE_TERMINAL_NONEMPTY = "tube.terminal_nonempty"
TUBE_TERMINAL_STATES = "tube.terminal_states"
TUBE_TIGHTENED_INPUTS = "tube.tightened_inputs"
TUBE_TIGHTENED_STATES = "tube.tightened_states"

# dmpc
DMPC_ABSOLUTE_STATES = "dmpc.absolute_states"
DMPC_CONVERGENCE = "dmpc.convergence"
DMPC_INITIAL_FEASIBILITY = "dmpc.initial_feasibility"
DMPC_INVERSE_OPTIMALITY = "dmpc.inverse_optimality"
DMPC_LOCAL_TUBE = "dmpc.local_tube"
DMPC_MODE_DECREASE = "dmpc.mode_decrease"
DMPC_RECURSIVE_FEASIBILITY = "dmpc.recursive_feasibility"
DMPC_REFERENCE = "dmpc.reference"
DMPC_S2_LYAPUNOV = "dmpc.s2_lyapunov"
DMPC_STATE_BOUNDS = "dmpc.state_bounds"
DMPC_SWITCHING = "dmpc.switching"
DMPC_TERMINAL_ADMISSIBLE = "dmpc.terminal_admissible"
DMPC_TERMINAL_SET_AS_PUBLISHED = "dmpc.terminal_set.as_published"
DMPC_TIGHTENED_INPUTS = "dmpc.tightened_inputs"

# model
MODEL_UNCERTAINTY = "model.uncertainty"

ALL: tuple[str, ...] = (
    GRAPH_CONNECTED,
    GRAPH_SPECTRUM,
    GRAPH_UNDIRECTED,
    NETWORK_CONNECTED,
    NETWORK_SCHEME,
    NETWORK_SPECTRUM,
    SYSTEM_CONSENSUSABLE,
    SYSTEM_CONTROLLABLE,
    SYSTEM_SEMISTABLE,
    GAIN_AS_PUBLISHED,
    GAIN_COST_BOUND,
    GAIN_RICCATI,
    GAIN_SWITCHING,
    TUBE_ABSOLUTE_STATES,
    TUBE_CONSENSUS_MODE,
    TUBE_DISAGREEMENT_BOUND,
    TUBE_INITIAL_FEASIBILITY,
    TUBE_RECURSIVE_FEASIBILITY,
    TUBE_SWITCHING,
    TUBE_TERMINAL_AS_PUBLISHED,
    TUBE_TERMINAL_CONSTRAINTS,
    TUBE_TERMINAL_INVARIANCE,
    TUBE_TERMINAL_NONEMPTY,
    TUBE_TERMINAL_STATES,
    TUBE_TIGHTENED_INPUTS,
    TUBE_TIGHTENED_STATES,
    DMPC_ABSOLUTE_STATES,
    DMPC_CONVERGENCE,
    DMPC_INITIAL_FEASIBILITY,
    DMPC_INVERSE_OPTIMALITY,
    DMPC_LOCAL_TUBE,
    DMPC_MODE_DECREASE,
    DMPC_RECURSIVE_FEASIBILITY,
    DMPC_REFERENCE,
    DMPC_S2_LYAPUNOV,
    DMPC_STATE_BOUNDS,
    DMPC_SWITCHING,
    DMPC_TERMINAL_ADMISSIBLE,
    DMPC_TERMINAL_SET_AS_PUBLISHED,
    DMPC_TIGHTENED_INPUTS,
    MODEL_UNCERTAINTY,
)
"""Every id, grouped by room (graph, network, system, gain, tube, dmpc, model)."""
