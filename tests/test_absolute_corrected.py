"""Absolute state bounds of the corrected scheme (docs/theory.md §6.7, Theorem Rₐ): the
orbit bounds against simulation, the three orbit cases and the refutation on small
agents, the shipped example, tampering and the simulation's record."""

from __future__ import annotations

import copy
import json
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from certify.bundle import make_bundle
from certify.certificate import Status, Verdict
from certify.crosscheck import corrected_crosscheck
from certify.dmpc.absolute import invariant_form_search
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.checker import check_bundle
from certify.trusted.core.jsonio import certificates_sha256
from certify.trusted.core.orbit import fixed_projector, invariant_form, orbit_point, orbit_sup

F = Fraction


def _agents(A: str, B: str, x0: list[list[str]], x_inf: str, horizon: int = 12) -> str:
    rows = ", ".join("[" + ", ".join(r) + "]" for r in x0)
    return f"""
name = "corrected_absolute"
protocol = "dmpc"
[agents]
A = {A}
B = {B}
[graph]
family = "path"
agents = {len(x0)}
[bounds]
u_inf = 1
x_inf = {x_inf}
[design]
Q = [[1, 0], [0, 1]]
R = [[1]]
[mpc]
horizon = {horizon}
[initial]
x0 = [{rows}]
[dmpc]
variant = "corrected"
"""


DI = "[[1, 1], [0, 1]]"


def _run(text: str) -> tuple[Any, dict[str, Any]]:
    r = run_certificates(loads_scenario(text))
    return r, json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))


def _cert(b: dict[str, Any]) -> dict[str, Any]:
    return next(c for c in b["certificates"] if c["id"] == "dmpc.absolute_states")


def _reseal(b: dict[str, Any]) -> dict[str, Any]:
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    return b


def _refused(b: dict[str, Any]) -> bool:
    return any(not f.ok and f.subject == "dmpc.absolute_states" for f in check_bundle(b))


# ----------------------------------------------------------------- the orbit bounds


def _mat(rows: list[list[int]], den: int) -> tuple[tuple[Fraction, ...], ...]:
    return tuple(tuple(F(v, den) for v in r) for r in rows)


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    st.lists(st.lists(st.integers(-9, 9), min_size=3, max_size=3), min_size=3, max_size=3),
    st.lists(st.integers(-9, 9), min_size=3, max_size=3),
    st.lists(st.integers(-3, 3), min_size=3, max_size=3),
)
def test_every_orbit_bound_lies_above_the_simulated_orbit(rows, m, a):
    """Whatever case applies to a random 3 × 3 matrix (scaled so that it is often Schur,
    sometimes with a fixed part), its μ is ≥ every value a·Aᵏm of 300 exact steps."""
    A = _mat(rows, 20)
    stoch = tuple(tuple((F(1) if i == j else F(0)) * F(1, 2) + A[i][j] / 2 for j in range(3)) for i in range(3))
    for M_ in (A, stoch):
        m0, av = [F(v) for v in m], [F(v) for v in a]
        x, values = m0, []
        for k in range(300):  # a·Aᵏm at every 7th step, walking the orbit once
            if k % 7 == 0:
                values.append(sum((p * q for p, q in zip(av, x, strict=True)), F(0)))
            x = orbit_point(M_, x, 1)
        for case in ("periodic", "schur"):
            mu = orbit_sup(M_, m0, av, case)
            if mu is not None:
                assert all(v <= mu for v in values), (case, M_)


def test_the_fixed_part_of_a_row_stochastic_matrix_is_its_limit():
    A = _mat([[8, 1, 1], [0, 9, 1], [1, 1, 8]], 10)
    Z = fixed_projector(A)
    assert Z is not None
    Zf = np.array([[float(v) for v in r] for r in Z])
    Af = np.linalg.matrix_power(np.array([[float(v) for v in r] for r in A]), 2000)
    assert np.allclose(Zf, Af, atol=1e-9)  # the limit of A^k
    assert fixed_projector(_mat([[1, 1], [0, 1]], 1)) is None  # a Jordan block at 1
    assert fixed_projector(_mat([[1, 0], [0, 1]], 2)) == ((F(0), F(0)), (F(0), F(0)))  # 1 is no eigenvalue


def test_an_invariant_ellipsoid_is_found_for_a_rotation_in_disguise():
    """A = T R T⁻¹ with R a rotation by an irrational angle (no period): the search finds
    P ≻ 0 with AᵀPA = P exactly, and its bound lies above a long orbit."""
    R = np.array([[0.6, 0.8], [-0.8, 0.6]])
    T = np.array([[1.0, 1.0], [0.0, 2.0]])
    Af = T @ R @ np.linalg.inv(T)
    A = tuple(tuple(F(v).limit_denominator(100) for v in r) for r in Af)
    assert np.allclose([[float(v) for v in r] for r in A], Af)
    P = invariant_form_search(A)
    assert P is not None and invariant_form(A, P)
    m0, a = [F(1), F(-1, 2)], [F(1), F(0)]
    mu = orbit_sup(A, m0, a, "quadratic", P)
    assert mu is not None and orbit_sup(A, m0, a, "periodic") is None
    x = np.array([1.0, -0.5])
    for _ in range(2000):
        assert x[0] <= float(mu) + 1e-12
        x = Af @ x
    forged = ((P[0][0] + 1, P[0][1]), (P[1][0], P[1][1]))
    assert not invariant_form(A, forged) and orbit_sup(A, m0, a, "quadratic", forged) is None


# ----------------------------------------------------------------- the certificates


def test_the_shipped_example_certifies_the_absolute_bound_and_its_simulation_keeps_it():
    r, b = _run(example_text("dmpc5_designed_spacing"))
    c = {x.id: x for x in r.certificates}["dmpc.absolute_states"]
    assert r.verdict is Verdict.CERTIFIED and c.status is Status.PASS and c.witness["orbit"] == "schur"
    assert all(f.ok for f in check_bundle(b))
    x = corrected_crosscheck(r).as_json()
    fam = x["families"]["undisturbed"]
    assert x["contradictions"] == [] and fam["min_absolute_slack"] >= 0 and max(fam["absolute_use"]) <= 1
    assert max(fam["relative_use"]) <= 1


@pytest.mark.parametrize(
    ("edit", "value"),
    [
        ("orbit", "periodic"),  # no period: the case does not apply
        ("orbit", "quadratic"),  # and no P
        ("orbit", "wobbly"),
        ("lambda_lo", "3"),  # above λ2 ≈ 1.38 of the cycle of five: the proof fails
    ],
)
def test_tampering_with_the_absolute_witness_is_caught(edit: str, value: str) -> None:
    _r, b = _run(example_text("dmpc5_designed_spacing"))
    forged = copy.deepcopy(b)
    _cert(forged)["witness"][edit] = value
    assert _refused(_reseal(forged))


def test_a_drifting_agreed_trajectory_is_refuted_at_the_step_it_leaves_the_bound():
    """Double integrators whose mean velocity is not zero: Aᵏm₀ grows linearly, and at the
    stated step it is beyond the bound by more than √J̄: an exact FAIL, re-derived."""
    x0 = [["0.5", "0.05"], ["-0.3", "0.05"], ["0.2", "0.05"], ["0.1", "0.05"]]
    r, b = _run(_agents(DI, "[[0.5], [1]]", x0, "5"))
    c = {x.id: x for x in r.certificates}["dmpc.absolute_states"]
    assert r.verdict is Verdict.NOT_CERTIFIED and c.status is Status.FAIL
    k = c.witness["step"]
    assert 0.125 + 0.05 * k > 5 and c.witness["row"] == 1  # mean position 0.125 + 0.05 k
    assert all(f.ok for f in check_bundle(b))
    early = copy.deepcopy(b)
    _cert(early)["witness"]["step"] = 10
    assert _refused(_reseal(early))
    forged = copy.deepcopy(b)
    _cert(forged).update(status="PASS", margin=0.5, witness={**_cert(b)["witness"], "orbit": "schur"})
    forged["verdict"] = "CERTIFIED"
    assert _refused(_reseal(forged))


def test_agreement_at_rest_is_a_fixed_point_and_a_rotation_an_ellipsoid():
    rest = [["0.5", "0"], ["-0.3", "0"], ["0.2", "0"], ["0.1", "0"]]
    r, b = _run(_agents(DI, "[[0.5], [1]]", rest, "2"))
    c = {x.id: x for x in r.certificates}["dmpc.absolute_states"]
    assert c.status is Status.PASS and c.witness["orbit"] == "periodic" and all(f.ok for f in check_bundle(b))
    moving = [["0.5", "0.05"], ["-0.3", "0.05"], ["0.2", "0.05"], ["0.1", "0.05"]]
    r, b = _run(_agents("[[0.6, 0.8], [-0.8, 0.6]]", "[[0], [1]]", moving, "3"))
    c = {x.id: x for x in r.certificates}["dmpc.absolute_states"]
    assert c.status is Status.PASS and c.witness["orbit"] == "quadratic" and all(f.ok for f in check_bundle(b))
    forged = copy.deepcopy(b)
    _cert(forged)["witness"]["P"] = [["2", "0"], ["0", "1"]]  # not invariant under the rotation
    assert _refused(_reseal(forged))


def test_a_tighter_bound_is_never_certified_where_a_looser_one_is_not():
    """Monotonicity on the shipped example: 2 is not certified (the local tube alone allows
    ρ ≈ 1.7, the agreed trajectory reaches 0.95), 4 and 6 are, and none is FAIL."""
    got = {}
    for v in ("2", "4", "6"):
        text = example_text("dmpc5_designed_spacing").replace("x_inf = 4 ", f"x_inf = {v} ")
        got[v] = next(c for c in run_certificates(loads_scenario(text)).certificates if c.id == "dmpc.absolute_states")
    assert got["2"].status is Status.INCONCLUSIVE and "need not be attained" in got["2"].reason
    assert got["4"].status is Status.PASS and got["6"].status is Status.PASS
    assert got["6"].margin > got["4"].margin
