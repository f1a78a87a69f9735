"""LP-duality witnesses, checked exactly.

For P = {x : Hx ≤ h} and a direction a, a vector y ≥ 0 with Hᵀy = a proves
max_{x∈P} aᵀx ≤ hᵀy for every x ∈ P (weak duality: aᵀx = yᵀHx ≤ yᵀh).  With a = 0 and
hᵀy < 0 the same y proves P empty (Farkas' lemma).  The producer finds y with a float
LP and rebuilds it over the rationals; here it is only checked.  Two cheaper forms are
re-derived instead of stored: the multipliers of a basis (solved exactly from the basis
rows), and a safe bound from any nonnegative multipliers whose residual is charged
against a proved box around the set.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import flint

from certify.trusted.core.exact import format_rational, parse_rational

__all__ = ["DualWitness", "verify_dual", "dual_from_json", "basis_dual", "safe_bound"]


@dataclass(frozen=True, slots=True)
class DualWitness:
    """y ≥ 0 (sparse: row index → multiplier) with Hᵀy = a; ``bound`` = hᵀy."""

    y: dict[int, Fraction]
    bound: Fraction

    def to_json(self) -> dict[str, object]:
        """Rationals as "p/q" strings, rows as decimal keys."""
        return {"y": {str(i): format_rational(v) for i, v in sorted(self.y.items())}, "bound": format_rational(self.bound)}


def dual_from_json(d: Any, rows: int) -> DualWitness:
    """Read a witness written by :meth:`DualWitness.to_json`; row indices must lie in
    ``range(rows)``.

    Raises
    ------
    ValueError
        If the data are malformed.
    """
    if not isinstance(d, Mapping) or not isinstance(d.get("y"), Mapping) or not isinstance(d.get("bound"), str):
        raise ValueError("a dual witness is an object with 'y' (row → rational) and 'bound'")
    y: dict[int, Fraction] = {}
    for k, v in d["y"].items():
        if not (isinstance(k, str) and k.isdigit() and len(k) <= 9) or not isinstance(v, str):
            raise ValueError("a dual witness row must be a decimal index with a rational value")
        i = int(k)
        if not 0 <= i < rows:
            raise ValueError(f"a dual witness names row {i}, but there are {rows}")
        y[i] = parse_rational(v)
    return DualWitness(y, parse_rational(d["bound"]))


def verify_dual(
    H: Sequence[Sequence[Fraction]],
    h: Sequence[Fraction],
    a: Sequence[Fraction],
    w: DualWitness,
    beta: Fraction | None = None,
) -> bool:
    """Exact check: y ≥ 0, Hᵀy = a, hᵀy = w.bound and (if given) w.bound ≤ β."""
    if any(v < 0 for v in w.y.values()) or any(not 0 <= i < len(H) for i in w.y):
        return False
    n = len(a)
    acc = [Fraction(0)] * n
    for i, v in w.y.items():
        row = H[i]
        if len(row) != n:
            return False
        if v:
            for k in range(n):
                if row[k]:
                    acc[k] += v * row[k]
    if any(x != y for x, y in zip(acc, a, strict=True)):
        return False
    if sum((v * h[i] for i, v in w.y.items()), Fraction(0)) != w.bound:
        return False
    return beta is None or w.bound <= beta


def basis_dual(
    H: Sequence[Sequence[int | Fraction]], a: Sequence[Fraction], basis: Sequence[int]
) -> dict[int, Fraction] | None:
    """The multipliers y supported on ``basis`` with Σ_{k∈basis} y_k H_k = a, solved
    exactly (FLINT), or ``None`` when those rows are not independent and square."""
    n = len(a)
    if len(basis) != n or len(set(basis)) != n or any(not 0 <= k < len(H) for k in basis):
        return None
    try:
        HB = flint.fmpq_mat(n, n, [_q(H[k][c]) for c in range(n) for k in basis])  # column k = row H_k
        sol = HB.solve(flint.fmpq_mat(n, 1, [_q(v) for v in a]))
    except ZeroDivisionError:
        return None
    return {k: Fraction(int(sol[i, 0].p), int(sol[i, 0].q)) for i, k in enumerate(basis) if sol[i, 0] != 0}


def safe_bound(
    H: Sequence[Sequence[int | Fraction]],
    h: Sequence[int | Fraction],
    a: Sequence[Fraction],
    y: dict[int, Fraction],
    box: Sequence[Fraction],
) -> Fraction | None:
    """An exact upper bound of max aᵀx over P = {Hx ≤ h}, given P ⊆ {|x_c| ≤ box_c} and any
    y ≥ 0 (Neumaier & Shcherbina, Math. Program. 99, 2004):

        aᵀx = yᵀHx + (a − Hᵀy)ᵀx ≤ yᵀh + Σ_c |a_c − (Hᵀy)_c| · box_c.

    The multipliers need not be optimal or exact duals: their residual is charged against
    the box.  Returns ``None`` if some y_k is negative or names no row."""
    if any(v < 0 for v in y.values()) or any(not 0 <= k < len(H) for k in y):
        return None
    n = len(a)
    resid = list(a)
    for k, v in y.items():
        if v:
            row = H[k]
            for c in range(n):
                if row[c]:
                    resid[c] -= v * row[c]
    return sum((v * h[k] for k, v in y.items()), Fraction(0)) + sum(
        (abs(e) * b for e, b in zip(resid, box, strict=True)), Fraction(0)
    )


def _q(v: int | Fraction) -> Any:
    f = Fraction(v)
    return flint.fmpq(f.numerator, f.denominator)
