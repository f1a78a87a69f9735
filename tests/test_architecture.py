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


def _emittable(key: str) -> set[str]:
    """Every id the catalogue can emit for a scheme: its own and audit lines, the lines
    each extension adds to it, its switching theorem's, and the shared lines."""
    from certify.trusted.extensions import _FACTS, _FAMILY_CLAIM, _GAIN_FACT, _H_PREMISES, EXTENSIONS, SWITCHED
    from certify.trusted.kinds import SCHEMES

    k = SCHEMES[key]
    out = {e.id for e in (*k.entries, *k.audit_before, *k.audit_after)}
    out |= {"model.uncertainty"} if key in _H_PREMISES else set()  # Theorem H's closing line
    out |= {e.id for x in EXTENSIONS.values() if key in x.lines for e in x.lines[key].entries}
    out |= {e.id for e in SWITCHED[key].entries} if key in SWITCHED else set()
    shared = {"graph.undirected", "graph.connected", "graph.spectrum", "system.controllable", "system.consensusable"}
    shared |= {"gain.riccati", "gain.cost_bound"} | ({"system.semistable"} if k.semistable is not None else set())
    return out | shared | {e.id for e in (*_FACTS, _GAIN_FACT, _FAMILY_CLAIM)}


def test_the_catalogue_drives_the_producers_and_every_line_has_one() -> None:
    """A producer for every line the catalogue can emit (the scheme's table, then the
    shared one), no producer for a line it cannot, and a checker rule for every line."""
    from certify.extensions import FEATURES
    from certify.kinds import SCHEMES
    from certify.producers import PRODUCERS
    from certify.trusted.common.network import NETWORK_RULES
    from certify.trusted.common.rules import RULES as COMMON
    from certify.trusted.core import ids
    from certify.trusted.extensions import EXTENSIONS
    from certify.trusted.kinds import SCHEMES as CHECKED

    every: set[str] = set()
    for key, scheme in SCHEMES.items():
        want = _emittable(key)
        every |= want
        own = dict(scheme.producers())
        for f in FEATURES.values():
            theirs = f.producers().get(key, {}) if f.producers is not None else {}
            restated = set(EXTENSIONS[f.key].restates)  # an extension's producer replaces these
            assert not (set(theirs) & set(own)) - restated, f"{key}: {f.key} produces a line the scheme produces too"
            lines = EXTENSIONS[f.key].lines.get(key)
            mine = {e.id for e in (lines.entries if lines else ())}
            placed = set(EXTENSIONS[f.key].claims)  # lines its ``arrange`` places (model.uncertainty)
            assert set(theirs) <= mine | restated | placed, f"{f.key}: not its lines"
            own |= theirs
        assert not want - set(own) - set(PRODUCERS), f"{key}: lines without a producer"
        assert set(own) <= want, f"{key}: producers of lines its catalogue never emits: {set(own) - want}"
        assert not set(own) & set(PRODUCERS), f"{key}: a line produced twice"
        rules = set(COMMON) | set(NETWORK_RULES) | set(CHECKED[key].rules)
        rules |= {i for x in EXTENSIONS.values() for i in x.rules}
        assert want - rules <= {"gain.as_published"}, f"{key}: lines without a checker rule"
    assert set(PRODUCERS) <= every
    assert list(FEATURES) == list(EXTENSIONS), "each extension has one record on each side, in the same order"
    assert set(ids.ALL) == every, "certify.trusted.core.ids names exactly the ids the catalogue can emit"
    assert len(ids.ALL) == len(set(ids.ALL))


def test_a_feature_is_an_extension_not_a_field_of_the_scheme() -> None:
    """The scheme records carry no per-feature field; each extension says where its lines
    go, and its checker rules are not also a scheme's."""
    from dataclasses import fields

    from certify.trusted.extensions import EXTENSIONS
    from certify.trusted.kinds import SCHEMES, SchemeRules

    names = {f.name for f in fields(SchemeRules)}
    assert not names & {"states", "states_before", "state_premises", "absolute", "absolute_before", "switching"}
    for x in EXTENSIONS.values():
        for key, lines in x.lines.items():
            own = {e.id for e in SCHEMES[key].entries}
            assert lines.before in own | {""}, f"{x.key} on {key}: inserted before an unknown line"
            assert set(lines.premises) <= own
            assert {e.id for e in lines.entries} <= set(x.rules), f"{x.key} on {key}: a line without its rule"
        assert set(x.restates) <= set(x.rules), f"{x.key}: a restated line without its rule"
        for rules in (s.rules for s in SCHEMES.values()):
            assert not (set(rules) & set(x.rules)) - set(x.restates), f"{x.key}: a rule is also a scheme's"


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
