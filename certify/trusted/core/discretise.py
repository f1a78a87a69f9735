"""Zero-order-hold discretisation of continuous-time agents, rigorously (docs/theory.md §2.7).

For ẋ = A_c x + B_c u with u held over each period dt, x(k+1) = A x(k) + B u(k) with

    [A  B]          ( [A_c  B_c]      )
    [0  I]  =  exp  ( [ 0    0 ] · dt ),

one exponential of an (n+m) × (n+m) matrix.  It is enclosed in Arb ball arithmetic at
ZOH_BITS bits (every ball contains the exact entry, whatever the rounding inside), and
each entry is rounded to the nearest multiple of 10⁻ᴰ (D = ROUND_DIGITS) of its ball's
midpoint.  The rounding is refused when the ball straddles the midpoint between two
multiples (then the rounded value could depend on the library's last bits) or when the
rigorous distance |exact − rounded| ≤ radius + |midpoint − rounded| could exceed
MAX_DISTANCE.  The certificates are then exact statements about the rounded model; the
distance says how close it is to the continuous one.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

__all__ = ["ZOH_BITS", "ROUND_DIGITS", "MAX_DISTANCE", "MAX_EXPONENT_NORM", "nilpotent_hold", "zero_order_hold"]

ZOH_BITS = 256
"""Working precision of the enclosure (bits)."""

ROUND_DIGITS = 32
"""The rounded entries are multiples of 10⁻³²."""

MAX_DISTANCE = Fraction(1, 10**30)
"""The largest distance between a rounded entry and the exact one that is accepted."""

MAX_EXPONENT_NORM = 40
"""Largest ‖[A_c B_c; 0 0]·dt‖∞ accepted (e⁴⁰ ≈ 2·10¹⁷: beyond, the entries are too large
for the rounding to stay within MAX_DISTANCE at this precision)."""


def _fraction(x: Any) -> Fraction:
    m, e = x.man_exp()
    return Fraction(int(m)) * (Fraction(2) ** int(e))


def _mul(X: Sequence[Sequence[Fraction]], Y: Sequence[Sequence[Fraction]]) -> list[list[Fraction]]:
    return [[sum((a * b for a, b in zip(row, col, strict=True)), Fraction(0)) for col in zip(*Y, strict=True)] for row in X]


def nilpotent_hold(
    Ac: Sequence[Sequence[Fraction]], Bc: Sequence[Sequence[Fraction]], dt: Fraction
) -> tuple[tuple[tuple[Fraction, ...], ...], tuple[tuple[Fraction, ...], ...]] | None:
    """The exact zero-order hold of a nilpotent A_c (A_cⁿ = 0, as for chains of
    integrators), where the exponential's series ends: A = Σ_{k<n} (A_c·dt)ᵏ/k! and
    B = Σ_{k<n} (A_c·dt)ᵏ/(k+1)!·B_c·dt, rational; None when A_c is not nilpotent."""
    n = len(Ac)
    step = [[v * dt for v in row] for row in Ac]
    power = [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]  # (A_c·dt)^k
    A = [[Fraction(0)] * n for _ in range(n)]
    S = [[Fraction(0)] * n for _ in range(n)]  # Σ (A_c·dt)^k/(k+1)!
    fact = 1
    for k in range(n):
        fact *= k + 1  # (k+1)!
        for i in range(n):
            for j in range(n):
                A[i][j] += power[i][j] * (k + 1) / fact  # /k!
                S[i][j] += power[i][j] / fact
        power = _mul(power, step)
    if any(v != 0 for row in power for v in row):
        return None
    B = _mul(S, [[v * dt for v in row] for row in Bc])
    return tuple(tuple(r) for r in A), tuple(tuple(r) for r in B)


def zero_order_hold(
    Ac: Sequence[Sequence[Fraction]], Bc: Sequence[Sequence[Fraction]], dt: Fraction
) -> tuple[tuple[tuple[Fraction, ...], ...], tuple[tuple[Fraction, ...], ...], Fraction]:
    """(A, B, distance): the rounded zero-order-hold model and a rigorous upper bound of
    max |entry − exact entry| over A and B; for a nilpotent A_c the exact model and 0
    (:func:`nilpotent_hold`).

    Raises
    ------
    ValueError
        dt ≤ 0, an exponent beyond MAX_EXPONENT_NORM, an enclosure that is not finite or
        too wide, or a ball that straddles a rounding tie — with the reason.
    """
    import flint

    if dt <= 0:
        raise ValueError("dt must be positive")
    exact = nilpotent_hold(Ac, Bc, dt)
    if exact is not None:
        return exact[0], exact[1], Fraction(0)
    n, m = len(Ac), len(Bc[0])
    size = n + m
    rows = [[Fraction(0)] * size for _ in range(size)]
    for i in range(n):
        for j in range(n):
            rows[i][j] = Ac[i][j] * dt
        for j in range(m):
            rows[i][n + j] = Bc[i][j] * dt
    norm = max(sum((abs(v) for v in r), Fraction(0)) for r in rows)
    if norm > MAX_EXPONENT_NORM:
        raise ValueError(
            f"‖[Ac Bc; 0 0]·dt‖∞ = {float(norm):.4g} exceeds {MAX_EXPONENT_NORM}: e^(Ac·dt) is too large to enclose "
            f"to 10⁻³⁰ at {ZOH_BITS} bits (a shorter dt)"
        )
    old = flint.ctx.prec
    flint.ctx.prec = ZOH_BITS
    try:
        M = flint.arb_mat(size, size, [flint.arb(flint.fmpq(v.numerator, v.denominator)) for r in rows for v in r])
        E = M.exp()
        scale = 10**ROUND_DIGITS
        out = [[Fraction(0)] * size for _ in range(n)]
        worst = Fraction(0)
        for i in range(n):
            for j in range(size):
                b = E[i, j]
                if not b.is_finite():
                    raise ValueError("the enclosure of e^(Ac·dt) is not finite")
                mid, rad = _fraction(b.mid()), _fraction(b.rad())
                lo, hi = (mid - rad) * scale, (mid + rad) * scale
                r_lo, r_hi = round(lo), round(hi)
                if r_lo != r_hi:
                    raise ValueError(
                        f"entry ({i + 1}, {j + 1}) of the discretised model lies within 10⁻⁷⁰ of a rounding tie at 10⁻³²: "
                        "its rounded value is not determined"
                    )
                val = Fraction(round(mid * scale), scale)
                dist = rad + abs(mid - val)
                if dist > MAX_DISTANCE:
                    raise ValueError(f"the enclosure of entry ({i + 1}, {j + 1}) is wider than 10⁻³⁰ at {ZOH_BITS} bits")
                worst = max(worst, dist)
                out[i][j] = val
    finally:
        flint.ctx.prec = old
    A = tuple(tuple(r[:n]) for r in out)
    B = tuple(tuple(r[n:]) for r in out)
    return A, B, worst
