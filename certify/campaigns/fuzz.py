"""``certify fuzz``: property campaigns over generated scenarios, on Hypothesis.

Each property is one Hypothesis campaign over :mod:`certify.campaigns.strategies`; a failure is
shrunk by Hypothesis and written as a scenario TOML (and, for relational properties, the
transformed variant) that ``certify run`` reproduces.

Properties
----------
soundness
    no simulation contradicts a PASS (vertex and adversarial disturbances for the tube
    scheme; Algorithm 2 and the linear protocol for the distributed one).
check
    ``certify check`` re-verifies every PASS and exact FAIL of the bundle.
relabel
    permuting the agents leaves the verdict and every margin unchanged.
coordinates
    permuting and sign-flipping the state coordinates (boxes map to boxes) leaves the
    verdict unchanged.
monotone_w, monotone_u (tube)
    CERTIFIED stays CERTIFIED when the disturbance bound is halved or the input bound
    doubled.
"""

from __future__ import annotations

import copy
import math
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, Verbosity, given, settings
from hypothesis import seed as hseed
from hypothesis import strategies as st
from hypothesis.errors import Flaky, HypothesisException

from certify.campaigns.strategies import scenario_documents
from certify.input.scenario import Scenario, scenario_from_dict, scenario_to_toml
from certify.trusted.checker import check_bundle
from certify.trusted.core.exact import format_rational
from certify.trusted.core.forms import form_of
from certify.trusted.core.scenario import graph_from_section

__all__ = ["PROPERTIES", "CampaignResult", "run_campaign", "fuzz"]

MARGIN_RTOL = 1e-6
"""Relative tolerance for comparing margins of relabelled scenarios (margins are floats
read off exact or solver data; the verdicts are compared exactly)."""


class PropertyViolationError(Exception):
    """A property does not hold for the example."""


@dataclass
class Outcome:
    verdict: str
    margins: dict[str, float]
    contradictions: list[Any]
    findings_failed: list[str]
    statuses: dict[str, str] = field(default_factory=dict)


def _evaluate(s: Scenario, *, sim: bool = False, check: bool = False) -> Outcome:
    from certify.run import execute

    run = execute(s, command="certify fuzz", simulate=sim, not_simulated="fuzz")
    r, cc = run.result, run.crosscheck
    failed: list[str] = []
    if check:
        failed = [str(f) for f in check_bundle(run.bundle) if not f.ok]
    margins = {c.id: float(c.margin) for c in r.certificates if c.margin is not None and math.isfinite(c.margin)}
    statuses = {c.id: c.status.value for c in r.certificates}
    return Outcome(r.verdict.value, margins, [c.as_json() for c in cc.contradictions], failed, statuses)


# ----------------------------------------------------------------- transformations


def relabel(doc: dict[str, Any], perm: list[int]) -> dict[str, Any]:
    """Agent i becomes agent perm[i] (edges, weights, initial states and per-agent
    deviation bounds follow); ``doc`` is a canonical scenario or a document whose graph
    is given as edges or a Laplacian."""

    out = _copy(doc)
    graph, _canon = graph_from_section(doc["graph"])
    out["graph"] = graph.relabelled(perm).to_canonical()

    def move(rows: list[Any]) -> list[Any]:
        new: list[Any] = [None] * len(rows)
        for i, row in enumerate(rows):
            new[perm[i]] = row
        return new

    out["initial"] = {"x0": move(doc["initial"]["x0"])}
    if isinstance(doc.get("dmpc", {}).get("delta"), list):
        out["dmpc"]["delta"] = move(doc["dmpc"]["delta"])
    out["name"] = doc["name"] + "-relabelled"
    return out


def transform_coordinates(doc: dict[str, Any], perm: list[int], signs: list[int]) -> dict[str, Any]:
    """x ↦ Sx with S a signed permutation: A ↦ SASᵀ, B ↦ SB, x0 ↦ Sx0, Q ↦ SQSᵀ,
    S2 ↦ SS2Sᵀ, K ↦ KSᵀ, the per-state w, relative and absolute bounds permuted (a box maps to
    a box)."""

    n = len(perm)

    def f(v: Any) -> Fraction:
        return Fraction(str(v))

    def sim(M: list[list[Any]]) -> list[list[str]]:  # (S M Sᵀ)[perm[i]][perm[j]] = s_i s_j M[i][j]
        out = [[""] * n for _ in range(n)]
        for i in range(n):
            for j in range(n):
                out[perm[i]][perm[j]] = format_rational(signs[i] * signs[j] * f(M[i][j]))
        return out

    def rows(M: list[list[Any]]) -> list[list[str]]:  # S M
        out: list[list[str]] = [[] for _ in range(n)]
        for i in range(n):
            out[perm[i]] = [format_rational(signs[i] * f(v)) for v in M[i]]
        return out

    def vec(x: list[Any]) -> list[str]:
        out = [""] * n
        for i in range(n):
            out[perm[i]] = format_rational(signs[i] * f(x[i]))
        return out

    d = _copy(doc)
    d["agents"] = {"A": sim(doc["agents"]["A"]), "B": rows(doc["agents"]["B"])}
    d["initial"] = {"x0": [vec(x) for x in doc["initial"]["x0"]]}
    if "Q" in doc.get("design", {}):
        d["design"]["Q"] = sim(doc["design"]["Q"])
    if "K" in doc.get("design", {}):  # K ↦ K Sᵀ: column perm[j] gets s_j K[:, j]
        K = doc["design"]["K"]
        newK = [[""] * n for _ in K]
        for r, row in enumerate(K):
            for j in range(n):
                newK[r][perm[j]] = format_rational(signs[j] * f(row[j]))
        d["design"]["K"] = newK
    section = form_of(doc).section  # the scheme's own section holds its S2
    if section is not None:
        d[section]["S2"] = sim(doc[section]["S2"])
    for key in ("w_inf", "relative_inf", "x_inf"):  # per-state boxes: permuted (a sign keeps a box)
        v = doc.get("bounds", {}).get(key)
        if isinstance(v, list):
            d["bounds"][key] = [v[perm.index(i)] for i in range(n)]
    d["name"] = doc["name"] + "-coordinates"
    return d


def _copy(doc: dict[str, Any]) -> dict[str, Any]:

    return copy.deepcopy(doc)


def _scaled(doc: dict[str, Any], key: str, factor: Any) -> dict[str, Any]:

    d = _copy(doc)
    d["bounds"][key] = format_rational(Fraction(str(doc["bounds"][key])) * factor)
    d["name"] = doc["name"] + f"-{key}"
    return d


# ----------------------------------------------------------------- properties


@dataclass
class Example:
    """What one property evaluation saw (for the summary)."""

    verdicts: list[str]
    margins: dict[str, float]


def _p_soundness(doc: dict[str, Any], _extra: Any) -> tuple[Example, dict[str, Any] | None]:
    o = _evaluate(scenario_from_dict(doc), sim=True)
    if o.contradictions:
        a = o.contradictions[0]
        raise PropertyViolationError(
            f"soundness: {a['claim']} contradicted by the {a['family']} simulation at step {a['step']}: {a['detail']}"
        )
    return Example([o.verdict], o.margins), None


def _p_check(doc: dict[str, Any], _extra: Any) -> tuple[Example, dict[str, Any] | None]:
    o = _evaluate(scenario_from_dict(doc), check=True)
    if o.findings_failed:
        raise PropertyViolationError("check: certify check rejects the bundle: " + o.findings_failed[0])
    return Example([o.verdict], o.margins), None


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= MARGIN_RTOL * max(abs(a), abs(b)) + 1e-9


def _relational(doc: dict[str, Any], variant: dict[str, Any], what: str, margins: bool) -> Example:
    o1 = _evaluate(scenario_from_dict(doc))
    o2 = _evaluate(scenario_from_dict(variant))
    if o1.verdict != o2.verdict:
        raise PropertyViolationError(f"{what}: the verdict changes from {o1.verdict} to {o2.verdict}")
    if margins:
        # a PASS margin is a minimum over every agent and row, so relabelling keeps it; a
        # FAIL's margin measures the refutation found (the first agent refuted), which the
        # labelling may change, so it is not compared
        for k in sorted(set(o1.margins) | set(o2.margins)):
            if o1.statuses.get(k) != "PASS" and o2.statuses.get(k) != "PASS":
                continue
            a, b = o1.margins.get(k), o2.margins.get(k)
            if a is None or b is None or not _close(a, b):
                raise PropertyViolationError(f"{what}: the margin of {k} changes from {a} to {b}")
    return Example([o1.verdict, o2.verdict], o1.margins)


def _p_relabel(doc: dict[str, Any], perm: list[int]) -> tuple[Example, dict[str, Any] | None]:
    variant = relabel(doc, perm)
    _CURRENT["variant"] = variant
    return _relational(doc, variant, f"relabel by {[p + 1 for p in perm]}", margins=True), variant


def _p_coordinates(doc: dict[str, Any], extra: tuple[list[int], list[int]]) -> tuple[Example, dict[str, Any] | None]:
    variant = transform_coordinates(doc, *extra)
    _CURRENT["variant"] = variant
    return _relational(doc, variant, f"state permutation {extra[0]} with signs {extra[1]}", margins=False), variant


def _p_monotone(key: str, factor: Any) -> Callable[[dict[str, Any], Any], tuple[Example, dict[str, Any] | None]]:
    def prop(doc: dict[str, Any], _extra: Any) -> tuple[Example, dict[str, Any] | None]:
        o1 = _evaluate(scenario_from_dict(doc))
        if o1.verdict != "CERTIFIED":
            return Example([o1.verdict], o1.margins), None
        variant = _scaled(doc, key, factor)
        _CURRENT["variant"] = variant
        o2 = _evaluate(scenario_from_dict(variant))
        if o2.verdict != "CERTIFIED":
            raise PropertyViolationError(
                f"monotonicity: CERTIFIED with {key} = {doc['bounds'][key]} but {o2.verdict} with {variant['bounds'][key]}"
            )
        return Example([o1.verdict, o2.verdict], o1.margins), variant

    return prop


_CURRENT: dict[str, Any] = {}

PROPERTIES: dict[str, tuple[Callable[..., Any], tuple[str, ...]]] = {
    "soundness": (_p_soundness, ("tube", "dmpc")),
    "check": (_p_check, ("tube", "dmpc")),
    "relabel": (_p_relabel, ("tube", "dmpc")),
    "coordinates": (_p_coordinates, ("tube", "dmpc")),
    "monotone_w": (_p_monotone("w_inf", Fraction(1, 2)), ("tube",)),
    "monotone_u": (_p_monotone("u_inf", 2), ("tube",)),
}
"""name → (property, protocols it applies to)."""


def _strategy(prop: str, protocol: str, n: int) -> st.SearchStrategy[Any]:
    docs = scenario_documents(protocol, n=n, steps=15, variant="any", states=True)
    if form_of({"protocol": protocol}).disturbed:
        docs = docs.map(lambda d: {**d, "simulation": {**d["simulation"], "disturbances": ["vertex", "adversarial"]}})
    if prop == "relabel":
        return docs.flatmap(lambda d: st.tuples(st.just(d), st.permutations(range(d["graph"]["agents"])).map(list)))
    if prop == "coordinates":
        return docs.flatmap(
            lambda d: st.tuples(
                st.just(d),
                st.tuples(st.permutations(range(n)).map(list), st.lists(st.sampled_from((1, -1)), min_size=n, max_size=n)),
            )
        )
    return docs.map(lambda d: (d, None))


# ----------------------------------------------------------------- campaigns


@dataclass
class CampaignResult:
    """One property's campaign."""

    prop: str
    protocol: str
    examples: int = 0
    verdicts: Counter[str] = field(default_factory=Counter)
    smallest_margins: dict[str, float] = field(default_factory=dict)
    counterexample: dict[str, Any] | None = None
    message: str = ""
    files: list[str] = field(default_factory=list)
    seconds: float = 0.0
    budget_exhausted: bool = False


def run_campaign(
    prop: str,
    *,
    protocol: str = "tube",
    examples: int = 10,
    seed: int = 0,
    deadline: float | None = None,
    n: int = 2,
    shrink_budget: float = 120.0,
    progress: Callable[[str], None] | None = None,
) -> CampaignResult:
    """Run one property for up to ``examples`` generated scenarios (shrinking a failure).

    Shrinking stops after ``shrink_budget`` seconds; the smallest failing example found by
    then is the counterexample (Hypothesis' own final replay is then skipped)."""
    fn, protocols = PROPERTIES[prop]
    if protocol not in protocols:
        raise ValueError(f"property {prop!r} applies to {', '.join(protocols)} only")
    res = CampaignResult(prop, protocol)
    last: dict[str, Any] = {}
    t0 = time.monotonic()
    say = progress or (lambda _m: None)

    @settings(
        max_examples=examples,
        database=None,
        deadline=None,
        verbosity=Verbosity.quiet,
        suppress_health_check=list(HealthCheck),
        print_blob=False,
    )
    @hseed(seed)
    @given(_strategy(prop, protocol, n))
    def campaign(case: tuple[dict[str, Any], Any]) -> None:
        if deadline is not None and time.monotonic() > deadline:
            res.budget_exhausted = True
            return
        if "found_at" in last and time.monotonic() > last["found_at"] + shrink_budget:
            return  # shrinking has had its time: keep the smallest failure found so far
        doc, extra = case
        _CURRENT.clear()
        try:
            ex, _variant = fn(doc, extra)
        except PropertyViolationError as exc:
            last.setdefault("found_at", time.monotonic())
            last.update(doc=doc, variant=_CURRENT.get("variant"), message=str(exc))
            raise
        except Exception as exc:  # a crash is a finding too (shrunk like any failure)
            last.setdefault("found_at", time.monotonic())
            last.update(doc=doc, variant=_CURRENT.get("variant"), message=f"crash: {type(exc).__name__}: {exc}")
            raise
        res.examples += 1
        for v in ex.verdicts:
            res.verdicts[v] += 1
        for k, m in ex.margins.items():
            if k not in res.smallest_margins or m < res.smallest_margins[k]:
                res.smallest_margins[k] = m
        say(f"{prop:12} {res.examples:4d}/{examples} examples  {time.monotonic() - t0:7.1f} s")

    try:
        campaign()
    except (Flaky, HypothesisException, Exception):  # every failure of the property is recorded below
        if not last:
            raise
        res.counterexample = last
        res.message = last["message"]
    res.seconds = time.monotonic() - t0
    return res


def _write_counterexample(res: CampaignResult, out: Path, seed: int) -> None:
    from certify.bundle import atomic_write_text

    assert res.counterexample is not None
    out.mkdir(parents=True, exist_ok=True)
    head = (
        f"certify fuzz counterexample: property {res.prop} ({res.protocol}), seed {seed}\n"
        f"{res.message}\n"
        "reproduce: certify run THIS_FILE"
    )
    doc = dict(res.counterexample["doc"])
    doc["name"] = f"fuzz-{res.prop}"
    p = atomic_write_text(out / f"{res.prop}-counterexample.toml", scenario_to_toml(doc, header=head))
    res.files.append(str(p))
    var = res.counterexample.get("variant")
    if var is not None:
        v = dict(var)
        v["name"] = f"fuzz-{res.prop}-variant"
        q = atomic_write_text(
            out / f"{res.prop}-variant.toml",
            scenario_to_toml(v, header=head + "\n(the transformed scenario of the relational property)"),
        )
        res.files.append(str(q))


def fuzz(
    props: list[str],
    *,
    protocol: str = "tube",
    examples: int = 10,
    seed: int = 0,
    out: Path = Path("certify-fuzz"),
    budget: float | None = None,
    n: int = 2,
    shrink_budget: float = 120.0,
    progress: bool = True,
) -> list[CampaignResult]:
    """Run the campaigns; write every shrunk counterexample below ``out``."""
    deadline = None if budget is None else time.monotonic() + budget

    def bar(msg: str) -> None:
        if progress:
            print(f"\r  {msg}", end="", file=sys.stderr, flush=True)

    results = []
    todo = [p for p in props if protocol in PROPERTIES[p][1]]
    for k, p in enumerate(todo):
        # the budget is shared: each property gets an equal part of what is left, so a
        # slow first property cannot leave the others with nothing
        share = None if deadline is None else time.monotonic() + max(0.0, deadline - time.monotonic()) / (len(todo) - k)
        r = run_campaign(
            p,
            protocol=protocol,
            examples=examples,
            seed=seed,
            deadline=share,
            n=n,
            shrink_budget=shrink_budget,
            progress=bar,
        )
        if progress:
            print(file=sys.stderr)
        if r.counterexample is not None:
            _write_counterexample(r, out, seed)
        results.append(r)
    return results
