"""A hostile user's corpus: every file ends in one clear answer, never a traceback or a hang.

Each case writes one file (a scenario, a grid or a bundle) and runs the real command line
in a fresh interpreter under a time limit.  The answer must be the stated exit code —
2 with one message naming the field for bad input, 1 for a valid scenario that fails a
check or a bundle that fails the check — with no traceback anywhere in the output.
"""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from certify.input.examples import example_text
from certify.results import Crosscheck

OSC = example_text("oscillators")
DMPC = example_text("dmpc5")
LAP4 = "laplacian = [[1, -1, 0, 0], [-1, 2, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]]"
X0 = "x0 = [[-0.08, 0.11], [0.12, -0.08], [-0.09, -0.14], [-0.12, 0.04]]"
TIMEOUT = 60


@dataclass(frozen=True)
class Case:
    """One hostile file: its content, the command, the exit code and a message fragment."""

    name: str
    content: bytes | str
    code: int
    message: str = ""
    command: str = "run"  # run | check | sweep | fuzz-args
    args: tuple[str, ...] = ()


def _osc(old: str, new: str) -> str:
    assert old in OSC, old
    return OSC.replace(old, new, 1)


def _dm(old: str, new: str) -> str:
    assert old in DMPC, old
    return DMPC.replace(old, new, 1)


def _graph(line: str, x0_rows: int | None = None) -> str:
    text = _osc(LAP4, line)
    if x0_rows is not None:
        text = text.replace(X0, "x0 = [" + ", ".join(["[0, 0]"] * x0_rows) + "]")
    return text


def _nested(depth: int, kind: str = "array") -> str:
    if kind == "array":
        return _osc("A = [[0, 1], [-1, 0]]", "A = " + "[" * depth + "1" + "]" * depth)
    return _osc("A = [[0, 1], [-1, 0]]", "A = [[0, 1], [-1, 0]]\nX = " + "{a = " * depth + "1" + "}" * depth)


SCENARIOS = [
    # ---------------------------------------------------------------- numbers
    Case("A-1e400", _osc("A = [[0, 1], [-1, 0]]", "A = [[0, 1e400], [-1, 0]]"), 2, "agents.A[0][1]"),
    Case("A-1e31", _osc("A = [[0, 1], [-1, 0]]", "A = [[0, 1e31], [-1, 0]]"), 2, "agents.A[0][1]"),
    Case("A-1e-31", _osc("A = [[0, 1], [-1, 0]]", "A = [[0, 1e-31], [-1, 0]]"), 2, "agents.A[0][1]"),
    Case("u_inf-1e400", _osc("u_inf = 0.1", "u_inf = 1e400"), 2, "bounds.u_inf"),
    Case("x0-1e400", _osc(X0, X0.replace("-0.08", "1e400", 1)), 2, "initial.x0[0][0]"),
    Case("int-5000-digits", _osc("u_inf = 0.1", "u_inf = " + "9" * 5000), 2, "bounds.u_inf"),
    Case("int-60000-digits", _osc("u_inf = 0.1", "u_inf = " + "9" * 60000), 2, "TOML line 14"),
    Case("w_inf-tiny-exponent", _osc("w_inf = 0.003", "w_inf = 1e-999999999"), 2, "bounds.w_inf"),
    Case("w_inf-string-exponent", _osc("w_inf = 0.003", 'w_inf = "1e999999999"'), 2, "bounds.w_inf"),
    Case("w_inf-nan", _osc("w_inf = 0.003", "w_inf = nan"), 2, "bounds.w_inf"),
    Case("w_inf-inf", _osc("w_inf = 0.003", "w_inf = inf"), 2, "bounds.w_inf"),
    Case("w_inf-string-nan", _osc("w_inf = 0.003", 'w_inf = "NaN"'), 2, "bounds.w_inf"),
    Case("w_inf-zero-denominator", _osc("w_inf = 0.003", 'w_inf = "1/0"'), 2, "bounds.w_inf"),
    Case("w_inf-hex", _osc("w_inf = 0.003", 'w_inf = "0x10"'), 2, "bounds.w_inf"),
    Case("w_inf-words", _osc("w_inf = 0.003", 'w_inf = "three"'), 2, "bounds.w_inf"),
    Case("w_inf-bool", _osc("w_inf = 0.003", "w_inf = true"), 2, "bounds.w_inf"),
    Case("w_inf-negative", _osc("w_inf = 0.003", "w_inf = -0.003"), 2, "bounds.w_inf"),
    Case("w_inf-zero", _osc("w_inf = 0.003", "w_inf = 0"), 2, "bounds.w_inf"),
    Case("u_inf-300-chars", _osc("u_inf = 0.1", 'u_inf = "0.' + "1" * 300 + '"'), 2, "bounds.u_inf"),
    Case("u_inf-ratio-ratio", _osc("u_inf = 0.1", 'u_inf = "1/3/4"'), 2, "bounds.u_inf"),
    Case("u_inf-date", _osc("u_inf = 0.1", "u_inf = 1979-05-27"), 2, "bounds.u_inf"),
    Case("u_inf-list-wrong-length", _osc("u_inf = 0.1", "u_inf = [0.1, 0.2]"), 2, "bounds.u_inf"),
    Case("epsilon-negative", _osc("epsilon = 0.001", "epsilon = -1"), 2, "design.epsilon"),
    # ---------------------------------------------------------------- shapes
    Case("A-not-square", _osc("A = [[0, 1], [-1, 0]]", "A = [[0, 1, 0], [-1, 0, 0]]"), 2, "agents.A"),
    Case("A-empty", _osc("A = [[0, 1], [-1, 0]]", "A = []"), 2, "agents.A"),
    Case("A-ragged", _osc("A = [[0, 1], [-1, 0]]", "A = [[0, 1], [-1]]"), 2, "agents.A"),
    Case("A-a-table", _osc("A = [[0, 1], [-1, 0]]", "A = {x = 1}"), 2, "agents.A"),
    Case("A-strings", _osc("A = [[0, 1], [-1, 0]]", 'A = [["a", "b"], ["c", "d"]]'), 2, "agents.A[0][0]"),
    Case(
        "A-31x31",
        _osc("A = [[0, 1], [-1, 0]]", "A = [" + ", ".join(["[" + ", ".join(["0"] * 31) + "]"] * 31) + "]"),
        2,
        "agents.A",
    ),
    Case("B-wrong-rows", _osc("B = [[0.5], [0.5]]", "B = [[0.5]]"), 2, "agents.B"),
    Case("K-wrong-shape", _osc("epsilon = 0.001", "K = [[1, 2, 3]]"), 2, "design.K"),
    Case("Q-asymmetric", _osc("Q = [[2, 0], [0, 1]]", "Q = [[2, 1], [0, 1]]"), 2, "design.Q"),
    Case("Q-negative", _osc("Q = [[2, 0], [0, 1]]", "Q = [[-2, 0], [0, 1]]"), 2, "design.Q"),
    Case("R-zero", _osc("R = [[1]]", "R = [[0]]"), 2, "design.R"),
    Case("x0-wrong-rows", _osc(X0, "x0 = [[0, 0]]"), 2, "initial.x0"),
    Case("x0-wrong-cols", _osc(X0, "x0 = [[0], [0], [0], [0]]"), 2, "initial.x0"),
    Case("u_H-no-constraint", _osc("u_inf = 0.1", "u_H = [[0]]\nu_h = [1]"), 2, "bounds.u_H[0]"),
    Case("u_H-one-sided", _osc("u_inf = 0.1", "u_H = [[1]]\nu_h = [0.1]"), 2, "bounds.u_H"),
    Case("w_H-unbounded", _osc("w_inf = 0.003", "w_H = [[1, 0], [-1, 0], [0, 1]]\nw_h = [1, 1, 1]"), 2, "bounds.w_H"),
    Case("w_H-wrong-columns", _osc("w_inf = 0.003", "w_H = [[1]]\nw_h = [1]"), 2, "bounds.w_H"),
    Case(
        "w_h-wrong-length", _osc("w_inf = 0.003", "w_H = [[1, 0], [-1, 0], [0, 1], [0, -1]]\nw_h = [1, 1]"), 2, "bounds.w_h"
    ),
    Case(
        "w_h-zero", _osc("w_inf = 0.003", "w_H = [[1, 0], [-1, 0], [0, 1], [0, -1]]\nw_h = [1, 0, 1, 1]"), 2, "bounds.w_h[1]"
    ),
    Case(
        "u_H-65-rows",
        _osc("u_inf = 0.1", "u_H = [" + ", ".join(["[1]", "[-1]"] * 33) + "]\nu_h = [" + ", ".join(["1"] * 66) + "]"),
        2,
        "bounds.u_H",
    ),
    Case("u_inf-and-u_H", _osc("u_inf = 0.1", "u_inf = 0.1\nu_H = [[1], [-1]]\nu_h = [1, 1]"), 2, "bounds.u_inf"),
    # ---------------------------------------------------------------- graphs
    Case("zero-laplacian", _graph("laplacian = [[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]"), 1),
    Case("edge-to-agent-100000", _graph("edges = [[1, 100000]]"), 2, "initial.x0"),
    Case("edge-to-agent-100001", _graph("edges = [[1, 100001]]"), 2, "graph.edges[0]"),
    Case("path-1e9", _graph('family = "path"\nagents = 1000000000'), 2, "graph.agents"),
    Case("complete-1e5", _graph('family = "complete"\nagents = 100000'), 2, "graph.agents"),
    Case("grid-1000x1000", _graph('family = "grid"\nagents = [1000, 1000]'), 2, "graph.agents"),
    Case("cycle-2", _graph('family = "cycle"\nagents = 2'), 2, "graph.agents"),
    Case("star-1", _graph('family = "star"\nagents = 1'), 2, "graph.agents"),
    Case("family-unknown", _graph('family = "hypercube"\nagents = 4'), 2, "graph.family"),
    Case("family-and-edges", _graph('family = "path"\nagents = 4\nedges = [[1, 2]]'), 2, "graph"),
    Case("family-agents-string", _graph('family = "path"\nagents = "4"'), 2, "graph.agents"),
    Case("regular-odd", _graph('family = "random_regular"\nagents = 5\ndegree = 3'), 2, "graph.degree"),
    Case("regular-degree-too-big", _graph('family = "random_regular"\nagents = 4\ndegree = 4'), 2, "graph.degree"),
    Case("erdos-p-zero", _graph('family = "erdos_renyi"\nagents = 4\nprobability = 0'), 2, "graph.probability"),
    Case("erdos-p-above-1", _graph('family = "erdos_renyi"\nagents = 4\nprobability = 2'), 2, "graph.probability"),
    Case("generated-from-by-hand", _graph('family = "path"\nagents = 4\ngenerated_from = {family = "x"}'), 2, "graph"),
    Case("edges-self-loop", _graph("edges = [[1, 1], [1, 2], [2, 3], [3, 4]]"), 2, "graph.edges[0]"),
    Case("edges-duplicate", _graph("edges = [[1, 2], [2, 1], [2, 3], [3, 4]]"), 2, "graph.edges[1]"),
    Case("edges-zero-based", _graph("edges = [[0, 1], [1, 2], [2, 3]]"), 2, "graph.edges[0]"),
    Case("edges-float", _graph("edges = [[1.0, 2], [2, 3], [3, 4]]"), 2, "graph.edges[0]"),
    Case("edges-triple", _graph("edges = [[1, 2, 3]]"), 2, "graph.edges[0]"),
    Case("edges-empty", _graph("edges = []"), 2, "graph.edges"),
    Case("weights-wrong-length", _graph("edges = [[1, 2], [2, 3], [3, 4]]\nweights = [1, 2]"), 2, "graph.weights"),
    Case("weights-negative", _graph("edges = [[1, 2], [2, 3], [3, 4]]\nweights = [1, -2, 1]"), 2, "graph.weights[1]"),
    Case(
        "laplacian-asymmetric",
        _graph("laplacian = [[1, -1, 0, 0], [0, 1, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]]"),
        2,
        "graph.laplacian",
    ),
    Case(
        "laplacian-positive-offdiag",
        _graph("laplacian = [[0, 1, -1, 0], [1, -2, 1, 0], [-1, 1, 1, -1], [0, 0, -1, 1]]"),
        2,
        "graph.laplacian",
    ),
    Case("laplacian-1001", _graph("laplacian = [" + ", ".join(["[0]"] * 1001) + "]"), 2, "graph.laplacian"),
    Case("two-graph-forms", _graph(LAP4 + "\nedges = [[1, 2]]"), 2, "graph"),
    Case("no-graph-form", _graph("agents = 4"), 2, "graph"),
    Case("tube-too-many-states", _graph('family = "path"\nagents = 300', x0_rows=300), 2, "graph"),
    Case(
        "dmpc-weighted",
        _dm("laplacian = [[2, -1, 0, -1, 0],", "laplacian = [[3, -2, 0, -1, 0],").replace(
            "[-1, 2, -1, 0, 0],", "[-2, 3, -1, 0, 0],", 1
        ),
        2,
        "graph",
    ),
    # ---------------------------------------------------------------- nesting
    Case("array-nested-5000", _nested(5000), 2, "TOML"),
    Case("table-nested-5000", _nested(5000, "table"), 2, "TOML"),
    Case("array-nested-40", _nested(40), 2, ""),
    # ---------------------------------------------------------------- sizes
    Case("horizon-1e9", _osc("horizon = 10", "horizon = 1000000000"), 2, "mpc.horizon"),
    Case("horizon-2-70", _osc("horizon = 10", "horizon = 1180591620717411303424"), 2, "mpc.horizon"),
    Case("horizon-string-1e9", _osc("horizon = 10", 'horizon = "1e9"'), 2, "mpc.horizon"),
    Case("horizon-float", _osc("horizon = 10", "horizon = 10.0"), 2, "mpc.horizon"),
    Case("horizon-zero", _osc("horizon = 10", "horizon = 0"), 2, "mpc.horizon"),
    Case("horizon-negative", _osc("horizon = 10", "horizon = -3"), 2, "mpc.horizon"),
    Case("horizon-1000-tube", _osc("horizon = 10", "horizon = 1000"), 2, "mpc.horizon"),
    Case("horizon-1000-dmpc", _dm("horizon = 10", "horizon = 1000"), 2, "mpc.horizon"),
    Case("steps-1e9", _osc("steps = 60", "steps = 1000000000"), 2, "simulation.steps"),
    Case("steps-zero", _osc("steps = 60", "steps = 0"), 2, "simulation.steps"),
    Case("seed-negative", _osc("seed = 0", "seed = -1"), 2, "simulation.seed"),
    Case("seed-huge", _osc("seed = 0", "seed = 1180591620717411303424"), 2, "simulation.seed"),
    Case(
        "description-20000",
        _osc('description = "Chapter 2', 'description = "' + "x" * 20000 + " Chapter 2"),
        2,
        "description",
    ),
    Case(
        "disturbance-unknown",
        _osc('disturbances = ["random", "vertex", "adversarial"]', 'disturbances = ["gaussian"]'),
        2,
        "simulation.disturbances[0]",
    ),
    Case(
        "disturbance-twice",
        _osc('disturbances = ["random", "vertex", "adversarial"]', 'disturbances = ["random", "random"]'),
        2,
        "simulation.disturbances",
    ),
    # ---------------------------------------------------------------- encodings
    Case("binary", bytes(range(256)) * 8, 2, "UTF-8"),
    Case("utf16", OSC.encode("utf-16"), 2, ""),
    Case("latin1", OSC.replace("Chapter 2 example", "Kapitel ä").encode("latin-1"), 2, "UTF-8"),
    Case("nul-bytes", OSC.replace("name =", "\x00name ="), 2, "TOML"),
    Case("empty-file", "", 2, "name"),
    Case("utf8-bom-is-accepted", "\ufeff" + OSC, 0),
    Case("not-toml", "this is : not toml {", 2, "TOML"),
    Case("toml-array-root", "[[x]]\na = 1\n", 2, ""),
    # ---------------------------------------------------------------- names and keys
    Case("name-newline", _osc('name = "oscillators"', 'name = "osc\\n"'), 2, "name"),
    Case("name-empty", _osc('name = "oscillators"', 'name = ""'), 2, "name"),
    Case("name-dotdot", _osc('name = "oscillators"', 'name = ".."'), 2, "name"),
    Case("name-slash", _osc('name = "oscillators"', 'name = "../etc"'), 2, "name"),
    Case("name-101", _osc('name = "oscillators"', 'name = "' + "a" * 101 + '"'), 2, "name"),
    Case("name-unicode", _osc('name = "oscillators"', 'name = "osç"'), 2, "name"),
    Case("name-number", _osc('name = "oscillators"', "name = 5"), 2, "name"),
    Case("name-missing", _osc('name = "oscillators"\n', ""), 2, "name"),
    Case("unknown-top-key", _osc('protocol = "tube"', 'protocol = "tube"\ncolour = "red"'), 2, "colour"),
    Case("unknown-section-key", _osc("horizon = 10", "horizon = 10\nterminal_kind = 3"), 2, "mpc.terminal_kind"),
    Case("dmpc-section-in-tube", _osc("[simulation]", "[dmpc]\nbeta_s = 1\n\n[simulation]"), 2, "dmpc"),
    Case("protocol-unknown", _osc('protocol = "tube"', 'protocol = "flood"'), 2, "protocol"),
    Case("audit-unknown", _osc('protocol = "tube"', 'protocol = "tube"\naudit = "yes"'), 2, "audit"),
    Case("section-missing", _osc("[mpc]\nhorizon = 10\n", ""), 2, "mpc"),
    Case("section-not-table", _osc("[mpc]\nhorizon = 10\n", "mpc = 3\n"), 2, "mpc"),
    Case("dmpc-w_inf", _dm("u_inf = 0.3", "u_inf = 0.3\nw_inf = 0.1"), 2, "bounds.w_inf"),
    Case("dmpc-S2-missing", _dm("S2 = ", "S3 = "), 2, "dmpc"),
    Case("dmpc-delta-wrong-length", _dm("delta = 0.3", "delta = [0.3, 0.3]"), 2, "dmpc.delta"),
    Case("dmpc-beta-negative", _dm("beta_s = 13.9", "beta_s = -13.9"), 2, "dmpc.beta_s"),
    Case(
        "dmpc-no-K",
        _dm(
            "K = [[0.1258",
            "Q = [[1, 0, 0, 0, 0], [0, 1, 0, 0, 0], [0, 0, 1, 0, 0], [0, 0, 0, 1, 0], [0, 0, 0, 0, 1]]\n"
            "R = [[1, 0], [0, 1]]\nepsilon = 0.001\nX = [[0.1258",
        ),
        2,
        "design",
    ),
    # ---------------------------------------------------------------- relative pairs listed
    Case(
        "pairs-huge-agent",
        _osc("w_inf = 0.003", "w_inf = 0.003\nrelative_inf = 1\nrelative_pairs = [[1, 1e400]]"),
        2,
        "bounds.relative_pairs[0]",
    ),
    Case(
        "pairs-nested",
        _osc("w_inf = 0.003", "w_inf = 0.003\nrelative_inf = 1\nrelative_pairs = [[[1, 2]]]"),
        2,
        "bounds.relative_pairs[0]",
    ),
    Case(
        "pairs-empty",
        _osc("w_inf = 0.003", "w_inf = 0.003\nrelative_inf = 1\nrelative_pairs = []"),
        2,
        "bounds.relative_pairs",
    ),
    Case(
        "pairs-self",
        _osc("w_inf = 0.003", "w_inf = 0.003\nrelative_inf = 1\nrelative_pairs = [[3, 3]]"),
        2,
        "bounds.relative_pairs[0]",
    ),
    Case(
        "pairs-without-bound", _osc("w_inf = 0.003", "w_inf = 0.003\nrelative_pairs = [[1, 2]]"), 2, "bounds.relative_pairs"
    ),
    Case(
        "pairs-a-table",
        _osc("w_inf = 0.003", "w_inf = 0.003\nrelative_inf = 1\nrelative_pairs = {a = 1}"),
        2,
        "bounds.relative_pairs",
    ),
]


def _bundle_text(mutate: object = None) -> str:
    """The oscillators' bundle (no simulation), optionally mutated and resealed."""
    from certify.bundle import make_bundle
    from certify.input.scenario import loads_scenario
    from certify.pipeline import run_certificates
    from certify.trusted.core.jsonio import certificates_sha256

    b = make_bundle(run_certificates(loads_scenario(OSC)), crosscheck=Crosscheck.skipped("test"), command="certify run osc")
    if callable(mutate):
        mutate(b)
        b["certificates_sha256"] = certificates_sha256(b["certificates"])
    return json.dumps(b)


def _cert(b: dict, ident: str) -> dict:
    return next(c for c in b["certificates"] if c["id"] == ident)


def _set(ident: str, path: tuple, value: object):
    def f(b: dict) -> None:
        node = _cert(b, ident)
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value

    return f


BUNDLES = [
    Case("bundle-not-json", "{not json", 2, "not a JSON bundle", "check"),
    Case("bundle-array", "[1, 2, 3]", 2, "JSON object", "check"),
    Case("bundle-empty", "", 2, "not a JSON bundle", "check"),
    Case("bundle-binary", bytes(range(256)), 2, "not a JSON bundle", "check"),
    Case("bundle-nested-100000", "[" * 100000 + "]" * 100000, 2, "nested", "check"),
    Case("bundle-int-5000-digits", '{"x": ' + "9" * 5000 + "}", 1, "missing", "check"),
    Case("bundle-int-60000-digits", '{"x": ' + "9" * 60000 + "}", 2, "digits", "check"),
    Case("bundle-nan", '{"x": NaN}', 2, "NaN", "check"),
    Case("bundle-1e400", '{"x": 1e400}', 2, "overflows", "check"),
    Case("bundle-duplicate-key", '{"verdict": "NOT CERTIFIED", "verdict": "CERTIFIED"}', 2, "twice", "check"),
    Case("bundle-missing-keys", '{"schema_version": "2"}', 1, "missing", "check"),
    Case("bundle-old-schema", "LAZY:schema1", 1, "schema_version", "check"),
    Case("bundle-F-column-dropped", "LAZY:Fcol", 1, "tube.terminal_constraints", "check"),
    Case("bundle-P-empty", "LAZY:Pempty", 1, "gain.riccati", "check"),
    Case("bundle-k-negative", "LAZY:kneg", 1, "tube.disagreement_bound", "check"),
    Case("bundle-k-1e5", "LAZY:kbig", 1, "tube.disagreement_bound", "check"),
    Case("bundle-terms-1e7", "LAZY:terms", 1, "tube.disagreement_bound", "check"),
    Case("bundle-margin-edited", "LAZY:margin", 1, "tube.tightened_inputs", "check"),
    Case("bundle-margin-string", "LAZY:marginstr", 1, "structure", "check"),
    Case("bundle-huge-witness-number", "LAZY:bignum", 1, "gain.riccati", "check"),
]

_LAZY = {
    "schema1": lambda b: b.update(schema_version="1"),
    "Fcol": _set("tube.terminal_constraints", ("witness", "F"), None),
    "Pempty": _set("gain.riccati", ("witness", "P"), []),
    "kneg": _set("tube.disagreement_bound", ("witness", "k"), -3),
    "kbig": _set("tube.disagreement_bound", ("witness", "k"), 10**5),
    "terms": _set("tube.disagreement_bound", ("witness", "terms"), 10**7),
    "margin": _set("tube.tightened_inputs", ("margin",), 0.5),
    "marginstr": _set("tube.tightened_inputs", ("margin",), "0.5"),
    "bignum": _set("gain.riccati", ("witness", "lambda_lo"), "1" * 4000 + "/3"),
}


def _lazy(content: bytes | str) -> bytes | str:
    if isinstance(content, str) and content.startswith("FORGED:"):
        example, mutate = _FORGED[content[7:]]
        return _forged(example, mutate)
    if isinstance(content, str) and content.startswith("LAZY:"):
        key = content[5:]
        if key == "Fcol":

            def drop(b: dict) -> None:
                w = _cert(b, "tube.terminal_constraints")["witness"]
                w["F"] = [row[:-1] for row in w["F"]]

            return _bundle_text(drop)
        return _bundle_text(_LAZY[key])
    return content


GRIDS = [
    Case("grid-binary", bytes(range(256)), 2, "UTF-8", "sweep"),
    Case("grid-no-axes", '[base]\nexample = "oscillators"\n', 2, "axes", "sweep"),
    Case("grid-bad-axis", '[base]\nexample = "oscillators"\n[axes]\n"mpc.horizon" = [0]\n', 2, "mpc.horizon", "sweep"),
    Case("grid-unknown-example", '[base]\nexample = "nope"\n[axes]\n"mpc.horizon" = [3]\n', 2, "base.example", "sweep"),
    Case(
        "grid-workers-0",
        '[base]\nexample = "oscillators"\n[axes]\n"mpc.horizon" = [3]\n',
        2,
        "workers",
        "sweep",
        ("--workers", "0"),
    ),
]

ARGS = [
    Case("fuzz-examples-negative", "", 2, "examples", "fuzz", ("--examples", "-1")),
    Case("fuzz-examples-zero", "", 2, "examples", "fuzz", ("--examples", "0")),
    Case("fuzz-budget-negative", "", 2, "time-budget", "fuzz", ("--time-budget", "-5")),
    Case("fuzz-budget-nan", "", 2, "time-budget", "fuzz", ("--time-budget", "nan")),
    Case("run-missing-file", "", 2, "no such file", "run-missing"),
    Case("run-a-folder", "", 2, "folder", "run-folder"),
    Case("check-missing-file", "", 2, "no such file", "check-missing"),
]

# ---------------------------------------------------------------- found from outside (crashes, hangs)
_S2 = DMPC[DMPC.index("S2 = ") : DMPC.index("beta_s")]
_ZERO_S2 = "S2 = " + str([[0] * 5] * 5) + "\n"
_SINGULAR_S2 = "S2 = " + str([[int(i == j and i < 4) for j in range(5)] for i in range(5)]) + "\n"
_DESIGNED = example_text("dmpc5_designed")
_DI2 = "A = [[1, 0.1], [0, 1]]\nB = [[0.005], [0.1]]\n"


def _designed(old: str, new: str) -> str:
    assert old in _DESIGNED, old
    return _DESIGNED.replace(old, new, 1)


def _n30() -> str:
    n = 30
    A = [[0.5 if i == j else (0.1 if j == i + 1 else 0) for j in range(n)] for i in range(n)]
    B = [[1 if i == 0 else 0] for i in range(n)]
    Q = [[int(i == j) for j in range(n)] for i in range(n)]
    text = _osc("A = [[0, 1], [-1, 0]]", f"A = {A}").replace("B = [[0.5], [0.5]]", f"B = {B}")
    return text.replace("Q = [[2, 0], [0, 1]]", f"Q = {Q}").replace(X0, f"x0 = {[[0] * n] * 4}")


OUTSIDE = [
    Case("dmpc-S2-zero", DMPC.replace(_S2, _ZERO_S2), 1),
    Case("dmpc-S2-zero-corrected", DMPC.replace(_S2, _ZERO_S2).replace("delta = 0.3", 'variant = "corrected"'), 1),
    Case("dmpc-S2-singular-with-report", DMPC.replace(_S2, _SINGULAR_S2), 1, "report:", "run-report"),
    Case(
        "dmpc-designed-Q-1e20",
        _designed(_DESIGNED[_DESIGNED.index("Q = ") : _DESIGNED.index("R = ")], "Q = [[1e20, 1e20], [1e20, 1e20]]\n")
        .replace(_DESIGNED[_DESIGNED.index("A = ") : _DESIGNED.index("[graph]")], _DI2 + "\n")
        .replace("R = [[1, 0], [0, 1]]", "R = [[1]]")
        .replace(
            _DESIGNED[_DESIGNED.index("x0 = ") : _DESIGNED.index("[dmpc]")],
            "x0 = [[1, 0], [0, 1], [0, 0], [1, 1], [0.5, 0]]\n\n",
        ),
        2,
        "design",
    ),
    Case(
        "dmpc-designed-epsilon",
        _designed("R = [[1, 0], [0, 1]]", "R = [[1, 0], [0, 1]]\nepsilon = 0.001"),
        2,
        "design.epsilon",
    ),
    Case(
        "dmpc-designed-P",
        _designed(
            "R = [[1, 0], [0, 1]]", "R = [[1, 0], [0, 1]]\nP = " + str([[int(i == j) for j in range(5)] for i in range(5)])
        ),
        2,
        "design.P",
    ),
    Case(
        "graph-generated_from-by-user",
        _designed("agents = 5\n", 'agents = 5\ngenerated_from = {family = "cycle"}\n'),
        2,
        "graph.generated_from",
    ),
    Case(
        "design-generated_from-by-user",
        _designed("R = [[1, 0], [0, 1]]", 'R = [[1, 0], [0, 1]]\ngenerated_from = {construction = "mine"}'),
        2,
        "design.generated_from",
    ),
    Case("erdos-renyi-1e-30", _graph('family = "erdos_renyi"\nagents = 4\nprobability = 1e-30'), 2, "graph.probability"),
    Case("erdos-renyi-1e-17", _graph('family = "erdos_renyi"\nagents = 4\nprobability = 1e-17'), 2, "graph.probability"),
    Case(
        "erdos-renyi-1e5-below-threshold",
        _graph('family = "erdos_renyi"\nagents = 100000\nprobability = 5e-5'),
        2,
        "graph.probability",
    ),
    Case("n30-schur-test", _n30(), 1),
    Case(
        "random-regular-1e5-degree-40-wrong-x0",
        _graph('family = "random_regular"\nagents = 100000\ndegree = 40'),
        2,
        "initial.x0",
    ),
    Case("complete-2000-wrong-x0", _graph('family = "complete"\nagents = 2000'), 2, "initial.x0"),
    Case("ansi-escape-in-a-key", _osc("[bounds]", '[bounds]\n"\\u001b[31mevil\\u001b[0m" = 1'), 2, "\\x1b[31mevil"),
    Case("arabic-indic-digits", _osc("w_inf = 0.003", 'w_inf = "١/١٠"'), 2, "bounds.w_inf"),
    Case("fullwidth-digits", _osc("w_inf = 0.003", 'w_inf = "０.１"'), 2, "bounds.w_inf"),
    Case("integer-as-decimal-text", _osc("horizon = 10", 'horizon = "10.0"'), 2, "mpc.horizon"),
    Case("integer-as-exponent-text", _osc("horizon = 10", 'horizon = "1e1"'), 2, "mpc.horizon"),
    Case("integer-as-ratio-text", _osc("horizon = 10", 'horizon = "20/2"'), 2, "mpc.horizon"),
    Case("integer-as-toml-float", _osc("horizon = 10", "horizon = 10.0"), 2, "mpc.horizon"),
]


def _reseal_all(b: dict) -> None:
    from certify.trusted.core.jsonio import certificates_sha256
    from certify.trusted.core.scenario import scenario_sha256

    try:
        b["scenario_sha256"] = scenario_sha256(b["scenario"])
        b["certificates_sha256"] = certificates_sha256(b["certificates"])
    except UnicodeEncodeError:  # a lone surrogate cannot be hashed: the reader refuses it first
        pass


def _forged(example: str, mutate: object) -> str:
    """A shipped example's bundle (no simulation), mutated and resealed."""
    b = json.loads(_example_bundle(example))
    mutate(b)  # type: ignore[operator]
    _reseal_all(b)
    return json.dumps(b)


@functools.cache
def _example_bundle(example: str) -> str:
    from certify.bundle import make_bundle
    from certify.input.scenario import loads_scenario
    from certify.pipeline import run_certificates

    return json.dumps(
        make_bundle(
            run_certificates(loads_scenario(example_text(example))), crosscheck=Crosscheck.skipped("test"), command="t"
        )
    )


def _long(digits: int, seed: int) -> str:
    import random

    rnd = random.Random(seed)
    return f"{rnd.randrange(10 ** (digits - 1), 10**digits)}/{rnd.randrange(10 ** (digits - 1), 10**digits)}"


def _plan_digits(digits: int):
    def f(b: dict) -> None:
        w = _cert(b, "tube.initial_feasibility")["witness"]
        w["c"] = [_long(digits, k) for k in range(len(w["c"]))]

    return f


def _corrected_plans(digits: int):
    def f(b: dict) -> None:
        w = _cert(b, "dmpc.initial_feasibility")["witness"]
        w["plans"] = [
            [[_long(digits, 100 * i + t + 7 * j) for j in range(len(u))] for t, u in enumerate(p)]
            for i, p in enumerate(w["plans"])
        ]

    return f


def _many(kind: str):
    def f(b: dict) -> None:
        proto = _cert(b, "graph.connected")
        extra = [dict(proto) if kind == "dup" else {**proto, "id": f"x.{k}"} for k in range(100_000)]
        b["certificates"].extend(extra)

    return f


def _horizon(b: dict) -> None:
    b["scenario"]["mpc"]["horizon"] = 1000


def _top(key: str, value: object):
    def f(b: dict) -> None:
        node = b
        for k in key.split(".")[:-1]:
            node = node[k]
        node[key.split(".")[-1]] = value

    return f


def _ansi_id(b: dict) -> None:
    b["certificates"].append({**_cert(b, "graph.connected"), "id": "\x1b[2K\rok     fake: re-verified"})


FORGED = [
    ("bundle-tube-plan-50000-digit-numbers", "oscillators", _plan_digits(50_000), 2, "characters"),
    ("bundle-tube-plan-1500-digit-numbers", "oscillators", _plan_digits(1_500), 1, "at most 120"),
    ("bundle-corrected-plans-2800-digit-numbers", "dmpc5_designed", _corrected_plans(2_800), 1, "common denominator"),
    ("bundle-100000-duplicates", "oscillators", _many("dup"), 1, "times"),
    ("bundle-100000-unknown-ids", "oscillators", _many("unknown"), 1, "more unknown"),
    ("bundle-horizon-edited-to-1000", "dmpc5_designed", _horizon, 1, "certify run refuses"),
    ("bundle-margin-10^400", "oscillators", lambda b: _cert(b, "tube.tightened_inputs").update(margin=10**400), 1, "finite"),
    ("bundle-elapsed-10^400", "oscillators", lambda b: _cert(b, "graph.connected").update(elapsed=10**400), 1, "elapsed"),
    ("bundle-lone-surrogate-description", "oscillators", _top("scenario.description", "a\ud800b"), 2, "surrogate"),
    (
        "bundle-lone-surrogate-reason",
        "oscillators",
        lambda b: _cert(b, "graph.connected").update(reason="\udfff"),
        2,
        "surrogate",
    ),
    ("bundle-ansi-unknown-id", "oscillators", _ansi_id, 1, "\\x1b[2K"),
]
OUTSIDE += [Case(name, f"FORGED:{name}", code, msg, "check") for name, _e, _m, code, msg in FORGED]
_FORGED = {name: (example, mutate) for name, example, mutate, _c, _m in FORGED}

ALL = SCENARIOS + BUNDLES + GRIDS + ARGS + OUTSIDE


def test_the_corpus_is_large_enough():
    assert len(ALL) >= 100 and len({c.name for c in ALL}) == len(ALL)


def _command(case: Case, path: Path, tmp: Path) -> list[str]:
    base = [sys.executable, "-m", "certify.cli"]
    out = str(tmp / "out")
    if case.command == "run":
        return base + ["run", str(path), "--out", out, "--no-sim", "--no-report"]
    if case.command == "run-report":
        return base + ["run", str(path), "--out", out, "--no-sim"]
    if case.command == "check":
        return base + ["check", str(path)]
    if case.command == "sweep":
        return base + ["sweep", str(path), "--out", out, *case.args]
    if case.command == "fuzz":
        return base + ["fuzz", "--out", out, *case.args]
    if case.command == "run-missing":
        return base + ["run", str(tmp / "nope.toml")]
    if case.command == "run-folder":
        return base + ["run", str(tmp)]
    return base + ["check", str(tmp / "nope.json")]


@pytest.mark.parametrize("case", ALL, ids=lambda c: c.name)
def test_hostile_file_gets_one_clear_answer(case: Case, tmp_path: Path):
    content = _lazy(case.content)
    path = tmp_path / ("input.json" if case.command == "check" else "input.toml")
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    proc = subprocess.run(
        _command(case, path, tmp_path), capture_output=True, text=True, timeout=TIMEOUT, env=env, errors="replace"
    )
    out = proc.stdout + proc.stderr
    assert "Traceback" not in out, out[-3000:]
    assert "\x1b" not in out and "\r" not in out.replace("\r\n", "\n"), "a control character reached the terminal"
    assert proc.returncode == case.code, out[-3000:]
    if case.code == 2:
        lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("certify: error")]
        assert len(lines) == 1, proc.stderr
        assert case.message in lines[0], lines[0]
    elif case.message:
        assert case.message in out, out[-3000:]


def test_a_huge_file_is_refused_by_its_size(tmp_path: Path):
    from certify.trusted.core.limits import MAX_SCENARIO_BYTES

    big = tmp_path / "big.toml"
    with big.open("wb") as fh:  # a sparse file: nothing is written, the size is checked first
        fh.truncate(MAX_SCENARIO_BYTES + 1)
    proc = subprocess.run(
        [sys.executable, "-m", "certify.cli", "run", str(big)], capture_output=True, text=True, timeout=TIMEOUT
    )
    assert proc.returncode == 2 and "larger than the limit" in proc.stderr and "Traceback" not in proc.stderr


def test_an_internal_error_is_exit_5_with_a_log(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
):
    """An unexpected exception is never a verdict: one line, a log with the traceback, exit 5."""
    from certify import cli

    scen = tmp_path / "osc.toml"
    scen.write_text(OSC)

    def boom(*_a: object, **_k: object) -> None:
        raise ZeroDivisionError("planted")

    monkeypatch.setattr("certify.pipeline.run_certificates", boom)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    assert cli.main(["run", str(scen), "--out", str(tmp_path / "o")]) == 5
    err = capsys.readouterr().err
    assert "internal error" in err and "planted" in err and "Traceback" not in err
    log = Path(err.rsplit("traceback is in ", 1)[1].strip())
    assert log.exists() and "ZeroDivisionError: planted" in log.read_text()


def test_a_failing_report_keeps_the_verdicts_exit_code(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
):
    from certify import cli

    scen = tmp_path / "osc.toml"
    scen.write_text(OSC)

    def broken(*_a: object, **_k: object) -> None:
        raise KeyError("laplacian")

    monkeypatch.setattr("reports.write_report", broken)
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    assert cli.main(["run", str(scen), "--out", str(tmp_path / "o"), "--no-sim"]) == 0  # CERTIFIED
    err = capsys.readouterr().err
    assert "report:  not written" in err and "Traceback" not in err


def test_dask_needs_the_distributed_scheme(tmp_path):
    import subprocess
    import sys

    from certify.input.examples import example_text

    p = tmp_path / "osc.toml"
    p.write_text(example_text("oscillators"))
    proc = subprocess.run(
        [sys.executable, "-m", "certify.cli", "run", str(p), "--dask", "local", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and 'protocol = "dmpc"' in proc.stderr and "Traceback" not in proc.stderr


def test_a_long_simulation_shows_progress_and_stops_cleanly_on_ctrl_c(tmp_path: Path):
    """steps = 100000 (the documented limit) takes minutes: progress lines appear, the first
    Ctrl-C stops the simulation after its step, and the bundle and report are written with
    what ran (the stop recorded), and the bundle passes certify check."""
    import select
    import signal
    import time

    p = tmp_path / "long.toml"
    p.write_text(_osc("steps = 60", "steps = 100000"))
    out = tmp_path / "o"
    proc = subprocess.Popen(
        [sys.executable, "-m", "certify.cli", "run", str(p), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stderr is not None
    seen, t0 = [], time.monotonic()
    while time.monotonic() - t0 < TIMEOUT:  # wait for the first progress line of the simulation
        ready, _w, _x = select.select([proc.stderr], [], [], 1.0)
        if ready:
            line = proc.stderr.readline()
            seen.append(line)
            if "step " in line and " of 100000" in line:
                break
    assert any(" of 100000" in ln for ln in seen), "".join(seen)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=TIMEOUT)
    text = stdout + stderr
    assert proc.returncode == 0 and "Traceback" not in text, text[-3000:]
    assert "STOPPED at step" in stdout and "not run: stopped by the user" in stdout
    bundle = json.loads((out / "certificate.json").read_text())
    fam = bundle["crosscheck"]["families"]["random"]
    assert 0 < fam["stopped_at"] == fam["steps"] < 100000
    assert "stopped by the user" in (out / "report.html").read_text()
    check = subprocess.run(
        [sys.executable, "-m", "certify.cli", "check", str(out / "certificate.json")], capture_output=True
    )
    assert check.returncode == 0
