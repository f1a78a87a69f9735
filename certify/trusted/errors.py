"""The exception tree of mascert.

Every error a user can cause subclasses both :class:`MascertError` and the builtin
exception it resembles, so callers may catch either (compare ``control/exception.py``
and ``hypothesis/errors.py``).  The command line turns a :class:`MascertError` into one
line on standard error and exit code 2.
"""

from __future__ import annotations

__all__ = ["MascertError", "ScenarioError", "BundleError", "UsageError"]


class MascertError(Exception):
    """Base class of every error mascert raises on purpose."""


class ScenarioError(MascertError, ValueError):
    """A scenario file is malformed; the message names the field and what was expected."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}" if field else message)


class BundleError(MascertError, ValueError):
    """A certificate bundle cannot be read (not JSON, wrong schema, missing keys)."""


class UsageError(MascertError, ValueError):
    """The command line was used wrongly."""
