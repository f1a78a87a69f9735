"""The exact polytope engine under every MPC certificate (docs/theory.md §5).

Float LPs (HiGHS) search; exact LP-duality witnesses, rebuilt over the rationals from the
final basis, prove.  ``sets`` knows nothing of agents or graphs.

>>> from sets import HPolytope, Box
>>> P = HPolytope([[1, 0], [0, 1], [-1, -1]], [1, 1, 0])
>>> P.pontryagin_difference(Box([-Fraction(1, 4)] * 2, [Fraction(1, 4)] * 2)).h
(Fraction(3, 4), Fraction(3, 4), Fraction(-1, 2))
"""

from fractions import Fraction

from sets._errors import EmptySetError, SetError, UnboundedError, VerificationError
from sets._lp import LPResult, LPStatus, maximize
from sets.base import Containment, ConvexSet, LinearMap, MinkowskiSum
from sets.box import Box
from sets.ellipsoid import Ellipsoid
from sets.hpolytope import HPolytope, InteriorPoint, Redundancy, SupportCertificate
from sets.invariant import (
    AdmissibleSet,
    RPIOuterBound,
    matrix_powers,
    maximal_admissible_set,
    mrpi_outer_bound,
    reach_support_sum,
)
from sets.witness import DualWitness, rebuild_dual, verify_dual

__all__ = [
    "AdmissibleSet",
    "Box",
    "Containment",
    "ConvexSet",
    "DualWitness",
    "Ellipsoid",
    "EmptySetError",
    "Fraction",
    "HPolytope",
    "InteriorPoint",
    "LPResult",
    "LPStatus",
    "LinearMap",
    "MinkowskiSum",
    "RPIOuterBound",
    "Redundancy",
    "SetError",
    "SupportCertificate",
    "UnboundedError",
    "VerificationError",
    "matrix_powers",
    "maximal_admissible_set",
    "maximize",
    "mrpi_outer_bound",
    "reach_support_sum",
    "rebuild_dual",
    "verify_dual",
]
