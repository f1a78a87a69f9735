"""The trusted exact core: rational matrices, exact LDLᵀ with inertia, rank, solve,
characteristic polynomials and the Schur–Cohn test.

Nothing in this package imports a solver or computes with floating point, except
:func:`rationalise`, whose *input* is a float and whose output is an exact rational.
Every PASS certificate of mascert is, in the end, a statement proved by these functions.
"""

from certify.trusted.core.exact.ldl import LDL, definiteness_counterexample, inertia, ldl
from certify.trusted.core.exact.linalg import (
    Matrix,
    Vector,
    add,
    column,
    from_rows,
    identity,
    is_symmetric,
    kron,
    matmul,
    matvec,
    neg,
    quad_form,
    rank,
    scale,
    shape,
    solve,
    sub,
    transpose,
    zeros,
)
from certify.trusted.core.exact.poly import (
    charpoly,
    is_schur,
    poly_deriv,
    poly_divide_linear,
    poly_eval,
)
from certify.trusted.core.exact.rational import (
    SQRT_BITS,
    format_rational,
    parse_rational,
    rationalise,
    rationalise_matrix,
    sqrt_lower,
    sqrt_upper,
)

__all__ = [
    "SQRT_BITS",
    "sqrt_lower",
    "sqrt_upper",
    "LDL",
    "Matrix",
    "Vector",
    "add",
    "charpoly",
    "column",
    "definiteness_counterexample",
    "format_rational",
    "from_rows",
    "identity",
    "inertia",
    "is_schur",
    "is_symmetric",
    "kron",
    "ldl",
    "matmul",
    "matvec",
    "neg",
    "parse_rational",
    "poly_deriv",
    "poly_divide_linear",
    "poly_eval",
    "quad_form",
    "rank",
    "rationalise",
    "rationalise_matrix",
    "scale",
    "shape",
    "solve",
    "sub",
    "transpose",
    "zeros",
]
