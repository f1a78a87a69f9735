"""The redesign changed nothing a user can see: verdicts, margins and witnesses of every
shipped example equal those recorded before it, and bundles written before it still pass.

The fingerprints in ``tests/data/golden`` and the bundles in ``tests/data/bundles/<commit>``
were written by the commit named (``scripts/golden.py --write``, and a run of each example
at that commit); nothing here recomputes them from the code under test.
"""

from __future__ import annotations

import gzip
import json
import sys
from pathlib import Path
from typing import Any

import pytest

from certify.input.examples import example_names
from certify.trusted.checker import check_bundle

DATA = Path(__file__).parent / "data"
sys.path.insert(0, str(Path(__file__).parent.parent / "scripts"))
from golden import example_bundle, fingerprint  # noqa: E402

CORRECTED_BEFORE_ISSUE_21 = {"dmpc5_designed", "dmpc5_designed_short"}
"""Corrected-variant bundles of 9609abf: their required flags predate Theorem R's premises."""

NEW_SINCE_THE_REDESIGN = {
    "platoon6_spacing",
    "platoon6_spacing_too_tight",
    "dmpc5_designed_spacing",
    "oscillators_cycle_failures",
    "oscillators_link_failure",
    "dmpc5_designed_failures",
    "platoon6_spacing_continuous",
    "quadrotors_altitude",
    "unicycles_lateral",
    "oscillators_topologies",
    "oscillators_switching",
    "dmpc5_designed_switching",
    "dmpc5_designed_disturbed",
    "platoon6_spacing_uncertain",
    "platoon6_spacing_uncertain_too_much",
    "platoon6_fleet",
    "quadrotors_altitude_uncertain",
}
"""Examples of a feature added after 786a25c (relative state bounds, docs/theory.md §5.6):
they have no bundle from before, and their fingerprints were written when they were added."""


def _before() -> list[str]:
    return [n for n in example_names() if n not in NEW_SINCE_THE_REDESIGN]


def _load(path: Path) -> dict[str, Any]:
    with gzip.open(path, "rt", encoding="utf-8") as fh:
        data: dict[str, Any] = json.load(fh)
    return data


@pytest.mark.parametrize("name", example_names())
def test_example_certificates_unchanged(name: str) -> None:
    want = json.loads((DATA / "golden" / f"{name}.json").read_text(encoding="utf-8"))
    got = fingerprint(example_bundle(name))
    assert got["verdict"] == want["verdict"]
    assert [(c["id"], c["status"], c["required"]) for c in got["certificates"]] == [
        (c["id"], c["status"], c["required"]) for c in want["certificates"]
    ]
    assert got == want


@pytest.mark.parametrize("name", _before())
def test_example_bundles_equal_those_written_before(name: str) -> None:
    """Everything but the timings: titles, statements, methods, reasons, witnesses,
    margins, information and the graph analysis, as the bundle of 786a25c holds them.

    Deliberate changes: an INCONCLUSIVE decides nothing, so its ``exact`` flag is now
    always False (one constructor; before, 6 of the examples' 24 INCONCLUSIVE
    certificates said True), and the flag is compared for PASS and FAIL only; the rounding
    note of dmpc.s2_lyapunov is said only of an S2 given to 3 decimals whose defect is of
    that size (it was said of a designed S2's defect of −1.6); and the reason why no
    terminal set was proved is given once, on tube.terminal_constraints, the two other
    terminal lines pointing to it."""
    old = _load(DATA / "bundles" / "786a25c" / f"{name}.json.gz")
    new = json.loads(json.dumps(example_bundle(name)))

    def timeless(b: dict[str, Any]) -> dict[str, Any]:
        skip = {"elapsed"}
        certs = [
            {k: v for k, v in c.items() if k not in skip and not (k == "exact" and c["status"] == "INCONCLUSIVE")}
            for c in b["certificates"]
        ]
        keep = ("schema_version", "scenario", "scenario_sha256", "verdict", "analysis")
        return {"certificates": certs, **{k: b[k] for k in keep}}

    assert all(not c["exact"] for c in new["certificates"] if c["status"] == "INCONCLUSIVE")
    note = " (the printed S2 has 3 decimals; the defect is of rounding size)"
    for c in old["certificates"]:
        if c["id"] == "dmpc.s2_lyapunov" and c["reason"].endswith(note):
            c["reason"] = c["reason"].removesuffix(note) + (
                " (S2 is given to 3 decimals, and the defect is of that rounding's size)" if "e-08" in c["reason"] else ""
            )
        first = next((x["reason"] for x in old["certificates"] if x["id"] == "tube.terminal_constraints"), None)
        terminal = c["id"] in ("tube.terminal_invariance", "tube.terminal_nonempty") and c["status"] == "INCONCLUSIVE"
        if terminal and c["reason"] == first and not first.startswith("gain.riccati"):
            c["reason"] = "no terminal set was proved (why: tube.terminal_constraints)"
    want, got = timeless(old), timeless(new)
    for a, b in zip(want["certificates"], got["certificates"], strict=True):
        assert a == b, a["id"]
    assert got == want


def test_every_example_has_a_fingerprint() -> None:
    assert sorted(p.stem for p in (DATA / "golden").glob("*.json")) == example_names()


@pytest.mark.parametrize("commit", ["786a25c", "9609abf"])
def test_bundles_written_before_pass_or_say_how_to_rerun(commit: str) -> None:
    paths = sorted((DATA / "bundles" / commit).glob("*.json.gz"))
    assert [p.name.removesuffix(".json.gz") for p in paths] == _before()
    for p in paths:
        name = p.name.removesuffix(".json.gz")
        bad = [f for f in check_bundle(_load(p)) if not f.ok]
        if commit == "9609abf" and name in CORRECTED_BEFORE_ISSUE_21:
            assert bad and all("needs a new run: certify run" in f.detail for f in bad), name
        else:
            assert not bad, (name, [(f.subject, f.detail) for f in bad])


def test_a_changed_witness_changes_the_fingerprint() -> None:
    b = _load(DATA / "bundles" / "786a25c" / "stable.json.gz")
    before = fingerprint(b)
    b["certificates"][-1]["witness"]["forged"] = 1
    assert fingerprint(b) != before


@pytest.mark.parametrize("name", _before())
def test_fingerprints_are_those_of_the_stored_bundles(name: str) -> None:
    want = json.loads((DATA / "golden" / f"{name}.json").read_text(encoding="utf-8"))
    assert fingerprint(_load(DATA / "bundles" / "786a25c" / f"{name}.json.gz")) == want
