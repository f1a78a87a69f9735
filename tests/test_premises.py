"""Each line's premises are exactly its theorem's (docs/theory.md §14), and a PASS rests on
them: the catalogue of every shipped example and of its variants (state bounds, static and
arbitrary switching) is compared with the table the theory documents, and a PASS whose
premise is not PASS is refused by the checker and never written by the pipeline."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path
from typing import Any

import pytest

from certify.bundle import make_bundle
from certify.certificate import Status
from certify.input.examples import example_names, example_text
from certify.input.scenario import loads_scenario
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from certify.trusted.catalogue import catalogue
from certify.trusted.checker import check_bundle
from certify.trusted.dmpc.disturbance import disturbed

THEORY = Path(__file__).resolve().parents[1] / "docs" / "theory.md"


def _table() -> dict[str, tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...] | None]]:
    """line (with its variant, if named) → (premises, with a relative bound also, under
    arbitrary switching instead), read from docs/theory.md §14."""
    text = THEORY.read_text(encoding="utf-8")
    part = text[text.index("## §14 The premises of every line") :]
    out = {}
    for line in part.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 6 or not cells[0].startswith("`"):
            continue
        ident = re.sub(r"`([^`]+)`(?: \((\w+)\))?", lambda m: m[1] + (f"/{m[2]}" if m[2] else ""), cells[0])

        def ids(cell: str) -> tuple[str, ...]:
            return tuple(re.findall(r"`([^`]+)`", cell))

        out[ident] = (ids(cells[2]), ids(cells[3]), ids(cells[4]) or None, ids(cells[5]))
    return out


def _variants() -> list[tuple[str, str]]:
    """Every shipped example, and the scenario kinds no example has: the corrected scheme
    with state bounds under arbitrary switching, the tube's absolute bound."""
    out = [(n, example_text(n)) for n in example_names()]
    switching = example_text("dmpc5_designed_switching").replace("u_inf = 0.3", "u_inf = 0.3\nrelative_inf = 4\nx_inf = 4")
    out.append(("dmpc5_designed_switching+bounds", switching))
    disturbed = example_text("dmpc5_designed_switching").replace(
        "u_inf = 0.3", "u_inf = 0.3\nrelative_inf = 4\nw_inf = 0.002"
    )
    out.append(("dmpc5_designed_switching+disturbed", disturbed))
    stable = example_text("stable").replace("w_inf = 0.003", "w_inf = 0.003\nrelative_inf = [0.5, 0.5]\nx_inf = [2, 2]")
    out.append(("stable+bounds", stable))
    out.append(("stable+bounds+model error", stable + "\n[uncertainty]\nA_rel = 0.001\n"))
    spacing = example_text("dmpc5_designed_spacing") + "\n[uncertainty]\nA_rel = 0.0001\nB_rel = 0.01\n"
    out.append(("dmpc5_designed_spacing+model error", spacing))
    return out


def _premises_expected(table: Any, s: Any, ident: str) -> tuple[str, ...]:
    variant = "tube" if ident == "model.uncertainty" and s.protocol == "tube" else s.variant
    key = f"{ident}/{variant}" if f"{ident}/{variant}" in table else ident
    base, states, switched, tube = table[key]
    if ident == "model.uncertainty" and s.uncertainty.needs_states:  # Theorem H bounds ΔA·x by X
        base = (*base, "tube.absolute_states" if s.protocol == "tube" else "dmpc.absolute_states")
    arbitrary = s.network is not None and s.network.switching == "arbitrary"
    if arbitrary and switched is not None:
        return switched
    return base + (states if s.relative is not None else ()) + (tube if disturbed(s) else ())


@pytest.mark.parametrize(("name", "text"), _variants(), ids=[n for n, _ in _variants()])
def test_every_lines_premises_are_its_theorems(name: str, text: str) -> None:
    table = _table()
    s = loads_scenario(text)
    s = getattr(s, "placeholder", s)
    for e in catalogue(s):
        variant = "tube" if e.id == "model.uncertainty" and s.protocol == "tube" else s.variant
        assert e.id in table or f"{e.id}/{variant}" in table, f"{e.id} is not in docs/theory.md §14"
        assert e.depends_on == _premises_expected(table, s, e.id), (name, e.id)


def test_the_table_names_only_lines_that_exist() -> None:
    """No stale row: every line of the table occurs in some catalogue."""
    seen = set()
    for _name, text in _variants():
        s = loads_scenario(text)
        s = getattr(s, "placeholder", s)
        seen |= {e.id for e in catalogue(s)}
        seen |= {f"{e.id}/{s.variant}" for e in catalogue(s)}
        seen |= {f"{e.id}/tube" for e in catalogue(s) if s.protocol == "tube"}
    assert set(_table()) <= seen


def test_a_pass_whose_premise_is_not_pass_is_refused_and_never_written() -> None:
    """Forge dmpc.recursive_feasibility to INCONCLUSIVE: dmpc.state_bounds' PASS (Theorem
    Rₛ) then rests on nothing, and the checker refuses it; the pipeline itself turns a PASS
    with an unproved premise into INCONCLUSIVE."""
    r = run_certificates(loads_scenario(example_text("dmpc5_designed_spacing")))
    b = json.loads(json.dumps(make_bundle(r, crosscheck=Crosscheck.skipped("t"), command="t")))
    assert all(f.ok for f in check_bundle(b))
    forged = copy.deepcopy(b)
    rec = next(c for c in forged["certificates"] if c["id"] == "dmpc.recursive_feasibility")
    rec.update(status="INCONCLUSIVE", exact=False, margin=None, witness={}, reason="forged")
    bad = {f.subject: f for f in check_bundle(forged) if not f.ok}
    assert "dmpc.state_bounds" in bad and "premises" in bad["dmpc.state_bounds"].detail

    from dataclasses import replace

    from certify.pipeline import conform_to_catalogue

    certs = [
        replace(c, status=Status.INCONCLUSIVE, exact=False, reason="forged") if c.id == "dmpc.recursive_feasibility" else c
        for c in r.certificates
    ]
    out = {c.id: c for c in conform_to_catalogue(r.scenario, certs)}
    assert out["dmpc.state_bounds"].status is Status.INCONCLUSIVE
    assert "dmpc.recursive_feasibility" in out["dmpc.state_bounds"].reason
