"""The Python interface: a scenario built from arrays is the scenario of the same TOML,
a bundle from ``certify()`` re-checks, and a bad array is refused naming its field."""

from __future__ import annotations

import json

import networkx as nx
import numpy as np
import pytest

from certify import Bundle, Scenario, certify
from certify.input.examples import example_text
from certify.trusted.core.errors import ScenarioError

OSC = dict(
    A=np.array([[0.0, 1.0], [-1.0, 0.0]]),
    B=np.array([[0.5], [0.5]]),
    u_inf=0.1,
    w_inf=0.003,
    Q=np.diag([2.0, 1.0]),
    R=[[1.0]],
    epsilon=0.001,
    horizon=10,
    x0=np.array([[-0.08, 0.11], [0.12, -0.08], [-0.09, -0.14], [-0.12, 0.04]]),
)


def _core(canonical: dict) -> dict:
    out = json.loads(json.dumps(canonical))
    for k in ("name", "description", "simulation"):
        out.pop(k, None)
    out["graph"] = {k: v for k, v in out["graph"].items() if k in ("agents", "edges", "weights")}
    return out


@pytest.mark.parametrize(
    "graph",
    [nx.path_graph(4), [[1, 2], [2, 3], [3, 4]], np.array([[1, -1, 0, 0], [-1, 2, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]])],
)
def test_arrays_give_the_scenario_of_the_toml_file(graph):
    """Floats become the exact rationals of their decimal text, as in a TOML file, and
    every graph form gives the same canonical edge list."""
    s = Scenario.from_arrays(graph=graph, name="oscillators", **OSC)
    toml = Scenario.from_toml(example_text("oscillators"))
    assert _core(s.data.canonical) == _core(toml.data.canonical)


def test_networkx_nodes_become_agents_in_node_order_and_weights_are_kept():
    """Agent i is the i-th node of graph.nodes, the order nx.laplacian_matrix uses too."""
    g = nx.Graph()
    g.add_edge("b", "a", weight=0.5)
    g.add_edge("b", "c")
    s = Scenario.from_arrays(graph=g, **{**OSC, "x0": OSC["x0"][:3]})
    assert s.data.graph.edges == ((0, 1), (0, 2))  # b = agent 1, a = agent 2, c = agent 3
    assert [str(w) for w in s.data.graph.weights] == ["1/2", "1"]
    lap = nx.laplacian_matrix(g).toarray()
    exact = np.array([[float(v) for v in row] for row in s.data.laplacian])
    assert np.array_equal(lap, exact)


def test_a_bad_array_is_refused_naming_its_field():
    with pytest.raises(ScenarioError, match="agents.B"):
        Scenario.from_arrays(graph=nx.path_graph(4), **{**OSC, "B": np.ones((3, 1))})
    with pytest.raises(ScenarioError, match="initial.x0"):
        Scenario.from_arrays(graph=nx.path_graph(4), **{**OSC, "x0": OSC["x0"][:2]})


def test_certify_returns_a_bundle_that_checks_and_catches_an_edit(tmp_path):
    s = Scenario.from_arrays(graph=nx.path_graph(4), name="osc_api", **OSC)
    b = certify(s, simulate=False)
    assert b.verdict == "CERTIFIED" and b.check()
    assert b["gain.riccati"]["status"] == "PASS"
    html = b._repr_html_()
    assert "gain.riccati" in html and "CERTIFIED" in html
    path = b.save(tmp_path / "certificate.json")
    again = Bundle.load(path)
    assert again.check() and again.verdict == b.verdict
    assert b.report(tmp_path / "r.html").read_text().count("CERTIFIED") >= 1
    forged = Bundle(json.loads(b.to_json()))
    forged.data["certificates"][-1]["status"] = "FAIL"
    assert not forged.check()


def test_numpy_scalars_and_vectors_as_bounds():
    s = Scenario.from_arrays(graph=nx.path_graph(4), **{**OSC, "u_inf": np.float64(0.1), "w_inf": np.array([0.003, 0.003])})
    t = Scenario.from_arrays(graph=nx.path_graph(4), **OSC)
    assert s.data.u_h == t.data.u_h and s.data.w_h == t.data.w_h


def _file_fields(example: str) -> tuple[dict, dict]:
    """Every field of an example's scenario file, flattened into from_arrays' arguments."""
    import tomllib

    doc = tomllib.loads(example_text(example))
    out = {
        "name": doc["name"],
        "protocol": doc["protocol"],
        "graph": doc["graph"].get("edges"),
    }
    for section in ("agents", "bounds", "design", "mpc", "dmpc", "simulation", "network"):
        for key, value in (doc.get(section) or {}).items():
            out[key] = np.array(value) if isinstance(value, list) and key not in ("relative_pairs", "topologies") else value
    out["x0"] = np.array(doc["initial"]["x0"])
    return out, doc


@pytest.mark.parametrize("example", ["dmpc5_designed_spacing", "platoon6_spacing_continuous", "oscillators_switching"])
def test_from_arrays_takes_every_field_of_the_file_format(example: str) -> None:
    """The state bounds, the continuous-time model, [network] and the corrected variant's
    keys were a raw TypeError; every key of a file's sections is an argument, from one
    table shared with the reader."""
    fields, doc = _file_fields(example)
    if fields["graph"] is None:  # a generated family: the same graph as its edge list
        fields["graph"] = _canonical(Scenario.from_toml(example_text(example)))["graph"]["edges"]
    s = Scenario.from_arrays(**fields)
    toml = Scenario.from_toml(example_text(example))
    assert _core(_canonical(s)) == _core(_canonical(toml))


def _canonical(s: Scenario) -> dict:
    """The canonical form (of the placeholder, for a scenario whose design is still to run)."""
    data = s.data
    return data.canonical if hasattr(data, "canonical") else data.placeholder.canonical


def test_from_arrays_takes_numpy_scalars_and_explicit_pairs() -> None:
    s = Scenario.from_arrays(
        graph=nx.path_graph(4),
        **{**OSC, "horizon": np.int64(10), "epsilon": np.float32(0.5)},
        relative_inf=np.array([0.5, 0.5]),
        relative_pairs=[[1, 3], [2, 4]],
    )
    assert s.data.horizon == 10 and s.data.state_pairs == ((0, 2), (1, 3))


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        ({"A": np.array([[1j, 0], [0, 1]])}, "agents.A[0][0]", "complex"),
        ({"A": np.zeros((2, 2, 2))}, "agents.A", ""),
        ({"horizon": np.float64(2.5)}, "mpc.horizon", "integer"),
        ({"relative_infinity": 1}, "relative_infinity", "unknown argument"),
        ({"u_inf": object()}, "bounds.u_inf", "expected a number"),
        ({"network": [1, 2]}, "network", "mapping"),
        ({"failures": 1.5}, "network.failures", ""),
    ],
)
def test_from_arrays_refuses_bad_arguments_by_name(change: dict, field: str, words: str) -> None:
    with pytest.raises(ScenarioError) as err:
        Scenario.from_arrays(graph=nx.path_graph(4), **{**OSC, **change})
    assert err.value.field.startswith(field) and words in err.value.message
