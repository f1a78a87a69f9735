"""``certify check`` rules for a network that changes (docs/theory.md §13)."""

from __future__ import annotations

from typing import Any

from certify.trusted.common.members import prove_lower
from certify.trusted.common.rules import UPPER_METHODS, prove_upper
from certify.trusted.core import ids
from certify.trusted.core.limits import MAX_EXACT_SPECTRUM_AGENTS
from certify.trusted.core.network import (
    MAX_SCHEME_MEMBERS,
    MODES,
    Network,
    fiedler_lower,
    member_document,
    member_proof_budget,
)
from certify.trusted.core.rules import Context, Refused, Rule, Verified, rational, require
from certify.trusted.core.scenario import Scenario

__all__ = ["NETWORK_RULES"]


def _net(s: Scenario) -> Network:
    require(s.network is not None, "the scenario has no [network]")
    assert s.network is not None
    return s.network


def _decide_connected(s: Scenario, ctx: Context) -> str:
    return "PASS" if _net(s).family.connected(s.graph)[0] else "FAIL"


def _pass_connected(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    try:
        return Verified(_net(s).family.check_connected(s.graph, c["witness"]))
    except ValueError as exc:
        raise Refused(str(exc)) from None


def _fail_connected(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    try:
        return Verified(_net(s).family.check_disconnected(s.graph, c["witness"]))
    except ValueError as exc:
        raise Refused(str(exc)) from None


def _member_lower(s: Scenario, w: dict[str, Any]) -> str:
    lo = rational(w, "lambda_lo")
    require(lo > 0, "λ_lo is not positive")
    how = w.get("lower")
    net = _net(s)
    fam = net.family
    if how == "members":
        count = net.count(s.graph)
        budget = member_proof_budget(s.agents, fam.downdates)
        require(count <= budget, f"{count} members are more than the {budget} proved one by one")
        method = w.get("lower_method")
        want = "inertia" if s.agents <= MAX_EXACT_SPECTRUM_AGENTS else "tree"
        require(method == want, f"the members' lower bounds are proved by {want} at this size")
        assert isinstance(method, str)
        bad = prove_lower(s.graph, fam, lo, method)
        if bad is not None:
            raise Refused(f"λ_lo is not proved below λ2 of {fam.describe(s.graph, bad)}")
        return f"below λ2 of each of the {count} members ({method})"
    require(how == "fiedler", "witness 'lower' must be 'members' or 'fiedler'")
    require(s.graph.is_unweighted, "Fiedler's bound is for unweighted graphs")
    kappa = fam.fiedler_connectivity(s.graph)
    require(kappa is not None and kappa >= 1, "no edge connectivity ≥ 1 is known for every member")
    assert kappa is not None
    require(lo <= fiedler_lower(kappa, s.agents), "λ_lo exceeds Fiedler's bound 2(κ − k)(1 − cos(π/M))")
    return f"Fiedler's bound with κ(G) − k = {kappa}"


def _pass_spectrum(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    ctx.passed(ids.NETWORK_CONNECTED)
    w = c["witness"]
    require(w.get("upper_method") in UPPER_METHODS, f"witness 'upper_method' must be one of {list(UPPER_METHODS)}")
    hi = rational(w, "lambda_hi")
    cover = _net(s).family.cover(s.graph)  # its Laplacian dominates every member's (§13.2)
    how_hi = prove_upper(s, hi, w, cover)
    how_lo = _member_lower(s, w)
    lo = rational(w, "lambda_lo")
    require(lo <= hi, "λ_lo exceeds λ_hi")
    return Verified(f"λ_lo {how_lo}; λ_hi ≥ λM of the members' cover graph ({how_hi}) and so of every member", lo / hi)


def _decide_spectrum(s: Scenario, ctx: Context) -> str | None:
    return "FAIL" if ctx.status(ids.NETWORK_CONNECTED) == "FAIL" else None


def _fail_spectrum(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    require(ctx.status(ids.NETWORK_CONNECTED) == "FAIL", "FAIL needs network.connected FAIL (a member with λ2 = 0)")
    return Verified("a member is disconnected (network.connected FAIL), so no λ_lo > 0 lies below its λ2")


def _pass_switching(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    wg = ctx.passed(ids.GAIN_RICCATI)
    wn = ctx.passed(ids.NETWORK_SPECTRUM)
    require(c["witness"] == {}, "the claim is re-derived from gain.riccati and network.spectrum; the witness is empty")
    lo_g, hi_g = rational(wg, "lambda_lo"), rational(wg, "lambda_hi")
    lo_n, hi_n = rational(wn, "lambda_lo"), rational(wn, "lambda_hi")
    require(lo_g <= lo_n and hi_n <= hi_g, "the gain's interval does not contain the family's")
    return Verified("Theorem N: M(λ) ≺ 0 on an interval containing every member's nonzero spectrum")


def _decide_scheme(s: Scenario, ctx: Context) -> str | None:
    net = _net(s)
    if not MODES[net.switching].members_certify or net.count(s.graph) > MAX_SCHEME_MEMBERS:
        return "INCONCLUSIVE"
    return None


def _member_job(
    s: Scenario, entry: Any, ctx: Context, want: str
) -> tuple[tuple[int, ...], str, tuple[dict[str, Any], list[Any], str]]:
    """One member's label, name and re-check job: its certificates as a bundle of the
    member's scenario, which is rebuilt here from the base scenario and the verified gain
    (never read)."""
    from certify.trusted.core.scenario import scenario_from_dict

    require(isinstance(entry, dict) and set(entry) == {"member", "verdict", "certificates"}, "a member entry is malformed")
    fam = _net(s).family
    try:
        label = fam.parse(s.graph, entry["member"])
    except ValueError as exc:
        raise Refused(str(exc)) from None
    name = fam.describe(s.graph, label)
    wg = ctx.passed(ids.GAIN_RICCATI)
    member = scenario_from_dict(member_document(s.canonical, fam, s.graph, label, wg["K"], wg["P"]))
    certs = entry["certificates"]
    require(isinstance(certs, list), "a member's certificates are not a list")
    require(entry["verdict"] == want, f"the member {name} is not {want}")
    return label, name, (member.canonical, certs, entry["verdict"])


def _recheck(ctx: Context, jobs: list[tuple[dict[str, Any], list[Any], str]]) -> list[list[Any]]:
    if ctx.recheck_all is not None:
        return ctx.recheck_all(jobs)
    require(ctx.recheck is not None, "no checker to re-check a member with")
    assert ctx.recheck is not None
    return [ctx.recheck(*job) for job in jobs]


def _judge(name: str, findings: list[Any]) -> None:
    bad = [f for f in findings if not f.ok]
    if bad:
        raise Refused(f"the member {name}: {bad[0].subject}: {bad[0].detail}")


def _pass_scheme(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    fam = _net(s).family
    entries = c["witness"].get("members")
    labels = list(fam.labels(s.graph))
    want = labels[1:]  # the scenario's own graph is this bundle
    require(isinstance(entries, list) and len(entries) == len(want), f"the witness must hold the {len(want)} members")
    assert isinstance(entries, list)
    # the required flags are the catalogue's: the checker compares each with it (a mismatch
    # fails the bundle), and every line before this one has been verified already
    required = [i for i, c in ctx.certificates.items() if c["required"] and i != ids.NETWORK_SCHEME]
    open_ = [i for i in required if ctx.status(i) != "PASS"]
    require(not open_, f"the scenario's own graph is not certified ({', '.join(open_[:3])})")
    jobs = []
    for entry, label in zip(entries, want, strict=True):
        got, name, job = _member_job(s, entry, ctx, "CERTIFIED")
        require(got == label, "the members are not in the family's order")
        jobs.append((name, job))
    for (name, _job), findings in zip(jobs, _recheck(ctx, [j for _n, j in jobs]), strict=True):
        _judge(name, findings)
    return Verified(f"every one of the {len(labels)} members certified (each re-checked in full here)")


def _fail_scheme(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    entries = c["witness"].get("members")
    require(isinstance(entries, list) and len(entries) == 1, "a refutation holds one member")
    assert isinstance(entries, list)
    label, name, job = _member_job(s, entries[0], ctx, "NOT CERTIFIED")
    require(label != next(iter(_net(s).family.labels(s.graph))), "the refuting member is the scenario's own graph")
    _judge(name, _recheck(ctx, [job])[0])
    return Verified(f"the member {name} re-checked: NOT CERTIFIED")


NETWORK_RULES: dict[str, Rule] = {
    ids.NETWORK_CONNECTED: Rule(_pass_connected, _fail_connected, _decide_connected),
    ids.NETWORK_SPECTRUM: Rule(_pass_spectrum, _fail_spectrum, _decide_spectrum),
    ids.GAIN_SWITCHING: Rule(_pass_switching),
    ids.NETWORK_SCHEME: Rule(_pass_scheme, _fail_scheme, _decide_scheme),
}
"""The checker's rules for ``[network]`` (every scheme)."""
