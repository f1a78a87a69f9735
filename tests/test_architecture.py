"""The architecture holds: no import circle, sets/ knows nothing of certify, data flows
one way (reading a scenario imports no producer)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent.parent / "scripts"))
from architecture import cycles, import_graph  # noqa: E402


def test_there_is_no_import_circle() -> None:
    assert cycles(import_graph()) == []


def test_the_circle_finder_finds_circles() -> None:
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert cycles(g) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_set_library_imports_nothing_of_the_tool() -> None:
    graph = import_graph()
    bad = {m: sorted(t for t in ts if not t.startswith("sets")) for m, ts in graph.items() if m.startswith("sets")}
    assert {m: ts for m, ts in bad.items() if ts} == {}


def test_the_reader_imports_no_producer() -> None:
    """certify.input is below the design stage, the analysis and the certificates."""
    graph = import_graph()
    seen, todo = set(), ["certify.input.scenario"]
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo.extend(graph.get(m, ()))
    assert sorted(m for m in seen if not m.startswith(("certify.input", "certify.trusted", "certify._version"))) in (
        [],
        ["certify"],
    )


ROOMS_BELOW = {
    "core": {"core"},
    "common": {"core", "common"},
    "tube": {"core", "common", "tube"},
    "dmpc": {"core", "common", "dmpc"},
}
"""The rooms of the trusted base and what each may import (the top level may import all)."""


def test_each_trusted_room_imports_only_the_rooms_below_it() -> None:
    graph = import_graph()
    bad = []
    for m, targets in graph.items():
        parts = m.split(".")
        if parts[:2] != ["certify", "trusted"] or len(parts) < 4:
            continue  # the top level assembles the rooms
        room = parts[2]
        for t in targets:
            tp = t.split(".")
            if tp[:2] == ["certify", "trusted"] and (len(tp) < 3 or tp[2] not in ROOMS_BELOW[room]):
                bad.append(f"{m} imports {t}")
    assert bad == []
    assert {m.split(".")[2] for m in graph if m.startswith("certify.trusted.") and m.count(".") >= 3} == set(ROOMS_BELOW)


def test_the_producer_and_checker_registries_know_the_same_kinds() -> None:
    from certify.kinds import SCHEMES as PRODUCED
    from certify.trusted.common.rules import RULES as COMMON
    from certify.trusted.kinds import SCHEMES as CHECKED

    assert set(PRODUCED) == set(CHECKED) == {"tube", "dmpc-thesis", "dmpc-corrected"}
    for key, rules in CHECKED.items():
        ids = {e.id for e in (*rules.entries, *rules.audit_before, *rules.audit_after)}
        assert ids <= set(rules.rules) | {"gain.as_published"}, f"{key}: a catalogue line has no checker rule"
        assert not set(rules.rules) & set(COMMON), f"{key}: a rule is defined twice"


def test_every_scheme_names_its_docs_and_the_dask_option_is_the_distributed_schemes() -> None:
    from certify.kinds import SCHEMES

    root = Path(__file__).parent.parent
    assert all((root / k.docs).is_file() for k in SCHEMES.values())
    assert {k.key for k in SCHEMES.values() if k.dask} == {"dmpc-thesis", "dmpc-corrected"}


def test_the_reader_accepts_exactly_the_registered_kinds() -> None:
    """The scenario reader (below every room) lists the names; the registries define them."""
    from certify.kinds import SCHEMES
    from certify.trusted.core.forms import FORMS
    from certify.trusted.core.scenario import TERMINAL_KINDS
    from certify.trusted.kinds import SCHEMES as CHECKED
    from certify.trusted.tube.terminals import AUTO, TERMINALS
    from certify.tube.terminals import KINDS

    assert (AUTO, *TERMINALS) == TERMINAL_KINDS and set(KINDS) == set(TERMINALS)
    assert [f.key for f in FORMS] == list(SCHEMES) == list(CHECKED)
    assert all(f.key == (f.protocol if f.section is None else f"{f.protocol}-{f.variant}") for f in FORMS)
