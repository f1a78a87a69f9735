"""Protocol simulations: the linear protocol, Algorithm 1 (tube MPC, with the disturbance
families of docs/theory.md §8) and Algorithm 2 (distributed MPC with explicit message passing,
:mod:`protocols.dmpc`).  Simulations only cross-check certificates; they never certify."""

from protocols.disturbances import box_vertices, make_family
from protocols.dmpc import DmpcData, DmpcTrajectory, simulate_dmpc, simulate_linear_dmpc
from protocols.tube_mpc import (
    EllipsoidTerminal,
    PolytopeTerminal,
    StepRecord,
    TerminalConstraint,
    Trajectory,
    TubeMPC,
    TubeProblemData,
    simulate,
    simulate_linear,
)

__all__ = [
    "DmpcData",
    "DmpcTrajectory",
    "simulate_dmpc",
    "simulate_linear_dmpc",
    "EllipsoidTerminal",
    "PolytopeTerminal",
    "StepRecord",
    "TerminalConstraint",
    "Trajectory",
    "TubeMPC",
    "TubeProblemData",
    "box_vertices",
    "make_family",
    "simulate",
    "simulate_linear",
]
