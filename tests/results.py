"""Helpers the tests share for a run's certificates and its bundle."""

from __future__ import annotations

import json
from typing import Any

from certify.bundle import make_bundle
from certify.results import Crosscheck
from certify.trusted.checker import check_bundle


def by_id(result: Any) -> dict[str, Any]:
    """The run's certificates by id."""
    return {c.id: c for c in result.certificates}


def bundle_of(result: Any) -> dict[str, Any]:
    """The run's bundle (without simulations) as JSON would give it back."""
    return json.loads(json.dumps(make_bundle(result, crosscheck=Crosscheck.skipped("t"), command="t")))


def failed_subjects(bundle: dict[str, Any]) -> list[str]:
    """What ``certify check`` refuses in the bundle (empty: it passes)."""
    return [f.subject for f in check_bundle(bundle) if not f.ok]
