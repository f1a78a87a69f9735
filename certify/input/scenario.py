"""Scenario files: reading TOML, expanding graph families, refusing what cannot finish.

A scenario is validated by :func:`certify.trusted.core.scenario.scenario_from_dict`, the one
definition of a valid scenario (``certify check`` uses it too).  This module adds what
only a *run* needs:

- reading a TOML file exactly (tomllib hands every float over as its decimal text), with
  the file size, the nesting depth and TOML's own errors turned into one clear message;
- ``[graph] family = …``: the graph is generated sparsely here and replaced by its edge
  list before validation, with the family recorded as ``generated_from``, so the
  bundle's canonical scenario holds the realised edges and a check never depends on a
  generator's version;
- workload limits: a scenario that is valid but could not finish on this tool's exact
  methods (a centralised tube scheme with thousands of states) is refused with the
  limit named;
- a distributed scenario that asks the tool for its gain (Q and R, no K) is read as a
  :class:`Draft`, validated with a placeholder gain: reading never runs a solver, and
  the pipeline's design stage (:mod:`certify.design`) completes it.

Every error raises :class:`~certify.trusted.core.errors.ScenarioError` naming the field; the
command line turns it into one line and exit code 2.  A well-formed scenario that fails a
check (a disconnected graph, a gain that does not stabilise) is *valid*: it becomes FAIL
certificates, not an error.
"""

from __future__ import annotations

import json
import math
import random
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.exact import format_rational
from certify.trusted.core.forms import form_of
from certify.trusted.core.limits import (
    MAX_AGENTS,
    MAX_DEPTH,
    MAX_EDGES,
    MAX_SCENARIO_BYTES,
)
from certify.trusted.core.network import MAX_TOPOLOGIES, MAX_TOPOLOGY_WORK
from certify.trusted.core.scenario import (
    DISTURBANCE_FAMILIES,
    FloatText,
    Scenario,
    canonical_json,
    exact_number,
    scenario_sha256,
)
from certify.trusted.core.scenario import scenario_from_dict as validate_document
from certify.trusted.workload import check_workload

__all__ = [
    "Scenario",
    "Draft",
    "read_scenario",
    "needs_design",
    "load_scenario",
    "loads_scenario",
    "loads_document",
    "read_text_file",
    "scenario_from_dict",
    "expand_graph",
    "canonical_json",
    "scenario_sha256",
    "scenario_to_toml",
    "refuse_tool_fields",
    "DISTURBANCE_FAMILIES",
    "GRAPH_FAMILIES",
]

GRAPH_FAMILIES = ("path", "cycle", "star", "complete", "grid", "random_regular", "erdos_renyi")
_FAMILY_KEYS = {
    "path": ("agents",),
    "cycle": ("agents",),
    "star": ("agents",),
    "complete": ("agents",),
    "grid": ("agents",),
    "random_regular": ("agents", "degree", "seed"),
    "erdos_renyi": ("agents", "probability", "seed"),
}
_CONNECTED_DRAWS = 100
"""Erdős–Rényi draws tried (seeded one after another) before giving up on a connected graph."""


# --------------------------------------------------------------------------- families


def _count(value: Any, where: str, *, minimum: int, maximum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(where, f"expected an integer, got {str(value)[:60]!r}")
    if value < minimum:
        raise ScenarioError(where, f"must be an integer ≥ {minimum}, got {value}")
    if value > maximum:
        shown = value if value < 10**30 else f"about 1e{len(str(value)) - 1}"
        raise ScenarioError(where, f"must be an integer ≤ {maximum} (the documented limit), got {shown}")
    return value


def _edges_limit(count: int, where: str) -> None:
    if count > MAX_EDGES:
        raise ScenarioError(where, f"this graph has {count} edges; at most {MAX_EDGES} are accepted")


def _family_size(g: Mapping[str, Any]) -> tuple[int, dict[str, Any]]:
    """A family's agent count and its validated parameters, before anything is generated
    (so that a wrong x0 or a size beyond the limits is refused in microseconds)."""
    fam = g["family"]
    if not isinstance(fam, str) or fam not in GRAPH_FAMILIES:
        raise ScenarioError(
            "graph.family", f"unknown family {str(fam)[:40]!r} (expected one of {', '.join(GRAPH_FAMILIES)})"
        )
    allowed = ("family", *_FAMILY_KEYS[fam])
    unknown = sorted(str(k) for k in set(g) - set(allowed))
    if unknown:
        raise ScenarioError(f"graph.{unknown[0][:40]}", f"unknown key for family = {fam!r} (allowed: {', '.join(allowed)})")
    if "agents" not in g:
        raise ScenarioError("graph.agents", f"required with family = {fam!r}")
    prov: dict[str, Any] = {"family": fam}
    if fam == "grid":
        dims = g["agents"]
        if not isinstance(dims, list) or len(dims) != 2:
            raise ScenarioError("graph.agents", "a grid needs agents = [rows, cols]")
        r = _count(dims[0], "graph.agents[0]", minimum=1, maximum=MAX_AGENTS)
        c = _count(dims[1], "graph.agents[1]", minimum=1, maximum=MAX_AGENTS)
        if r * c > MAX_AGENTS:
            raise ScenarioError("graph.agents", f"a {r}×{c} grid has {r * c} agents; at most {MAX_AGENTS} are accepted")
        if r * c < 2:
            raise ScenarioError("graph.agents", "a grid needs at least 2 agents")
        prov["agents"] = [r, c]
        return r * c, prov
    size = _count(g["agents"], "graph.agents", minimum=3 if fam == "cycle" else 2, maximum=MAX_AGENTS)
    prov["agents"] = size
    if fam == "complete":
        _edges_limit(size * (size - 1) // 2, "graph.agents")
    if fam in ("random_regular", "erdos_renyi"):
        prov["seed"] = _count(g.get("seed", 0), "graph.seed", minimum=0, maximum=2**32 - 1)
    if fam == "random_regular":
        if "degree" not in g:
            raise ScenarioError("graph.degree", "required with family = 'random_regular'")
        d = _count(g["degree"], "graph.degree", minimum=1, maximum=size - 1)
        if size * d % 2:
            raise ScenarioError("graph.degree", f"agents × degree must be even ({size} × {d} is odd)")
        _edges_limit(size * d // 2, "graph.degree")
        prov["degree"] = d
    if fam == "erdos_renyi":
        if "probability" not in g:
            raise ScenarioError("graph.probability", "required with family = 'erdos_renyi'")

        p = exact_number(g["probability"], "graph.probability")
        if not 0 < p <= 1:
            raise ScenarioError("graph.probability", f"must lie in (0, 1], got {format_rational(p)}")
        _edges_limit(int(p * size * (size - 1) / 2 * 1.1) + 10, "graph.probability")
        _connectable(size, p)
        prov["probability"] = format_rational(p)
    return size, prov


def _connectable(size: int, p: Fraction) -> None:
    """Refuse at once a G(M, p) that is all but surely disconnected, so that no draw is
    made: a connected graph needs M − 1 edges, and the union bound over sets of M − 1
    edges gives P(connected) ≤ C(E, M−1)·p^(M−1) (E = M(M−1)/2); and above ~20 expected
    isolated agents, M(1 − p)^(M−1), a connected draw is astronomically unlikely."""
    pf = float(p)
    threshold = math.log(size) / size
    edges = size * (size - 1) // 2
    log_union = (
        math.lgamma(edges + 1) - math.lgamma(size) - math.lgamma(edges - size + 2) + (size - 1) * math.log(pf)
        if pf > 0
        else -math.inf
    )
    isolated = size * math.exp((size - 1) * math.log1p(-pf)) if pf < 1 else 0.0
    if log_union + math.log(_CONNECTED_DRAWS) < math.log(1e-6) or isolated > 20:
        raise ScenarioError(
            "graph.probability",
            f"{format_rational(p) if pf >= 1e-6 else f'{pf:.3g}'} is far below the connectivity threshold "
            f"ln(M)/M = {threshold:.3g} for {size} agents: G({size}, p) is all but surely disconnected "
            f"(about {isolated:.3g} isolated agents expected); try a probability of at least {1.5 * threshold:.3g}",
        )


def _family_edges(g: Mapping[str, Any]) -> tuple[int, list[tuple[int, int]], dict[str, Any]]:
    size, prov = _family_size(g)
    fam = prov["family"]
    if fam == "grid":
        r, c = prov["agents"]
        edges = [(i * c + j, i * c + j + 1) for i in range(r) for j in range(c - 1)]
        edges += [(i * c + j, (i + 1) * c + j) for i in range(r - 1) for j in range(c)]
        return size, sorted(edges), prov
    if fam == "path":
        return size, [(i, i + 1) for i in range(size - 1)], prov
    if fam == "cycle":
        return size, sorted([(i, i + 1) for i in range(size - 1)] + [(0, size - 1)]), prov
    if fam == "star":
        return size, [(0, i) for i in range(1, size)], prov
    if fam == "complete":
        return size, [(i, j) for i in range(size) for j in range(i + 1, size)], prov
    import networkx as nx  # the random families only

    seed = prov["seed"]
    if fam == "random_regular":
        graph = nx.random_regular_graph(prov["degree"], size, seed=seed)
        return size, sorted((min(a, b), max(a, b)) for a, b in graph.edges), prov
    pf = float(Fraction(prov["probability"]))
    rng = random.Random(seed)
    for attempt in range(_CONNECTED_DRAWS):
        graph = nx.fast_gnp_random_graph(size, pf, seed=rng.randrange(2**32))
        if nx.is_connected(graph):
            prov["draws"] = attempt + 1
            return size, sorted((min(a, b), max(a, b)) for a, b in graph.edges), prov
    raise ScenarioError(
        "graph.probability",
        f"{_CONNECTED_DRAWS} seeded draws of G({size}, {pf:g}) were all disconnected; raise the probability",
    )


def expand_graph(graph: Mapping[str, Any]) -> dict[str, Any]:
    """A ``[graph]`` table with ``family`` replaced by its edge list (other forms
    unchanged); the family is recorded under ``generated_from``."""
    if not isinstance(graph, Mapping) or "family" not in graph:
        return dict(graph) if isinstance(graph, Mapping) else graph
    if "generated_from" in graph:
        raise ScenarioError("graph.generated_from", "is written by the tool; give family, edges or laplacian")
    if any(k in graph for k in ("laplacian", "edges")):
        forms = [k for k in ("laplacian", "edges", "family") if k in graph]
        raise ScenarioError("graph", f"give exactly one of laplacian, edges or family (got {', '.join(forms)})")
    size, edges, prov = _family_edges(graph)
    if not edges:
        raise ScenarioError("graph.agents", "the family has no edge for this size")
    return {"agents": size, "edges": [[i + 1, j + 1] for i, j in edges], "generated_from": prov}


def _expand_topologies(entries: list[Any], agents: Any) -> list[Any]:
    """``[network] topologies`` with each ``family`` entry expanded as ``[graph]``'s is
    (errors name the entry: network.topologies[i].…).  Nothing is generated for a list the
    reader refuses by its size, or for a family of another size than the scenario's
    ``agents`` (when known), which is refused here, before its edges exist."""
    known = isinstance(agents, int) and not isinstance(agents, bool)
    if len(entries) > MAX_TOPOLOGIES or (known and len(entries) * agents > MAX_TOPOLOGY_WORK):
        return entries  # refused by name by the reader, before any generation
    out = []
    for i, entry in enumerate(entries):
        try:
            if known and isinstance(entry, Mapping) and "family" in entry:
                size = _family_size(entry)[0]
                if size != agents:
                    raise ScenarioError("graph.agents", f"has {size} agents; the scenario's graph has {agents}")
            got = expand_graph(entry)
        except ScenarioError as exc:
            raise ScenarioError(f"network.topologies[{i}]" + exc.field.removeprefix("graph"), exc.message) from None
        if isinstance(got, dict):
            got.pop("generated_from", None)
        out.append(got)
    return out


# --------------------------------------------------------------------------- entry points


def refuse_tool_fields(doc: Any) -> None:
    """Refuse, in a document a user wrote, the fields only the tool writes: how it
    generated a graph or a design (``generated_from``).  Accepted there, they would be
    stored in the bundle as if the tool had written them.  (Documents the tool itself
    made, such as a bundle's canonical scenario, keep them.)"""
    for section in ("graph", "design"):
        sec = doc.get(section) if isinstance(doc, Mapping) else None
        if isinstance(sec, Mapping) and "generated_from" in sec:
            raise ScenarioError(
                f"{section}.generated_from",
                f"is written by the tool (how it generated the {section}); remove it from the scenario",
            )


def _x0_rows_match(doc: Mapping[str, Any], size: int) -> None:
    initial = doc.get("initial")
    raw = initial.get("x0") if isinstance(initial, Mapping) else None
    if isinstance(raw, list) and len(raw) != size:
        raise ScenarioError("initial.x0", f"has {len(raw)} rows; the graph has {size} agents, so it needs {size}")


def needs_design(doc: Any) -> bool:
    """A scenario of a scheme that certifies a given gain (the distributed one) whose
    [design] gives Q and R but no K: the tool designs the gain."""
    if not isinstance(doc, Mapping):
        return False
    try:
        form = form_of(doc)
    except ScenarioError:
        return False  # reading reports it
    design = doc.get("design")
    return form.gain_given and isinstance(design, Mapping) and "K" not in design and "Q" in design and "R" in design


def unit_delta(doc: Mapping[str, Any]) -> dict[str, Any]:
    """A placeholder Δ for a variant that reads one (the thesis'; the corrected one tracks a
    reference instead)."""
    return {} if form_of(doc).reference else {"delta": 1}


@dataclass(frozen=True, slots=True)
class Draft:
    """A scenario read and validated except for the gain the tool is asked to design.

    Reading never runs a solver: a distributed scenario that gives Q and R but no K is
    validated with a placeholder (a zero gain, S2 = I, β_s = 1 and, for the thesis'
    variant, Δ = 1: every field a user typed is checked as in any scenario), and the
    pipeline's design stage (:func:`certify.design.design`) turns it into a
    :class:`Scenario`.

    Attributes
    ----------
    document : dict
        The scenario as read, its graph family expanded into edges.
    placeholder : Scenario
        The document validated with the placeholder design.
    """

    document: dict[str, Any]
    placeholder: Scenario

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self.placeholder.name

    @property
    def protocol(self) -> str:
        """The scheme (``"dmpc"``: only the distributed scheme is designed at this stage)."""
        return self.placeholder.protocol

    @property
    def graph(self) -> Any:
        """The validated communication graph."""
        return self.placeholder.graph


def _placeholder(doc: Mapping[str, Any]) -> Scenario:
    """The scenario with a zero gain and unit S2, β_s, Δ: exact A, B, graph, bounds, Q, R."""
    given = doc["design"]
    if "epsilon" in given:
        raise ScenarioError(
            "design.epsilon",
            "is the tube scheme's design parameter; the distributed designer (docs/theory.md §6.4) designs K and S2 "
            "from Q and R alone: remove epsilon",
        )
    if "P" in given:
        raise ScenarioError(
            "design.P",
            'with protocol = "dmpc" the designer writes S2 (the [dmpc] section), and P is not used: remove it, '
            "or give K (and S2) to certify your own design",
        )
    agents = doc.get("agents")
    A = agents.get("A") if isinstance(agents, Mapping) else None
    B = agents.get("B") if isinstance(agents, Mapping) else None
    if not (isinstance(A, list) and isinstance(B, list) and B and isinstance(B[0], list)):
        return validate_document(doc)  # the reader names what is wrong
    n, m = len(A), len(B[0])
    d = {**doc, "design": {**given, "K": [[0] * n for _ in range(m)]}}
    dm = dict(doc.get("dmpc") or {})
    d["dmpc"] = {"S2": [[int(i == j) for j in range(n)] for i in range(n)], "beta_s": 1, **unit_delta(doc), **dm}
    return validate_document(d)


def read_scenario(doc: Mapping[str, Any]) -> Scenario | Draft:
    """Validate a scenario given as a (TOML-shaped) mapping, without running a solver.

    A graph ``family`` is expanded into its edges first.  A distributed scenario whose
    gain is to be designed comes back as a :class:`Draft` for the design stage.

    Raises
    ------
    ScenarioError
        naming the first offending field.
    """
    if isinstance(doc, Mapping) and isinstance(doc.get("graph"), Mapping):
        graph = doc["graph"]
        if "family" in graph and not any(k in graph for k in ("laplacian", "edges", "generated_from")):
            _x0_rows_match(doc, _family_size(graph)[0])  # before a single edge is generated
        doc = {**doc, "graph": expand_graph(graph)}
    net = doc.get("network") if isinstance(doc, Mapping) else None
    if isinstance(net, Mapping) and isinstance(net.get("topologies"), list):
        g = doc.get("graph")
        agents = g.get("agents") if isinstance(g, Mapping) else None
        if agents is None:  # a Laplacian or an edge list without agents: x0's rows
            x0 = (doc.get("initial") or {}).get("x0") if isinstance(doc.get("initial"), Mapping) else None
            agents = len(x0) if isinstance(x0, list) else None
        doc = {**doc, "network": {**net, "topologies": _expand_topologies(net["topologies"], agents)}}
    if needs_design(doc):
        return Draft(dict(doc), check_workload(_placeholder(doc)))
    return check_workload(validate_document(doc))


def scenario_from_dict(doc: Mapping[str, Any]) -> Scenario:
    """Validate a complete scenario (its gain given, e.g. a bundle's canonical form).

    Raises
    ------
    ScenarioError
        naming the first offending field, or ``design`` when the document asks for a
        designed gain (read it with :func:`read_scenario` and design it with
        :func:`certify.design.design`).
    """
    s = read_scenario(doc)
    if isinstance(s, Draft):
        raise ScenarioError(
            "design",
            "gives Q and R but no K: the gain is designed by the pipeline's design stage "
            "(certify.design.design), not when a scenario is read",
        )
    return s


def loads_document(text: str, *, where: str = "TOML") -> dict[str, Any]:
    """Parse TOML text without validating it, keeping every float's decimal text exact."""
    if len(text) > MAX_SCENARIO_BYTES:
        raise ScenarioError(where, f"{len(text)} characters is larger than the limit of {MAX_SCENARIO_BYTES}")
    text = text.removeprefix("\ufeff")  # a byte-order mark some editors write
    try:
        return tomllib.loads(text, parse_float=FloatText)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(where, f"syntax error: {exc}") from None
    except RecursionError:
        raise ScenarioError(where, f"arrays or tables are nested deeper than the limit of {MAX_DEPTH} levels") from None
    except ValueError as exc:  # e.g. an integer with more digits than Python converts
        long = re.search(r"\d{1000,}", text)
        if long:
            line = text.count("\n", 0, long.start()) + 1
            raise ScenarioError(
                f"{where} line {line}",
                f"a number with {len(long.group())} digits is beyond the limit (at most 200 characters)",
            ) from None
        raise ScenarioError(where, f"cannot be read: {str(exc)[:200]}") from None


def read_text_file(path: str | Path, *, where: str | None = None) -> str:
    """A UTF-8 text file, with its size checked before it is read."""
    p = Path(path)
    label = where or str(p)
    try:
        if p.is_dir():
            raise ScenarioError(label, "is a folder, not a file")
        size = p.stat().st_size
        if size > MAX_SCENARIO_BYTES:
            raise ScenarioError(label, f"{size} bytes is larger than the limit of {MAX_SCENARIO_BYTES} bytes")
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(label, "no such file") from None
    except OSError as exc:
        raise ScenarioError(label, f"cannot be read: {exc.strerror}") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(label, f"is not UTF-8 text (byte {exc.start}); a scenario is a TOML text file") from None


def loads_scenario(text: str) -> Scenario | Draft:
    """Parse and validate scenario TOML text that a user wrote (numbers exact; no solver
    runs: a gain to be designed comes back as a :class:`Draft`)."""
    doc = loads_document(text)
    refuse_tool_fields(doc)
    return read_scenario(doc)


def load_scenario(path: str | Path) -> Scenario | Draft:
    """Read and validate a scenario file (see :func:`loads_scenario`)."""
    return loads_scenario(read_text_file(path))


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, Fraction):
        return json.dumps(format_rational(v))
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def scenario_to_toml(doc: Mapping[str, Any], *, header: str = "") -> str:
    """A scenario document (e.g. a canonical form) as TOML text that :func:`loads_scenario`
    reads back to the same scenario.  ``header`` lines become comments."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    for k, v in doc.items():  # what the tool wrote is kept as a comment (a reader refuses it as a key)
        if isinstance(v, Mapping) and "generated_from" in v:
            lines.append(f"# [{k}] was generated: {json.dumps(v['generated_from'], ensure_ascii=False)}")
    doc = {
        k: ({kk: vv for kk, vv in v.items() if kk != "generated_from"} if isinstance(v, Mapping) else v)
        for k, v in doc.items()
    }
    for k, v in doc.items():
        if not isinstance(v, Mapping):
            lines.append(f"{k} = {_toml_value(v)}")
    for k, v in doc.items():
        if isinstance(v, Mapping):
            lines.append("")
            lines.append(f"[{k}]")
            for kk, vv in v.items():
                lines.append(f"{kk} = {_toml_value(vv)}")
    return "\n".join(lines) + "\n"
