"""The engineer's models (docs/theory.md §2.7): continuous-time agents discretised by a
rigorous zero-order hold, and python-control state-space models — the same certificates
as the hand-typed discrete matrices they produce."""

from __future__ import annotations

import json
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from certify import Scenario
from certify.bundle import make_bundle
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.checker import check_bundle
from certify.trusted.core.discretise import MAX_DISTANCE, nilpotent_hold, zero_order_hold
from certify.trusted.core.errors import ScenarioError

F = Fraction
PLATOON = example_text("platoon6_spacing")
CONTINUOUS = example_text("platoon6_spacing_continuous")


def _mat(rows: list[list[int]], den: int) -> list[list[Fraction]]:
    return [[F(v, den) for v in r] for r in rows]


# ----------------------------------------------------------------- the zero-order hold


def test_the_hold_of_double_integrators_is_exact() -> None:
    got_a, got_b, dist = zero_order_hold(_mat([[0, 1], [0, 0]], 1), _mat([[0], [1]], 1), F(1, 10))
    assert got_a == ((1, F(1, 10)), (0, 1)) and got_b == ((F(1, 200),), (F(1, 10),))
    assert dist == 0


def test_a_nilpotent_hold_is_the_exact_one_even_where_rounding_is_not() -> None:
    """dt = 1/3: B = (1/18, 1/3), and 1/18 is no multiple of 10⁻³²: rounding would be 4e-33
    away, the finite series is exact (docs/theory.md §2.7)."""
    got_a, got_b, dist = zero_order_hold(_mat([[0, 1], [0, 0]], 1), _mat([[0], [1]], 1), F(1, 3))
    assert got_a == ((1, F(1, 3)), (0, 1)) and got_b == ((F(1, 18),), (F(1, 3),)) and dist == 0
    # a triple integrator with a gain, against the closed form e^{A_c t} = I + A_c t + A_c²t²/2
    Ac, Bc, t = _mat([[0, 1, 0], [0, 0, 1], [0, 0, 0]], 1), _mat([[0], [0], [2]], 1), F(3, 10)
    got_a, got_b, dist = zero_order_hold(Ac, Bc, t)
    assert got_a == ((1, t, t * t / 2), (0, 1, t), (0, 0, 1)) and dist == 0
    assert got_b == ((2 * t**3 / 6,), (2 * t * t / 2,), (2 * t,))
    assert nilpotent_hold(_mat([[0, 1], [0, -1]], 2), _mat([[0], [1]], 1), F(1, 10)) is None  # not nilpotent


def test_a_rotation_is_within_the_stated_distance_of_cos_and_sin() -> None:
    """ẋ = [0 1; −1 0]x: e^{Ac·dt} is the rotation by dt, compared with cos and sin
    enclosed independently at 512 bits."""
    import flint

    A, B, dist = zero_order_hold(_mat([[0, 1], [-1, 0]], 1), _mat([[0], [1]], 1), F(3, 10))
    old = flint.ctx.prec
    flint.ctx.prec = 512
    try:
        x = flint.arb(3) / 10
        exact = [[x.cos(), x.sin()], [-x.sin(), x.cos()]]
        b_exact = [[1 - x.cos()], [x.sin()]]  # ∫₀^dt e^{Ac s} ds · [0; 1]
        for got, want in ((A, exact), (B, b_exact)):
            for r, row in enumerate(got):
                for c, v in enumerate(row):
                    gap = abs(want[r][c] - flint.arb(flint.fmpq(v.numerator, v.denominator)))
                    assert gap.upper() <= flint.arb(flint.fmpq(dist.numerator, dist.denominator)) + flint.arb(10) ** -150
    finally:
        flint.ctx.prec = old
    assert dist <= MAX_DISTANCE


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    st.lists(st.integers(-20, 20), min_size=4, max_size=4),
    st.lists(st.integers(-10, 10), min_size=2, max_size=2),
    st.integers(1, 50),
)
def test_the_hold_agrees_with_scipy_and_its_bound_is_tiny(a: list[int], b: list[int], dt100: int) -> None:
    Ac, Bc, dt = _mat([a[:2], a[2:]], 10), _mat([[b[0]], [b[1]]], 10), F(dt100, 100)
    A, B, dist = zero_order_hold(Ac, Bc, dt)
    Z = np.zeros((3, 3))
    Z[:2, :2] = np.array(Ac, dtype=float)
    Z[:2, 2:] = np.array(Bc, dtype=float)
    E = scipy.linalg.expm(Z * float(dt))
    assert np.allclose(np.array(A, dtype=float), E[:2, :2], rtol=1e-10, atol=1e-12)
    assert np.allclose(np.array(B, dtype=float), E[:2, 2:], rtol=1e-10, atol=1e-12)
    assert dist <= MAX_DISTANCE and all(v.denominator <= 10**32 for r in (*A, *B) for v in r)


@pytest.mark.parametrize(
    ("edit", "field", "words"),
    [
        ("\ndt = 0.1", "\ndt = 0", "agents.dt"),
        ("\ndt = 0.1", "\ndt = -0.1", "agents.dt"),
        ("\ndt = 0.1", "\n", "agents.dt"),
        ("Bc = [[0], [1]]", "Bc = [[0], [1], [2]]", "agents.Bc"),
        ("\ndt = 0.1", "\ndt = 0.1\nA = [[1, 0], [0, 1]]", "agents.A"),
        ("Ac = [[0, 1], [0, 0]]", "Ac = [[0, 500], [-500, 0]]", "agents.Ac"),
    ],
)
def test_hostile_continuous_models_are_refused_by_name(edit: str, field: str, words: str) -> None:
    text = CONTINUOUS.replace(edit, field, 1)
    with pytest.raises(ScenarioError) as err:
        loads_scenario(text)
    assert err.value.field == words


# ----------------------------------------------------------------- the same certificates


def _evidence(r: Any) -> list[tuple[Any, ...]]:
    return [(c.id, c.status, c.margin, json.dumps(c.witness, sort_keys=True)) for c in r.certificates]


@pytest.fixture(scope="module")
def platoons():
    return run_certificates(loads_scenario(PLATOON)), run_certificates(loads_scenario(CONTINUOUS))


def test_the_continuous_platoon_has_the_certificates_of_the_discrete_one(platoons) -> None:
    discrete, continuous = platoons
    assert continuous.scenario.A == discrete.scenario.A and continuous.scenario.B == discrete.scenario.B
    assert _evidence(continuous) == _evidence(discrete)
    b = json.loads(json.dumps(make_bundle(continuous, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert b["scenario"]["agents"] == {"Ac": [["0", "1"], ["0", "0"]], "Bc": [["0"], ["1"]], "dt": "1/10"}
    zoh = b["analysis"]["agents"]["discretised"]
    assert zoh["A"] == [["1", "1/10"], ["0", "1"]] and zoh["distance_bound"] < 1e-30
    assert all(f.ok for f in check_bundle(b))  # the checker discretises again and re-derives everything


_TUBE_DESIGN: dict[str, Any] = dict(u_inf=1, w_inf=0.001, Q=np.eye(2), R=[[1]], epsilon=0.001, horizon=10)
"""The bounds and design the platoon and quadrotor examples share."""


def test_a_python_control_model_gives_the_same_scenario() -> None:
    control = pytest.importorskip("control")
    base = dict(
        graph=[[i, i + 1] for i in range(1, 6)],
        x0=[[0.2, 0.05], [0.1, -0.05], [0.0, 0.0], [-0.1, 0.05], [-0.2, -0.05], [0.0, 0.0]],
        name="platoon_from_control",
        **_TUBE_DESIGN,
    )
    ct = control.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], [[0]])
    s_ct = Scenario.from_arrays(system=ct, dt=0.1, **base).data
    s_hand = Scenario.from_arrays(A=[[1, 0.1], [0, 1]], B=[[0.005], [0.1]], **base).data
    assert (s_ct.A, s_ct.B) == (s_hand.A, s_hand.B) and s_ct.dt == F(1, 10)
    assert s_ct.canonical["agents"]["Ac"] == [["0", "1"], ["0", "0"]]
    dtsys = control.ss([[1, 0.1], [0, 1]], [[0.005], [0.1]], [[1, 0]], [[0]], 0.1)
    s_dt = Scenario.from_arrays(system=dtsys, **base).data
    assert (s_dt.A, s_dt.B, s_dt.dt) == (s_hand.A, s_hand.B, F(1, 10)) and s_dt.discretisation_distance is None
    for kwargs, field in (
        ({"system": ct}, "agents.dt"),  # continuous without a period
        ({"system": dtsys, "dt": 0.2}, "agents.dt"),  # a period that contradicts the model's
        ({"system": ct, "dt": 0.1, "A": [[1]]}, "agents.A"),
        ({"system": "a transfer function", "dt": 0.1}, "agents"),
    ):
        with pytest.raises(ScenarioError) as err:
            Scenario.from_arrays(**{**base, **kwargs})
        assert err.value.field == field


def test_the_report_says_which_model_is_certified(platoons) -> None:
    from reports.html import render_report

    _d, continuous = platoons
    html = render_report(json.loads(json.dumps(make_bundle(continuous, crosscheck=Crosscheck.skipped("t"), command="t"))))
    assert "A_c is nilpotent" in html and "exact sampled model" in html and "A_c" in html


@pytest.mark.parametrize(
    ("example", "Ac", "Bc", "graph"),
    [
        ("quadrotors_altitude", [[0, 1], [0, -0.5]], [[0], [1]], [[1, 2], [2, 3], [3, 4], [1, 4]]),
        ("unicycles_lateral", [[0, 1, 0], [0, 0, 1], [0, 0, -2]], [[0], [0], [2]], [[1, 2], [2, 3], [3, 4]]),
    ],
)
def test_the_continuous_examples_are_the_python_control_models(example: str, Ac: Any, Bc: Any, graph: Any) -> None:
    """examples/quadrotors_altitude.toml (an altitude loop with drag) and
    unicycles_lateral.toml (a unicycle's lateral loop with a steering lag) and control.ss
    of the same plants give the same rounded model, within the stated distance of scipy's
    float exponential."""
    control = pytest.importorskip("control")
    s = loads_scenario(example_text(example))
    n = len(Ac)
    sys_ct = control.ss(Ac, Bc, [[1] + [0] * (n - 1)], [[0]])
    doc = s.canonical
    design = {**_TUBE_DESIGN, "Q": np.eye(n), "w_inf": float(F(doc["bounds"]["w_inf"][0]))}
    t = Scenario.from_arrays(system=sys_ct, dt=0.1, graph=graph, x0=doc["initial"]["x0"], name=example, **design).data
    assert (t.A, t.B) == (s.A, s.B) and s.discretisation_distance is not None
    assert s.discretisation_distance < F(1, 10**30)
    Z = np.zeros((n + 1, n + 1))
    Z[:n, :n], Z[:n, n:] = Ac, Bc
    E = scipy.linalg.expm(Z * 0.1)
    assert np.allclose(np.array(s.A, dtype=float), E[:n, :n], atol=1e-15)
    assert np.allclose(np.array(s.B, dtype=float), E[:n, n:], atol=1e-15)
    assert any(a.denominator > 10**30 for row in s.A for a in row)  # irrational: a rounding, not an exact copy


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (("\ndt = 0.1", "\ndt = 0"), "agents.dt"),
        (("Ac = [[0, 1], [0, 0]]", "Ac = [[0, 1e300], [0, 0]]"), "agents.Ac"),
        (("[network]", "[network]"), None),
    ],
)
def test_the_command_line_refuses_a_bad_model_in_one_line(tmp_path: Any, capsys: Any, edit: Any, field: Any) -> None:
    from certify.cli import main

    if field is None:  # a hostile [network] on the same scenario: a billion failures
        text = CONTINUOUS + "\n[network]\nfailures = 1000000000\n"
        field = "network.failures"
    else:
        text = CONTINUOUS.replace(*edit, 1)
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-sim"]) == 2
    err = capsys.readouterr().err.strip()
    assert field in err and "\n" not in err and "Traceback" not in err


def test_the_report_shows_the_recomputed_model_not_the_analysis(platoons) -> None:
    """The analysis is commentary: a bundle whose analysis claims another model still shows
    the zero-order hold recomputed from Ac, Bc and dt."""
    from reports.html import render_report

    _d, continuous = platoons
    b = json.loads(json.dumps(make_bundle(continuous, crosscheck=Crosscheck.skipped("t"), command="t")))
    b["analysis"]["agents"]["discretised"]["A"] = [["7", "7"], ["7", "7"]]
    b["analysis"]["agents"]["discretised"]["distance_bound"] = 0.5
    html = render_report(b)
    assert "<tr><td>1</td><td>1/10</td></tr><tr><td>0</td><td>1</td></tr>" in html  # the recomputed A
    assert "<td>7</td>" not in html and "0.5 of the exact" not in html
