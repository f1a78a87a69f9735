"""Scenario files (docs/theory.md §11): every shipped example loads; malformed input is one clear
ScenarioError naming the field (exit 2 on the command line, no traceback)."""

import subprocess
import sys
from fractions import Fraction

import pytest

from certify.design import design
from certify.input.examples import example_names, example_text
from certify.input.scenario import loads_scenario, scenario_from_dict
from certify.trusted.core.errors import ScenarioError

BASE = example_text("oscillators")


def _edit(old: str, new: str, text: str = BASE) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def test_every_example_loads_and_round_trips():
    for name in example_names():
        s = design(loads_scenario(example_text(name)))
        assert s.name == name
        again = scenario_from_dict(s.canonical)
        assert again.canonical == s.canonical and again.sha256 == s.sha256


def test_numbers_are_exact():
    s = loads_scenario(BASE)
    assert s.B[0][0] == Fraction(1, 2)
    assert s.u_h[0] == Fraction(1, 10)  # the decimal text 0.1, not the binary float
    assert s.w_h[0] == Fraction(3, 1000)
    s2 = loads_scenario(_edit("u_inf = 0.1", 'u_inf = "1/10"'))
    assert s2.sha256 == s.sha256


def test_graph_forms_agree():
    lap = loads_scenario(BASE).laplacian
    edges = loads_scenario(
        _edit(
            "laplacian = [[1, -1, 0, 0], [-1, 2, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]]",
            "edges = [[1, 2], [2, 3], [3, 4]]",
        )
    ).laplacian
    fam = loads_scenario(
        _edit(
            "laplacian = [[1, -1, 0, 0], [-1, 2, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]]",
            'family = "path"\nagents = 4',
        )
    ).laplacian
    assert lap == edges == fam


LAP = "laplacian = [[1, -1, 0, 0], [-1, 2, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]]"

MALFORMED = [
    ("toml syntax", _edit("horizon = 10", "horizon = = 10"), "TOML: syntax error"),
    ("unknown top key", BASE + '\ncolour = "red"\n', "colour: unknown key"),
    ("unknown section key", _edit("horizon = 10", "horizon = 10\nhorizn = 3"), "mpc.horizn: unknown key"),
    ("missing section", _edit("[mpc]\nhorizon = 10\n", ""), r"\[mpc\]: missing section"),
    ("unsafe name", _edit('name = "oscillators"', 'name = "../etc"'), "name: '../etc' is not a safe name"),
    ("name with space", _edit('name = "oscillators"', 'name = "a b"'), "name: 'a b' is not a safe name"),
    (
        "A not square",
        _edit("A = [[0, 1], [-1, 0]]", "A = [[0, 1, 0], [-1, 0, 0]]"),
        "agents.A: must be square",
    ),
    (
        "B rows",
        _edit("B = [[0.5], [0.5]]", "B = [[0.5], [0.5], [1]]"),
        "agents.B: has 3 rows; A is 2×2, so B needs 2",
    ),
    (
        "ragged A",
        _edit("A = [[0, 1], [-1, 0]]", "A = [[0, 1], [-1]]"),
        "agents.A: rows have different lengths",
    ),
    (
        "nan entry",
        _edit("A = [[0, 1], [-1, 0]]", "A = [[0, nan], [-1, 0]]"),
        r"agents.A\[0\]\[1\]: expected a finite number",
    ),
    ("inf bound", _edit("u_inf = 0.1", "u_inf = inf"), "bounds.u_inf: expected a finite number"),
    ("non-numeric string", _edit("u_inf = 0.1", 'u_inf = "tiny"'), "bounds.u_inf: expected a number"),
    (
        "boolean number",
        _edit("u_inf = 0.1", "u_inf = true"),
        "bounds.u_inf: expected a number, got the boolean",
    ),
    ("zero bound", _edit("u_inf = 0.1", "u_inf = 0"), "bounds.u_inf: must be positive"),
    ("negative w", _edit("w_inf = 0.003", "w_inf = -0.003"), "bounds.w_inf: must be positive"),
    ("u list length", _edit("u_inf = 0.1", "u_inf = [0.1, 0.2]"), "bounds.u_inf: expected 1 entries"),
    ("missing w for tube", _edit("w_inf = 0.003\n", ""), "bounds.w_inf: missing"),
    (
        "asymmetric laplacian",
        _edit(LAP, "laplacian = [[1, -1, 0, 0], [0, 1, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]]"),
        "graph.laplacian: must be symmetric",
    ),
    (
        "row sum",
        _edit(LAP, "laplacian = [[2, -1, 0, 0], [-1, 2, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]]"),
        "graph.laplacian: row 0 sums to 1",
    ),
    (
        "positive off-diagonal",
        _edit(LAP, "laplacian = [[0, 1, -1, 0], [1, -2, 1, 0], [-1, 1, 1, -1], [0, 0, -1, 1]]"),
        "graph.laplacian: off-diagonal entry",
    ),
    ("self loop", _edit(LAP, "edges = [[1, 2], [2, 2], [3, 4]]"), r"graph.edges\[1\]: self loop at agent 2"),
    (
        "zero-based edge",
        _edit(LAP, "edges = [[0, 1], [1, 2], [2, 3]]"),
        r"graph.edges\[0\]: agent indices are 1-based",
    ),
    (
        "edge beyond agents",
        _edit(LAP, "edges = [[1, 2], [2, 5]]\nagents = 4"),
        "graph.edges: names agent 5 but graph.agents = 4",
    ),
    (
        "duplicate edge",
        _edit(LAP, "edges = [[1, 2], [2, 1], [3, 4]]"),
        r"graph.edges\[1\]: edge \[1, 2\] is listed twice",
    ),
    (
        "two graph forms",
        _edit(LAP, LAP + '\nfamily = "path"'),
        "graph: give exactly one of laplacian, edges or family",
    ),
    ("unknown family", _edit(LAP, 'family = "hypercube"\nagents = 4'), "graph.family: unknown family"),
    ("family without agents", _edit(LAP, 'family = "cycle"'), "graph.agents: required"),
    ("horizon zero", _edit("horizon = 10", "horizon = 0"), "mpc.horizon: must be an integer ≥ 1"),
    ("horizon float", _edit("horizon = 10", "horizon = 10.5"), "mpc.horizon: expected an integer"),
    ("horizon 10.0", _edit("horizon = 10", "horizon = 10.0"), "mpc.horizon: expected an integer"),
    (
        "x0 rows",
        _edit("x0 = [[-0.08, 0.11], [0.12, -0.08], [-0.09, -0.14], [-0.12, 0.04]]", "x0 = [[-0.08, 0.11]]"),
        "initial.x0: has 1 rows; the graph has 4 agents",
    ),
    (
        "x0 width",
        _edit("x0 = [[-0.08, 0.11], [0.12, -0.08], [-0.09, -0.14], [-0.12, 0.04]]", "x0 = [[1], [2], [3], [4]]"),
        "initial.x0: rows have 1 entries; the state dimension is 2",
    ),
    ("K shape", _edit("epsilon = 0.001", "K = [[1, 2, 3]]"), "design.K: is 1×3"),
    (
        "epsilon and K",
        _edit("epsilon = 0.001", "epsilon = 0.001\nK = [[1, 2]]"),
        "design: give epsilon .* or K",
    ),
    ("Q not symmetric", _edit("Q = [[2, 0], [0, 1]]", "Q = [[2, 1], [0, 1]]"), "design.Q: must be symmetric"),
    (
        "Q indefinite",
        _edit("Q = [[2, 0], [0, 1]]", "Q = [[1, 2], [2, 1]]"),
        "design.Q: must be positive semidefinite",
    ),
    ("R not PD", _edit("R = [[1]]", "R = [[0]]"), "design.R: must be positive definite"),
    ("R shape", _edit("R = [[1]]", "R = [[1, 0], [0, 1]]"), "design.R: is 2×2"),
    ("missing Q", _edit("Q = [[2, 0], [0, 1]]\n", ""), "design.Q: missing"),
    ("neither epsilon nor K", _edit("epsilon = 0.001\n", ""), "design.epsilon: missing"),
    (
        "P not symmetric",
        _edit("epsilon = 0.001", "K = [[1, 2]]\nP = [[1, 2], [3, 4]]"),
        "design.P: must be symmetric",
    ),
    ("bad protocol", _edit('protocol = "tube"', 'protocol = "mpc"'), "protocol: expected"),
    (
        "dmpc without section",
        _edit('protocol = "tube"', 'protocol = "dmpc"')
        .replace("w_inf = 0.003\n", "")
        .replace("epsilon = 0.001", "K = [[1, 2]]"),
        r"\[dmpc\]: missing section",
    ),
    (
        "dmpc section on tube",
        BASE + "\n[dmpc]\nS2 = [[1, 0], [0, 1]]\nbeta_s = 1\ndelta = 1\n",
        r"\[dmpc\]: only allowed",
    ),
    (
        "unknown disturbance",
        _edit('disturbances = ["random", "vertex", "adversarial"]', 'disturbances = ["gaussian"]'),
        r"simulation.disturbances\[0\]: unknown family",
    ),
    ("negative seed", _edit("seed = 0", "seed = -1"), "simulation.seed: must be an integer ≥ 0"),
    (
        "u_H columns",
        _edit("u_inf = 0.1", "u_H = [[1, 0], [-1, 0]]\nu_h = [1, 1]"),
        "bounds.u_H: has 2 columns",
    ),
    (
        "u_h not positive",
        _edit("u_inf = 0.1", "u_H = [[1], [-1]]\nu_h = [1, 0]"),
        r"bounds.u_h\[1\]: must be positive",
    ),
    (
        "section not a table",
        _edit("[mpc]\nhorizon = 10\n", "").replace('protocol = "tube"', 'protocol = "tube"\nmpc = 3'),
        "mpc: expected a table",
    ),
    ("audit value", _edit('protocol = "tube"', 'protocol = "tube"\naudit = "yes"'), "audit: expected"),
]


@pytest.mark.parametrize("label, text, message", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_scenarios_name_the_field(label, text, message):
    with pytest.raises(ScenarioError, match=message):
        loads_scenario(text)


def test_enough_malformed_cases():
    assert len(MALFORMED) >= 25


def test_cli_reports_bad_input_in_one_line_with_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(_edit("B = [[0.5], [0.5]]", "B = [[0.5], [0.5], [1]]"))
    proc = subprocess.run(
        [sys.executable, "-m", "certify.cli", "run", str(bad), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert lines == ["certify: error: agents.B: has 3 rows; A is 2×2, so B needs 2"]


def test_cli_missing_file_is_exit_2(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "certify.cli", "run", str(tmp_path / "nope.toml")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "no such file" in proc.stderr and "Traceback" not in proc.stderr
