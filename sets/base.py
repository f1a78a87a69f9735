"""The small interface every set implements, and operations derived from it once.

A set defines ``dim``, ``support(d)`` and ``contains(x)`` (LazySets' ConvexSet
interface).  Linear maps act on directions: ``support(d, M·X) = support(Mᵀd, X)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from sets._errors import SetError
from sets._exact import is_exact_number, qmat, to_q

__all__ = ["ConvexSet", "Number", "Containment", "LinearMap", "MinkowskiSum"]

Number = Fraction | float


@dataclass(frozen=True, slots=True)
class Containment:
    """Result of X ⊆ Y.  When it holds, ``witnesses[j]`` proves row j of Y (a dual
    witness over X's rows for an H-polytope X, or the exact support value otherwise);
    when it fails, ``counterexample`` is a point of X outside Y and ``row`` the violated row."""

    holds: bool
    witnesses: tuple[Any, ...] = ()
    counterexample: tuple[Number, ...] | None = None
    row: int | None = None

    def __bool__(self) -> bool:
        return self.holds


class ConvexSet(ABC):
    """A closed convex set in R^dim."""

    @property
    @abstractmethod
    def dim(self) -> int:
        """Ambient dimension."""

    @property
    def exact(self) -> bool:
        """True when the data are rational and support values are exact rationals."""
        return False

    @abstractmethod
    def support(self, d: Sequence[Any]) -> Number:
        """h(d) = max_{x∈X} dᵀx (exact Fraction for exact sets, float otherwise)."""

    @abstractmethod
    def contains(self, x: Sequence[Any]) -> bool:
        """x ∈ X (exact for exact sets and rational x)."""

    def concretize(self) -> Any:
        """This set as a concrete :class:`~sets.hpolytope.HPolytope` (lazy operations
        evaluated, exactly for exact data).

        Raises
        ------
        SetError
            When the set is not a polytope (an ellipsoid) or cannot be made concrete.
        """
        raise SetError(f"a {type(self).__name__} has no concrete polytope form")

    def linear_map(self, M: Sequence[Sequence[Any]] | np.ndarray) -> LinearMap:
        """The lazy image M·X."""
        return LinearMap(M, self)

    def minkowski_sum(self, other: ConvexSet) -> MinkowskiSum:
        """The lazy sum X ⊕ Y."""
        return MinkowskiSum(self, other)

    def is_subset(self, other: Any) -> Containment:
        """X ⊆ Y for an H-polytope Y, row by row through support values (exact when X is);
        the witnesses are the support values h_X(G_j) ≤ g_j, and a failure names the row
        (subclasses add a counterexample point where they can)."""
        rows, rhs = getattr(other, "H", None), getattr(other, "h", None)
        if rows is None or rhs is None:
            raise TypeError("is_subset needs an H-polytope (rows H, right-hand sides h) on the right")
        if other.dim != self.dim:
            raise SetError(f"dimensions differ: R^{self.dim} and R^{other.dim}")
        both_exact = self.exact and bool(other.exact)
        vals = []
        for j, (g, b) in enumerate(zip(rows, rhs, strict=True)):
            v = self.support(list(g))
            bad = to_q(v) > to_q(b) if both_exact else float(v) > float(b) + 1e-9 * (1 + abs(float(b)))
            if bad:
                return Containment(False, (), self._maximiser(list(g)), j)
            vals.append(v)
        return Containment(True, tuple(vals))

    def _maximiser(self, d: Sequence[Any]) -> tuple[Any, ...] | None:
        """A point of X attaining h_X(d), when the representation can give one."""
        return None

    def _check_direction(self, d: Sequence[Any]) -> None:
        if len(d) != self.dim:
            raise SetError(f"direction has {len(d)} entries; the set lives in R^{self.dim}")


class LinearMap(ConvexSet):
    """M·X = {Mx : x ∈ X}; support(d) = X.support(Mᵀd)."""

    def __init__(self, M: Sequence[Sequence[Any]] | np.ndarray, X: ConvexSet) -> None:
        rows = [list(r) for r in M]
        if not rows or any(len(r) != X.dim for r in rows):
            raise SetError(f"M must have {X.dim} columns to act on a set in R^{X.dim}")
        self._exact_m = all(is_exact_number(v) for r in rows for v in r)
        self.M: Any = qmat(rows) if self._exact_m else np.array(rows, dtype=float)
        self.X = X

    @property
    def dim(self) -> int:
        return len(self.M)

    @property
    def exact(self) -> bool:
        return self._exact_m and self.X.exact

    def support(self, d: Sequence[Any]) -> Number:
        self._check_direction(d)
        if self.exact:
            dq = [to_q(v) for v in d]
            md = [sum((self.M[i][j] * dq[i] for i in range(self.dim)), Fraction(0)) for j in range(self.X.dim)]
            return self.X.support(md)
        md_f = np.asarray(self.M, dtype=float).T @ np.array([float(v) for v in d])
        return float(self.X.support(list(md_f)))

    def contains(self, x: Sequence[Any]) -> bool:
        raise SetError("membership in a lazy linear map needs an LP; use HPolytope.affine_preimage for invertible maps")

    def concretize(self) -> Any:
        """M·X as a polytope, from the images of X's vertices (low dimension; X bounded).

        The image is built by the concrete type X turned into (a polytope class with
        ``from_vertices``), so this interface names no concrete type."""
        X = self.X.concretize()
        M = [list(r) for r in self.M] if self._exact_m else self.M.tolist()
        V = [
            tuple(sum((a * b for a, b in zip(row, v, strict=True)), Fraction(0) if self._exact_m else 0.0) for row in M)
            for v in X.vertices()
        ]
        return type(X).from_vertices(V).remove_redundancy_fast()


class MinkowskiSum(ConvexSet):
    """X ⊕ Y; support(d) = h_X(d) + h_Y(d)."""

    def __init__(self, X: ConvexSet, Y: ConvexSet) -> None:
        if X.dim != Y.dim:
            raise SetError(f"dimensions differ: R^{X.dim} and R^{Y.dim}")
        self.X, self.Y = X, Y

    @property
    def dim(self) -> int:
        return self.X.dim

    @property
    def exact(self) -> bool:
        return self.X.exact and self.Y.exact

    def support(self, d: Sequence[Any]) -> Number:
        self._check_direction(d)
        a, b = self.X.support(d), self.Y.support(d)
        if self.exact:
            return to_q(a) + to_q(b)
        return float(a) + float(b)

    def contains(self, x: Sequence[Any]) -> bool:
        raise SetError("membership in a lazy Minkowski sum needs an LP; use concretize() in low dimension")

    def concretize(self) -> Any:
        """X ⊕ Y as a polytope, through vertices (low dimension; both bounded)."""
        return self.X.concretize().minkowski_sum_concrete(self.Y.concretize())
