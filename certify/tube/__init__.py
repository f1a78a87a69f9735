"""Certificates of the centralised tube-based robust MPC (thesis Chapter 2)."""

from certify.tube.certificates import TubeResult, certify_tube

__all__ = ["TubeResult", "certify_tube"]
