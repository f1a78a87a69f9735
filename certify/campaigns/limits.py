"""``certify limits SCENARIO --vary PARAM``: the certified limit of one parameter, found by
bisection on the verdict, every probe a bundle that ``certify check`` re-verifies.

The answer is a bracket: the *certified* value (CERTIFIED, its bundle) and the first
value past it that is not (its bundle and why — an exact FAIL, or INCONCLUSIVE with the
reason), within ``rel_tol`` (integers: adjacent).  Monotonicity is not assumed: every
probe is kept, and a CERTIFIED probe beyond a failing one is reported, with the bracket
said to hold for the probes made.  Probes run in a local process pool or on Dask (as
``certify sweep``), ``workers`` at a time (a k-section instead of a bisection), and a probe
whose bundle already exists with the same scenario is not run again, so an interrupted
search resumes.  Two parameters give a region: the first one's limit for each value of
the second on a grid.
"""

from __future__ import annotations

import copy
import json
import math
import re
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path
from typing import Any

from certify.campaigns.sweep import (
    executor,
    reusable_row,
    run_point,
    serial_executor,
    set_field,
    slug,
    worth_a_pool,
)
from certify.design import designed_from_dict
from certify.trusted.checker import passes_check
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.exact import format_rational

__all__ = ["PARAMETERS", "Parameter", "Probe", "Limit", "Region", "limits", "region"]


@dataclass(frozen=True)
class Parameter:
    """A parameter ``certify limits`` varies: which way is better, and its kind."""

    key: str
    better: str  # "larger" (the limit is the largest certified value) or "smaller"
    integer: bool
    meaning: str
    entry: int | None = None
    """For a per-state or per-input bound, the one entry varied (0-based, as the reader
    names fields: ``bounds.relative_inf[1]``); None: the whole bound."""

    @property
    def name(self) -> str:
        """The parameter as the user wrote it."""
        return self.key if self.entry is None else f"{self.key}[{self.entry}]"


PARAMETERS: dict[str, Parameter] = {
    p.key: p
    for p in (
        Parameter("bounds.w_inf", "larger", False, "the disturbance bound (a list: the factor on it)"),
        Parameter("bounds.u_inf", "smaller", False, "the input bound (a list: the factor on it)"),
        Parameter("bounds.relative_inf", "smaller", False, "the relative state bound (a list: the factor on it)"),
        Parameter("mpc.horizon", "smaller", True, "the horizon N"),
        Parameter("initial.scale", "larger", False, "the factor s on x0's disagreement: x_i(0) = x̄ + s(x_i(0) − x̄)"),
        Parameter("network.failures", "larger", True, "the number of links that may be down"),
        Parameter("uncertainty.B_rel", "larger", False, "the relative model error in B: |ΔB| ≤ δ·|B| (Theorem H)"),
        Parameter("uncertainty.A_rel", "larger", False, "the relative model error in A: |ΔA| ≤ α·|A| (Theorem H)"),
        Parameter("uncertainty.scale", "larger", False, "the factor on the model-error bounds A_abs, B_abs"),
    )
}
"""Every parameter, with the direction in which the scheme gets harder to certify."""


@dataclass
class Probe:
    """One certified scenario of the search."""

    value: Fraction
    text: str
    verdict: str = ""
    bundle: str = ""
    why: str = ""
    margin: float | None = None
    shown: str = ""
    """The value in the scenario's own units (a whole list-valued bound: the factor and the
    bound it gives); ``text`` is the number itself."""

    @property
    def label(self) -> str:
        return self.shown or self.text

    @property
    def good(self) -> bool:
        return self.verdict == "CERTIFIED"

    def as_json(self) -> dict[str, Any]:
        return {
            "value": self.text,
            "shown": self.label,
            "verdict": self.verdict,
            "bundle": self.bundle,
            "why": self.why,
            "margin": self.margin,
        }


@dataclass
class Limit:
    """The bracket of one parameter: ``certified`` (None: no probe certified) and
    ``failing`` (None: certified across the range), every probe, and whether the probes
    contradict monotonicity."""

    parameter: str
    better: str
    certified: Probe | None
    failing: Probe | None
    probes: list[Probe] = field(default_factory=list)
    monotone: bool = True
    note: str = ""

    def as_json(self) -> dict[str, Any]:
        """The ``limits.json`` document (bundle paths relative to the output folder)."""
        return {
            "parameter": self.parameter,
            "better": self.better,
            "certified": None if self.certified is None else self.certified.as_json(),
            "failing": None if self.failing is None else self.failing.as_json(),
            "monotone": self.monotone,
            "note": self.note,
            "probes": [p.as_json() for p in sorted(self.probes, key=lambda p: p.value)],
        }


@dataclass
class Region:
    """Two parameters: the first one's limit for each value of the second."""

    first: str
    second: str
    rows: list[tuple[str, Limit]]

    def as_json(self) -> dict[str, Any]:
        return {
            "parameter": self.first,
            "over": self.second,
            "region": [{"value": v, **lim.as_json()} for v, lim in self.rows],
        }


# ----------------------------------------------------------------- the scenario at a value


def _get(doc: Mapping[str, Any], key: str) -> Any:
    node: Any = doc
    for k in key.split("."):
        if not isinstance(node, Mapping) or k not in node:
            return None
        node = node[k]
    return node


def _text(v: Fraction, integer: bool) -> str:
    if integer:
        return str(int(v))
    return f"{float(v):.6g}"


def _shown(base: Mapping[str, Any], p: Parameter, v: Fraction) -> str:
    """A probe's value in the scenario's own units: a list-valued bound scaled as a whole
    shows the factor and the bound it gives (``×2 = [0.2, 1]``)."""
    old = _get(base, p.key)
    if p.entry is None and isinstance(old, list) and not p.integer:
        values = ", ".join(f"{float(Fraction(str(x)) * v):.6g}" for x in old)
        return f"×{_text(v, False)} = [{values}]"
    return _text(v, p.integer)


def _apply(base: dict[str, Any], p: Parameter, value: Fraction) -> dict[str, Any]:
    """The base document with ``p`` set to ``value`` (a list-valued bound scaled by it)."""
    doc = copy.deepcopy(base)
    if p.key == "initial.scale":
        x0 = [[Fraction(str(v)) for v in row] for row in doc["initial"]["x0"]]
        n = len(x0[0])
        mean = [sum((r[c] for r in x0), Fraction(0)) / len(x0) for c in range(n)]
        doc["initial"]["x0"] = [[format_rational(mean[c] + value * (r[c] - mean[c])) for c in range(n)] for r in x0]
        return doc
    old = _get(base, p.key)
    if p.entry is not None:
        assert isinstance(old, list)  # made a list by _setup
        new = list(old)
        new[p.entry] = format_rational(value)
        set_field(doc, p.key, new)
    elif p.integer:
        set_field(doc, p.key, int(value))
    elif isinstance(old, list):
        set_field(doc, p.key, [format_rational(Fraction(str(v)) * value) for v in old])
    else:
        set_field(doc, p.key, _text(value, False))
    return doc


def _base_value(base: Mapping[str, Any], p: Parameter) -> Fraction:
    old = _get(base, p.key)
    if p.entry is not None:
        return Fraction(str(old[p.entry]))
    if p.key == "initial.scale" or isinstance(old, list):
        return Fraction(1)
    if old is None:
        return Fraction(0) if p.integer else Fraction(1)
    return Fraction(str(old))


def _default_range(base: Mapping[str, Any], p: Parameter, scenario: Any) -> tuple[Fraction, Fraction]:
    v = _base_value(base, p)
    if p.key == "mpc.horizon":
        return Fraction(1), Fraction(max(4 * int(v), 8))
    if p.key == "network.failures":
        return Fraction(0), Fraction(max(len(scenario.graph.edges) - 1, 0))
    if p.key == "initial.scale":
        return Fraction(1, 64), Fraction(64)
    if p.key in ("uncertainty.B_rel", "uncertainty.A_rel") and _get(base, p.key) is None:
        return Fraction(1, 1000), Fraction(2)  # a relative error from 0.1 % to 200 %
    return v / 64, v * 64


# ----------------------------------------------------------------- the search


@dataclass
class _Search:
    base: dict[str, Any]
    p: Parameter
    out: Path
    submit: Callable[..., Any]
    say: Callable[[str], None]
    done: dict[Fraction, Probe] = field(default_factory=dict)
    ran: int = 0
    """Probes certified by this search (not refused as input, not found on disk)."""

    def probe(self, values: list[Fraction]) -> None:
        jobs, fresh = [], []
        for v in values:
            if v in self.done:
                continue
            doc = _apply(self.base, self.p, v)
            text, shown = _text(v, self.p.integer), _shown(self.base, self.p, v)
            tag = self.p.key.split(".")[-1] + ("" if self.p.entry is None else str(self.p.entry))
            doc["name"] = f"{self.base['name']}.{tag}-{slug(text)}"[:100]
            try:
                s = designed_from_dict(doc)
            except ScenarioError as exc:  # a value the reader refuses is a failing probe with the reason
                self.done[v] = Probe(v, text, "INVALID", "", f"{exc.field}: {exc.message}", shown=shown)
                continue
            probe = Probe(v, text, bundle=f"{s.name}/certificate.json", shown=shown)
            row = reusable_row(self.out, s.canonical)
            if row is not None:
                self._record(probe, row)
                continue
            fresh.append(probe)
            jobs.append((len(fresh) - 1, (json.dumps(s.canonical), str(self.out), True, True)))
        if jobs:
            for i, row in self.submit(run_point, jobs):
                self.ran += 1
                self._record(fresh[i], row)

    def _record(self, probe: Probe, row: Mapping[str, Any]) -> None:
        probe.verdict = str(row.get("verdict") or row.get("status") or "")
        probe.why = " ".join(str(x) for x in (row.get("first_not_pass"), row.get("first_not_pass_reason")) if x)[:400]
        if row.get("error"):
            probe.why = str(row["error"])[:400]
        m = row.get("smallest_margin")
        probe.margin = float(m) if m not in ("", None) else None
        self.done[probe.value] = probe
        self.say(f"  {self.p.name} = {probe.label}: {probe.verdict}")


def _interior(a: Fraction, b: Fraction, k: int, integer: bool) -> list[Fraction]:
    """k points strictly between a and b (geometric for positive reals, else arithmetic)."""
    if integer:
        lo, hi = int(min(a, b)), int(max(a, b))
        pts = sorted({lo + round((hi - lo) * (i + 1) / (k + 1)) for i in range(k)} - {lo, hi})
        return [Fraction(v) for v in pts]
    if a > 0 and b > 0:
        la, lb = math.log(float(a)), math.log(float(b))
        raw = [math.exp(la + (lb - la) * (i + 1) / (k + 1)) for i in range(k)]
    else:
        raw = [float(a) + (float(b) - float(a)) * (i + 1) / (k + 1) for i in range(k)]
    return [Fraction(f"{v:.6g}") for v in raw if Fraction(f"{v:.6g}") not in (a, b)]


def _converged(good: Fraction, bad: Fraction, rel_tol: float, integer: bool) -> bool:
    if integer:
        return abs(bad - good) <= 1
    scale = abs(good) if good != 0 else abs(bad)
    return scale == 0 or abs(bad - good) <= Fraction(rel_tol) * scale


def _bracket(sr: _Search, lo: Fraction, hi: Fraction, rel_tol: float, widen: Callable[[float, int], int]) -> Limit:
    """The bracket search; ``widen(seconds per probe, probes left about)`` says, once the
    two ends are probed, how many points each later round probes together."""
    p = sr.p
    larger = p.better == "larger"
    easy, hard = (lo, hi) if larger else (hi, lo)
    t0 = time.perf_counter()
    sr.probe([easy, hard])
    per_probe = (time.perf_counter() - t0) / sr.ran if sr.ran else 0.0
    workers = 1
    out = Limit(p.name, p.better, None, None)
    if sr.done[easy].verdict == "INVALID":
        out.failing = sr.done[easy]
        out.note = (
            f"the easy end of the range ({p.name} = {sr.done[easy].label}) was refused as input, not certified: "
            f"{sr.done[easy].why} (choose a range the scenario accepts)"
        )
    elif not sr.done[easy].good:
        out.failing = sr.done[easy]
        out.note = f"not certified even at the easy end of the range ({p.name} = {sr.done[easy].label})"
    elif sr.done[hard].good and p.key == "mpc.horizon" and hard == 1:
        out.certified = sr.done[hard]
        out.note = "mpc.horizon = 1 is certified: it is the shortest horizon there is"
    elif sr.done[hard].good:
        out.certified = sr.done[hard]
        out.note = f"certified across the range: the limit lies beyond {p.name} = {sr.done[hard].label}"
    else:
        good, bad = easy, hard
        workers = widen(per_probe, 2)  # at least one more round of two points
        for _round in range(200):
            if _converged(good, bad, rel_tol, p.integer):
                break
            pts = _interior(good, bad, max(workers, 1), p.integer)
            if not pts:
                break
            sr.probe(pts)
            # the new bracket: the last good point before the first bad one, walking from good
            path = sorted({good, bad, *pts}, reverse=not larger)
            for v in path:
                if sr.done[v].good:
                    good = v
                else:
                    bad = v
                    break
        out.certified, out.failing = sr.done[good], sr.done[bad]
    out.probes = list(sr.done.values())
    beyond = [
        q
        for q in out.probes
        if q.good
        and out.failing is not None
        and out.failing.verdict != "INVALID"  # a refused end says nothing of monotonicity
        and ((q.value > out.failing.value) == larger)
    ]
    if beyond:
        out.monotone = False
        past = out.failing.label if out.failing else ""
        out.note = (
            f"not monotone: {p.name} = {beyond[0].label} is CERTIFIED beyond the failing {past}; "
            "the bracket holds for the probes made"
        )
    return out


_ENTRY = re.compile(r"^(?P<key>[a-z_.]+)\[(?P<entry>[0-9]{1,4})\]$")
_PER_ENTRY = {"bounds.w_inf": "n", "bounds.u_inf": "m", "bounds.relative_inf": "n"}
"""The bounds that may be varied one entry at a time, with the dimension of their list."""


def _setup(base_doc: dict[str, Any], vary: str) -> Parameter:
    """The parameter ``vary`` names; for one entry of a bound, the base's bound is made a
    list first (a scalar bound is the same on every entry)."""
    got = _ENTRY.match(vary)
    if got and got["key"] in _PER_ENTRY:
        key, entry = got["key"], int(got["entry"])
        p = replace(PARAMETERS[key], entry=entry, meaning=f"entry [{entry}] of {key}, the others fixed")
        old = _get(base_doc, p.key)
        if old is None:
            raise ScenarioError("--vary", f"{p.key} is not in the scenario")
        dims = designed_from_dict(base_doc)
        size = dims.n if _PER_ENTRY[p.key] == "n" else dims.m
        if not isinstance(old, list):
            old = [old] * size
            set_field(base_doc, p.key, old)
        if p.entry is not None and not 0 <= p.entry < len(old):
            raise ScenarioError("--vary", f"{p.key} has entries [0] to [{len(old) - 1}], got [{p.entry}]")
        return p
    if vary not in PARAMETERS:
        raise ScenarioError(
            "--vary",
            f"unknown parameter {vary[:60]!r} (one of {', '.join(PARAMETERS)}; one entry of a bound as "
            f"{', '.join(k + '[i]' for k in _PER_ENTRY)})",
        )
    p = PARAMETERS[vary]
    if p.key == "network.failures" and "failures" not in (base_doc.get("network") or {}):
        raise ScenarioError("--vary", "network.failures needs a [network] section with failures = k in the scenario")
    if p.key == "bounds.relative_inf" and _get(base_doc, p.key) is None:
        raise ScenarioError("--vary", "bounds.relative_inf needs a relative state bound in the scenario")
    return p


def limits(
    base_doc: Mapping[str, Any],
    vary: str,
    *,
    value_range: tuple[Any, Any] | None = None,
    rel_tol: float = 0.01,
    out: Path | str = "limits-out",
    workers: int = 1,
    mode: str = "pool",
    dask_processes: bool = True,
    progress: Callable[[str], None] | None = None,
) -> Limit:
    """The certified limit of ``vary`` for the scenario document ``base_doc`` (see the
    module docstring); writes OUT/limits.json, OUT/limits.html and a bundle per probe.

    Raises
    ------
    ScenarioError
        An unknown parameter, a range that is empty or of the wrong kind, a base scenario
        or a probe the reader refuses at the range's ends.
    """
    say = progress or (lambda m: print(m, file=sys.stderr, flush=True))
    base = dict(copy.deepcopy(dict(base_doc)))
    p = _setup(base, vary)
    s = designed_from_dict(base)
    lo, hi = _range(base, p, s, value_range, rel_tol)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    # the pool mode starts its processes only once the two ends, probed here, show that a
    # probe takes long enough for them to pay (sweep.POOL_WORTH_SECONDS)
    submit, close = executor(mode, max(workers, 1), dask_processes) if mode != "pool" else serial_executor()
    closers = [close]

    def widen(seconds: float, remaining: int) -> int:
        if mode != "pool" or not worth_a_pool(seconds, remaining, workers):
            if mode == "pool" and workers > 1:
                say(f"  probes take {seconds:.1f} s: one at a time, here (a pool starts for probes of a few seconds)")
            return workers if mode != "pool" else 1
        sr.submit, close_pool = executor(mode, workers, dask_processes)
        closers.append(close_pool)
        return workers

    try:
        sr = _Search(base, p, folder, submit, say)
        span = f"[{_text(lo, p.integer)}, {_text(hi, p.integer)}]"
        say(f"certify limits: {p.name} ({p.meaning}) in {span}, {p.better} is better")
        got = _bracket(sr, lo, hi, rel_tol, widen)
    finally:
        for c in closers:
            c()
    _recheck_ends(got, folder, say)
    _write(folder, got.as_json())
    return got


def _recheck_ends(got: Limit, folder: Path, say: Callable[[str], None]) -> None:
    """Re-check the bracket's two bundles exactly before they are reported: an end whose
    bundle does not pass ``certify check`` is not reported as certified (or failing)."""
    for end in ("certified", "failing"):
        probe = getattr(got, end)
        if probe is None or probe.verdict == "INVALID":
            continue
        try:
            bundle = json.loads((folder / probe.bundle).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            bundle = None
        if bundle is None or not passes_check(bundle) or bundle.get("verdict") != probe.verdict:
            say(f"  {got.parameter} = {probe.label}: its bundle does not pass certify check; not reported")
            setattr(got, end, None)
            got.note = (
                f"the {end} end ({got.parameter} = {probe.label}) did not pass certify check on its bundle: "
                "no limit is reported (run again into an empty folder)"
            )


def region(
    base_doc: Mapping[str, Any],
    vary: str,
    over: str,
    *,
    value_range: tuple[Any, Any] | None = None,
    over_values: list[Any] | None = None,
    rel_tol: float = 0.01,
    out: Path | str = "limits-out",
    workers: int = 1,
    mode: str = "pool",
    dask_processes: bool = True,
    progress: Callable[[str], None] | None = None,
) -> Region:
    """The limit of ``vary`` for each value of ``over`` (its grid: ``over_values``, else
    five points of its default range); writes OUT/limits.json and OUT/limits.html."""
    say = progress or (lambda m: print(m, file=sys.stderr, flush=True))
    base = dict(copy.deepcopy(dict(base_doc)))
    q = _setup(base, over)
    _setup(base, vary)
    s = designed_from_dict(base)
    if over_values is None:
        lo, hi = _default_range(base, q, s)
        grid = sorted({lo, hi, *_interior(lo, hi, 3, q.integer)})
    else:
        grid = [Fraction(str(v)) for v in over_values]
    folder = Path(out)
    rows = []
    for v in grid:
        doc = _apply(base, q, v)
        doc["name"] = f"{base['name']}.{q.key.split('.')[-1]}-{slug(_text(v, q.integer))}"[:100]
        say(f"{q.key} = {_text(v, q.integer)}")
        lim = limits(
            doc,
            vary,
            value_range=value_range,
            rel_tol=rel_tol,
            out=folder,
            workers=workers,
            mode=mode,
            dask_processes=dask_processes,
            progress=say,
        )
        rows.append((_text(v, q.integer), lim))
    got = Region(vary, over, rows)
    _write(folder, got.as_json())
    return got


def _range(
    base: Mapping[str, Any], p: Parameter, s: Any, value_range: tuple[Any, Any] | None, rel_tol: float
) -> tuple[Fraction, Fraction]:
    if not 0 < rel_tol < 1:
        raise ScenarioError("--rel-tol", f"must lie in (0, 1), got {rel_tol}")
    if value_range is None:
        return _default_range(base, p, s)
    try:
        lo, hi = (Fraction(str(v)) for v in value_range)
    except (ValueError, ZeroDivisionError):
        raise ScenarioError("--range", f"expected two numbers, got {value_range!r}") from None
    if not lo < hi:
        raise ScenarioError("--range", f"expected LO < HI, got {value_range[0]} and {value_range[1]}")
    if p.integer and (lo.denominator != 1 or hi.denominator != 1):
        raise ScenarioError("--range", f"{p.key} is an integer")
    if lo < 0 or (lo == 0 and not p.integer and p.key != "initial.scale"):
        raise ScenarioError("--range", f"{p.key} must stay positive")
    return lo, hi


def _write(folder: Path, data: dict[str, Any]) -> None:
    from certify.bundle import atomic_write_text
    from reports.limits import render_limits

    atomic_write_text(folder / "limits.json", json.dumps(data, indent=2, ensure_ascii=False))
    atomic_write_text(folder / "limits.html", render_limits(data))
