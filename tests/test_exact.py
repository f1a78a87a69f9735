"""The trusted exact core: LDLᵀ and inertia, rank, solve, charpoly, Schur–Cohn, rationals."""

from fractions import Fraction

import flint
import numpy as np
import pytest
from hypothesis import assume, given, note
from hypothesis import strategies as st
from strategies import matrices, symmetric_matrices

from certify.trusted.core.exact import (
    charpoly,
    definiteness_counterexample,
    format_rational,
    from_rows,
    identity,
    inertia,
    is_schur,
    ldl,
    matmul,
    parse_rational,
    quad_form,
    rank,
    rationalise,
    solve,
)


def _f(a):
    return np.array([[float(v) for v in r] for r in a])


@given(symmetric_matrices())
def test_ldl_reconstructs_exactly(a):
    assert ldl(a).reconstruct() == a


@given(symmetric_matrices())
def test_inertia_agrees_with_numpy_when_separated(a):
    ev = np.linalg.eigvalsh(_f(a))
    scale = max(1.0, float(np.abs(ev).max()))
    assume(all(abs(v) > 1e-6 * scale or v == 0 for v in ev))
    zero_ev = np.isclose(ev, 0.0, atol=1e-9 * scale)
    assume(np.linalg.matrix_rank(_f(a)) == len(a) - zero_ev.sum())
    expected = (int((ev > 1e-9 * scale).sum()), int((ev < -1e-9 * scale).sum()), int(zero_ev.sum()))
    note(f"eigenvalues {ev}")
    assert inertia(a) == expected
    assert ldl(a).inertia == expected


@given(symmetric_matrices())
def test_definiteness_counterexample_refutes(a):
    x = definiteness_counterexample(a)
    pd = inertia(a)[0] == len(a)
    assert (x is None) == pd
    if x is not None:
        assert any(x) and quad_form(a, x) <= 0


def test_zero_diagonal_needs_two_by_two_pivot():
    a = from_rows([[0, 1, 0], [1, 0, 2], [0, 2, 0]])  # eigenvalues 0, ±√5
    f = ldl(a)
    assert f.inertia == (1, 1, 1)
    assert any(len(idx) == 2 for idx, _ in f.blocks)
    assert f.reconstruct() == a


@given(st.integers(1, 5), st.integers(1, 5), st.data())
def test_rank_agrees_with_fraction_free_elimination(r, c, data):
    a = data.draw(matrices(r, c))
    den = 1
    for row in a:
        for v in row:
            den = den * v.denominator // np.gcd(den, v.denominator)
    ints = flint.fmpz_mat([[int(v * den) for v in row] for row in a])  # FLINT: fraction-free
    assert rank(a) == ints.rank()


@given(st.integers(1, 5), st.data())
def test_solve_is_exact(n, data):
    a = data.draw(matrices(n, n))
    assume(rank(a) == n)
    b = data.draw(matrices(n, 2))
    x = solve(a, b)
    assert matmul(a, x) == b


def test_solve_rejects_singular():
    with pytest.raises(ValueError, match="singular"):
        solve(from_rows([[1, 2], [2, 4]]), identity(2))


@given(st.integers(1, 5), st.data())
def test_charpoly_and_schur_agree_with_numpy(n, data):
    a = data.draw(matrices(n, n))
    p = charpoly(a)
    assert np.allclose([float(c) for c in p], np.poly(_f(a))[::-1], atol=1e-7)
    rho = max(abs(np.linalg.eigvals(_f(a))))
    assume(abs(rho - 1) > 1e-6)
    assert is_schur(p) == (rho < 1)


@pytest.mark.parametrize(
    "poly, schur",
    [
        ((Fraction(1), Fraction(0), Fraction(1)), False),  # z² + 1: on the circle
        ((Fraction(-1), Fraction(1)), False),  # z − 1
        ((Fraction(1, 2), Fraction(1)), True),  # z + 1/2
        ((Fraction(6, 25), Fraction(-1), Fraction(1)), True),  # (z − .4)(z − .6)
    ],
)
def test_schur_boundary_cases(poly, schur):
    assert is_schur(poly) is schur


@pytest.mark.parametrize(
    "text, value",
    [
        ("0.1", Fraction(1, 10)),
        ("-2.5e-3", Fraction(-1, 400)),
        ("1/3", Fraction(1, 3)),
        (" 6 / -4 ", Fraction(-3, 2)),
        ("7", Fraction(7)),
    ],
)
def test_parse_rational(text, value):
    assert parse_rational(text) == value
    assert parse_rational(format_rational(value)) == value


@pytest.mark.parametrize("text", ["nan", "inf", "1/0", "abc", "0x10", "1e", ""])
def test_parse_rational_rejects(text):
    with pytest.raises(ValueError):
        parse_rational(text)


@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12))
def test_rationalise_is_close(x):
    q = rationalise(x, digits=12)
    assert abs(float(q) - x) <= 1e-11 * max(abs(x), 1e-300) + 1e-300


def test_rationalise_rejects_nan():
    with pytest.raises(ValueError, match="non-finite"):
        rationalise(float("nan"))


def test_the_schur_cohn_test_in_flint_agrees_with_the_roots() -> None:
    """The exact test runs in FLINT's rationals (Fraction's gcds took 115 s at degree 78 in a
    complete graph of 40 agents); its answer matches numpy's roots on both sides of 1."""
    import numpy as np

    from certify.trusted.core.exact.poly import is_schur

    rng = np.random.default_rng(3)
    for trial in range(6):
        roots = rng.uniform(0.2, 1.02, 12) * np.exp(2j * np.pi * rng.uniform(0, 1, 12))
        roots = np.concatenate([roots, roots.conj()])
        coeffs = np.real(np.poly(roots))[::-1]  # lowest degree first
        p = tuple(Fraction(float(c)).limit_denominator(2**20) for c in coeffs)
        radius = np.abs(np.roots([float(c) for c in p[::-1]])).max()
        if abs(radius - 1) > 1e-6:
            assert is_schur(p) == bool(radius < 1), trial
