"""``certify check``: re-derive a bundle with exact rational arithmetic only.

A bundle is evidence, never trusted as stored.  The checker

1. reads the bundle strictly (:mod:`certify.trusted.core.jsonio`) and checks its structure;
2. re-validates the stored scenario (:mod:`certify.trusted.core.scenario`), which must be in
   canonical form, and recomputes its sha256 and the certificates' digest;
3. derives the scenario's catalogue (:mod:`certify.trusted.catalogue`) and fails on a
   missing, unknown, duplicated or reordered certificate and on a ``required`` flag or a
   premise list that differs from it;
4. re-proves every PASS and every FAIL from its witness, decides outright the claims it
   can decide from the scenario alone (and then requires the stored status to match,
   INCONCLUSIVE included), and re-derives every margin (stored NaN or infinity is
   refused by the reader; an INCONCLUSIVE claim has no margin);
5. recomputes the verdict from the catalogue's flags and the statuses.

It imports only the standard library, FLINT and the trusted base; no solver.  Two
floating-point proofs exist, each a theorem about IEEE-754 arithmetic in its own module
and loaded only by bundles that use it: the verified Cholesky criterion of
:mod:`certify.trusted.common.rump` (enclosures of big graphs) and the rigorous binary64
tightening bounds of :mod:`certify.trusted.tube.tightening_float`.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

from certify.trusted.catalogue import catalogue, verdict_from
from certify.trusted.common.network import NETWORK_RULES
from certify.trusted.common.rules import RULES
from certify.trusted.core.errors import BundleError, MascertError, printable
from certify.trusted.core.jsonio import certificates_sha256
from certify.trusted.core.pool import default_workers, map_spawned
from certify.trusted.core.rules import Context, Refused, Verified, witness_chars_limit
from certify.trusted.core.scenario import Scenario, scenario_from_dict, scenario_sha256
from certify.trusted.extensions import applied, overriding_rule
from certify.trusted.kinds import scheme_of
from certify.trusted.workload import check_workload

COMMON = {**RULES, **NETWORK_RULES}
"""The rules every scheme shares: the graph, the agents, the gain, the network."""

__all__ = ["Finding", "check_bundle", "passes_check", "SCHEMA_VERSION"]

SCHEMA_VERSION = "2"
"""The bundle format this checker reads (``schema_version``)."""


_TOP: dict[str, type] = {
    "schema_version": str,
    "tool_version": str,
    "command": str,
    "scenario": dict,
    "scenario_sha256": str,
    "verdict": str,
    "certificates": list,
    "certificates_sha256": str,
    "analysis": dict,
    "crosscheck": dict,
    "environment": dict,
}
_OPTIONAL_TOP = {"command", "analysis"}
_CERT: dict[str, Any] = {
    "id": str,
    "title": str,
    "statement": str,
    "status": str,
    "margin": (int, float, type(None)),
    "method": str,
    "exact": bool,
    "witness": dict,
    "depends_on": list,
    "reason": str,
    "elapsed": (int, float),
    "required": bool,
    "info": dict,
}
_STATUSES = ("PASS", "FAIL", "INCONCLUSIVE")
_VERDICTS = ("CERTIFIED", "NOT CERTIFIED", "INCONCLUSIVE")


_LISTED = 20
"""At most this many unknown (or repeated) certificate ids are named one by one."""


@dataclass(frozen=True, slots=True)
class Finding:
    """One line of the check: what was checked and whether it held."""

    subject: str
    ok: bool
    detail: str

    def __str__(self) -> str:
        return printable(f"{'ok    ' if self.ok else 'FAILED'} {self.subject}: {self.detail}").replace("\n", " ")


def _structure(bundle: Any) -> str | None:
    """Why the bundle's shape is wrong, or None."""
    if not isinstance(bundle, dict):
        return "a bundle is a JSON object"
    for key, typ in _TOP.items():
        if key not in bundle:
            if key in _OPTIONAL_TOP:
                continue
            return f"the key {key!r} is missing"
        if not isinstance(bundle[key], typ) or isinstance(bundle[key], bool):
            return f"{key!r} must be a {typ.__name__}"
    extra = sorted(set(bundle) - set(_TOP))
    if extra:
        return f"unknown key {extra[0][:40]!r}"
    if bundle["schema_version"] != SCHEMA_VERSION:
        return f"schema_version {bundle['schema_version'][:20]!r}; this checker reads version {SCHEMA_VERSION}"
    if bundle["verdict"] not in _VERDICTS:
        return f"verdict {bundle['verdict'][:40]!r} is not one of {', '.join(_VERDICTS)}"
    for i, c in enumerate(bundle["certificates"]):
        if not isinstance(c, dict):
            return f"certificates[{i}] is not an object"
        if set(c) != set(_CERT):
            diff = sorted(set(c) ^ set(_CERT))
            return f"certificates[{i}] has the wrong keys ({', '.join(k[:30] for k in diff[:3])})"
        for key, kind in _CERT.items():
            if not isinstance(c[key], kind) or (isinstance(c[key], bool) and kind is not bool):
                return f"certificates[{i}].{key} has the wrong type"
        if c["status"] not in _STATUSES:
            return f"certificates[{i}].status {c['status'][:20]!r} is not PASS, FAIL or INCONCLUSIVE"
        m = c["margin"]
        if m is not None and not _finite(m):
            return f"certificates[{i}].margin is not a finite double"
        if not (_finite(c["elapsed"]) and c["elapsed"] >= 0):
            return f"certificates[{i}].elapsed is not a time"
        if not all(isinstance(d, str) for d in c["depends_on"]):
            return f"certificates[{i}].depends_on is not a list of ids"
    return None


def _finite(v: float) -> bool:
    """A JSON number that a double holds (an integer like 10⁴⁰⁰ does not)."""
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


def _margin_ok(cert: dict[str, Any], derived: Verified) -> str | None:
    stored = cert["margin"]
    want = None if derived.margin is None else float(derived.margin)
    if stored is None and want is None:
        return None
    if stored is None or want is None or float(stored) != want:
        shown = "none" if want is None else f"{want!r}"
        return f"the margin {stored!r} differs from the one re-derived from the witness ({shown})"
    return None


def _verify(s: Scenario, cert: dict[str, Any], ctx: Context, premises: tuple[str, ...]) -> Finding:
    """Re-derive one certificate.  A PASS rests on its theorem: every premise the catalogue
    lists (``premises``) must have been re-verified PASS before it, whatever its own rule
    checks (a FAIL needs none: a refutation stands on its own witness)."""
    ident, status = cert["id"], cert["status"]
    rule = (
        overriding_rule(s, ident)
        or COMMON.get(ident)
        or scheme_of(s).rules.get(ident)
        or next((x.rules[ident] for x in applied(s) if ident in x.rules), None)
    )
    if rule is None:
        return Finding(ident, False, "no exact checker exists for this id (fail closed)")
    unproved = [d for d in premises if ctx.verified.get(d) != "PASS"]
    if status == "PASS" and unproved:
        return Finding(ident, False, f"a PASS needs its premises PASS (re-verified): {', '.join(unproved)} is not")
    try:
        if rule.decide is not None:
            decided = rule.decide(s, ctx)
            if decided == "PASS" and unproved:
                decided = "INCONCLUSIVE"
            if decided is not None and decided != status:
                return Finding(
                    ident,
                    False,
                    f"from the scenario and its premises as re-verified here it is {decided}; the bundle says {status}",
                )
        if status == "INCONCLUSIVE":
            if cert["margin"] is not None:
                return Finding(ident, False, "an INCONCLUSIVE claim proves nothing and carries no margin")
            ctx.verified[ident] = status
            return Finding(ident, True, "INCONCLUSIVE (claims nothing)")
        if not cert["exact"]:
            return Finding(ident, False, f"a {status} must rest on an exact re-check (exact is false)")
        fn = rule.on_pass if status == "PASS" else rule.on_fail
        if fn is None:
            return Finding(ident, False, f"{status} has no exact checker for this id (fail closed)")
        got = fn(s, cert, ctx)
        bad = _margin_ok(cert, got)
        if bad:
            return Finding(ident, False, bad)
        ctx.verified[ident] = status
        return Finding(ident, True, f"{status} re-verified: {got.detail}")
    except Refused as exc:
        return Finding(ident, False, f"{status} does not re-verify: {exc}")
    except (ValueError, ArithmeticError, KeyError, IndexError, TypeError, AttributeError) as exc:
        # malformed data a verifier did not anticipate: the check fails closed
        return Finding(
            ident, False, f"{status} does not re-verify: the witness is malformed ({type(exc).__name__}: {str(exc)[:200]})"
        )


class _ReadLog(dict[str, Any]):
    """A witness that records which of its top-level fields were looked at (by key, by
    ``get``, by ``in``, or all of them by a comparison or an iteration over its items)."""

    def __init__(self, data: Any, sink: set[str]) -> None:
        super().__init__(data if isinstance(data, dict) else {})
        self._sink = sink

    def __getitem__(self, key: str) -> Any:
        self._sink.add(key)
        return super().__getitem__(key)

    def get(self, key: str, default: Any = None) -> Any:
        self._sink.add(key)
        return super().get(key, default)

    def __contains__(self, key: object) -> bool:
        if isinstance(key, str):
            self._sink.add(key)
        return super().__contains__(key)

    def __eq__(self, other: object) -> bool:
        self._sink.update(super().keys())
        return dict(self) == other

    def __ne__(self, other: object) -> bool:
        return not self.__eq__(other)

    def items(self) -> Any:
        self._sink.update(super().keys())
        return super().items()

    def values(self) -> Any:
        self._sink.update(super().keys())
        return super().values()

    __hash__ = None


def _long_number(certs: list[dict[str, Any]], limit: int) -> tuple[str, int] | None:
    """The path and length of the first witness number longer than ``limit`` characters."""
    for i, c in enumerate(certs):
        stack: list[tuple[str, Any]] = [(f"certificates[{i}] ({str(c['id'])[:60]}).witness", c["witness"])]
        while stack:
            path, v = stack.pop()
            if isinstance(v, str) and len(v) > limit:
                return path, len(v)
            if isinstance(v, int) and not isinstance(v, bool) and v.bit_length() > 3.33 * limit:
                return path, len(str(v))
            if isinstance(v, dict):
                stack.extend((f"{path}.{str(k)[:40]}", x) for k, x in v.items())
            elif isinstance(v, list):
                stack.extend((f"{path}[{j}]", x) for j, x in enumerate(v))
    return None


PARALLEL_MEMBERS = 4
"""Members re-checked on spawned processes from this many on (each worker starts a fresh
interpreter that imports the checker only)."""


def _recheck_job(job: tuple[dict[str, Any], list[Any], str]) -> list[Finding]:
    return _recheck(*job)


def _recheck_all(jobs: list[tuple[dict[str, Any], list[Any], str]]) -> list[list[Finding]]:
    """:func:`_recheck` over every member, in order; on spawned processes from
    PARALLEL_MEMBERS members on (the same findings: each member is checked on its own)."""

    w = default_workers() if len(jobs) >= PARALLEL_MEMBERS else 1
    return map_spawned(_recheck_job, jobs, workers=w, what="members re-checked")


def _recheck(scenario: dict[str, Any], certificates: list[Any], verdict: str) -> list[Finding]:
    """The findings of another scenario's certificates (a family's member), checked as a
    bundle of their own: the scenario is the caller's, rebuilt, never read from a file."""
    return check_bundle(
        {
            "schema_version": SCHEMA_VERSION,
            "tool_version": "member",
            "command": "member",
            "scenario": scenario,
            "scenario_sha256": scenario_sha256(scenario),
            "verdict": verdict,
            "certificates": certificates,
            "certificates_sha256": certificates_sha256(certificates) if isinstance(certificates, list) else "",
            "crosscheck": {},
            "environment": {},
        }
    )


_EARLIER_SCOPE = (
    " (under [network] each claim now names what it is proved for, docs/theory.md §13.7: a bundle written "
    "by an earlier mascert needs a new run: certify run scenario.toml)"
)


def passes_check(bundle: Any) -> bool:
    """Whether every finding of :func:`check_bundle` is ok (a bundle the checker cannot
    read does not pass): what a resumed search or an index asks before it shows a verdict."""
    try:
        return all(f.ok for f in check_bundle(bundle))
    except Exception:  # noqa: BLE001 — any failure to re-derive is a failed check
        return False


def check_bundle(bundle: Any) -> list[Finding]:
    """All findings of an exact re-check; the bundle passes iff every finding is ok."""
    why = _structure(bundle)
    if why:
        return [Finding("structure", False, why)]
    out = [Finding("structure", True, f"a schema version {SCHEMA_VERSION} bundle")]
    try:
        s = scenario_from_dict(bundle["scenario"])
    except MascertError as exc:
        return out + [Finding("scenario", False, f"the stored scenario is invalid: {exc}")]
    if s.canonical != bundle["scenario"]:
        out.append(Finding("scenario", False, "the stored scenario is not in canonical exact form (edited?)"))
        return out
    try:  # the limits of certify run hold here too, before any work
        check_workload(s)
    except MascertError as exc:
        return out + [Finding("scenario", False, f"certify run refuses this scenario, so no run wrote it: {exc}")]
    limit = witness_chars_limit(s)
    long = _long_number(bundle["certificates"], limit)
    if long is not None:
        raise BundleError(
            f"{long[0]}: a witness number of {long[1]} characters; this scenario's witnesses need at most {limit} "
            "(docs/trusted.md, witness sizes): refused before any arithmetic"
        )
    digest = scenario_sha256(bundle["scenario"])
    ok = digest == bundle["scenario_sha256"]
    out.append(
        Finding(
            "scenario_sha256",
            ok,
            "matches the scenario" if ok else f"the scenario hashes to {digest}, the bundle says another (edited)",
        )
    )
    certs: list[dict[str, Any]] = bundle["certificates"]
    ok = certificates_sha256(certs) == bundle["certificates_sha256"]
    out.append(
        Finding(
            "certificates_sha256",
            ok,
            "matches the certificates" if ok else "the certificates were edited after the run (digest mismatch)",
        )
    )
    entries = catalogue(s)
    want = [e.id for e in entries]
    got = [c["id"] for c in certs]
    if got != want:
        counts = Counter(got)  # one pass: a forged bundle may hold 10⁵ copies
        wanted = set(want)
        missing = [i for i in want if i not in counts]
        unknown = [i for i in counts if i not in wanted]
        dups = sorted(i for i, k in counts.items() if k > 1)
        for i in missing:
            out.append(Finding(i, False, "missing: the scenario's catalogue requires this certificate"))
        for i in unknown[:_LISTED]:
            out.append(Finding(i[:80], False, "unknown: not in the scenario's catalogue"))
        for i in dups[:_LISTED]:
            out.append(Finding(i[:80], False, f"appears {counts[i]} times"))
        hidden = max(0, len(unknown) - _LISTED) + max(0, len(dups) - _LISTED)
        if hidden:
            out.append(Finding("certificates", False, f"{hidden} more unknown or repeated ids are not listed"))
        if not (missing or unknown or dups):
            first = next(k for k, (a, b) in enumerate(zip(got, want, strict=True)) if a != b)
            out.append(Finding(got[first], False, f"out of order: position {first + 1} belongs to {want[first]}"))
        return out
    out.append(Finding("catalogue", True, f"the {len(want)} certificates of the scenario's catalogue, in order"))
    # every witness is read through a log of the fields the verifiers look at: a PASS or
    # FAIL whose witness holds a field that no verifier read fails closed, so nothing in a
    # witness is evidence by being there
    read: dict[str, set[str]] = {c["id"]: set() for c in certs}
    logged = [{**c, "witness": _ReadLog(c["witness"], read[c["id"]])} for c in certs]
    ctx = Context(s, {c["id"]: c for c in logged}, recheck=_recheck, recheck_all=_recheck_all)
    first = len(out)
    for entry, cert in zip(entries, logged, strict=True):
        if cert["required"] != entry.required:
            out.append(
                Finding(
                    entry.id,
                    False,
                    f"required is {cert['required']}, the catalogue says {entry.required}"
                    + (scheme_of(s).earlier_flags if cert["required"] else "")
                    + (_EARLIER_SCOPE if s.network is not None else ""),
                )
            )
            continue
        if tuple(cert["depends_on"]) != entry.depends_on:
            out.append(Finding(entry.id, False, f"depends_on differs from the catalogue ({list(entry.depends_on)})"))
            continue
        if cert["statement"] != entry.statement:
            earlier = s.network is not None  # the claims of a [network] scenario changed with their scopes
            out.append(
                Finding(
                    entry.id,
                    False,
                    f"the statement differs from the catalogue's claim ({entry.statement!r})"
                    + (_EARLIER_SCOPE if earlier else ""),
                )
            )
            continue
        out.append(_verify(s, cert, ctx, entry.depends_on))
    for k, cert in enumerate(logged):
        f = out[first + k] if first + k < len(out) else None
        if f is None or f.subject != cert["id"] or not f.ok or cert["status"] == "INCONCLUSIVE":
            continue
        unread = sorted(str(key) for key in cert["witness"] if key not in read[cert["id"]])
        if unread:
            out[first + k] = Finding(
                cert["id"],
                False,
                f"the witness holds {', '.join(unread[:5])[:200]}, which certify check does not verify: a witness "
                "carries only what the check re-derives",
            )
    verdict = verdict_from(entries, {c["id"]: c["status"] for c in certs})
    ok = verdict == bundle["verdict"]
    out.append(
        Finding(
            "verdict",
            ok,
            verdict if ok else f"the catalogue and the statuses give {verdict}, the bundle says {bundle['verdict']}",
        )
    )
    return out
