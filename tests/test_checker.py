"""`certify check` (docs/theory.md §7): exact re-verification, and tampering is detected by name."""

import copy
import json
import subprocess
import sys

import jsonschema
import pytest

from certify.bundle import bundle_schema, certificates_sha256, make_bundle
from certify.cli import main
from certify.input.examples import example_names, example_text
from certify.input.scenario import loads_scenario, scenario_sha256
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.checker import check_bundle


def _bundle(name):
    r = run_certificates(loads_scenario(example_text(name)))
    return make_bundle(r, crosscheck=Crosscheck.skipped("test"), command=f"certify run {name}")


@pytest.fixture(scope="module")
def osc():
    return _bundle("oscillators")


@pytest.fixture(scope="module")
def published():
    return _bundle("oscillators_as_published")


def _failed(bundle):
    return [f for f in check_bundle(bundle) if not f.ok]


def _reseal(b):
    """Recompute the digests, as a careful forger would."""
    b["certificates_sha256"] = certificates_sha256(b["certificates"])
    b["scenario_sha256"] = scenario_sha256(b["scenario"])
    return b


@pytest.mark.parametrize("name", example_names())
def test_every_bundle_validates_and_checks(name):
    b = _bundle(name)
    jsonschema.validate(b, bundle_schema())
    assert _failed(b) == []


def test_check_reproves_every_pass(osc):
    findings = {f.subject: f for f in check_bundle(osc)}
    for c in osc["certificates"]:
        if c["status"] == "PASS":
            assert findings[c["id"]].ok and "re-verified" in findings[c["id"]].detail


def _cert(b, ident):
    return next(c for c in b["certificates"] if c["id"] == ident)


def test_edited_witness_is_detected_even_after_resealing(osc):
    b = copy.deepcopy(osc)
    w = _cert(b, "gain.riccati")["witness"]
    w["P"][0][0] = "1/1000"  # P no longer certifies M(λ) ≺ 0
    bad = _failed(b)
    assert any(f.subject == "certificates_sha256" for f in bad)
    _reseal(b)
    bad = _failed(b)
    # the gain no longer re-verifies, and every claim built on it (the cost bound, the
    # tube certificates) fails too: a premise that does not verify proves nothing
    assert bad[0].subject == "gain.riccati" and "does not re-verify" in bad[0].detail
    later = {f.subject for f in bad[1:]}
    assert {"gain.cost_bound", "tube.tightened_inputs", "tube.initial_feasibility"} <= later
    assert all("needs" in f.detail or "premises" in f.detail for f in bad[1:])


def test_edited_spectrum_bound_is_detected(osc):
    b = copy.deepcopy(osc)
    _cert(b, "graph.spectrum")["witness"]["lambda_lo"] = "3/5"  # above λ2 ≈ 0.5858
    _reseal(b)
    assert "graph.spectrum" in [f.subject for f in _failed(b)]


def test_edited_status_is_detected(published):
    b = copy.deepcopy(published)
    _cert(b, "gain.riccati")["status"] = "PASS"
    bad = {f.subject for f in _failed(b)}
    assert {"certificates_sha256", "verdict", "gain.riccati"} <= bad
    _reseal(b)
    b["verdict"] = "INCONCLUSIVE"
    assert "gain.riccati" in {f.subject for f in _failed(b)}


def test_edited_scenario_number_is_detected(osc):
    b = copy.deepcopy(osc)
    b["scenario"]["agents"]["A"][1][0] = "-2"
    bad = {f.subject for f in _failed(b)}
    assert "scenario_sha256" in bad
    _reseal(b)  # even with a recomputed hash the witnesses no longer prove the claims
    assert "gain.riccati" in {f.subject for f in _failed(b)}


def test_edited_hash_is_detected(osc):
    b = copy.deepcopy(osc)
    b["scenario_sha256"] = "0" * 64
    assert {f.subject for f in _failed(b)} == {"scenario_sha256"}


def test_non_canonical_scenario_is_detected(osc):
    b = copy.deepcopy(osc)
    b["scenario"]["bounds"]["u_inf"] = ["0.1"]
    _reseal(b)
    assert "scenario" in {f.subject for f in _failed(b)}


def test_schema_violation_is_reported(osc):
    b = copy.deepcopy(osc)
    _cert(b, "graph.connected")["status"] = "PASSED"
    assert [f.subject for f in _failed(b)] == ["structure"]


def test_pass_without_checker_fails_closed(osc):
    b = copy.deepcopy(osc)
    b["certificates"].append({**_cert(b, "graph.connected"), "id": "graph.imaginary_claim"})
    _reseal(b)
    assert "graph.imaginary_claim" in {f.subject for f in _failed(b)}


def test_cli_run_and_check_exit_codes(tmp_path):
    scen = tmp_path / "osc.toml"
    scen.write_text(example_text("oscillators"))
    out = tmp_path / "out"
    assert main(["run", str(scen), "--out", str(out), "--no-sim"]) == 0  # CERTIFIED
    assert main(["check", str(out / "certificate.json")]) == 0
    assert (out / "report.html").exists()
    pub = tmp_path / "pub.toml"
    pub.write_text(example_text("oscillators_as_published"))
    assert main(["run", str(pub), "--out", str(tmp_path / "pub"), "--no-report"]) == 1
    assert not (tmp_path / "pub" / "report.html").exists()
    data = json.loads((out / "certificate.json").read_text())
    _cert(data, "gain.riccati")["witness"]["K"][0][0] = "1"
    (out / "certificate.json").write_text(json.dumps(data))
    assert main(["check", str(out / "certificate.json")]) == 1


def test_cli_check_rejects_garbage_with_exit_2(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    proc = subprocess.run([sys.executable, "-m", "certify.cli", "check", str(p)], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "not a JSON bundle" in proc.stderr


def test_cli_example_lists_and_prints(capsys):
    assert main(["example"]) == 0
    names = capsys.readouterr().out.split()
    assert {
        "oscillators",
        "stable",
        "unstable",
        "dmpc5",
        "oscillators_as_published",
        "dmpc5_as_published",
    } <= set(names)
    assert main(["example", "dmpc5"]) == 0
    assert 'name = "dmpc5"' in capsys.readouterr().out
    assert main(["example", "nope"]) == 2


def test_usage_error_is_exit_2():
    proc = subprocess.run([sys.executable, "-m", "certify.cli", "frobnicate"], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_disconnected_graph_is_a_fail_with_exit_1_not_an_input_error(tmp_path):
    """Valid input that fails a check is NOT CERTIFIED (exit 1), never exit 2."""
    text = example_text("oscillators").replace(
        "laplacian = [[1, -1, 0, 0], [-1, 2, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]]", "edges = [[1, 2], [3, 4]]"
    )
    scen = tmp_path / "split.toml"
    scen.write_text(text)
    out = tmp_path / "split"
    assert main(["run", str(scen), "--out", str(out)]) == 1
    data = json.loads((out / "certificate.json").read_text())
    assert _cert(data, "graph.connected")["status"] == "FAIL"
    assert _cert(data, "graph.connected")["witness"] == {"component": [1, 2]}
    assert main(["check", str(out / "certificate.json")]) == 0
