"""Every CERTIFIED is true of the network as deployed (docs/theory.md §13.4, §13.6, §13.7).

- the pairs a relative state bound constrains are the scenario's, the same for every member
  of a ``[network]`` family: a failed link does not drop a spacing bound;
- under arbitrary switching no required line is a claim about the scenario's graph's own
  closed loop: the tube's disagreement bound is Theorem T′'s β′, recomputed by the checker;
- each line's claim says which graph or family it is for.
"""

from __future__ import annotations

import copy
import json
from fractions import Fraction
from typing import Any

import numpy as np
import pytest

from certify.bundle import make_bundle
from certify.crosscheck import tube_crosscheck
from certify.crosscheck.tube import _switching_envelope
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.catalogue import catalogue
from certify.trusted.checker import check_bundle
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.graph import Graph
from certify.trusted.core.network import member_document
from certify.trusted.core.scenario import scenario_from_dict
from certify.trusted.core.spread import resistance_bound

PLATOON = example_text("platoon6_spacing")
RING = (
    PLATOON.replace('family = "path"', 'family = "cycle"').replace(
        "x0 = [[0.2, 0.05], [0.1, -0.05], [0, 0], [-0.1, 0.05], [-0.15, 0], [-0.2, -0.05]]",
        "x0 = [[0.22, 0.15], [-0.23, -0.15], [-0.15, -0.1], [-0.05, -0.05], [0.05, 0.05], [0.15, 0.1]]",
    )
    + '\n[network]\nfailures = 1\nswitching = "static"\n'
)


def _cert(b: dict[str, Any], ident: str) -> dict[str, Any]:
    return next(c for c in b["certificates"] if c["id"] == ident)


# ----------------------------------------------------------------- the constrained pairs


def test_every_member_of_a_static_family_constrains_the_scenarios_pairs() -> None:
    """The hold-out: six double integrators on a ring, one link may be down.  The member
    without link (1, 2) used to constrain only its own five links, so |x1 − x2| was not
    bounded there (0.58 > 0.5 simulated).  Every member now constrains the ring's six pairs."""
    s = loads_scenario(RING)
    assert s.network is not None
    fam = s.network.family
    want = s.state_pairs
    assert len(want) == 6 and (0, 1) in want
    for label in fam.labels(s.graph):
        doc = member_document(s.canonical, fam, s.graph, label, [["-1", "-1"]], [["1", "0"], ["0", "1"]])
        member = scenario_from_dict(doc)
        assert member.state_pairs == want, label
        gone = set(s.graph.edges) - set(member.graph.edges)
        assert gone <= set(member.state_pairs)  # a failed link's pair is still constrained


def test_an_explicit_list_of_pairs_is_read_and_kept_in_canonical_form() -> None:
    text = PLATOON.replace("relative_inf = [0.5, 0.5]", "relative_inf = [0.5, 0.5]\nrelative_pairs = [[3, 1], [1, 2]]")
    s = loads_scenario(text)
    assert s.state_pairs == ((0, 1), (0, 2)) and s.pair_count == 2
    assert s.canonical["bounds"]["relative_pairs"] == [[1, 2], [1, 3]]
    assert scenario_from_dict(json.loads(json.dumps(s.canonical))).state_pairs == s.state_pairs
    assert "(1, 3)" in s.pairs_label


@pytest.mark.parametrize(
    ("pairs", "field", "words"),
    [
        ("[]", "bounds.relative_pairs", "at least one pair"),
        ("[[1, 1]]", "bounds.relative_pairs[0]", "two different agents"),
        ("[[1, 7]]", "bounds.relative_pairs[0]", "≤ 6"),
        ("[[0, 2]]", "bounds.relative_pairs[0]", "≥ 1"),
        ("[[1, 2], [2, 1]]", "bounds.relative_pairs[1]", "second time"),
        ('[["a", 2]]', "bounds.relative_pairs[0]", "integer"),
        ("[[1.0, 2]]", "bounds.relative_pairs[0]", "integer"),
        ("[[1, 2, 3]]", "bounds.relative_pairs[0]", "pair [i, j]"),
        ("[1, 2]", "bounds.relative_pairs[0]", "pair [i, j]"),
        ('"some"', "bounds.relative_pairs", "list of pairs"),
        ("[[[[1]]]]", "bounds.relative_pairs[0]", "pair [i, j]"),
    ],
)
def test_a_bad_pair_list_is_refused_by_name(pairs: str, field: str, words: str) -> None:
    text = PLATOON.replace("relative_inf = [0.5, 0.5]", f"relative_inf = [0.5, 0.5]\nrelative_pairs = {pairs}")
    with pytest.raises(ScenarioError) as err:
        loads_scenario(text)
    assert err.value.field == field and words in err.value.message


def test_the_resistance_bound_counts_weights_and_listed_pairs() -> None:
    """R_ij ≤ Σ 1/w along a path: one link of weight 1/2 has R = 2, not 1."""
    path = Graph(3, ((0, 1), (1, 2)), None)
    assert resistance_bound(path, "edges") == 1
    assert resistance_bound(path, ((0, 2),)) == 2  # the exact R of a path of two unit links
    assert resistance_bound(path, "all") == 4  # twice the eccentricity of agent 1
    weighted = Graph(3, ((0, 1), (1, 2)), (Fraction(1, 2), Fraction(4)))
    assert resistance_bound(weighted, "edges") == 2
    assert resistance_bound(weighted, ((0, 2),)) == Fraction(9, 4)
    L = np.array([[0.5, -0.5, 0], [-0.5, 4.5, -4], [0, -4, 4]])
    pinv = np.linalg.pinv(L)
    for (i, j), bound in (((0, 1), 2), ((0, 2), Fraction(9, 4)), ((1, 2), 2)):
        R = pinv[i, i] + pinv[j, j] - 2 * pinv[i, j]
        assert float(bound) + 1e-12 >= R  # the bound holds for the true effective resistance
    assert resistance_bound(Graph(3, ((0, 1),), None), ((0, 2),)) is None  # disconnected


# ----------------------------------------------------------------- scope under [network]


def test_under_arbitrary_switching_no_required_line_is_about_the_graphs_own_closed_loop() -> None:
    s = loads_scenario(example_text("oscillators_switching"))
    entries = {e.id: e for e in catalogue(s)}
    for ident in ("tube.recursive_feasibility", "tube.disagreement_bound", "gain.cost_bound"):
        assert not entries[ident].required and "not claimed under switching" in entries[ident].statement
    assert entries["tube.switching"].required and "β′" in entries["tube.switching"].statement
    assert "every switching sequence" in entries["tube.switching"].statement
    for e in entries.values():
        if e.required:
            assert e.scope in ("agents", "graph", "members", "switching"), e.id
    d = loads_scenario(example_text("dmpc5_designed_switching"))
    d = getattr(d, "placeholder", d)  # designed from Q and R: the catalogue is known before the design
    dmpc = {e.id: e for e in catalogue(d)}
    assert not dmpc["dmpc.recursive_feasibility"].required and not dmpc["dmpc.convergence"].required
    assert dmpc["dmpc.switching"].required


def test_a_static_family_claims_every_member_without_contradicting_itself() -> None:
    s = loads_scenario(example_text("oscillators_cycle_failures"))
    entries = {e.id: e for e in catalogue(s)}
    assert "not certified by this release" not in entries["network.scheme"].statement
    assert "every member" in entries["network.scheme"].statement
    assert entries["tube.disagreement_bound"].required  # the scenario's graph is a member
    assert "for the scenario's graph, every link up" in entries["tube.disagreement_bound"].statement
    plain = loads_scenario(example_text("oscillators"))
    assert all("[for " not in e.statement and "[under " not in e.statement for e in catalogue(plain))


@pytest.fixture(scope="module")
def switching_run() -> Any:
    r = run_certificates(loads_scenario(example_text("oscillators_switching")))
    return r, json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))


def test_theorem_t_prime_bound_is_recomputed_and_a_forged_one_refused(switching_run) -> None:
    r, b = switching_run
    assert b["verdict"] == "CERTIFIED" and all(f.ok for f in check_bundle(b))
    c = _cert(b, "tube.switching")
    beta = Fraction(c["witness"]["beta"])
    # independently, in floats: √(2 max (P⁻¹)_ii)·σ_W/(1 − ρ) with T′'s own numbers
    info = c["info"]
    inv = np.linalg.inv(np.array([[float(Fraction(v)) for v in row] for row in _ellipsoid_P(b)]))
    want = np.sqrt(2 * inv.diagonal().max()) * info["sigma_W"] / (1 - info["rho"])
    assert want <= float(beta) <= want * (1 + 1e-6)
    base = Fraction(_cert(b, "tube.disagreement_bound")["witness"]["beta"])
    assert beta > base  # the scenario's graph's β is smaller: it is not the claim under switching
    forged = copy.deepcopy(b)
    _cert(forged, "tube.switching")["witness"]["beta"] = str(beta - Fraction(1, 2**40))
    assert not all(f.ok for f in check_bundle(forged))


def test_the_switched_runs_are_held_to_theorem_t_primes_bound_at_every_step(switching_run) -> None:
    """T′ bounds the disagreement at every step, not only in the limit; a forged, smaller β′
    makes the claimed switched runs raise the alarm."""
    r, _b = switching_run
    bound = _switching_envelope(r)
    assert bound is not None and abs(bound(10**6) - _beta(r)) < 1e-9  # the envelope tends to β′
    cc = tube_crosscheck(r)
    runs = {k: v for k, v in cc.families.items() if k.endswith(" switching")}
    assert set(runs) == {"random switching", "burst switching", "adversarial switching", "spreading switching"}
    assert not cc.contradictions
    for run in runs.values():
        assert all(dis <= bound(k) * (1 + 1e-6) for k, dis in enumerate(run.disagreement))
    from dataclasses import replace

    certs = tuple(
        replace(c, info={**c.info, "beta": c.info["beta"] / 4}) if c.id == "tube.switching" else c for c in r.certificates
    )
    alarms = tube_crosscheck(replace(r, certificates=certs)).contradictions
    assert any(a.claim == "tube.switching" and "exceeds T′'s" in a.detail for a in alarms)


def _beta(r: Any) -> float:
    return float(next(c for c in r.certificates if c.id == "tube.switching").info["beta"])


def _ellipsoid_P(b: dict[str, Any]) -> Any:
    w = _cert(b, "tube.terminal_constraints")["witness"]
    return w["P"]


def test_the_spreading_adversary_breaks_the_graphs_beta_but_not_theorem_t_primes() -> None:
    """The hold-out: the switched loop, members and disturbances chosen by an adversary,
    goes above tube.disagreement_bound's β (computed for the cycle's Φ alone: 0.0148) —
    the claim that was required under switching and was false — and stays below Theorem
    T′'s per-step bound, which is what is claimed now."""
    text = example_text("oscillators_switching").replace("steps = 60", "steps = 300")
    r = run_certificates(loads_scenario(text))
    beta = float(Fraction(next(c for c in r.certificates if c.id == "tube.disagreement_bound").witness["beta"]))
    cc = tube_crosscheck(r)
    run = cc.families["spreading switching"]
    assert max(run.disagreement) > 1.3 * beta  # the old claim would have raised the alarm
    bound = _switching_envelope(r)
    assert not cc.contradictions and all(v <= bound(k) * (1 + 1e-6) for k, v in enumerate(run.disagreement))


def test_a_network_bundle_written_before_the_scopes_says_how_to_rerun() -> None:
    """oscillators_switching as 95ad5bf wrote it (β of the cycle required under switching):
    it no longer checks, and every differing line says to run it again."""
    import gzip
    from pathlib import Path

    path = Path(__file__).parent / "data" / "bundles" / "95ad5bf" / "oscillators_switching.json.gz"
    old = json.loads(gzip.decompress(path.read_bytes()))
    bad = [f for f in check_bundle(old) if not f.ok]
    differ = [f for f in bad if "statement differs" in f.detail or "required is" in f.detail]
    assert differ and all("certify run scenario.toml" in f.detail for f in differ)
    assert any(f.subject == "tube.disagreement_bound" and "required is True" in f.detail for f in bad)
