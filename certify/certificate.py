"""Certificates: frozen values with a closed set of statuses, and the verdict (docs/theory.md §7)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any

__all__ = ["Status", "Verdict", "Certificate", "verdict_of", "Timer", "issue", "maker", "start_fail"]


class Status(StrEnum):
    """The three outcomes of a claim."""

    PASS = "PASS"
    FAIL = "FAIL"
    INCONCLUSIVE = "INCONCLUSIVE"


class Verdict(StrEnum):
    """The scenario-level verdict."""

    CERTIFIED = "CERTIFIED"
    NOT_CERTIFIED = "NOT CERTIFIED"
    INCONCLUSIVE = "INCONCLUSIVE"


@dataclass(frozen=True, slots=True)
class Certificate:
    """One claim about a scenario and its evidence.

    Attributes
    ----------
    id : str
        The catalogue id, e.g. ``"gain.riccati"``; audit findings end in ``.as_published``.
    title, statement : str
        A short name and the claim in one line of plain math.
    status : Status
        PASS (proved, witness re-verified exactly), FAIL (refuted), INCONCLUSIVE.
    margin : float or None
        Slack of the deciding inequality in the claim's units (positive = slack), exactly
        re-derived by ``certify check`` from the witness; ``None`` when the claim has no
        natural slack (and always for INCONCLUSIVE).
    method : str
        How the claim was decided.
    exact : bool
        True when the status rests on exact rational arithmetic only.
    witness : dict
        JSON data (rationals as ``"p/q"`` strings) that ``certify check`` re-verifies.
    depends_on : tuple of str
        Ids of certificates this one builds on.
    reason : str
        Why a FAIL or INCONCLUSIVE came out (empty for PASS).
    elapsed : float
        Seconds spent.
    required : bool
        Whether the verdict needs it PASS (information and audit findings are not).
    info : dict
        Extra float data for reports (never used by the checker).
    """

    id: str
    title: str
    statement: str
    status: Status
    margin: float | None = None
    method: str = ""
    exact: bool = True
    witness: dict[str, Any] = field(default_factory=dict)
    depends_on: tuple[str, ...] = ()
    reason: str = ""
    elapsed: float = 0.0
    required: bool = True
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status is Status.PASS and not self.exact:
            raise ValueError(f"{self.id}: a PASS must rest on an exact re-check")
        if self.status is not Status.PASS and not self.reason:
            raise ValueError(f"{self.id}: a {self.status.value} needs a reason")
        if self.margin is not None and not math.isfinite(self.margin):
            raise ValueError(f"{self.id}: a margin must be finite (or None), got {self.margin!r}")
        if self.status is Status.INCONCLUSIVE and self.margin is not None:
            raise ValueError(f"{self.id}: an INCONCLUSIVE claim proves nothing, so it has no margin")

    def __repr__(self) -> str:
        m = "" if self.margin is None else f" margin={self.margin:.3g}"
        return f"<{self.status.value} {self.id}{m}>"

    def with_elapsed(self, seconds: float) -> Certificate:
        """A copy with ``elapsed`` set."""
        return replace(self, elapsed=seconds)

    def to_json(self) -> dict[str, Any]:
        """The bundle form (docs/theory.md §11 keys)."""
        return {
            "id": self.id,
            "title": self.title,
            "statement": self.statement,
            "status": self.status.value,
            "margin": self.margin,
            "method": self.method,
            "exact": self.exact,
            "witness": self.witness,
            "depends_on": list(self.depends_on),
            "reason": self.reason,
            "elapsed": round(self.elapsed, 6),
            "required": self.required,
            "info": _finite_only(self.info),
        }


def _finite_only(value: Any) -> Any:
    """Information (commentary) with every non-finite float shown as None: a NaN that a
    float diagnostic produced must not make the bundle unwritable (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite_only(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_only(v) for v in value]
    return value


def issue(ident: str, status: Status, started: float | None = None, **fields: Any) -> Certificate:
    """The one constructor of a certificate.

    Its title and claim come from the catalogue's one table
    (:func:`certify.trusted.catalogue.claim`; the pipeline then sets the scenario's own
    claim, premises and ``required`` flag from the catalogue), ``elapsed`` is the time
    since ``started`` (a :func:`time.perf_counter` reading, when given), and ``exact`` is
    False for an INCONCLUSIVE (it decides nothing) and True otherwise unless given.

    Examples
    --------
    >>> issue("graph.connected", Status.PASS).title
    'Connected graph'
    """
    from certify.trusted.catalogue import claim

    c = claim(None, ident)
    fields.setdefault("exact", status is not Status.INCONCLUSIVE)
    if started is not None:
        fields.setdefault("elapsed", time.perf_counter() - started)
    return Certificate(id=ident, title=c.title, statement=c.statement, status=status, **fields)


def maker(ident: str, **common: Any) -> Callable[..., Certificate]:
    """``done(status, **fields)`` for one certificate, its clock started now; the fields
    given here are defaults that ``done``'s keywords override."""
    started = time.perf_counter()

    def done(status: Status, **fields: Any) -> Certificate:
        return issue(ident, status, started, **{**common, **fields})

    return done


def verdict_of(certs: Iterable[Certificate | dict[str, Any]]) -> Verdict:
    """CERTIFIED iff every required certificate is PASS; NOT CERTIFIED if a required one
    FAILs; otherwise INCONCLUSIVE (docs/theory.md §7)."""
    statuses = []
    for c in certs:
        if isinstance(c, Certificate):
            if c.required:
                statuses.append(c.status.value)
        elif c.get("required", True):
            statuses.append(c["status"])
    if not statuses:
        return Verdict.INCONCLUSIVE
    if any(s == "FAIL" for s in statuses):
        return Verdict.NOT_CERTIFIED
    if all(s == "PASS" for s in statuses):
        return Verdict.CERTIFIED
    return Verdict.INCONCLUSIVE


class Timer:
    """Wall-clock seconds of a block: ``with Timer() as t: ...; t.seconds``."""

    seconds: float = 0.0

    def __enter__(self) -> Timer:
        self._start = time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        self.seconds = time.perf_counter() - self._start


def start_fail(ident: str, s: Any, kind: str, started: float) -> Certificate | None:
    """The FAIL of a state-bound line whose bound x(0) already violates (``kind``
    "relative" or "absolute"; docs/theory.md §14), or None when x(0) meets it."""
    from certify.trusted.core.start import start_witness, start_words

    w = start_witness(s, kind)
    if w is None:
        return None
    return issue(
        ident, Status.FAIL, started, method="exact: x(0) is outside the bound", witness=w, reason=start_words(w, kind)
    )
