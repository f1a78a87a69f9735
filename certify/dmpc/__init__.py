"""The distributed MPC's certificates (thesis Chapter 3 and the corrected variant)."""

from certify.dmpc.certificates import CORRECTED_PRODUCERS, THESIS_PRODUCERS, DmpcResult

__all__ = ["DmpcResult", "THESIS_PRODUCERS", "CORRECTED_PRODUCERS"]
