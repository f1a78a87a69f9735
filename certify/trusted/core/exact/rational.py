"""Exact rational numbers: parsing, formatting and controlled rationalisation.

Scenario numbers are read exactly: the decimal text ``"0.1"`` is the rational 1/10, never
the binary float nearest to it.  Witnesses are written as ``"p/q"`` strings.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from fractions import Fraction
from math import isqrt

__all__ = ["parse_rational", "format_rational", "rationalise", "rationalise_matrix", "sqrt_lower", "sqrt_upper", "SQRT_BITS"]

# ASCII digits only: "١/١٠" or a fullwidth "０.１" is not a number here (\d would take them)
_DECIMAL = re.compile(r"^[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?$", re.ASCII)
_RATIO = re.compile(r"^[+-]?[0-9]+[ \t]*/[ \t]*[+-]?[0-9]+$", re.ASCII)


def parse_rational(text: str, *, max_chars: int = 100_002, max_exponent: int = 100) -> Fraction:
    """Read a rational from decimal or ``p/q`` text, exactly.

    Parameters
    ----------
    text : str
        ``"3"``, ``"-2.5e-3"``, ``"1/3"``.  No ``nan``, ``inf``, hexadecimal or spaces
        inside a number.
    max_chars : int
        Longest accepted text (checked first).
    max_exponent : int
        Largest |e| of a decimal exponent, checked on the text before the exact value is
        built: ``"1e999999999"`` is refused at once instead of computing 10^999999999.

    Returns
    -------
    Fraction

    Raises
    ------
    ValueError
        If the text is not a finite rational number or breaks a limit.

    Examples
    --------
    >>> parse_rational("0.1") == Fraction(1, 10)
    True
    >>> parse_rational("-6/4")
    Fraction(-3, 2)
    """
    if len(text) > max_chars:
        raise ValueError(f"a number of {len(text)} characters is longer than the limit of {max_chars}")
    s = text.strip(" \t").replace("_", "")
    m = _DECIMAL.match(s)
    if m:
        if m.group(3) and abs(int(m.group(3)[1:])) > max_exponent:
            raise ValueError(f"{text[:40]!r}: the exponent is beyond ±{max_exponent}")
        return Fraction(s)
    if _RATIO.match(s):
        num, den = (part.strip() for part in s.split("/"))
        if int(den) == 0:
            raise ValueError(f"{text!r} has a zero denominator")
        return Fraction(int(num), int(den))
    raise ValueError(f"{text[:60]!r} is not a rational number (expected e.g. 3, -2.5e-3 or 1/3)")


def format_rational(q: Fraction | int) -> str:
    """Format a rational as ``"p/q"`` (or ``"p"`` for an integer); inverse of
    :func:`parse_rational`.

    >>> format_rational(Fraction(-3, 2))
    '-3/2'
    """
    q = Fraction(q)
    return str(q.numerator) if q.denominator == 1 else f"{q.numerator}/{q.denominator}"


def rationalise(x: float, *, digits: int = 12) -> Fraction:
    """Round a float to a nearby rational with a short decimal expansion.

    The result is ``round(x, s)`` with ``s`` chosen so that about ``digits`` significant
    decimal digits are kept; it is an exact rational with a power-of-ten denominator, easy
    to read in a witness.  The rounding error is at most ``0.5·10^(e−digits+1)`` where
    ``e = floor(log10|x|)``.

    Raises
    ------
    ValueError
        If ``x`` is NaN or infinite (a failed rationalisation is never silently a number).

    >>> rationalise(0.1 + 0.2, digits=12)
    Fraction(3, 10)
    """
    if not math.isfinite(x):
        raise ValueError(f"cannot rationalise the non-finite value {x!r}")
    if x == 0.0:
        return Fraction(0)
    e = math.floor(math.log10(abs(x)))
    places = digits - 1 - e
    if places >= 0:
        scale = 10**places
        return Fraction(round(Fraction(x) * scale), scale)
    scale = 10 ** (-places)
    return Fraction(round(Fraction(x) / scale) * scale)


def rationalise_matrix(
    rows: Sequence[Sequence[float]], *, digits: int = 12, symmetric: bool = False
) -> tuple[tuple[Fraction, ...], ...]:
    """Rationalise every entry of a float matrix (see :func:`rationalise`).

    With ``symmetric=True`` the upper triangle is mirrored, so the result is exactly
    symmetric even when the float input is only symmetric up to rounding.
    """
    out = [[rationalise(float(v), digits=digits) for v in row] for row in rows]
    if symmetric:
        n = len(out)
        for i in range(n):
            if len(out[i]) != n:
                raise ValueError("a symmetric matrix must be square")
            for j in range(i):
                out[i][j] = out[j][i]
    return tuple(tuple(r) for r in out)


SQRT_BITS = 64
"""Default precision of the rational square-root bounds (2^−64)."""


def sqrt_upper(q: Fraction, bits: int = SQRT_BITS) -> Fraction:
    """A rational r ≥ √q with r − √q ≤ 2^−bits (q ≥ 0)."""
    if q < 0:
        raise ValueError("sqrt of a negative number")
    t = -((-q.numerator * 4**bits) // q.denominator)  # ceil(q · 4^bits)
    r = isqrt(t)
    if r * r < t:
        r += 1
    return Fraction(r, 2**bits)


def sqrt_lower(q: Fraction, bits: int = SQRT_BITS) -> Fraction:
    """A rational r ≤ √q with √q − r ≤ 2^−bits (q ≥ 0)."""
    if q < 0:
        raise ValueError("sqrt of a negative number")
    return Fraction(isqrt((q.numerator * 4**bits) // q.denominator), 2**bits)
