"""Certificates of the distributed MPC with assumed neighbour trajectories (thesis Chapter 3)."""

from certify.dmpc.certificates import DmpcResult, certify_dmpc, certify_dmpc_corrected

__all__ = ["DmpcResult", "certify_dmpc", "certify_dmpc_corrected"]
