"""Margins that the checker can re-derive exactly.

A certificate's margin is the slack of its deciding inequality in the claim's own
units (positive = slack).  Some slacks are exact rationals computed from the witness
(the smallest tightened bound, the interior radius of a terminal set) and are stored as
their nearest double.  Others are eigenvalues, which exact arithmetic does not give in
closed form; for those the margin is *defined* as the true slack rounded down to
:data:`GRID_BITS` significant bits, a dyadic rational m = k·2^e with
2^(GRID_BITS−1) ≤ k < 2^GRID_BITS, and proved by a bracket: the claim holds with slack m
and fails with slack :func:`next_up` (m).  Both sides are exact definiteness tests, so
the checker re-derives the same number and catches an edited margin either way.
"""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction

__all__ = ["GRID_BITS", "floor_to_grid", "next_up", "next_down", "on_grid", "search_margin", "bracket_holds"]

GRID_BITS = 10
"""Significant bits of a bracketed margin (relative resolution 2⁻⁹ ≈ 0.2 %)."""

_MAX_SEARCH = 200


def _exponent(x: Fraction) -> int:
    """e with 2^(GRID_BITS−1)·2^e ≤ x < 2^GRID_BITS·2^e (x > 0)."""
    e = x.numerator.bit_length() - x.denominator.bit_length() - GRID_BITS
    while Fraction(2) ** e * 2 ** (GRID_BITS - 1) > x:
        e -= 1
    while Fraction(2) ** e * 2**GRID_BITS <= x:
        e += 1
    return e


def floor_to_grid(x: Fraction) -> Fraction:
    """The largest grid value ≤ x (x > 0).

    >>> floor_to_grid(Fraction(1, 3))
    Fraction(341, 1024)
    """
    if x <= 0:
        raise ValueError("grid margins are positive")
    e = _exponent(x)
    k = int(x / Fraction(2) ** e)
    return k * Fraction(2) ** e


def on_grid(m: Fraction) -> bool:
    """True when m > 0 is a grid value."""
    return m > 0 and floor_to_grid(m) == m


def next_up(m: Fraction) -> Fraction:
    """The grid value just above the grid value m."""
    e = _exponent(m)
    return m + Fraction(2) ** e


def next_down(m: Fraction) -> Fraction:
    """The grid value just below the grid value m."""
    e = _exponent(m)
    k = m / Fraction(2) ** e
    return (k - 1) * Fraction(2) ** e if k > 2 ** (GRID_BITS - 1) else m - Fraction(2) ** (e - 1)


def bracket_holds(holds: Callable[[Fraction], bool], m: Fraction) -> bool:
    """The checker's test: m is on the grid, the claim holds with slack m and fails with
    slack next_up(m)."""
    return on_grid(m) and holds(m) and not holds(next_up(m))


def search_margin(holds: Callable[[Fraction], bool], estimate: float) -> Fraction | None:
    """The producer's search for the bracketed margin from a float estimate of the true
    slack (``holds`` must be monotone: true below the true slack, false above).  Returns
    ``None`` when no positive slack holds within 2⁻²⁰⁰ of the estimate's scale."""
    if not 0 < estimate < float("inf"):
        estimate = 1.0
    m = floor_to_grid(Fraction(estimate))
    if holds(m):
        lo, hi = m, next_up(m)
        for _ in range(_MAX_SEARCH):
            if not holds(hi):
                break
            lo, hi = hi, floor_to_grid(hi * 2)
        else:
            return None
    else:
        lo, hi = None, m
        for _ in range(_MAX_SEARCH):
            cand = floor_to_grid(hi / 2) if hi > m / 4 else floor_to_grid(hi / 1024)
            if holds(cand):
                lo = cand
                break
            hi = cand
        if lo is None:
            return None
    assert lo is not None
    while next_up(lo) != hi:
        mid = floor_to_grid((lo + hi) / 2)
        if mid == lo:
            mid = next_up(lo)
        if holds(mid):
            lo = mid
        else:
            hi = mid
    return lo
