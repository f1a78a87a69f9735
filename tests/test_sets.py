"""The exact polytope engine (sets/): Hypothesis laws, literature cases, degenerate input."""

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given, note, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from sets import (
    Box,
    DualWitness,
    Ellipsoid,
    EmptySetError,
    HPolytope,
    LinearMap,
    SetError,
    UnboundedError,
    maximal_admissible_set,
    mrpi_outer_bound,
    reach_support_sum,
    verify_dual,
)

F = Fraction


@st.composite
def vertex_polytopes(draw, min_dim=2, max_dim=3):
    """Full-dimensional polytopes as hulls of random integer point clouds."""
    n = draw(st.integers(min_dim, max_dim))
    pts = draw(st.lists(st.tuples(*[st.integers(-5, 5)] * n), min_size=n + 1, max_size=n + 6, unique=True))
    arr = np.array(pts, dtype=float)
    assume(np.linalg.matrix_rank(arr[1:] - arr[0]) == n)
    return HPolytope.from_vertices(pts)


@st.composite
def h_polytopes(draw, min_dim=2, max_dim=5):
    """Random H-representations: random integer normals with positive offsets, plus a box
    so that the set is bounded (and contains 0 in its interior)."""
    n = draw(st.integers(min_dim, max_dim))
    k = draw(st.integers(0, 2 * n))
    rows = [list(draw(st.tuples(*[st.integers(-4, 4)] * n))) for _ in range(k)]
    rhs = [F(draw(st.integers(1, 9)), draw(st.integers(1, 3))) for _ in range(k)]
    box = Box([-F(draw(st.integers(1, 6))) for _ in range(n)], [F(draw(st.integers(1, 6))) for _ in range(n)]).to_hpolytope()
    return HPolytope(rows + [list(r) for r in box.H], rhs + list(box.h), dim=n)


directions = st.lists(st.integers(-5, 5), min_size=5, max_size=5)


def _d(draw_list, n):
    d = draw_list[:n]
    assume(any(d))
    return d


def _same_set(P, Q):
    return P.is_subset(Q).holds and Q.is_subset(P).holds


@given(vertex_polytopes(), vertex_polytopes(), directions)
def test_support_of_minkowski_sum_is_additive(P, Q, d):
    assume(P.dim == Q.dim)
    d = _d(d, P.dim)
    S = P.minkowski_sum_concrete(Q)
    assert S.support(d) == P.support(d) + Q.support(d)
    assert P.minkowski_sum(Q).support(d) == P.support(d) + Q.support(d)  # lazy


@given(h_polytopes(max_dim=3), st.integers(1, 4))
def test_erosion_then_dilation_stays_inside(P, r):
    B = Box([-F(1, r)] * P.dim, [F(1, r)] * P.dim)
    E = P.pontryagin_difference(B)
    assume(not E.is_empty() and E.interior_point().margin > 0)
    assert E.minkowski_sum_concrete(B.to_hpolytope()).is_subset(P).holds  # (P ⊖ Q) ⊕ Q ⊆ P


@given(vertex_polytopes())
def test_dilation_then_erosion_contains(P):
    B = Box([F(-1, 2)] * P.dim, [F(1, 2)] * P.dim)
    back = P.minkowski_sum_concrete(B.to_hpolytope()).pontryagin_difference(B)
    assert P.is_subset(back).holds  # P ⊆ (P ⊕ Q) ⊖ Q


@given(h_polytopes(max_dim=4))
def test_h_v_h_round_trip_is_exact(P):
    V = P.vertices()
    back = HPolytope.from_vertices(V)
    assert _same_set(P, back)
    assert sorted(back.vertices()) == sorted(V)


@given(h_polytopes())
def test_redundancy_removal_preserves_the_set_and_its_proofs_verify(P):
    R = P.remove_redundancy()
    note(f"{P.rows} → {R.rows} rows")
    assert _same_set(P, R)
    red = R.redundancy
    assert red is not None and len(red.kept) + len(red.dropped) == P.rows
    for i in red.dropped:  # each drop is proved by the rows kept at that moment
        w = red.witnesses[i]
        assert verify_dual(P.H, P.h, P.H[i], w, P.h[i])
        assert all(k not in red.dropped[: red.dropped.index(i) + 1] for k in w.y)


@given(h_polytopes(max_dim=3), st.lists(st.integers(-3, 3), min_size=9, max_size=9), directions)
def test_linear_map_acts_on_directions(P, entries, d):
    n = P.dim
    M = [entries[i * n : (i + 1) * n] for i in range(n)]
    d = _d(d, n)
    image = LinearMap(M, P)
    by_vertices = max(sum(d[i] * sum(M[i][j] * v[j] for j in range(n)) for i in range(n)) for v in P.vertices())
    assert image.support(d) == by_vertices
    Mt_d = [sum(M[i][j] * d[i] for i in range(n)) for j in range(n)]
    assert image.support(d) == (P.support(Mt_d) if any(Mt_d) else 0)


@given(h_polytopes(), directions)
def test_exact_and_float_paths_agree(P, d):
    d = _d(d, P.dim)
    Pf = HPolytope(np.array(P.H, dtype=float), np.array(P.h, dtype=float))
    exact = P.support(d)
    assert abs(float(exact) - Pf.support(d)) <= 1e-7 * (1 + abs(float(exact)))
    cert = P.support_certificate(d)
    assert P.contains(cert.x) and verify_dual(P.H, P.h, [F(v) for v in d], cert.dual, cert.value)


@given(h_polytopes(), directions, st.integers(0, 10))
def test_tampered_dual_witness_is_rejected(P, d, k):
    d = _d(d, P.dim)
    w = P.support_bound(d)
    a = [F(v) for v in d]
    assert verify_dual(P.H, P.h, a, w)
    keys = sorted(w.y) or [0]
    i = keys[k % len(keys)]
    bumped = DualWitness({**w.y, i: w.y.get(i, F(0)) + F(1, 7)}, w.bound)
    assert not verify_dual(P.H, P.h, a, bumped)
    assert not verify_dual(P.H, P.h, a, DualWitness(w.y, w.bound - F(1, 10**9)))
    assert not verify_dual(P.H, P.h, a, w, w.bound - F(1, 10**9))


@given(h_polytopes(max_dim=3), st.integers(1, 8))
def test_containment_counterexample_really_lies_outside(P, r):
    big = Box([-F(r)] * P.dim, [F(r)] * P.dim).to_hpolytope()
    res = big.is_subset(P)
    if res.holds:
        for j, w in enumerate(res.witnesses):
            assert verify_dual(big.H, big.h, P.H[j], w, P.h[j])
    else:
        x = res.counterexample
        assert big.contains(x) and not P.contains(x)
        assert sum(a * b for a, b in zip(P.H[res.row], x, strict=True)) > P.h[res.row]


# ------------------------------------------------------------------ invariant sets


def _scaled_rotation(rho):
    return [[F(0), -rho], [rho, F(0)]]


def test_gilbert_tan_analytic_case():
    """x⁺ = ρRx (R a quarter turn), |x₁| ≤ 1: O∞ = {|x₁| ≤ 1, |x₂| ≤ 1/ρ}, index 1 — a
    finitely determined case in the sense of Gilbert & Tan (1991)."""
    rho = F(9, 10)
    O = maximal_admissible_set(_scaled_rotation(rho), [[1, 0]], HPolytope([[1], [-1]], [1, 1]))
    assert O.index == 1
    box = HPolytope([[1, 0], [-1, 0], [0, 1], [0, -1]], [1, 1, 1 / rho, 1 / rho])
    assert _same_set(O.polytope, box)
    assert O.minimality is not None and abs(O.minimality[1]) > 1 / rho  # index 0 is not enough
    assert O.verify()


def _check_mas(Phi, C, Y, O):
    P = O.polytope
    n = len(Phi)
    # admissible: the t = 0 rows are included, so CX ⊆ Y
    assert P.is_subset(
        HPolytope([[sum(g[i] * C[i][j] for i in range(len(C))) for j in range(n)] for g in Y.H], list(Y.h))
    ).holds
    # invariant: Φ O ⊆ O  ⇔  O ⊆ {x : Φx ∈ O}
    assert P.is_subset(P.affine_preimage(Phi)).holds
    # the next constraint adds nothing: every recorded witness verifies exactly
    assert O.verify()
    assert len(O.implied) == Y.rows and all(r.step == O.index + 1 for r in O.implied)
    # and the recorded rows really are the next step's constraints G·C·Φ^{t*+1}
    Pw = np.linalg.matrix_power(np.array(Phi, dtype=float), O.index + 1)
    expected = np.array(Y.H, dtype=float) @ np.array(C, dtype=float) @ Pw
    assert np.allclose(np.array([[float(v) for v in r.vector] for r in O.implied]), expected)


@given(st.integers(2, 3), st.lists(st.integers(-4, 4), min_size=9, max_size=9), st.integers(3, 9))
def test_maximal_admissible_set_is_admissible_invariant_and_final(n, entries, den):
    Phi = [[F(entries[i * n + j], den) for j in range(n)] for i in range(n)]
    rho = max(abs(np.linalg.eigvals(np.array(Phi, dtype=float))))
    assume(rho < 0.95)
    C = [[1] + [0] * (n - 1)]
    obs = np.vstack([np.array(C, dtype=float) @ np.linalg.matrix_power(np.array(Phi, dtype=float), k) for k in range(n)])
    assume(np.linalg.matrix_rank(obs) == n)  # observable, so O∞ is bounded
    Y = HPolytope([[1], [-1]], [1, 2])
    O = maximal_admissible_set(Phi, C, Y)
    note(f"index {O.index}")
    _check_mas(Phi, C, Y, O)
    # brute force: random points of O satisfy the constraints for 60 steps
    rng = np.random.default_rng(0)
    ip = O.polytope.interior_point()
    Pf = np.array(Phi, dtype=float)
    for _ in range(20):
        x = np.array([float(v) for v in ip.x]) + rng.uniform(-1, 1, n) * float(ip.margin)
        for _t in range(60):
            assert -2 - 1e-9 <= x[0] <= 1 + 1e-9
            x = Pf @ x


def test_shrinking_sequence_needs_the_limit_argument():
    """With Y_t shrinking, next-step redundancy is not a sound stop: at t = 1 the step-2
    rows are implied, yet a much later, tighter Y_t still cuts the set (docs/theory.md §5)."""
    Phi = [[F(1, 2), F(0)], [F(0), F(99, 100)]]
    C = [[1, 1]]

    def Y(t):
        b = F(1, 2) + F(1, 2) * F(99, 100) ** t  # shrinks towards 1/2
        return HPolytope([[1], [-1]], [b, b])

    with pytest.raises(SetError, match="limit"):
        maximal_admissible_set(Phi, C, Y)
    O = maximal_admissible_set(Phi, C, Y, limit=HPolytope([[1], [-1]], [F(1, 2), F(1, 2)]))
    assert "limit set" in O.method and O.verify()
    # soundness: no point of O violates any later constraint (checked exactly to t = 400)
    P = O.polytope
    powers = [[[F(1), F(0)], [F(0), F(1)]]]
    for _ in range(400):
        a = powers[-1]
        powers.append([[sum(a[i][k] * Phi[k][j] for k in range(2)) for j in range(2)] for i in range(2)])
    for t in range(0, 401, 7):
        row = [sum(C[0][i] * powers[t][i][j] for i in range(2)) for j in range(2)]
        bt = Y(t).h[0]
        if any(row):
            assert P.support(row) <= bt and P.support([-v for v in row]) <= bt


def test_mrpi_scalar_case_rakovic():
    """x⁺ = ax + w, |w| ≤ 1: F∞ = [−1/(1−a), 1/(1−a)]; the outer bound satisfies
    F∞ ⊆ F(α, s) ⊆ F∞ ⊕ B(ε) (Raković et al. 2005)."""
    a, eps = F(4, 5), F(1, 1000)
    R = mrpi_outer_bound([[a]], Box([-1], [1]), epsilon=eps)
    exact = 1 / (1 - a)
    assert exact <= R.support([1]) <= exact + eps
    assert R.alpha < 1


def test_reach_support_sum_for_boxes_is_a_weighted_one_norm():
    W = Box([F(-1, 10)] * 2, [F(1, 10)] * 2)
    maps = [[[1, 0], [0, 1]], [[F(1, 2), 1], [0, F(1, 2)]]]
    d = [2, -3]
    # |d|·w̄ summed: (2 + 3)/10 + (|1| + |2 − 3/2|)/10
    assert reach_support_sum(maps, W, d) == F(5, 10) + F(1, 10) + F(1, 2) / 10 * 1 + F(0)


# ------------------------------------------------------------------ cross-checks and degenerate input


@given(st.lists(st.tuples(st.integers(-9, 9), st.integers(-9, 9)), min_size=3, max_size=12, unique=True))
def test_vertices_match_scipy_convex_hull_2d(pts):
    arr = np.array(pts, dtype=float)
    assume(np.linalg.matrix_rank(arr[1:] - arr[0]) == 2)
    hull = ConvexHull(arr)
    ours = sorted(tuple(int(v) for v in p) for p in HPolytope.from_vertices(pts).vertices())
    assert ours == sorted(tuple(int(v) for v in arr[i]) for i in hull.vertices)


def test_empty_set_has_a_verified_farkas_certificate():
    P = HPolytope([[1, 0], [-1, 0], [0, 1]], [-1, 0, 5])  # x ≤ −1 and x ≥ 0
    assert P.is_empty()
    with pytest.raises(EmptySetError) as info:
        P.interior_point()
    w = info.value.farkas
    assert verify_dual(P.H, P.h, [0, 0], w) and w.bound < 0
    with pytest.raises(EmptySetError):
        P.support([1, 0])


def test_lower_dimensional_set_is_nonempty_without_interior():
    P = HPolytope([[1, 0], [-1, 0], [0, 1], [0, -1]], [0, 0, 1, 1])  # the segment x = 0
    assert not P.is_empty()
    assert P.interior_point().margin == 0


def test_unbounded_h_representation():
    P = HPolytope([[1, 0], [0, 1]], [1, 1])
    assert not P.is_bounded()
    with pytest.raises(UnboundedError):
        P.support([-1, 0])
    with pytest.raises(UnboundedError):
        P.vertices()


def test_zero_and_duplicate_rows():
    P = HPolytope([[0, 0], [1, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], [3, 1, 1, 1, 1, 1])
    R = P.remove_redundancy()
    assert R.rows == 4 and _same_set(P, R)
    assert HPolytope([[0, 0]], [-1], dim=2).is_empty()


@pytest.mark.parametrize("scale", [F(1, 10**9), F(10**9)])
def test_huge_and_tiny_scales(scale):
    P = HPolytope([[scale, 0], [-scale, 0], [0, 1], [0, -1]], [scale, scale, 1, 1])
    assert P.support([1, 1]) == 2
    assert P.is_bounded() and not P.is_empty()


def test_bad_input_is_a_clear_error():
    with pytest.raises(SetError, match="rows"):
        HPolytope([[1, 0]], [1, 2])
    with pytest.raises(SetError, match="finite"):
        HPolytope([[float("nan"), 0]], [1.0])
    with pytest.raises(SetError, match="direction"):
        HPolytope([[1, 0]], [1]).support([1])
    with pytest.raises(SetError, match="exceeds"):
        Box([1], [0])


def test_ellipsoid_in_polytope_exact():
    E = Ellipsoid([0, 0], [[4, 0], [0, 1]])  # semi-axes 2 and 1
    assert E.is_inside(Box([-2, -1], [2, 1]).to_hpolytope()).holds
    res = E.is_inside(Box([-2, F(-99, 100)], [2, F(99, 100)]).to_hpolytope())
    assert not res.holds
    assert E.contains([2, 0]) and not E.contains([2, F(1, 100)])


@given(st.integers(1, 4), st.integers(2, 4))
def test_box_and_lazy_containment_with_counterexample(r, n):
    P = HPolytope([[1] * n, [-1] * n], [r, r])  # a slab |Σx| ≤ r (unbounded, fine for the right side)
    B = Box([F(-1, 2)] * n, [F(1, 2)] * n)
    res = B.is_subset(P)
    assert res.holds == (F(n, 2) <= r)
    if not res.holds:
        assert B.contains(res.counterexample) and not P.contains(res.counterexample)
    lazy = B.minkowski_sum(B)  # the box of half-width 1
    assert lazy.is_subset(P).holds == (n <= r)


def test_a_box_is_taken_as_constant_constraints():
    """maximal_admissible_set accepts any set with a concrete polytope form; a Box gives
    the same set as its HPolytope."""
    from sets import Box, HPolytope, maximal_admissible_set

    Phi = [[Fraction(1, 2), Fraction(1)], [Fraction(0), Fraction(1, 3)]]
    C = [[Fraction(1), Fraction(0)]]
    a = maximal_admissible_set(Phi, C, Box([-1], [1]))
    b = maximal_admissible_set(Phi, C, HPolytope([[1], [-1]], [1, 1]))
    assert a.index == b.index
    assert a.polytope.is_subset(b.polytope).holds and b.polytope.is_subset(a.polytope).holds


def test_lazy_sets_concretize_to_the_same_support():
    from sets import Box, Ellipsoid, LinearMap, MinkowskiSum
    from sets._errors import SetError

    X, Y = Box([-1, -1], [1, 1]), Box([0, -2], [1, 0])
    S = MinkowskiSum(LinearMap([[1, 1], [0, 2]], X), Y)
    P = S.concretize()
    for d in ([1, 0], [0, 1], [1, -1], [-3, 2], [2, 5]):
        assert P.support(d) == S.support(d)
    with pytest.raises(SetError):
        Ellipsoid([0, 0], [[1, 0], [0, 1]]).concretize()


@settings(max_examples=15, deadline=None)
@given(st.integers(2, 3), st.lists(st.integers(-6, 6), min_size=9, max_size=9), st.integers(8, 14))
def test_the_float_search_first_changes_nothing_the_exact_loop_proves(n, entries, den):
    """maximal_admissible_set finds the index by the float Gilbert–Tan search, then proves
    it exactly: the result equals the exact loop's from the start (index, rows, the
    implied rows' witnesses and the minimality point), and it re-verifies."""
    Phi = [[F(entries[i * n + j], den) for j in range(n)] for i in range(n)]
    rho = max(abs(np.linalg.eigvals(np.array(Phi, dtype=float))))
    assume(rho < 0.95)
    C = [[1] + [0] * (n - 1), [0, 1] + [0] * (n - 2)]
    Y = HPolytope([[1, 0], [-1, 0], [0, 1], [0, -1]], [1, 2, 1, 1])
    fast = maximal_admissible_set(Phi, C, Y)
    slow = maximal_admissible_set(Phi, C, Y, search=False)
    assert fast.index == slow.index and fast.polytope.H == slow.polytope.H and fast.polytope.h == slow.polytope.h
    assert [(r.step, r.row, r.witness) for r in fast.implied] == [(r.step, r.row, r.witness) for r in slow.implied]
    assert fast.minimality == slow.minimality and fast.verify()


@given(
    st.integers(1, 4).flatmap(
        lambda n: st.lists(st.lists(st.integers(-2, 2), min_size=n, max_size=n), min_size=1, max_size=30)
    ),
    st.randoms(use_true_random=False),
)
def test_independent_rows_is_the_greedy_choice_over_the_whole_order(rows, rnd):
    """The grown-prefix rref keeps exactly the rows a one-by-one rank test keeps."""
    from sets._exact import independent_rows

    order = list(range(len(rows)))
    rnd.shuffle(order)
    q = [[Fraction(v) for v in r] for r in rows]
    kept: list[int] = []
    for i in order:  # the definition: keep a row when it raises the rank
        if np.linalg.matrix_rank(np.array([rows[k] for k in [*kept, i]], dtype=float)) > len(kept):
            kept.append(i)
    assert independent_rows(q, order) == kept


def test_a_large_admissible_set_proved_with_warm_lps_and_the_searchs_cut_point():
    """Past WARM_ROWS rows the proof shares one warm LP session and takes its minimality
    point from the float search: the index and rows equal the exact loop's from the start,
    the point is exact (inside the rows before the last step, outside a row of it), and
    every recorded proof re-verifies."""
    import sys
    from pathlib import Path

    from sets import HPolytope, maximal_admissible_set
    from sets.invariant import WARM_ROWS

    sys.path.insert(0, str(Path(__file__).parents[1] / "bench"))
    from bench_sets import _system

    m = 16
    Phi, C = _system(m)
    Y = HPolytope(
        [[int(i == j) for j in range(m)] for i in range(m)] + [[-int(i == j) for j in range(m)] for i in range(m)],
        [F(1, 10)] * (2 * m),
    )
    fast = maximal_admissible_set(Phi, C, Y)
    slow = maximal_admissible_set(Phi, C, Y, search=False)
    assert fast.polytope.rows >= WARM_ROWS and fast.index == slow.index
    assert fast.polytope.H == slow.polytope.H and fast.polytope.h == slow.polytope.h
    assert fast.minimality is not None and fast.verify()
    cut = fast.polytope.rows - fast.rows_per_step
    before = HPolytope(list(fast.polytope.H[:cut]), list(fast.polytope.h[:cut]), dim=fast.polytope.dim)
    assert before.contains(fast.minimality) and not fast.polytope.contains(fast.minimality)
