"""Forged bundles: ``certify check`` re-derives everything and names what was forged.

A forger edits a bundle and reseals both digests, as a careful one would.  Every forgery
that claims more than the evidence proves must fail the check, naming the certificate;
a bundle may claim less (turn a FAIL it cannot re-prove into INCONCLUSIVE: an
INCONCLUSIVE claims nothing), never more.
"""

from __future__ import annotations

import copy
import json
import subprocess
import sys
import time
from functools import cache
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st

from certify.bundle import make_bundle
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.catalogue import catalogue, verdict_from
from certify.trusted.checker import check_bundle
from certify.trusted.core.jsonio import certificates_sha256
from certify.trusted.core.scenario import scenario_from_dict, scenario_sha256

CHECK_SECONDS = 30.0
"""The stated bound: one check of a mutated example bundle never takes longer."""


@cache
def _bundle(name: str) -> str:
    r = run_certificates(loads_scenario(example_text(name)))
    return json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("test"), command=f"certify run {name}"))


def bundle(name: str) -> dict[str, Any]:
    """A fresh copy of an example's bundle."""
    return json.loads(_bundle(name))


def reseal(b: dict[str, Any]) -> dict[str, Any]:
    """Recompute both digests, as a careful forger would."""
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    b["scenario_sha256"] = scenario_sha256(b["scenario"])
    return b


def failed(b: dict[str, Any]) -> dict[str, str]:
    return {f.subject: f.detail for f in check_bundle(b) if not f.ok}


def cert(b: dict[str, Any], ident: str) -> dict[str, Any]:
    return next(c for c in b["certificates"] if c["id"] == ident)


def _required_not_pass(b: dict[str, Any]) -> list[str]:
    return [c["id"] for c in b["certificates"] if c["required"] and c["status"] != "PASS"]


def test_dmpc5_is_not_certified_and_checks():
    b = bundle("dmpc5")
    assert b["verdict"] == "NOT CERTIFIED" and failed(b) == {}
    assert {"dmpc.terminal_admissible", "dmpc.recursive_feasibility"} <= set(_required_not_pass(b))


def test_deleting_the_unfavourable_certificates_is_caught():
    b = bundle("dmpc5")
    bad = _required_not_pass(b)
    b["certificates"] = [c for c in b["certificates"] if c["id"] not in bad]
    b["verdict"] = "CERTIFIED"
    errors = failed(reseal(b))
    for ident in bad:
        assert "missing" in errors[ident], ident


def test_unrequiring_the_unfavourable_certificates_is_caught():
    b = bundle("dmpc5")
    bad = _required_not_pass(b)
    for ident in bad:
        cert(b, ident)["required"] = False
    b["verdict"] = "CERTIFIED"
    errors = failed(reseal(b))
    for ident in bad:
        assert "the catalogue says True" in errors[ident], ident
    assert "verdict" in errors


def test_keeping_only_one_certificate_is_caught():
    b = bundle("dmpc5")
    b["certificates"] = [cert(b, "graph.undirected")]
    b["verdict"] = "CERTIFIED"
    errors = failed(reseal(b))
    assert "gain.riccati" in errors and "dmpc.recursive_feasibility" in errors


def test_a_verdict_edit_alone_is_caught():
    b = bundle("dmpc5")
    b["verdict"] = "CERTIFIED"
    assert "NOT CERTIFIED" in failed(reseal(b))["verdict"]


def test_reordering_is_caught():
    b = bundle("oscillators")
    b["certificates"].reverse()
    errors = failed(reseal(b))
    assert any("out of order" in d for d in errors.values())


def test_swapping_two_certificates_is_caught():
    b = bundle("oscillators")
    c = b["certificates"]
    i, j = [k for k, x in enumerate(c) if x["id"] in ("gain.riccati", "gain.cost_bound")]
    c[i], c[j] = c[j], c[i]
    errors = failed(reseal(b))
    assert "gain.cost_bound" in errors and "out of order" in errors["gain.cost_bound"]


def test_swapping_two_statuses_is_caught():
    b = bundle("dmpc5")
    a, z = cert(b, "dmpc.terminal_admissible"), cert(b, "dmpc.tightened_inputs")
    a["status"], z["status"] = z["status"], a["status"]
    errors = failed(reseal(b))
    assert {"dmpc.terminal_admissible", "dmpc.tightened_inputs"} <= set(errors)


def test_a_duplicated_certificate_is_caught():
    b = bundle("oscillators")
    b["certificates"].insert(3, copy.deepcopy(cert(b, "gain.riccati")))
    assert "appears 2 times" in failed(reseal(b))["gain.riccati"]


def test_an_unknown_certificate_is_caught():
    b = bundle("oscillators")
    b["certificates"].append({**cert(b, "graph.connected"), "id": "graph.imaginary"})
    assert "unknown" in failed(reseal(b))["graph.imaginary"]


def test_a_decidable_fail_turned_inconclusive_is_caught():
    b = bundle("dmpc5")
    c = cert(b, "dmpc.terminal_admissible")
    c["status"], c["margin"], c["witness"] = "INCONCLUSIVE", None, {}
    b["verdict"] = "INCONCLUSIVE"
    errors = failed(reseal(b))
    assert "it is FAIL" in errors["dmpc.terminal_admissible"]


def test_a_bundle_may_claim_less_but_never_more():
    """A FAIL the checker cannot decide outright may be withdrawn to INCONCLUSIVE (the
    bundle then claims nothing about it); it may never become a PASS."""
    b = bundle("dmpc5_admissible")
    c = cert(b, "dmpc.initial_feasibility")
    assert c["status"] == "FAIL"
    weaker = copy.deepcopy(b)
    cw = cert(weaker, "dmpc.initial_feasibility")
    cw["status"], cw["margin"] = "INCONCLUSIVE", None
    weaker["verdict"] = "INCONCLUSIVE"
    assert failed(reseal(weaker)) == {}
    stronger = copy.deepcopy(b)
    cs = cert(stronger, "dmpc.initial_feasibility")
    cs["status"], cs["margin"] = "PASS", 0.5
    assert "dmpc.initial_feasibility" in failed(reseal(stronger))


@pytest.mark.parametrize("value", [0.123, -1.0, 0.0, None, 1e300])
def test_an_edited_margin_is_caught(value: float | None):
    b = bundle("oscillators")
    for ident in ("tube.tightened_inputs", "gain.riccati", "tube.initial_feasibility"):
        b2 = copy.deepcopy(b)
        cert(b2, ident)["margin"] = value
        assert "margin" in failed(reseal(b2))[ident], ident


def test_a_margin_on_an_inconclusive_claim_is_caught():
    b = bundle("dmpc5")
    cert(b, "dmpc.recursive_feasibility")["margin"] = 1.0
    assert "margin" in failed(reseal(b))["dmpc.recursive_feasibility"]


def test_a_pass_not_marked_exact_is_caught():
    b = bundle("oscillators")
    cert(b, "tube.tightened_inputs")["exact"] = False
    assert "exact" in failed(reseal(b))["tube.tightened_inputs"]


def test_edited_premises_are_caught():
    b = bundle("oscillators")
    cert(b, "tube.initial_feasibility")["depends_on"] = []
    assert "depends_on" in failed(reseal(b))["tube.initial_feasibility"]


@pytest.mark.parametrize(
    "text,fragment",
    [
        ('{"verdict": "CERTIFIED", "verdict": "NOT CERTIFIED"}', "twice"),
        ('{"margin": NaN}', "NaN"),
        ('{"margin": Infinity}', "Infinity"),
        ('{"margin": 1e999}', "overflows"),
    ],
)
def test_unreadable_evidence_is_refused_at_reading(tmp_path: Path, text: str, fragment: str):
    p = tmp_path / "b.json"
    p.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "certify.cli", "check", str(p)], capture_output=True, text=True)
    assert proc.returncode == 2 and fragment in proc.stderr and "Traceback" not in proc.stderr


def test_a_duplicated_key_inside_a_certificate_is_refused(tmp_path: Path):
    text = _bundle("dmpc5")
    forged = text.replace('"status": "FAIL"', '"status": "FAIL", "status": "PASS"', 1)
    assert forged != text
    p = tmp_path / "b.json"
    p.write_text(forged)
    proc = subprocess.run([sys.executable, "-m", "certify.cli", "check", str(p)], capture_output=True, text=True)
    assert proc.returncode == 2 and "twice" in proc.stderr


def test_the_report_of_a_forged_bundle_says_so(tmp_path: Path):
    b = bundle("dmpc5")
    bad = _required_not_pass(b)
    b["certificates"] = [c for c in b["certificates"] if c["id"] not in bad]
    b["verdict"] = "CERTIFIED"
    p = tmp_path / "b.json"
    p.write_text(json.dumps(reseal(b)))
    out = tmp_path / "r.html"
    proc = subprocess.run(
        [sys.executable, "-m", "certify.cli", "report", str(p), "--out", str(out)], capture_output=True, text=True
    )
    assert proc.returncode == 1, proc.stderr
    html = out.read_text()
    assert "check failed" in html.lower() and "not evidence" in html.lower()


def test_check_runs_without_solvers_or_float_libraries(tmp_path: Path):
    """The trusted base in a fresh interpreter: no LP/QP/SDP solver, numpy, scipy,
    networkx, cdd or jsonschema is ever imported by ``certify check``."""
    for name in ("oscillators", "dmpc5", "oscillators_audit"):
        p = tmp_path / f"{name}.json"
        p.write_text(_bundle(name))
        code = (
            "import sys; from certify.cli import main; rc = main(['check', sys.argv[1]]); "
            "bad = [m for m in ('numpy', 'scipy', 'highspy', 'cvxpy', 'clarabel', 'networkx', 'cdd', 'jsonschema', "
            "'matplotlib', 'sets', 'protocols', 'certify.analysis', 'certify.tube', 'certify.dmpc') if m in sys.modules]; "
            "print('IMPORTED', bad); sys.exit(rc)"
        )
        proc = subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert "IMPORTED []" in proc.stdout, proc.stdout


def test_the_trusted_room_imports_nothing_from_the_producers():
    root = Path(__file__).resolve().parents[1] / "certify" / "trusted"
    allowed = ("certify.trusted", "__future__", "flint")
    # the two floating-point proofs (Rump's criterion and the rigorous tightening bounds),
    # imported only for big graphs
    float_proof = {"rump.py": ("numpy", "scipy", "sksparse", "threadpoolctl"), "tightening_float.py": ("numpy",)}
    import ast

    stdlib = set(sys.stdlib_module_names)
    for path in root.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for n in names:
                ok = n.startswith(allowed) or n.split(".")[0] in stdlib or n.startswith(float_proof.get(path.name, ()))
                assert ok, f"{path.name} imports {n}"


# ---------------------------------------------------------------- random mutations


def _leaves(v: Any, path: tuple = (), limit: int = 400) -> list[tuple]:
    out: list[tuple] = []
    stack = [(v, path)]
    while stack and len(out) < limit:
        x, p = stack.pop()
        if isinstance(x, dict) and x:
            stack.extend((y, (*p, k)) for k, y in x.items())
        elif isinstance(x, list) and x:
            stack.extend((y, (*p, i)) for i, y in enumerate(x[:6]))
        else:
            out.append(p)
    return out


def _set_path(root: Any, path: tuple, value: Any) -> None:
    node = root
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value


JSON_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from(["0", "1", "-1", "1/3", "PASS", "FAIL", "INCONCLUSIVE", "", "10000000/3", "x"]),
    st.lists(st.sampled_from(["0", "1", "1/2"]), max_size=3),
    st.just({}),
)

MUTATIONS = st.sampled_from(
    ["status", "required", "delete", "duplicate", "swap", "margin", "exact", "witness", "drop_key", "verdict"]
)


@st.composite
def mutated(draw: Any) -> tuple[str, dict[str, Any], list[str]]:
    name = draw(st.sampled_from(["oscillators", "dmpc5", "dmpc5_admissible"]))
    b = bundle(name)
    certs = b["certificates"]
    log = []
    for _ in range(draw(st.integers(1, 3))):
        op = draw(MUTATIONS)
        i = draw(st.integers(0, len(certs) - 1))
        c = certs[i]
        if op == "status":
            c["status"] = draw(st.sampled_from(["PASS", "FAIL", "INCONCLUSIVE"]))
            if draw(st.booleans()):
                c["margin"] = None
        elif op == "required":
            c["required"] = not c["required"]
        elif op == "delete" and len(certs) > 1:
            certs.pop(i)
        elif op == "duplicate":
            certs.insert(draw(st.integers(0, len(certs))), copy.deepcopy(c))
        elif op == "swap":
            j = draw(st.integers(0, len(certs) - 1))
            certs[i], certs[j] = certs[j], certs[i]
        elif op == "margin":
            c["margin"] = draw(st.one_of(st.none(), st.floats(allow_nan=False, allow_infinity=False, width=64)))
        elif op == "exact":
            c["exact"] = not c["exact"]
        elif op == "witness":
            leaves = [p for p in _leaves(c["witness"]) if p]
            if leaves:
                _set_path(c["witness"], draw(st.sampled_from(leaves)), draw(JSON_VALUES))
        elif op == "drop_key" and c["witness"]:
            c["witness"].pop(draw(st.sampled_from(sorted(c["witness"]))))
        log.append(f"{op} {c['id']}")
    if draw(st.booleans()):  # the careful forger also makes the verdict consistent
        s = scenario_from_dict(b["scenario"])
        b["verdict"] = verdict_from(catalogue(s), {c["id"]: c["status"] for c in certs})
    else:
        b["verdict"] = draw(st.sampled_from(["CERTIFIED", "NOT CERTIFIED", "INCONCLUSIVE"]))
    return name, reseal(b), log


@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large], deadline=None)
@given(mutated())
def test_a_mutated_bundle_never_checks_with_a_better_verdict(case: tuple[str, dict[str, Any], list[str]]):
    name, b, log = case
    note(f"{name}: {log}")
    original = bundle(name)
    start = time.perf_counter()
    findings = check_bundle(b)  # never raises
    assert time.perf_counter() - start < CHECK_SECONDS
    if all(f.ok for f in findings):
        orig = {c["id"]: c["status"] for c in original["certificates"]}
        for c in b["certificates"]:  # every PASS and FAIL that checks is the original's
            if c["status"] in ("PASS", "FAIL"):
                assert orig[c["id"]] == c["status"], c["id"]
        if b["verdict"] == "CERTIFIED":
            assert original["verdict"] == "CERTIFIED"
        if b["verdict"] == "NOT CERTIFIED":
            assert original["verdict"] == "NOT CERTIFIED"


def test_the_trusted_base_table_is_current():
    """docs/trusted.md lists every file of the trusted room with its line count
    (``python scripts/trusted_base.py --write`` updates it)."""
    proc = subprocess.run(
        [sys.executable, "scripts/trusted_base.py"], capture_output=True, text=True, cwd=Path(__file__).parents[1]
    )
    assert proc.returncode == 0, "docs/trusted.md is out of date:\n" + proc.stdout
    assert "TODO" not in proc.stdout


# ----------------------------------------------------------------- fields once accepted unchecked


def _edit(name: str, ident: str, key: str, value: Any) -> dict[str, Any]:
    b = bundle(name)
    cert(b, ident)["witness"][key] = value
    return reseal(b)


@pytest.mark.parametrize(
    ("name", "ident", "key", "value"),
    [
        ("dmpc5_admissible", "dmpc.terminal_admissible", "beta_max_sq", "1000000"),
        ("dmpc5_admissible", "dmpc.terminal_admissible", "q", ["1", "1", "1", "1"]),
        ("dmpc5_admissible", "dmpc.terminal_admissible", "degree_max", 7),
        ("dmpc5", "dmpc.terminal_admissible", "beta_max_sq", "1000000"),
        ("dmpc5_designed", "dmpc.reference", "theta", "1"),
        ("dmpc5_designed", "dmpc.recursive_feasibility", "theorem", "proved for every graph and every K"),
        ("dmpc5_designed", "dmpc.recursive_feasibility", "premises", []),
        ("oscillators", "system.controllable", "controllability_matrix_columns", 99),
        ("dmpc5", "system.semistable", "charpoly", ["1", "1"]),
        ("oscillators", "tube.disagreement_bound", "per_pair", [[1, 2, 1, "0"]]),
    ],
)
def test_a_witness_field_that_was_accepted_unchecked_is_now_re_derived(name, ident, key, value):
    """Found from outside: each of these edits passed certify check and was then shown by the
    report as evidence."""
    errors = failed(_edit(name, ident, key, value))
    assert ident in errors, errors


def test_a_witness_replaced_by_nothing_is_caught():
    b = bundle("dmpc5_admissible")
    cert(b, "dmpc.terminal_admissible")["witness"] = {}
    assert "dmpc.terminal_admissible" in failed(reseal(b))


def test_a_case_count_edited_in_the_tightening_witness_is_caught():
    b = bundle("dmpc5")
    cert(b, "dmpc.tightened_inputs")["witness"]["cases"][0]["agents"] = 99
    assert "dmpc.tightened_inputs" in failed(reseal(b))


def test_a_forged_claim_text_is_caught_and_never_shown():
    from reports.html import render_report

    b = bundle("oscillators")
    cert(b, "gain.riccati")["statement"] = "proved for every graph and every K"
    errors = failed(reseal(b))
    assert "statement differs" in errors["gain.riccati"]
    assert "proved for every graph and every K" not in render_report(b)


@pytest.mark.parametrize(("old", "new"), [("auto", "ellipsoid"), ("auto", "polytope")])
def test_the_terminal_kind_must_agree_with_the_scenario(old, new):
    b = bundle("oscillators")  # its terminal set is a polytope, found with terminal = "auto"
    assert b["scenario"]["mpc"].get("terminal", "auto") == old
    b["scenario"]["mpc"]["terminal"] = new
    kind = cert(b, "tube.terminal_constraints")["witness"]["kind"]
    errors = failed(reseal(b))
    if kind == new:
        assert "tube.terminal_constraints" not in errors
    else:
        assert "tube.terminal_constraints" in errors and "must agree" in errors["tube.terminal_constraints"]


@pytest.mark.parametrize(("name", "ident"), [("oscillators", "gain.riccati"), ("dmpc5", "dmpc.terminal_admissible")])
def test_a_witness_field_that_no_verifier_reads_fails_closed(name, ident):
    """Anything added to a witness is either re-derived by the check or refused: a bundle
    cannot carry an unchecked field that a reader would take for evidence."""
    b = bundle(name)
    cert(b, ident)["witness"]["claim"] = "proved for every graph and every K"
    errors = failed(reseal(b))
    assert ident in errors and "does not verify" in errors[ident] and "claim" in errors[ident]


def test_the_enclosure_methods_repeated_in_a_witness_are_re_proved():
    """gain.riccati repeats the spectrum's λ_lo, λ_hi and how they were proved; an edited
    method name is proved with that method or refused, never ignored."""
    b = bundle("oscillators")
    cert(b, "gain.riccati")["witness"]["lower_method"] = "telepathy"
    assert "gain.riccati" in failed(reseal(b))
