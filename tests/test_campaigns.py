"""Public strategies, `certify fuzz` (with a mutant it must catch) and `certify sweep`
(process pool and Dask agree, resumption)."""

import csv
import io
from fractions import Fraction

import pytest
from hypothesis import find, given, settings
from hypothesis import strategies as st

from certify.campaigns.fuzz import relabel, run_campaign, transform_coordinates
from certify.campaigns.strategies import KINDS, connected_graphs, scenario_documents, systems
from certify.campaigns.sweep import TIMING_COLUMNS, load_grid, sweep
from certify.cli import main
from certify.input.scenario import loads_scenario, scenario_from_dict, scenario_to_toml

# ----------------------------------------------------------------- strategies

FIND = settings(database=None, derandomize=True)
"""find() shrinks best-effort; derandomised it is the same minimal example on every machine."""


@given(st.sampled_from(["tube", "dmpc"]).flatmap(lambda p: scenario_documents(p, max_agents=5, n=2)))
def test_generated_scenarios_load_validate_and_round_trip_through_toml(doc):
    s = scenario_from_dict(doc)
    again = loads_scenario(scenario_to_toml(s.canonical))
    assert again.canonical == s.canonical and again.sha256 == s.sha256


@given(st.sampled_from(KINDS).flatmap(lambda k: st.tuples(st.just(k), systems(n=3, m=1, kind=k))))
def test_systems_have_the_requested_spectral_class(case):
    import numpy as np

    kind, (A, B) = case
    rho = max(abs(np.linalg.eigvals(np.array([[float(v) for v in r] for r in A]))))
    if kind == "stable":
        assert rho < 1
    elif kind == "unstable":
        assert rho > 1
    else:
        assert abs(rho - 1) < 1e-12
    from certify.trusted.core.proofs import is_controllable, semistability

    assert is_controllable(A, B)
    if kind == "semistable":
        assert semistability(A)[0]


@given(connected_graphs(min_agents=2, max_agents=7))
def test_graphs_are_connected(g):
    import networkx as nx

    assert nx.is_connected(g)


def test_generated_values_shrink_to_small_readable_cases():
    doc = find(scenario_documents("tube"), lambda d: True, settings=FIND)
    assert doc["graph"]["agents"] == 2 and len(doc["graph"]["edges"]) == 1
    # shrinking reaches the smallest scales (how far depends on Hypothesis' version)
    assert all(abs(Fraction(v)) <= Fraction(1, 10) for row in doc["initial"]["x0"] for v in row)


def test_transformations_give_valid_scenarios_and_identity_is_identity():
    doc = find(scenario_documents("tube", min_agents=3), lambda d: d["graph"]["agents"] == 3, settings=FIND)
    r = scenario_from_dict(relabel(doc, [2, 0, 1]))
    assert r.agents == 3
    same = scenario_from_dict(transform_coordinates(doc, [0, 1], [1, 1]))
    base = scenario_from_dict(doc)
    assert same.A == base.A and same.B == base.B and same.x0 == base.x0
    flipped = scenario_from_dict(transform_coordinates(doc, [1, 0], [1, -1]))
    assert flipped.A[1][1] == base.A[0][0] and flipped.B[1][0] == base.B[0][0] and flipped.B[0][0] == -base.B[1][0]


# ----------------------------------------------------------------- certify fuzz


def test_short_campaign_runs_clean(tmp_path, capsys):
    code = main(["fuzz", "--examples", "3", "--property", "soundness", "--property", "relabel", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "no counterexample found" in out and "soundness" in out and "relabel" in out
    assert list(tmp_path.iterdir()) == []


def test_campaign_catches_a_tightening_that_forgets_a_term(tmp_path, monkeypatch, capsys):
    """A mutant in the tube certificate (σ_t drops the s = 0 term) is caught by the
    `check` property, shrunk, and written as a scenario that `certify run` reproduces."""
    from fractions import Fraction

    import certify.tube.certificates as tube
    from certify.trusted.tube.model import TubeModel, mat_to_rows

    class Mutant(TubeModel):
        def tightening(self, t_max):
            out = [[Fraction(0)] * len(self.g)]
            GLK = self.G * self.LK
            for s_ in range(t_max):
                rows = mat_to_rows(GLK * self.phi_power(s_))
                out.append([out[-1][r] + (self.support_w(rows[r]) if s_ > 0 else 0) for r in range(len(self.g))])
            return out

    monkeypatch.setattr(tube, "TubeModel", Mutant)
    code = main(
        ["fuzz", "--property", "check", "--examples", "6", "--states", "1", "--shrink-budget", "5", "--out", str(tmp_path)]
    )
    out = capsys.readouterr().out
    assert code == 1 and "COUNTEREXAMPLE (check)" in out and "tube.tightened_inputs" in out
    ce = tmp_path / "check-counterexample.toml"
    s = loads_scenario(ce.read_text())
    assert s.n == 1 and 2 <= s.agents <= 4
    # `certify run` reproduces it: with the mutant in place its bundle fails `certify check`
    assert main(["run", str(ce), "--out", str(tmp_path / "run"), "--no-sim", "--no-report"]) in (0, 1, 3)
    assert main(["check", str(tmp_path / "run" / "certificate.json")]) == 1


def test_campaign_reports_a_failing_relational_property_with_its_variant(tmp_path, monkeypatch):
    """A deliberately label-dependent verdict (a mutant) is found and both scenarios written.
    The mutant's evaluation is a stub (no certification: the campaign's generation, relational
    check, shrinking and writing are what is tested; the real evaluation runs in the
    campaigns above)."""
    import certify.campaigns.fuzz as fz

    def biased(s, **kw):
        leaf = s.laplacian[0][0] == 1 and s.agents > 2  # agent 1 is a leaf
        return fz.Outcome("INCONCLUSIVE" if leaf else "CERTIFIED", {}, [], [], {})

    monkeypatch.setattr(fz, "_evaluate", biased)
    r = run_campaign("relabel", examples=25, seed=0, shrink_budget=20)
    assert r.counterexample is not None and "verdict changes" in r.message
    assert r.counterexample["doc"]["graph"]["agents"] == 3  # shrunk to the smallest network with a leaf that moves
    fz._write_counterexample(r, tmp_path, 0)
    assert {p.name for p in tmp_path.iterdir()} == {"relabel-counterexample.toml", "relabel-variant.toml"}


def test_fuzz_usage_errors_exit_2(capsys):
    assert main(["fuzz", "--protocol", "dmpc", "--property", "monotone_w"]) == 2
    assert "applies to protocol tube" in capsys.readouterr().err


# ----------------------------------------------------------------- certify sweep


GRID = """
[base]
example = "stable"

[axes]
"bounds.w_inf" = [0.001, 0.002]
"mpc.horizon" = [4, 6]

[options]
out = "out"
no_sim = true
"""


def _rows(path):
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in csv.DictReader(io.StringIO(path.read_text()))]


@pytest.fixture(scope="module")
def pool_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    (d / "grid.toml").write_text(GRID)
    grid = load_grid(d / "grid.toml")
    rows = sweep(grid, mode="pool", workers=2, progress=lambda m: None)
    return d, grid, rows


def test_sweep_writes_bundles_reports_results_and_index(pool_run):
    d, grid, rows = pool_run
    assert len(rows) == 4 and all(r["status"] == "ran" for r in rows)
    for r in rows:
        assert (grid.out / r["name"] / "certificate.json").exists() and (grid.out / r["name"] / "report.html").exists()
        assert main(["check", str(grid.out / r["name"] / "certificate.json")]) == 0
    table = _rows(grid.out / "results.csv")
    assert [t["bounds.w_inf"] for t in table] == ["0.001", "0.001", "0.002", "0.002"]
    assert [t["mpc.horizon"] for t in table] == ["4", "6", "4", "6"]
    index = (grid.out / "index.html").read_text()
    assert all(f'href="{r["name"]}/report.html"' in index for r in rows)


def test_dask_local_cluster_gives_the_same_results(pool_run, tmp_path):
    from dataclasses import replace

    d, grid, _ = pool_run
    g2 = replace(grid, out=tmp_path / "dask")
    sweep(g2, mode="local", workers=2, dask_processes=False, progress=lambda m: None)
    assert _rows(g2.out / "results.csv") == _rows(grid.out / "results.csv")


def test_sweep_resumes_after_an_interruption(pool_run, tmp_path):
    import shutil

    d, grid, rows = pool_run
    from dataclasses import replace

    g2 = replace(grid, out=tmp_path / "resume")
    shutil.copytree(grid.out, g2.out)
    # an interrupted run: one point never finished, another left a half-written temp file
    shutil.rmtree(g2.out / rows[1]["name"])
    (g2.out / rows[2]["name"] / "certificate.json").unlink()
    (g2.out / rows[2]["name"] / ".certificate.json.x.tmp").write_text("{")
    again = sweep(g2, mode="pool", workers=1, progress=lambda m: None)
    assert [r["status"] for r in again] == ["skipped", "ran", "ran", "skipped"]
    assert _rows(g2.out / "results.csv") == _rows(grid.out / "results.csv")


def test_a_resumed_sweep_runs_again_a_point_whose_bundle_was_edited(pool_run, tmp_path):
    """Editing only a point's verdict used to give ``skipped,CERTIFIED`` in results.csv: a
    bundle on disk is re-checked before its verdict is reused."""
    import json
    import shutil
    from dataclasses import replace

    d, grid, rows = pool_run
    g2 = replace(grid, out=tmp_path / "forged")
    shutil.copytree(grid.out, g2.out)
    path = g2.out / rows[0]["name"] / "certificate.json"
    bundle = json.loads(path.read_text())
    true_verdict = bundle["verdict"]
    bundle["verdict"] = "NOT CERTIFIED" if true_verdict == "CERTIFIED" else "CERTIFIED"
    path.write_text(json.dumps(bundle))
    again = sweep(g2, mode="pool", workers=1, progress=lambda m: None)
    assert again[0]["status"] == "ran" and again[0]["verdict"] == true_verdict
    assert [r["status"] for r in again[1:]] == ["skipped"] * (len(again) - 1)


def test_grid_errors_name_the_field_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(GRID.replace("[0.001, 0.002]", '[0.001, "many"]'))
    assert main(["sweep", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bounds.w_inf = many" in err and "Traceback" not in err
    bad.write_text(GRID + "\n[extra]\nx = 1\n")
    assert main(["sweep", str(bad)]) == 2
    assert "grid.extra" in capsys.readouterr().err


def test_the_shipped_grid_validates():
    grid = load_grid("examples/grids/oscillators_grid.toml")
    assert len(grid.points) == 6 and grid.no_sim
    assert len({p["name"] for p in grid.points}) == 6
