"""mascert — exact certificates for MPC-based consensus of linear multi-agent systems.

``certify run scenario.toml`` turns a scenario (docs/theory.md §11) into certificates (docs/theory.md §3–§6),
each PASS backed by a witness that ``certify check`` re-verifies in exact rational
arithmetic.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
