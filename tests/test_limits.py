"""``certify limits`` (bisection on the verdict): the bracket's ends re-check as stated,
limits.json is what scripts read, the search resumes, monotonicity is checked not
assumed, and bad parameters are refused by name."""

from __future__ import annotations

import json
import tomllib
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

from certify import Scenario
from certify import limits as api_limits
from certify.campaigns.limits import PARAMETERS, Probe, _bracket, _Search, limits
from certify.cli import main
from certify.input.examples import example_text
from certify.trusted.checker import check_bundle
from certify.trusted.core.errors import ScenarioError

OSC = tomllib.loads(example_text("oscillators"))


def _bundle(folder: Path, probe: dict[str, Any]) -> dict[str, Any]:
    return json.loads((folder / probe["bundle"]).read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def w_limit(tmp_path_factory):
    out = tmp_path_factory.mktemp("w")
    return out, limits(OSC, "bounds.w_inf", out=out, progress=lambda _m: None)


def test_the_largest_disturbance_is_bracketed_within_one_percent_and_both_ends_recheck(w_limit) -> None:
    out, lim = w_limit
    assert lim.certified is not None and lim.failing is not None and lim.monotone
    lo, hi = lim.certified.value, lim.failing.value
    assert Fraction(3, 1000) <= lo < hi <= lo * Fraction(101, 100)  # the example's own w is certified
    data = json.loads((out / "limits.json").read_text(encoding="utf-8"))
    assert data["parameter"] == "bounds.w_inf" and data["certified"]["value"] == lim.certified.text
    good = _bundle(out, data["certified"])
    assert good["verdict"] == "CERTIFIED" and all(f.ok for f in check_bundle(good))
    assert set(good["scenario"]["bounds"]["w_inf"]) == {format(Fraction(lim.certified.text))}  # the value probed
    bad = _bundle(out, data["failing"])
    assert bad["verdict"] != "CERTIFIED" and all(f.ok for f in check_bundle(bad)) and data["failing"]["why"]
    assert not Path(data["certified"]["bundle"]).is_absolute()  # relative to the output folder
    assert (out / "limits.html").read_text(encoding="utf-8").count("<tr>") == len(data["probes"]) + 1


def test_a_second_search_reuses_every_probe(w_limit) -> None:
    out, lim = w_limit
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("*/certificate.json")}
    again = limits(OSC, "bounds.w_inf", out=out, progress=lambda _m: None)
    assert (again.certified.text, again.failing.text) == (lim.certified.text, lim.failing.text)
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/certificate.json")} == stamps


@pytest.fixture(scope="module")
def horizon_limit(tmp_path_factory):
    out = tmp_path_factory.mktemp("n")
    return out, api_limits(Scenario.from_toml(example_text("oscillators")), "mpc.horizon", out=out)


def test_the_shortest_horizon_is_refuted_exactly_one_step_below(horizon_limit) -> None:
    out, lim = horizon_limit
    assert lim.certified is not None and lim.failing is not None
    assert lim.failing.value == lim.certified.value - 1
    bad = _bundle(out, lim.failing.as_json())
    assert bad["verdict"] == "NOT CERTIFIED" and "FAIL" in lim.failing.why  # an exact refutation, not a guess


def test_the_search_on_a_dask_cluster_finds_the_serial_bracket(horizon_limit, tmp_path: Path) -> None:
    """Two Dask workers (a trisection, other probes than the serial bisection) end at the
    same adjacent pair, and their bundles re-check."""
    _out, serial = horizon_limit
    lim = limits(OSC, "mpc.horizon", out=tmp_path, workers=2, mode="local", dask_processes=False, progress=lambda _m: None)
    assert lim.certified is not None and lim.failing is not None and serial.certified and serial.failing
    assert (lim.certified.value, lim.failing.value) == (serial.certified.value, serial.failing.value)
    assert {p.value for p in lim.probes} != {p.value for p in serial.probes}  # a different search, same answer
    for probe in (lim.certified, lim.failing):
        assert all(f.ok for f in check_bundle(_bundle(tmp_path, probe.as_json())))


def test_the_index_of_a_results_folder_links_its_limits(w_limit) -> None:
    """``certify report DIR`` lists each limits.json with its bracket and page, beside the
    probes' bundles."""
    out, lim = w_limit
    assert main(["report", str(out)]) == 0
    page = (out / "index.html").read_text(encoding="utf-8")
    assert 'href="limits.html"' in page and "bounds.w_inf (larger is better)" in page
    assert f"<td>{lim.certified.text}</td>" in page and f"{lim.failing.text}: {lim.failing.verdict}" in page
    assert page.count("certificate.json") == len(list(out.glob("*/certificate.json")))  # every probe a row


class _Fake(_Search):
    """A search whose verdicts come from a function, not from certify (the logic alone)."""

    def __init__(self, verdict: Any, key: str = "bounds.w_inf") -> None:
        super().__init__({}, PARAMETERS[key], Path("."), None, lambda _m: None)  # type: ignore[arg-type]
        self.verdict = verdict

    def probe(self, values: list[Fraction]) -> None:
        for v in values:
            self.done.setdefault(v, Probe(v, f"{float(v):.6g}", self.verdict(v)))


def test_monotonicity_is_checked_not_assumed() -> None:
    """CERTIFIED below 1 and on a small island near 8: the bracket found near 1 is
    reported as holding for the probes made, with the island named."""

    def verdict(v: Fraction) -> str:
        return "CERTIFIED" if v <= 1 or Fraction(79, 10) <= v <= Fraction(81, 10) else "INCONCLUSIVE"

    lim = _bracket(
        _Fake(verdict), Fraction(1, 64), Fraction(64), 0.01, lambda _s, _n: 7
    )  # a 7-section meets the island at 8
    assert lim.certified is not None and lim.failing is not None
    assert lim.certified.value <= 1 < lim.failing.value <= lim.certified.value * Fraction(101, 100)
    assert not lim.monotone and "not monotone" in lim.note and "= 8 is CERTIFIED" in lim.note
    plain = _bracket(
        _Fake(lambda v: "CERTIFIED" if v <= 1 else "NOT CERTIFIED"), Fraction(1, 64), Fraction(64), 0.01, lambda *_: 1
    )
    assert plain.monotone and plain.certified is not None and plain.failing is not None
    assert plain.certified.value <= 1 < plain.failing.value


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--vary", "bounds.x_inf"], "--vary"),
        (["--vary", "bounds.w_inf", "--range", "0.01", "0.001"], "--range"),
        (["--vary", "mpc.horizon", "--range", "2.5", "8"], "--range"),
        (["--vary", "bounds.w_inf", "--rel-tol", "0"], "--rel-tol"),
        (["--vary", "network.failures"], "[network]"),
        (["--vary", "bounds.w_inf", "--vary", "mpc.horizon", "--vary", "bounds.u_inf"], "--vary"),
    ],
)
def test_bad_limits_requests_name_the_option(tmp_path: Path, capsys: Any, args: list[str], words: str) -> None:
    assert main(["limits", "oscillators", "--out", str(tmp_path), *args]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err


def test_two_parameters_give_a_region(tmp_path: Path) -> None:
    reg = api_limits(
        Scenario.from_toml(example_text("oscillators")),
        "bounds.w_inf",
        over="mpc.horizon",
        out=tmp_path,
        value_range=("0.001", "0.02"),
        rel_tol=0.3,
    )
    assert len(reg.rows) == 5 and reg.rows[0][0] == "1" and reg.rows[-1][0] == "40"  # N over [1, 4·10]
    data = json.loads((tmp_path / "limits.json").read_text(encoding="utf-8"))
    assert data["over"] == "mpc.horizon" and len(data["region"]) == len(reg.rows)
    for _v, lim in reg.rows:
        if lim.certified is not None:
            assert _bundle(tmp_path, lim.certified.as_json())["verdict"] == "CERTIFIED"
    page = (tmp_path / "limits.html").read_text(encoding="utf-8")
    probes = sum(len(r["probes"]) for r in data["region"])
    assert page.count("<svg") == 1 and page.count("<use") >= probes  # every probe of the grid is a marker
    assert page.count("bundle</a>") == sum(1 for r in data["region"] if r["certified"])


def _forged_failing_probe(out: Path, copy: Path) -> tuple[Path, dict[str, Any], Path]:
    """A copy of a search's folder whose failing probe's bundle was edited to CERTIFIED."""
    import shutil

    shutil.copytree(out, copy)
    data = json.loads((copy / "limits.json").read_text(encoding="utf-8"))
    path = copy / data["failing"]["bundle"]
    forged = json.loads(path.read_text(encoding="utf-8"))
    forged["verdict"] = "CERTIFIED"
    path.write_text(json.dumps(forged), encoding="utf-8")
    return copy, data, path


def test_a_resumed_search_rechecks_its_probes_and_runs_a_forged_one_again(w_limit, tmp_path: Path) -> None:
    """A probe's bundle on disk is evidence, not a result: the failing probe edited to
    CERTIFIED (it no longer passes certify check) is run again, and the limit is the true one."""
    out, lim = w_limit
    copy, data, path = _forged_failing_probe(out, tmp_path / "forged")
    again = limits(OSC, "bounds.w_inf", out=copy, progress=lambda _m: None)
    assert again.failing is not None and again.failing.text == lim.failing.text
    assert again.failing.verdict != "CERTIFIED" and again.certified.text == lim.certified.text
    rerun = json.loads(path.read_text(encoding="utf-8"))
    assert rerun["verdict"] != "CERTIFIED" and all(f.ok for f in check_bundle(rerun))


def test_the_index_shows_no_verdict_from_a_bundle_that_does_not_check(w_limit, tmp_path: Path) -> None:
    from reports import render_index

    out, _lim = w_limit
    copy, data, _path = _forged_failing_probe(out, tmp_path / "index")
    data["certified"] = {**data["failing"], "verdict": "CERTIFIED"}  # limits.json edited to claim it
    (copy / "limits.json").write_text(json.dumps(data), encoding="utf-8")
    page = render_index(copy)
    assert "does not pass certify check (claims CERTIFIED)" in page
    assert f"{data['failing']['value']} claimed; its bundle does not pass certify check" in page


def test_the_notes_say_what_the_ends_are() -> None:
    """A refused end is said to be refused (not "not certified"), and N = 1 certified is
    the shortest horizon there is, not "a limit beyond mpc.horizon = 1"."""
    refused = _bracket(
        _Fake(lambda v: "INVALID" if v < Fraction(1, 10**6) else "CERTIFIED"),
        Fraction(1, 10**9),
        Fraction(1),
        0.01,
        lambda *_: 1,
    )
    assert "was refused as input" in refused.note and "not certified even" not in refused.note
    short = _bracket(_Fake(lambda v: "CERTIFIED", "mpc.horizon"), Fraction(1), Fraction(8), 0.01, lambda *_: 1)
    assert short.certified is not None and short.certified.value == 1
    assert "shortest horizon there is" in short.note and "beyond" not in short.note


def test_one_entry_of_a_bound_is_varied_in_the_scenarios_units(tmp_path: Path) -> None:
    """``--vary bounds.relative_inf[1]`` varies the speed entry only; the whole bound's
    probes show the factor and the bound it gives, not the factor as if it were the value."""
    from certify.campaigns.limits import _setup, _shown

    platoon = tomllib.loads(example_text("platoon6_spacing"))
    osc = tomllib.loads(example_text("oscillators").replace("w_inf = 0.003", "w_inf = 0.003\nrelative_inf = [0.5, 0.4]"))
    lim = limits(
        osc,
        "bounds.relative_inf[1]",
        value_range=("0.15", "0.3"),
        rel_tol=0.5,
        out=tmp_path / "one",
        progress=lambda _m: None,
    )
    assert lim.parameter == "bounds.relative_inf[1]" and lim.certified is not None and lim.failing is not None
    good = json.loads((tmp_path / "one" / lim.certified.bundle).read_text(encoding="utf-8"))
    entries = [Fraction(v) for v in good["scenario"]["bounds"]["relative_inf"]]
    assert entries[0] == Fraction(1, 2) and entries[1] == Fraction(lim.certified.text)  # entry 0 kept, entry 1 probed
    whole = PARAMETERS["bounds.relative_inf"]
    assert _shown(platoon, whole, Fraction(2)) == "×2 = [1, 1]" and lim.certified.label == lim.certified.text
    scalar = {**platoon, "bounds": {**platoon["bounds"], "relative_inf": 0.5}}
    p = _setup(scalar, "bounds.relative_inf[0]")  # a scalar bound becomes the list it means
    assert p.entry == 0 and scalar["bounds"]["relative_inf"] == [0.5, 0.5]
    with pytest.raises(ScenarioError) as err:
        limits(platoon, "bounds.relative_inf[2]", out=tmp_path / "bad", progress=lambda _m: None)
    assert err.value.field == "--vary" and "[0] to [1]" in err.value.message


def test_a_pool_starts_only_for_probes_that_pay_for_it(monkeypatch) -> None:
    """Probes shorter than POOL_WORTH_SECONDS stay in this process (a bisection, as with one
    worker); longer ones widen the search to one point per worker."""
    from certify.campaigns import sweep

    asked: list[tuple[float, int]] = []

    def widen(seconds: float, remaining: int) -> int:
        asked.append((seconds, remaining))
        return 1 if not sweep.worth_a_pool(seconds, remaining, 2) else 2

    lim = _bracket(_Fake(lambda v: "CERTIFIED" if v <= 1 else "INCONCLUSIVE"), Fraction(1, 64), Fraction(64), 0.01, widen)
    assert len(asked) == 1 and asked[0][0] < sweep.POOL_WORTH_SECONDS  # the fake probes take no time
    serial = _bracket(
        _Fake(lambda v: "CERTIFIED" if v <= 1 else "INCONCLUSIVE"), Fraction(1, 64), Fraction(64), 0.01, lambda *_: 1
    )
    assert [p.value for p in lim.probes] == [p.value for p in serial.probes]
    assert not sweep.worth_a_pool(1.0, 10, 2) and sweep.worth_a_pool(sweep.POOL_WORTH_SECONDS, 2, 2)
    assert not sweep.worth_a_pool(60.0, 10, 1) and not sweep.worth_a_pool(60.0, 1, 2)
