"""The centralised tube MPC's certificates (thesis Chapter 2)."""

from certify.tube.certificates import PRODUCERS, TubeResult

__all__ = ["TubeResult", "PRODUCERS"]
