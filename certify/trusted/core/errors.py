"""The exception tree of mascert.

Every error a user can cause subclasses both :class:`MascertError` and the builtin
exception it resembles, so callers may catch either (compare ``control/exception.py``
and ``hypothesis/errors.py``).  The command line turns a :class:`MascertError` into one
line on standard error and exit code 2.
"""

from __future__ import annotations

import unicodedata

__all__ = ["MascertError", "ScenarioError", "BundleError", "UsageError", "printable"]


def printable(text: object) -> str:
    """``text`` safe to print on a terminal: control and format characters (ANSI
    escapes, carriage returns, bidi overrides) and lone surrogates are shown escaped
    (``\\x1b``, ``\\u202e``, ``\\ud800``), so text taken from a file can neither draw
    over the tool's own lines nor fail to encode.  A newline or tab is kept."""
    out = []
    for ch in str(text):
        if ch in "\n\t" or unicodedata.category(ch) not in ("Cc", "Cf", "Cs", "Co", "Cn"):
            out.append(ch)
        else:
            code = ord(ch)
            out.append(f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}")
    return "".join(out)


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
