"""Model error as a disturbance (Theorem H, docs/theory.md §15), exactly.

Every agent's true model may differ from the nominal (A, B) entrywise by |ΔA| ≤ A_abs,
|ΔB| ≤ B_abs (per agent, changing in time).  While its state lies in X and its input in
U, the lumped disturbance w + ΔA x + ΔB u lies in the box

    W̃ = {w : |w_c| ≤ ŵ_c + (A_abs x̂)_c + (B_abs û)_c},

x̂, û, ŵ the entrywise bounds of X, U and W (Lemma H).  The reader computes W̃ and hands it
to the scheme as its disturbance set; the record below keeps the bounds and the W the
scenario gave, for the report and the simulations (which draw from W and run true models).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

from certify.trusted.core.exact import Matrix
from certify.trusted.core.polytope import is_box, vertices

__all__ = ["Uncertainty", "entry_bounds", "lumped_box", "INTERIOR_FRACTION"]

INTERIOR_FRACTION = Fraction(1, 10**6)
"""A state that no disturbance and no model error reaches gets this fraction of the smallest
other half-width, so that W̃ has an interior (the local tube's test Φ_eˢW ⊆ αW needs one);
a larger W̃ only makes the certificates cover more."""


@dataclass(frozen=True, slots=True)
class Uncertainty:
    """The model-error bounds of a scenario.

    Attributes
    ----------
    A_abs, B_abs : Matrix
        The entrywise bounds of ΔA (n × n) and ΔB (n × m), already scaled.
    w_H, w_h : Matrix or None
        The disturbance set the scenario gave (None: none); the scheme certifies with W̃.
    lumped : tuple of Fraction
        The half-widths of W̃.
    models : tuple of (Matrix, Matrix)
        A heterogeneous fleet's own models, one per agent (empty: the error is only bounded).
    """

    A_abs: Matrix
    B_abs: Matrix
    w_H: Matrix | None
    w_h: tuple[Fraction, ...] | None
    lumped: tuple[Fraction, ...]
    models: tuple[tuple[Matrix, Matrix], ...] = ()

    @property
    def needs_states(self) -> bool:
        """ΔA x enters (A_abs ≠ 0): Theorem H needs a proved absolute state bound."""
        return any(v for row in self.A_abs for v in row)


def entry_bounds(H: Matrix, h: Sequence[Fraction]) -> list[Fraction]:
    """max over {Hx ≤ h} of |x_c| for every coordinate c, exactly (a symmetric box's
    half-widths, else over the exact vertices of the bounded polytope)."""
    box = is_box(H, h)
    if box is not None:
        return list(box)
    V = vertices(H, h)
    return [max(abs(v[c]) for v in V) for c in range(len(H[0]))]


def lumped_box(
    A_abs: Matrix, B_abs: Matrix, w_hat: Sequence[Fraction], x_hat: Sequence[Fraction], u_hat: Sequence[Fraction]
) -> tuple[Fraction, ...]:
    """The half-widths ŵ_c + (A_abs x̂)_c + (B_abs û)_c of W̃ (Lemma H); a zero one, when the
    others are not, becomes :data:`INTERIOR_FRACTION` of the smallest positive one."""
    out = []
    for c, w in enumerate(w_hat):
        a = sum((A_abs[c][j] * x_hat[j] for j in range(len(x_hat))), Fraction(0))
        b = sum((B_abs[c][j] * u_hat[j] for j in range(len(u_hat))), Fraction(0))
        out.append(w + a + b)
    positive = [v for v in out if v > 0]
    if positive and len(positive) < len(out):  # a state no error reaches: W̃ still needs an interior
        floor = min(positive) * INTERIOR_FRACTION
        out = [v if v > 0 else floor for v in out]
    return tuple(out)
