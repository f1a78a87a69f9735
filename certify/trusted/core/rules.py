"""What every verifier of ``certify check`` shares: reading witness fields strictly, the
context of already-verified certificates, and the result type.

A verifier receives the validated scenario, one certificate as stored in the bundle and
the context, and either returns :class:`Verified` (what was proved, and the margin it
re-derived) or raises :class:`Refused` with the reason.  Witness fields are read with
their shapes and sizes checked first, so a malformed witness is a refusal, never a
crash and never an unbounded computation.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

from certify.trusted.core.exact import Matrix, format_rational, from_rows, parse_rational
from certify.trusted.core.limits import MAX_WITNESS_DIGITS
from certify.trusted.core.scenario import Scenario

__all__ = [
    "Refused",
    "Verified",
    "Context",
    "Rule",
    "require",
    "rational",
    "rational_list",
    "matrix",
    "integer",
    "stored_margin",
    "witness_chars_limit",
    "shared_denominator",
]

_MAX_CHARS = 2 * MAX_WITNESS_DIGITS + 2


_NUMBER = re.compile(r"^[+-]?[0-9][0-9./eE+-]*$", re.ASCII)


def witness_chars_limit(s: Scenario) -> int:
    """The most characters one witness number of this scenario's bundle may have.

    Exact witnesses grow with the horizon: a corrected plan's entries carry the
    reference's denominators, which gain about as many digits per step as the scenario's
    own numbers have (dmpc5_designed: 2016 characters at N = 30, 6626 at N = 100); the
    other witnesses of the shipped examples stay below a thousand.  The limit is
    5000 + 150·N·⌈g/20⌉ characters, g the longest number of the scenario as written
    canonically or of the model certified (a continuous-time model's A and B are its
    rounded zero-order hold, with 32-digit denominators), and never more than the
    reader's global limit: a forged number beyond it is refused before any arithmetic is
    done with it."""
    longest = 1
    stack: list[Any] = [s.canonical]
    while stack:
        v = stack.pop()
        if isinstance(v, str):
            if _NUMBER.match(v):
                longest = max(longest, len(v))
        elif isinstance(v, dict):
            stack.extend(v.values())
        elif isinstance(v, list):
            stack.extend(v)
    for row in (*s.A, *s.B):
        longest = max([longest, *(len(format_rational(x)) for x in row)])
    return min(_MAX_CHARS, 5000 + 150 * s.horizon * -(-min(longest, 200) // 20))


def shared_denominator(values: Iterable[Fraction], what: str, limit_chars: int) -> None:
    """Refuse rationals whose common denominator has more than ``limit_chars`` digits.

    An honest exact vector shares its denominators (a corrected plan's entries all carry
    the same (CCᵀ)⁻¹e; a rounded one powers of ten), so their lcm is about as long as one
    of them; forged entries with unrelated long denominators compound along every exact
    product that follows.  The lcm is built one entry at a time and the test stops as soon
    as the bound is passed, so its own cost stays bounded."""
    bound = 10**limit_chars
    den = 1
    for v in values:
        den = den * v.denominator // math.gcd(den, v.denominator)
        if den > bound:
            raise Refused(
                f"{what}: its entries share no common denominator of at most {limit_chars} digits "
                "(an exact witness of this scenario needs no more)"
            )


class Refused(Exception):  # noqa: N818 - a verdict of the checker, not a program error
    """The witness does not prove the claim (the message says why)."""


@dataclass(frozen=True, slots=True)
class Verified:
    """A claim re-proved: what was shown, and the margin re-derived from the witness
    (``None`` when the claim has no natural margin)."""

    detail: str
    margin: Fraction | None = None


@dataclass
class Context:
    """The scenario and the certificates verified so far (by id → status)."""

    scenario: Scenario
    certificates: dict[str, dict[str, Any]]
    verified: dict[str, str] = field(default_factory=dict)
    cache: dict[str, Any] = field(default_factory=dict)
    recheck: Callable[[dict[str, Any], list[Any], str], list[Any]] | None = None
    """The checker applied to another scenario's certificates (canonical scenario,
    certificates, verdict) → its findings: a family's members are re-checked with it."""
    recheck_all: Callable[[list[tuple[dict[str, Any], list[Any], str]]], list[list[Any]]] | None = None
    """``recheck`` over many members at once (on spawned processes when they are many),
    the findings in order."""

    def passed(self, ident: str) -> dict[str, Any]:
        """The witness of ``ident``, which must have been verified as PASS."""
        if self.verified.get(ident) != "PASS":
            raise Refused(f"it needs {ident} PASS (re-verified), which it is not")
        return self.certificates[ident]["witness"]

    def status(self, ident: str) -> str | None:
        """The verified status of ``ident`` (None when it did not verify)."""
        return self.verified.get(ident)


Verifier = Callable[[Scenario, dict[str, Any], Context], Verified]


@dataclass(frozen=True, slots=True)
class Rule:
    """How ``certify check`` treats one certificate id.

    ``on_pass`` and ``on_fail`` re-prove a PASS or a FAIL from its witness (missing: the
    status cannot be re-proved, so the check fails closed).  ``decide`` is set for claims
    the checker decides outright from the scenario and the verified premises; then the
    stored status must equal the decided one, INCONCLUSIVE included (``decide`` may
    return ``None`` where it has no outright answer).
    """

    on_pass: Verifier | None = None
    on_fail: Verifier | None = None
    decide: Callable[[Scenario, Context], str | None] | None = None


def require(cond: bool, msg: str) -> None:
    """Refuse unless ``cond``."""
    if not cond:
        raise Refused(msg)


def _text(v: Any, what: str) -> str:
    if isinstance(v, bool) or not isinstance(v, str | int):
        raise Refused(f"{what} is not a rational (got {type(v).__name__})")
    s = str(v)
    if len(s) > _MAX_CHARS:
        raise Refused(f"{what} has {len(s)} characters, beyond the limit")
    return s


def rational(w: Any, key: str) -> Fraction:
    """The rational witness field ``key``."""
    if not isinstance(w, dict) or key not in w:
        raise Refused(f"witness field {key!r} is missing")
    try:
        return parse_rational(_text(w[key], f"witness field {key!r}"))
    except ValueError as exc:
        raise Refused(f"witness field {key!r} is not a rational ({exc})") from None


def rational_list(
    v: Any, what: str, *, length: int | None = None, max_length: int = 10_000_000, max_chars: int | None = None
) -> list[Fraction]:
    """A list of rationals (of the given length; each at most ``max_chars`` characters
    where the producer's format bounds it, as for a plan rounded from floats)."""
    if not isinstance(v, list):
        raise Refused(f"{what} is not a list")
    if length is not None and len(v) != length:
        raise Refused(f"{what} has {len(v)} entries; {length} are needed")
    if len(v) > max_length:
        raise Refused(f"{what} has {len(v)} entries, beyond the limit of {max_length}")
    if max_chars is not None:
        long = next((x for x in v if isinstance(x, str) and len(x) > max_chars), None)
        if long is not None:
            raise Refused(
                f"{what} holds a number of {len(long)} characters; this witness is written with at most {max_chars}"
            )
    try:
        return [parse_rational(_text(x, what)) for x in v]
    except ValueError as exc:
        raise Refused(f"{what} holds a value that is not a rational ({exc})") from None


def matrix(v: Any, what: str, *, rows: int | None = None, cols: int | None = None, max_rows: int = 1_000_000) -> Matrix:
    """A rational matrix with the given shape (rows and columns checked first)."""
    if not isinstance(v, list) or not v or not all(isinstance(r, list) for r in v):
        raise Refused(f"{what} is not a non-empty matrix")
    if rows is not None and len(v) != rows:
        raise Refused(f"{what} has {len(v)} rows; {rows} are needed")
    if len(v) > max_rows:
        raise Refused(f"{what} has {len(v)} rows, beyond the limit of {max_rows}")
    width = len(v[0])
    if width == 0 or any(len(r) != width for r in v):
        raise Refused(f"{what} has rows of different lengths")
    if cols is not None and width != cols:
        raise Refused(f"{what} has {width} columns; {cols} are needed")
    return from_rows(rational_list(r, what) for r in v)


def integer(w: Any, key: str, *, minimum: int, maximum: int) -> int:
    """An integer witness field within [minimum, maximum]."""
    if not isinstance(w, dict) or key not in w:
        raise Refused(f"witness field {key!r} is missing")
    v = w[key]
    if isinstance(v, bool) or not isinstance(v, int):
        raise Refused(f"witness field {key!r} is not an integer")
    if not minimum <= v <= maximum:
        raise Refused(f"witness field {key!r} = {v} is outside [{minimum}, {maximum}]")
    return v


def stored_margin(cert: dict[str, Any]) -> Fraction | None:
    """The stored margin as the exact rational value of its double (None stays None)."""
    m = cert.get("margin")
    return None if m is None else Fraction(m)
