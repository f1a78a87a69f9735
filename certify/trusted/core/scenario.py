"""The exact scenario: validation of a scenario document and its canonical form.

This is the one definition of what a valid scenario is.  ``certify run`` reaches it
through :mod:`certify.input.scenario` (which reads TOML and expands graph families into
edges first); ``certify check`` calls it directly on the canonical form stored in a
bundle, and requires that form to be a fixed point (validating it gives it back).

Every number is read exactly: integers, decimal text (TOML floats reach us as their
text) and ``"p/q"`` strings.  Numbers, sizes and nesting are held to the documented
limits (:mod:`certify.trusted.core.limits`) before any work is done.  Any malformed input
raises :class:`~certify.trusted.core.errors.ScenarioError` naming the field.

The canonical form keeps the sections and keys of the scenario file with every number
as a ``"p/q"`` string, except the graph, which is always stored as its realised edge
list (``{"agents": M, "edges": [[i, j], ...]}`` with 1-based agents, and ``"weights"``
when some weight is not 1), so a check never depends on a graph generator.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from math import isqrt
from typing import Any

from certify.trusted.core.discretise import zero_order_hold
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.exact import Matrix, format_rational, from_rows, identity, inertia, is_symmetric, parse_rational
from certify.trusted.core.forms import AUDITS, FORMS, Form, form_of
from certify.trusted.core.graph import Graph
from certify.trusted.core.jsonio import canonical_text, sha256_of
from certify.trusted.core.limits import (
    MAX_AGENTS,
    MAX_DENSE_LAPLACIAN,
    MAX_DEPTH,
    MAX_EDGES,
    MAX_EXPONENT,
    MAX_HORIZON,
    MAX_INPUT_DIM,
    MAX_MAGNITUDE_EXP10,
    MAX_NUMBER_CHARS,
    MAX_POLYTOPE_ROWS,
    MAX_STATE_DIM,
    MAX_STEPS,
    MAX_VERTEX_SUBSETS,
    nesting_depth,
)
from certify.trusted.core.network import MODES, Network, common_level_sq, read_network
from certify.trusted.core.polytope import enumeration_size, recession_direction
from certify.trusted.core.proofs import disagreement_cost
from certify.trusted.core.spread import SWITCHED_PAIR_FACTOR, Pairs, default_rho, resistance_bound, spread_rows
from certify.trusted.core.uncertainty import Uncertainty, entry_bounds, lumped_box

__all__ = [
    "Scenario",
    "RelativeBound",
    "AbsoluteBound",
    "FloatText",
    "exact_number",
    "graph_from_section",
    "scenario_from_dict",
    "canonical_json",
    "scenario_sha256",
    "DISTURBANCE_FAMILIES",
    "TERMINAL_KINDS",
    "TOP_LEVEL_KEYS",
    "SECTION_KEYS",
]

DISTURBANCE_FAMILIES = ("random", "vertex", "adversarial")
TERMINAL_KINDS = ("auto", "polytope", "ellipsoid")
THETA_DIGITS = 6
REFERENCE_STARTS = ("mean", "local")
RELATIVE_PAIRS = ("edges", "all")
"""Which pairs of agents a relative state bound constrains: neighbours, or every pair."""
"""How the corrected variant's reference starts (docs/theory.md §6.5)."""
"""θ chosen automatically is rounded down to this many decimal places."""
_NAME = re.compile(r"[A-Za-z0-9_.-]{1,100}")
TOP_LEVEL_KEYS = (
    "uncertainty",
    "name",
    "description",
    "protocol",
    "audit",
    "agents",
    "graph",
    "bounds",
    "design",
    "mpc",
    "initial",
    "dmpc",
    "network",
    "simulation",
)
SECTION_KEYS: dict[str, tuple[str, ...]] = {
    "agents": ("A", "B", "Ac", "Bc", "dt", "models"),
    "bounds": (
        "u_inf",
        "u_H",
        "u_h",
        "w_inf",
        "w_H",
        "w_h",
        "x_inf",
        "x_H",
        "x_h",
        "relative_inf",
        "relative_H",
        "relative_h",
        "relative_pairs",
    ),
    "design": ("Q", "R", "epsilon", "K", "P", "generated_from"),
    "mpc": ("horizon", "terminal"),
    "initial": ("x0",),
    "dmpc": ("variant", "S2", "beta_s", "delta", "theta", "reference_start", "rho", "K_local"),
    "simulation": ("steps", "disturbances", "seed"),
    "network": ("failures", "switching", "topologies"),
    "uncertainty": ("A_abs", "B_abs", "A_rel", "B_rel", "scale"),
}
"""The keys each section accepts (``graph`` has its own forms)."""


class FloatText(str):
    """The decimal text of a TOML float, kept so that it is read exactly (and so that
    ``3.0`` is not taken where an integer is required)."""


_LIMIT_HI = Fraction(10) ** MAX_MAGNITUDE_EXP10
_LIMIT_LO = Fraction(1, 10**MAX_MAGNITUDE_EXP10)
_MAX_DESCRIPTION = 10_000


@dataclass(frozen=True, slots=True)
class RelativeBound:
    """A relative state bound H(x_i − x_j) ≤ h for every constrained pair, at every step.

    Attributes
    ----------
    H : Matrix
        Its rows (a box |x_i − x_j| ≤ d gives ±e_c per state).
    h : tuple of Fraction
        Their bounds, positive.
    pairs : Pairs
        ``"edges"`` (the edges of ``[graph]``, whatever the member or switching step),
        ``"all"`` (every pair), or an explicit tuple of 0-based pairs (i, j), i < j.
    """

    H: Matrix
    h: tuple[Fraction, ...]
    pairs: Pairs


@dataclass(frozen=True, slots=True)
class AbsoluteBound:
    """An absolute state bound H_a x_i ≤ h_a for every agent, at every step.

    Attributes
    ----------
    H : Matrix
        Its rows.
    h : tuple of Fraction
        Their bounds, positive.
    """

    H: Matrix
    h: tuple[Fraction, ...]


@dataclass(frozen=True, slots=True)
class Scenario:
    """A validated scenario; all numbers exact.

    ``canonical`` is the scenario as a plain dict with every number a ``"p/q"`` string
    and the graph as its edge list (what a bundle stores and hashes); the other
    attributes are its parsed values.
    """

    name: str
    description: str
    protocol: str
    A: Matrix
    B: Matrix
    graph: Graph
    u_H: Matrix
    u_h: tuple[Fraction, ...]
    u_is_box: bool
    w_H: Matrix | None
    w_h: tuple[Fraction, ...] | None
    relative: RelativeBound | None
    """The relative state bound (None: none; docs/theory.md §5.6)."""
    absolute: AbsoluteBound | None
    """The absolute state bound (None: none; docs/theory.md §5.7)."""
    Q: Matrix | None
    R: Matrix | None
    epsilon: Fraction | None
    K: Matrix | None
    P: Matrix | None
    horizon: int
    terminal: str
    x0: Matrix
    S2: Matrix | None
    beta_s: Fraction | None
    delta: tuple[Fraction, ...] | None
    variant: str
    theta: Fraction | None
    rho: tuple[Fraction, ...] | None
    """The corrected variant's local tube radius per state, |x_i − r_i| ≤ ρ (with a relative
    state bound only; docs/theory.md §6.6)."""
    reference_start: str
    """The corrected variant's reference start: "mean" (r(0) = 1⊗x̄ + θ(x(0) − 1⊗x̄), needs
    the network-wide mean x̄) or "local" (r(0) = θ·x(0), computed by each agent alone)."""
    steps: int
    disturbances: tuple[str, ...]
    seed: int
    audit: bool
    canonical: dict[str, Any] = field(repr=False, compare=False)
    network: Network | None = None
    """The family of graphs ``[network]`` allows (None: the graph alone; docs/theory.md §13)."""
    dt: Fraction | None = None
    """The sampling period, when the scenario gives one (continuous-time agents always do)."""
    discretisation_distance: Fraction | None = None
    """For continuous-time agents (Ac, Bc, dt): a rigorous upper bound of the largest
    distance between an entry of the rounded A, B and the exact zero-order hold (§2.7)."""
    uncertainty: Uncertainty | None = None
    """The model-error bounds (``[uncertainty]``, Theorem H of docs/theory.md §15); then
    ``w_H``, ``w_h`` are the lumped disturbance box W̃ the scheme certifies with."""
    K_local: Matrix | None = None
    """The corrected variant's ancillary gain K_e of its local tubes, when the scenario
    gives it (``[dmpc] K_local``; otherwise it is designed and carried by the certificate,
    docs/theory.md §6.8)."""

    @property
    def n(self) -> int:
        """State dimension of one agent."""
        return len(self.A)

    @property
    def m(self) -> int:
        """Input dimension of one agent."""
        return len(self.B[0])

    @property
    def agents(self) -> int:
        """Number of agents M."""
        return self.graph.agents

    @property
    def pair_count(self) -> int:
        """How many pairs a relative state bound constrains (0 without one), without
        listing them."""
        if self.relative is None:
            return 0
        M, pairs = self.agents, self.relative.pairs
        if isinstance(pairs, tuple):
            return len(pairs)
        return M * (M - 1) // 2 if pairs == "all" else len(self.graph.edges)

    @property
    def state_pairs(self) -> tuple[tuple[int, int], ...]:
        """The constrained pairs (i, j), i < j, 0-based: the edges of the scenario's graph,
        every pair, or the listed ones; empty without a relative state bound."""
        if self.relative is None:
            return ()
        if isinstance(self.relative.pairs, tuple):
            return self.relative.pairs
        if self.relative.pairs == "all":
            M = self.agents
            return tuple((i, j) for i in range(M) for j in range(i + 1, M))
        return tuple(sorted((min(i, j), max(i, j)) for i, j in self.graph.edges))

    @property
    def pairs_label(self) -> str:
        """The constrained pairs in words, for claims and reports."""
        pairs = self.relative.pairs if self.relative is not None else "edges"
        if isinstance(pairs, tuple):
            shown = ", ".join(f"({i + 1}, {j + 1})" for i, j in pairs[:8])
            more = f", … ({len(pairs)} pairs)" if len(pairs) > 8 else ""
            return f"the listed pairs {shown}{more}"
        return "every pair of agents" if pairs == "all" else "the edges of the scenario's graph"

    @property
    def laplacian(self) -> Matrix:
        """The Laplacian as a dense exact matrix (built on each call; small graphs only —
        use :attr:`graph` for anything that scales)."""
        return self.graph.dense()

    @property
    def sha256(self) -> str:
        """sha256 of the canonical JSON form."""
        return scenario_sha256(self.canonical)


# --------------------------------------------------------------------------- numbers


def exact_number(value: Any, where: str, *, integer: bool = False, bounded: bool = True) -> Fraction:
    """An exact number from an int, a decimal or ``p/q`` string, a Fraction or (from
    Python callers only) a finite float, within the documented limits."""
    if isinstance(value, bool):
        raise ScenarioError(where, f"expected a number, got the boolean {value!r}")
    if isinstance(value, int):
        q = Fraction(value)
    elif isinstance(value, Fraction):
        q = value
    elif isinstance(value, str):
        text = str(value)
        low = text.strip().lower().lstrip("+-")
        if low in {"nan", "inf", "infinity"}:
            raise ScenarioError(where, f"expected a finite number, got {text}")
        try:
            q = parse_rational(text, max_chars=MAX_NUMBER_CHARS, max_exponent=MAX_EXPONENT)
        except ValueError as exc:
            if len(text) > MAX_NUMBER_CHARS or "exponent" in str(exc):
                raise ScenarioError(
                    where, f"{exc} (numbers have at most {MAX_NUMBER_CHARS} characters and |exponent| ≤ {MAX_EXPONENT})"
                ) from None
            raise ScenarioError(where, f'expected a number (e.g. 3, -2.5e-3 or "1/3"), got {text[:60]!r}') from None
        if integer and (q.denominator != 1 or isinstance(value, FloatText)):
            raise ScenarioError(where, f"expected an integer, got {text[:60]}")
    elif isinstance(value, float):  # only from dicts built in Python, never from TOML
        if value != value or value in (float("inf"), float("-inf")):
            raise ScenarioError(where, f"expected a finite number, got {value!r}")
        q = Fraction(repr(value))
    else:
        raise ScenarioError(where, f"expected a number, got {type(value).__name__} {str(value)[:60]}")
    if integer and q.denominator != 1:
        raise ScenarioError(where, f"expected an integer, got {format_rational(q)}")
    if bounded and q != 0 and not _LIMIT_LO <= abs(q) <= _LIMIT_HI:
        e10 = len(str(abs(q.numerator))) - len(str(q.denominator))
        raise ScenarioError(
            where,
            f"a number of magnitude about 1e{e10} is outside the accepted range "
            f"1e-{MAX_MAGNITUDE_EXP10} … 1e{MAX_MAGNITUDE_EXP10} (or 0)",
        )
    return q


def _positive(value: Any, where: str) -> Fraction:
    q = exact_number(value, where)
    if q <= 0:
        raise ScenarioError(where, f"must be positive, got {format_rational(q)}")
    return q


_INTEGER_TEXT = re.compile(r"^[+-]?[0-9]+$", re.ASCII)


def _integer(value: Any, where: str, *, minimum: int, maximum: int | None = None) -> int:
    """An integer field: one rule for every source — an integer, or its plain digits as
    text; never a decimal point, an exponent or a fraction ("10.0", "1e1", "20/2")."""
    if isinstance(value, bool) or not isinstance(value, int | str | Fraction):
        raise ScenarioError(where, f"expected an integer, got {str(value)[:60]!r}")
    if isinstance(value, str) and not _INTEGER_TEXT.match(value.strip(" \t")):
        raise ScenarioError(where, f"expected an integer written with digits only, got {value[:60]!r}")
    if isinstance(value, int) and maximum is not None and value.bit_length() > 64:
        raise ScenarioError(where, f"must be an integer ≤ {maximum}, got one with {len(str(value))} digits")
    q = exact_number(value, where, integer=True, bounded=False)
    if q < minimum:
        raise ScenarioError(where, f"must be an integer ≥ {minimum}, got {format_rational(q)}")
    if maximum is not None and q > maximum:
        shown = format_rational(q) if abs(q) < 10**30 else f"about 1e{len(str(q.numerator)) - 1}"
        raise ScenarioError(where, f"must be an integer ≤ {maximum} (the documented limit), got {shown}")
    return int(q)


def _vector(value: Any, where: str, length: int | None = None, *, max_length: int | None = None) -> tuple[Fraction, ...]:
    if not isinstance(value, list) or not value:
        raise ScenarioError(where, f"expected a non-empty list of numbers, got {str(value)[:60]!r}")
    if length is not None and len(value) != length:
        raise ScenarioError(where, f"expected {length} entries, got {len(value)}")
    if max_length is not None and len(value) > max_length:
        raise ScenarioError(where, f"has {len(value)} entries; at most {max_length} are accepted")
    return tuple(exact_number(v, f"{where}[{i}]") for i, v in enumerate(value))


def _matrix(value: Any, where: str, *, max_rows: int | None = None, max_cols: int | None = None) -> Matrix:
    if not isinstance(value, list) or not value or not all(isinstance(r, list) for r in value):
        raise ScenarioError(where, "expected a matrix as a non-empty list of rows, e.g. [[1, 0], [0, 1]]")
    if max_rows is not None and len(value) > max_rows:
        raise ScenarioError(where, f"has {len(value)} rows; at most {max_rows} are accepted")
    widths = {len(r) for r in value}
    if len(widths) != 1 or 0 in widths:
        raise ScenarioError(where, f"rows have different lengths {sorted(widths)[:5]}; every row needs the same")
    if max_cols is not None and len(value[0]) > max_cols:
        raise ScenarioError(where, f"has {len(value[0])} columns; at most {max_cols} are accepted")
    return from_rows([exact_number(v, f"{where}[{i}][{j}]") for j, v in enumerate(r)] for i, r in enumerate(value))


def _dims(m: Matrix) -> str:
    return f"{len(m)}×{len(m[0])}"


def _shape(m: Matrix, where: str, rows: int, cols: int, why: str) -> None:
    if (len(m), len(m[0])) != (rows, cols):
        raise ScenarioError(where, f"is {_dims(m)}; {why}, so it must be {rows}×{cols}")


def _symmetric(m: Matrix, where: str) -> None:
    if len(m) != len(m[0]):
        raise ScenarioError(where, f"must be square, got {_dims(m)}")
    if not is_symmetric(m):
        i, j = next((i, j) for i in range(len(m)) for j in range(i) if m[i][j] != m[j][i])
        raise ScenarioError(
            where,
            f"must be symmetric; entry [{i}][{j}] = {format_rational(m[i][j])} but [{j}][{i}] = {format_rational(m[j][i])}",
        )


def _fmt_matrix(m: Matrix) -> list[list[str]]:
    return [[format_rational(v) for v in r] for r in m]


# --------------------------------------------------------------------------- sections


def _section(doc: Mapping[str, Any], key: str, *, required: bool) -> dict[str, Any] | None:
    if key not in doc:
        if required:
            raise ScenarioError(f"[{key}]", "missing section")
        return None
    sec = doc[key]
    if not isinstance(sec, dict):
        raise ScenarioError(key, f"expected a table [{key}], got {type(sec).__name__}")
    if key in SECTION_KEYS:
        _no_unknown(sec, SECTION_KEYS[key], key)
    return sec


def _no_unknown(sec: Mapping[str, Any], allowed: Sequence[str], where: str) -> None:
    unknown = sorted(str(k) for k in set(sec) - set(allowed))
    if unknown:
        prefix = f"{where}." if where else ""
        raise ScenarioError(
            f"{prefix}{unknown[0][:60]}",
            f"unknown key (allowed here: {', '.join(sorted(allowed))})",
        )


def _graph_from_laplacian(value: Any) -> Graph:
    if isinstance(value, list) and len(value) > MAX_DENSE_LAPLACIAN:
        raise ScenarioError(
            "graph.laplacian",
            f"a dense Laplacian is accepted for at most {MAX_DENSE_LAPLACIAN} agents (got {len(value)}); give edges instead",
        )
    lap = _matrix(value, "graph.laplacian")
    _symmetric(lap, "graph.laplacian")
    size = len(lap)
    if size < 2:
        raise ScenarioError("graph.laplacian", "needs at least 2 agents")
    edges: list[tuple[int, int]] = []
    weights: list[Fraction] = []
    for i in range(size):
        for j in range(size):
            if i != j and lap[i][j] > 0:
                raise ScenarioError(
                    "graph.laplacian",
                    f"off-diagonal entry [{i}][{j}] = {format_rational(lap[i][j])} is "
                    "positive; a Laplacian has non-positive off-diagonal entries",
                )
        if sum(lap[i]) != 0:
            raise ScenarioError(
                "graph.laplacian",
                f"row {i} sums to {format_rational(sum(lap[i]))}; Laplacian rows sum to 0",
            )
        for j in range(i + 1, size):
            if lap[i][j] != 0:
                edges.append((i, j))
                weights.append(-lap[i][j])
    unit = all(w == 1 for w in weights)
    return Graph(size, tuple(edges), None if unit else tuple(weights))


def _graph_from_edges(g: Mapping[str, Any]) -> Graph:
    edges = g["edges"]
    if not isinstance(edges, list) or not edges:
        raise ScenarioError("graph.edges", "expected a non-empty list of [i, j] pairs")
    if len(edges) > MAX_EDGES:
        raise ScenarioError("graph.edges", f"has {len(edges)} edges; at most {MAX_EDGES} are accepted")
    pairs: list[tuple[int, int]] = []
    for k, e in enumerate(edges):
        if not isinstance(e, list) or len(e) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) for v in e):
            raise ScenarioError(f"graph.edges[{k}]", f"expected a pair of integers, got {str(e)[:60]}")
        i, j = e
        if i < 1 or j < 1:
            raise ScenarioError(f"graph.edges[{k}]", f"agent indices are 1-based, got {e!r}")
        if i > MAX_AGENTS or j > MAX_AGENTS:
            raise ScenarioError(f"graph.edges[{k}]", f"names agent {max(i, j)}; at most {MAX_AGENTS} agents are accepted")
        if i == j:
            raise ScenarioError(f"graph.edges[{k}]", f"self loop at agent {i}")
        pairs.append((min(i, j) - 1, max(i, j) - 1))
    top = max(j for _, j in pairs) + 1
    size = top
    if "agents" in g:
        size = _integer(g["agents"], "graph.agents", minimum=2, maximum=MAX_AGENTS)
        if top > size:
            raise ScenarioError("graph.edges", f"names agent {top} but graph.agents = {size}")
    if size < 2:
        raise ScenarioError("graph.edges", "needs at least 2 agents")
    weights: list[Fraction] | None = None
    if "weights" in g:
        weights = list(_vector(g["weights"], "graph.weights", len(pairs)))
        for k, w in enumerate(weights):
            if w <= 0:
                raise ScenarioError(f"graph.weights[{k}]", f"must be positive, got {format_rational(w)}")
    order = sorted(range(len(pairs)), key=lambda k: pairs[k])
    for a, b in zip(order, order[1:], strict=False):
        if pairs[a] == pairs[b]:
            raise ScenarioError(f"graph.edges[{b}]", f"edge {[v + 1 for v in pairs[b]]} is listed twice")
    sp = tuple(pairs[k] for k in order)
    sw = None if weights is None or all(w == 1 for w in weights) else tuple(weights[k] for k in order)
    return Graph(size, sp, sw)


def _provenance(value: Any, where: str = "graph.generated_from") -> dict[str, Any]:
    """How a graph or a design was generated (recorded for readers, never used by a
    proof): a flat table of names and integers."""
    if not isinstance(value, dict) or not value or len(value) > 8:
        raise ScenarioError(where, "expected a small table describing the generator")
    for k, v in value.items():
        ok = isinstance(v, str) and len(v) <= 100 or isinstance(v, int) and not isinstance(v, bool) and abs(v) < 2**63
        ok = ok or isinstance(v, list) and len(v) <= 3 and all(isinstance(x, int) and not isinstance(x, bool) for x in v)
        if not (isinstance(k, str) and len(k) <= 40 and ok):
            raise ScenarioError(f"{where}.{str(k)[:40]}", "expected a name, an integer or a short list of integers")
    return dict(value)


def graph_from_section(g: Mapping[str, Any]) -> tuple[Graph, dict[str, Any]]:
    """The graph of a ``[graph]`` table given as ``laplacian`` or ``edges`` (families are
    expanded to edges by :mod:`certify.input.scenario` before this is called), and its
    canonical form."""
    forms = [k for k in ("laplacian", "edges") if k in g]
    if len(forms) != 1:
        raise ScenarioError(
            "graph",
            "give exactly one of laplacian, edges or family" + (f" (got {', '.join(forms)})" if len(forms) > 1 else ""),
        )
    if forms[0] == "laplacian":
        _no_unknown(g, ["laplacian"], "graph")
        graph = _graph_from_laplacian(g["laplacian"])
    else:
        _no_unknown(g, ["edges", "agents", "weights", "generated_from"], "graph")
        graph = _graph_from_edges(g)
    canon = graph.to_canonical()
    if "generated_from" in g:
        canon["generated_from"] = _provenance(g["generated_from"])
    return graph, canon


def _polytope(
    sec: Mapping[str, Any], prefix: str, dim: int, what: str
) -> tuple[Matrix, tuple[Fraction, ...], bool, dict[str, Any]] | None:
    key_inf, key_H, key_h = f"{prefix}_inf", f"{prefix}_H", f"{prefix}_h"
    has_inf = key_inf in sec
    has_poly = key_H in sec or key_h in sec
    if has_inf and has_poly:
        raise ScenarioError(f"bounds.{key_inf}", f"give either {key_inf} or {key_H}/{key_h}, not both")
    if has_inf:
        raw = sec[key_inf]
        if isinstance(raw, list):
            bound = _vector(raw, f"bounds.{key_inf}", dim)
            for i, b in enumerate(bound):
                if b <= 0:
                    raise ScenarioError(f"bounds.{key_inf}[{i}]", f"must be positive, got {format_rational(b)}")
        else:
            bound = (_positive(raw, f"bounds.{key_inf}"),) * dim
        eye = identity(dim)
        H = tuple(eye) + tuple(tuple(-v for v in r) for r in eye)
        h = bound + bound
        canon: dict[str, Any] = {key_inf: [format_rational(b) for b in bound]}
        return H, h, True, canon
    if has_poly:
        if key_H not in sec or key_h not in sec:
            raise ScenarioError(f"bounds.{key_H}", f"{key_H} and {key_h} go together")
        H = _matrix(sec[key_H], f"bounds.{key_H}", max_rows=MAX_POLYTOPE_ROWS)
        if len(H[0]) != dim:
            raise ScenarioError(f"bounds.{key_H}", f"has {len(H[0])} columns; {what} has dimension {dim}")
        h = _vector(sec[key_h], f"bounds.{key_h}", len(H))
        for i, b in enumerate(h):
            if b <= 0:
                raise ScenarioError(
                    f"bounds.{key_h}[{i}]",
                    f"must be positive so that 0 is in the interior, got {format_rational(b)}",
                )
        for i, row in enumerate(H):
            if not any(row):
                raise ScenarioError(f"bounds.{key_H}[{i}]", "is a zero row: it constrains nothing")
        if max(enumeration_size(len(H), dim), enumeration_size(len(H), dim - 1)) > MAX_VERTEX_SUBSETS:
            raise ScenarioError(
                f"bounds.{key_H}",
                f"{len(H)} rows in dimension {dim} are beyond the exact vertex enumeration "
                f"(C({len(H)}, {dim}) subsets); give a box as {key_inf} or fewer rows",
            )
        d = recession_direction(H)
        if d is not None:
            raise ScenarioError(
                f"bounds.{key_H}",
                f"{what} set {{{key_H}·v ≤ {key_h}}} is unbounded: it contains the ray "
                f"t·({', '.join(format_rational(v) for v in d)}), t ≥ 0; a bounded polytope is needed",
            )
        canon = {
            key_H: [[format_rational(v) for v in r] for r in H],
            key_h: [format_rational(v) for v in h],
        }
        return H, h, False, canon
    return None


# --------------------------------------------------------------------------- entry point


def scenario_from_dict(doc: Mapping[str, Any]) -> Scenario:
    """Validate a scenario document (TOML-shaped; graph as ``laplacian`` or ``edges``).

    Raises
    ------
    ScenarioError
        naming the first offending field.
    """
    if not isinstance(doc, Mapping):
        raise ScenarioError("", "a scenario is a TOML table")
    if nesting_depth(dict(doc)) > MAX_DEPTH:
        raise ScenarioError("", f"nested deeper than the limit of {MAX_DEPTH} levels")
    _no_unknown(doc, TOP_LEVEL_KEYS, "")
    name, description, audit = _header(doc)
    form = form_of(doc)
    protocol = form.protocol
    A, B, agents_canon, dt, zoh, fleet = _agents(doc)
    n, m = len(A), len(B[0])
    graph_sec = _section(doc, "graph", required=True)
    assert graph_sec is not None
    graph, graph_canon = graph_from_section(graph_sec)
    size = graph.agents
    u_H, u_h, u_box, u_canon, w_H, w_h, w_canon = _bounds(doc, form, n, m)
    rel_H, rel_h, pairs, state_canon = _states(doc, form, n, size)
    abs_H, abs_h, abs_canon = _absolute(doc, form, n)
    Q, R, epsilon, K, P, design_canon = _design(doc, form, n, m)
    mpc = _section(doc, "mpc", required=True)
    assert mpc is not None
    if "horizon" not in mpc:
        raise ScenarioError("mpc.horizon", "missing")
    horizon = _integer(mpc["horizon"], "mpc.horizon", minimum=1, maximum=MAX_HORIZON)
    terminal = mpc.get("terminal", "auto")
    if terminal not in TERMINAL_KINDS:
        raise ScenarioError("mpc.terminal", f"expected one of {', '.join(TERMINAL_KINDS)}, got {str(terminal)[:40]!r}")
    if not form.terminal_choice and "terminal" in mpc:
        raise ScenarioError(
            "mpc.terminal", f'not for protocol = "{protocol}" (the distributed scheme has its own terminal sets)'
        )
    if not form.weighted_graph and not graph.is_unweighted:
        raise ScenarioError(
            "graph", f'protocol = "{protocol}" needs an unweighted graph (its local problems use plain neighbour sums)'
        )
    x0 = _initial(doc, size, n)
    network, network_canon = read_network(doc, graph, lambda entry: graph_from_section(entry)[0])
    if network is not None and not form.weighted_graph:
        for label in network.family.labels(graph):
            if not network.family.graph(graph, label).is_unweighted:
                raise ScenarioError(
                    "network.topologies",
                    f'protocol = "{protocol}" needs unweighted graphs ({network.family.describe(graph, label)} has weights)',
                )
    # under switching the corrected reference must start in the common level set as well
    # (docs/theory.md §13.5): the default θ is chosen for both
    common = None
    if network is not None and not MODES[network.switching].members_certify:
        common = (K, u_H, u_h, network.family.largest_row_sq(graph))
    S2, beta, delta, variant, theta, dmpc_canon = _dmpc(doc, form, n, size, graph, x0, common)
    rho = _tube_radius(doc, form, S2, theta, graph, x0, rel_H, rel_h, pairs, dmpc_canon, common is not None)
    if fleet and len(fleet) != size:
        raise ScenarioError("agents.models", f"{len(fleet)} models for {size} agents: give one per agent")
    uncertainty, unc_canon = _uncertainty(doc, form, A, B, u_H, u_h, w_H, w_h, abs_H, abs_h, network, fleet)
    if uncertainty is not None and any(uncertainty.lumped):  # Theorem H: the scheme certifies with W̃
        w_H = tuple(tuple(Fraction(s * int(r == c)) for c in range(n)) for s in (1, -1) for r in range(n))
        w_h = uncertainty.lumped * 2
    K_local = _local_gain(doc, form, n, m, w_H is not None, dmpc_canon)
    steps, dist, seed = _simulation(doc, form, w_H is not None)
    canonical: dict[str, Any] = {
        "name": name,
        "description": description,
        "protocol": protocol,
        "audit": audit,
        "agents": agents_canon,
        "graph": graph_canon,
        "bounds": {**u_canon, **w_canon, **state_canon, **abs_canon},
        "design": design_canon,
        "mpc": {"horizon": horizon, "terminal": terminal} if form.terminal_choice else {"horizon": horizon},
        "initial": {"x0": _fmt_matrix(x0)},
        "simulation": {"steps": steps, "disturbances": list(dist), "seed": seed},
    }
    if form.section is not None:
        canonical[form.section] = dmpc_canon
    if network is not None:
        canonical["network"] = network_canon
    if uncertainty is not None and unc_canon:
        canonical["uncertainty"] = unc_canon
    return Scenario(
        name=name,
        description=description,
        protocol=protocol,
        A=A,
        B=B,
        graph=graph,
        u_H=u_H,
        u_h=u_h,
        u_is_box=u_box,
        w_H=w_H,
        w_h=w_h,
        relative=RelativeBound(rel_H, rel_h, pairs) if rel_H is not None and rel_h is not None else None,
        absolute=AbsoluteBound(abs_H, abs_h) if abs_H is not None and abs_h is not None else None,
        Q=Q,
        R=R,
        epsilon=epsilon,
        K=K,
        P=P,
        horizon=horizon,
        terminal=terminal if form.terminal_choice else "none",
        x0=x0,
        S2=S2,
        beta_s=beta,
        delta=delta,
        variant=variant,
        theta=theta,
        rho=rho,
        reference_start=str(dmpc_canon.get("reference_start", "mean")),
        steps=steps,
        disturbances=tuple(dist),
        seed=seed,
        audit=AUDITS[audit],
        canonical=canonical,
        network=network,
        dt=dt,
        discretisation_distance=zoh,
        K_local=K_local,
        uncertainty=uncertainty,
    )


def _header(doc: Mapping[str, Any]) -> tuple[str, str, str]:
    if "name" not in doc:
        raise ScenarioError("name", "missing (a name made of [A-Za-z0-9_.-])")
    name = doc["name"]
    if not isinstance(name, str) or not _NAME.fullmatch(name) or name in {".", ".."}:
        raise ScenarioError("name", f"{str(name)[:60]!r} is not a safe name (use 1–100 characters of A-Z a-z 0-9 _ . -)")
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError("description", "expected a string")
    if len(description) > _MAX_DESCRIPTION:
        raise ScenarioError("description", f"has {len(description)} characters; at most {_MAX_DESCRIPTION} are accepted")
    form_of(doc)  # the protocol (and variant) before anything that depends on them
    audit = doc.get("audit", "none")
    if not isinstance(audit, str) or audit not in AUDITS:
        raise ScenarioError("audit", f'expected "thesis" or "none", got {str(audit)[:60]!r}')
    return name, description, audit


Fleet = tuple[tuple[Matrix, Matrix], ...]


def _models(agents: dict[str, Any]) -> Fleet:
    """``agents.models``: a heterogeneous fleet, one {A = …, B = …} per agent (discrete time),
    all of one shape."""
    raw = agents["models"]
    if not isinstance(raw, list) or not raw:
        raise ScenarioError("agents.models", "expected a non-empty list of tables {A = [[...]], B = [[...]]}")
    if len(raw) > MAX_AGENTS:
        raise ScenarioError("agents.models", f"{len(raw)} models, beyond the limit of {MAX_AGENTS} agents")
    if "Ac" in agents or "Bc" in agents:
        raise ScenarioError("agents.models", "a fleet's models are discrete-time (A, B): give A and B, not Ac, Bc")
    out: list[tuple[Matrix, Matrix]] = []
    for i, m in enumerate(raw):
        where = f"agents.models[{i}]"
        if not isinstance(m, dict):
            raise ScenarioError(where, f"expected a table {{A = [[...]], B = [[...]]}}, got {type(m).__name__}")
        _no_unknown(m, ("A", "B"), where)
        for k in ("A", "B"):
            if k not in m:
                raise ScenarioError(f"{where}.{k}", "missing")
        Ai = _matrix(m["A"], f"{where}.A", max_rows=MAX_STATE_DIM, max_cols=MAX_STATE_DIM)
        Bi = _matrix(m["B"], f"{where}.B", max_rows=MAX_STATE_DIM, max_cols=MAX_INPUT_DIM)
        if out:
            _shape(Ai, f"{where}.A", len(out[0][0]), len(out[0][0]), "the first model's A")
            _shape(Bi, f"{where}.B", len(out[0][1]), len(out[0][1][0]), "the first model's B")
        elif len(Ai) != len(Ai[0]) or len(Bi) != len(Ai):
            raise ScenarioError(f"{where}.B", f"has {len(Bi)} rows; A is {_dims(Ai)}")
        out.append((Ai, Bi))
    return tuple(out)


def _midpoint(ms: list[Matrix]) -> list[list[str]]:
    rows, cols = len(ms[0]), len(ms[0][0])
    return [
        [format_rational((max(m[r][c] for m in ms) + min(m[r][c] for m in ms)) / 2) for c in range(cols)]
        for r in range(rows)
    ]


def _agents(doc: Mapping[str, Any]) -> tuple[Matrix, Matrix, dict[str, Any], Fraction | None, Fraction | None, Fleet]:
    """(A, B, the section's canonical form, dt, the discretisation's distance bound, a
    heterogeneous fleet's models): the agents as given (A, B, with an optional sampling
    period dt), or continuous-time (Ac, Bc, dt) discretised by a rigorous zero-order hold
    (docs/theory.md §2.7); with ``models`` (A, B) is the nominal, the entrywise midpoint
    when omitted (docs/theory.md §15)."""
    agents = _section(doc, "agents", required=True)
    assert agents is not None
    fleet: Fleet = ()
    if "models" in agents:
        fleet = _models(agents)
        if "A" not in agents and "B" not in agents:
            agents = {**agents, "A": _midpoint([a for a, _ in fleet]), "B": _midpoint([b for _, b in fleet])}
    continuous = "Ac" in agents or "Bc" in agents
    names = ("Ac", "Bc", "dt") if continuous else ("A", "B")
    if continuous and ("A" in agents or "B" in agents):
        raise ScenarioError(
            "agents.A" if "A" in agents else "agents.B",
            "give either A and B (discrete time) or Ac, Bc and dt (continuous time, discretised here), not both",
        )
    for k in names:
        if k not in agents:
            raise ScenarioError(
                f"agents.{k}", "missing" + (" (continuous-time agents need Ac, Bc and dt)" if continuous else "")
            )
    a, b = names[0], names[1]
    A = _matrix(agents[a], f"agents.{a}", max_rows=MAX_STATE_DIM, max_cols=MAX_STATE_DIM)
    if len(A) != len(A[0]):
        raise ScenarioError(f"agents.{a}", f"must be square, got {_dims(A)}")
    n = len(A)
    B = _matrix(agents[b], f"agents.{b}", max_rows=MAX_STATE_DIM, max_cols=MAX_INPUT_DIM)
    if len(B) != n:
        raise ScenarioError(f"agents.{b}", f"has {len(B)} rows; {a} is {n}×{n}, so {b} needs {n}")
    dt = _positive(agents["dt"], "agents.dt") if "dt" in agents else None
    canon: dict[str, Any] = {a: _fmt_matrix(A), b: _fmt_matrix(B)}
    if dt is not None:
        canon["dt"] = format_rational(dt)
    if fleet:
        _shape(fleet[0][0], "agents.models[0].A", n, n, f"A is {n}×{n}")
        _shape(fleet[0][1], "agents.models[0].B", n, len(B[0]), f"B is {_dims(B)}")
        canon["models"] = [{"A": _fmt_matrix(Ai), "B": _fmt_matrix(Bi)} for Ai, Bi in fleet]
    if not continuous:
        return A, B, canon, dt, None, fleet

    assert dt is not None
    try:
        Ad, Bd, distance = zero_order_hold(A, B, dt)
    except ValueError as exc:
        raise ScenarioError("agents.Ac", f"the zero-order hold is refused: {exc}") from None
    return Ad, Bd, canon, dt, distance, fleet


def _bounds(
    doc: Mapping[str, Any], form: Form, n: int, m: int
) -> tuple[Matrix, tuple[Fraction, ...], bool, dict[str, Any], Matrix | None, tuple[Fraction, ...] | None, dict[str, Any]]:
    bounds = _section(doc, "bounds", required=True)
    assert bounds is not None
    u = _polytope(bounds, "u", m, "the input")
    if u is None:
        raise ScenarioError("bounds.u_inf", "missing (or give u_H and u_h)")
    w = _polytope(bounds, "w", n, "the disturbance")
    if form.disturbed and w is None:
        raise ScenarioError("bounds.w_inf", "missing: the tube scheme needs a disturbance bound")
    if not form.disturbed and not form.disturbance_optional and w is not None:
        raise ScenarioError(
            "bounds.w_inf",
            f'not used by protocol = "{form.protocol}" with variant = "{form.variant}" (its scheme is undisturbed; '
            '[dmpc] variant = "corrected" certifies disturbed agents); remove it',
        )
    u_H, u_h, u_box, u_canon = u
    if w is None:
        return u_H, u_h, u_box, u_canon, None, None, {}
    return u_H, u_h, u_box, u_canon, w[0], w[1], w[3]


def _absolute(
    doc: Mapping[str, Any], form: Form, n: int
) -> tuple[Matrix | None, tuple[Fraction, ...] | None, dict[str, Any]]:
    """The absolute state bound of [bounds], H_a x_i ≤ h_a for every agent (refused, with
    the reason, by a scheme that does not certify it)."""
    bounds = _section(doc, "bounds", required=True)
    assert bounds is not None
    got = _polytope(bounds, "x", n, "the state")
    if got is None:
        return None, None, {}
    if form.absolute_states:
        raise ScenarioError("bounds.x_inf" if "x_inf" in bounds else "bounds.x_H", form.absolute_states)
    H, h, _box, canon = got
    return H, h, canon


MAX_LISTED_PAIRS = 10**6
"""Longest explicit ``bounds.relative_pairs`` list."""


def _listed_pairs(raw: list[Any], agents: int) -> tuple[tuple[int, int], ...]:
    """An explicit list of 1-based pairs [[i, j], ...], as sorted 0-based pairs i < j."""
    where = "bounds.relative_pairs"
    if not raw:
        raise ScenarioError(where, "an explicit list names at least one pair [i, j]")
    if len(raw) > MAX_LISTED_PAIRS:
        raise ScenarioError(where, f"lists {len(raw)} pairs; at most {MAX_LISTED_PAIRS} are accepted")
    seen: set[tuple[int, int]] = set()
    for k, pair in enumerate(raw):
        at = f"{where}[{k}]"
        if not isinstance(pair, list) or len(pair) != 2:
            raise ScenarioError(at, f"expected a pair [i, j] of agents, got {str(pair)[:40]!r}")
        i, j = (_integer(v, at, minimum=1, maximum=agents) - 1 for v in pair)
        if i == j:
            raise ScenarioError(at, f"pairs two different agents, got [{i + 1}, {j + 1}]")
        key = (min(i, j), max(i, j))
        if key in seen:
            raise ScenarioError(at, f"lists the pair [{key[0] + 1}, {key[1] + 1}] a second time")
        seen.add(key)
    return tuple(sorted(seen))


def _states(
    doc: Mapping[str, Any], form: Form, n: int, agents: int
) -> tuple[Matrix | None, tuple[Fraction, ...] | None, Pairs, dict[str, Any]]:
    """The relative state bound of [bounds]: H(x_i − x_j) ≤ h over the constrained pairs,
    which are the scenario's own and the same for every member of a ``[network]`` family
    and every switching step (docs/theory.md §13.4)."""
    bounds = _section(doc, "bounds", required=True)
    assert bounds is not None
    rel = _polytope(bounds, "relative", n, "the relative state")
    raw = bounds.get("relative_pairs", "edges")
    pairs: Pairs
    if "relative_pairs" in bounds and rel is None:
        raise ScenarioError("bounds.relative_pairs", "goes with a relative state bound (relative_inf or relative_H)")
    if isinstance(raw, list):
        pairs = _listed_pairs(raw, agents)
    elif isinstance(raw, str) and raw in RELATIVE_PAIRS:
        pairs = raw
    else:
        raise ScenarioError(
            "bounds.relative_pairs",
            f"expected one of {', '.join(RELATIVE_PAIRS)} or a list of pairs [[i, j], ...], got {str(raw)[:40]!r}",
        )
    if rel is None:
        return None, None, "edges", {}
    if form.relative_states:
        key = "relative_inf" if "relative_inf" in bounds else "relative_H"
        raise ScenarioError(f"bounds.{key}", form.relative_states)
    H, h, _box, canon = rel
    if pairs != "edges":  # the default is left out, so that canonical forms stay unique
        shown: Any = pairs if isinstance(pairs, str) else [[i + 1, j + 1] for i, j in pairs]
        canon = {**canon, "relative_pairs": shown}
    return H, h, pairs, canon


def _design(
    doc: Mapping[str, Any], form: Form, n: int, m: int
) -> tuple[Matrix | None, Matrix | None, Fraction | None, Matrix | None, Matrix | None, dict[str, Any]]:
    design = _section(doc, "design", required=True)
    assert design is not None
    Q = R = K = P = None
    epsilon = None
    if form.weights_required or "Q" in design or "R" in design:
        for k in ("Q", "R"):
            if k not in design:
                raise ScenarioError(f"design.{k}", "missing (Q and R are always given)")
        Q = _matrix(design["Q"], "design.Q", max_rows=MAX_STATE_DIM, max_cols=MAX_STATE_DIM)
        _shape(Q, "design.Q", n, n, f"A is {n}×{n}")
        _symmetric(Q, "design.Q")
        if inertia(Q)[1] > 0:
            raise ScenarioError("design.Q", "must be positive semidefinite (it has a negative eigenvalue)")
        R = _matrix(design["R"], "design.R", max_rows=MAX_INPUT_DIM, max_cols=MAX_INPUT_DIM)
        _shape(R, "design.R", m, m, f"B has {m} column(s)")
        _symmetric(R, "design.R")
        if inertia(R)[0] != m:
            raise ScenarioError("design.R", "must be positive definite")
    if "epsilon" in design and "K" in design:
        raise ScenarioError("design", "give epsilon (design a gain) or K (certify a gain), not both")
    if "epsilon" in design:
        epsilon = _positive(design["epsilon"], "design.epsilon")
        if "P" in design:
            raise ScenarioError("design.P", "P goes with a given K, not with epsilon")
    elif "K" in design:
        K = _matrix(design["K"], "design.K", max_rows=MAX_INPUT_DIM, max_cols=MAX_STATE_DIM)
        _shape(K, "design.K", m, n, f"u_i = K Σ(x_i − x_j) maps R^{n} to R^{m}")
        if "P" in design:
            P = _matrix(design["P"], "design.P", max_rows=MAX_STATE_DIM, max_cols=MAX_STATE_DIM)
            _shape(P, "design.P", n, n, f"A is {n}×{n}")
            _symmetric(P, "design.P")
    else:
        raise ScenarioError("design.epsilon", "missing: give epsilon (design K) or K (certify it)")
    if form.gain_given and K is None:
        raise ScenarioError("design.K", f'protocol = "{form.protocol}" certifies a given gain K')
    canon: dict[str, Any] = {}
    if Q is not None and R is not None:
        canon.update(Q=_fmt_matrix(Q), R=_fmt_matrix(R))
    if epsilon is not None:
        canon["epsilon"] = format_rational(epsilon)
    if K is not None:
        canon["K"] = _fmt_matrix(K)
    if P is not None:
        canon["P"] = _fmt_matrix(P)
    if "generated_from" in design:
        canon["generated_from"] = _provenance(design["generated_from"], "design.generated_from")
    return Q, R, epsilon, K, P, canon


def _initial(doc: Mapping[str, Any], size: int, n: int) -> Matrix:
    initial = _section(doc, "initial", required=True)
    assert initial is not None
    if "x0" not in initial:
        raise ScenarioError("initial.x0", "missing")
    raw = initial["x0"]
    if isinstance(raw, list) and len(raw) != size:
        raise ScenarioError("initial.x0", f"has {len(raw)} rows; the graph has {size} agents, so it needs {size}")
    x0 = _matrix(raw, "initial.x0", max_cols=MAX_STATE_DIM)
    if len(x0[0]) != n:
        raise ScenarioError("initial.x0", f"rows have {len(x0[0])} entries; the state dimension is {n}")
    return x0


def disagreement_value(graph: Graph, S2: Matrix, x: Sequence[Sequence[Fraction]]) -> Fraction:
    """V(x) = xᵀ(L⊗S2)x = Σ_{(i,j)∈E} w_ij (x_i − x_j)ᵀS2(x_i − x_j), exactly, in O(|E|·n²)."""
    total = Fraction(0)
    for k, (i, j) in enumerate(graph.edges):
        d = [a - b for a, b in zip(x[i], x[j], strict=True)]
        q = sum((d[a] * sum((S2[a][b] * d[b] for b in range(len(d))), Fraction(0)) for a in range(len(d))), Fraction(0))
        total += graph.weight(k) * q
    return total


def auto_theta(V0: Fraction, beta: Fraction) -> Fraction:
    """The largest θ ∈ [0, 1] with THETA_DIGITS decimals and θ²·V0 ≤ β² (exact integer square root)."""
    return auto_theta_sq(V0, beta * beta)


def auto_theta_sq(V0: Fraction, beta_sq: Fraction) -> Fraction:
    """The largest θ ∈ [0, 1] with THETA_DIGITS decimals and θ²·V0 ≤ β_sq."""
    if beta_sq >= V0:
        return Fraction(1)
    scale_ = 10**THETA_DIGITS
    ratio = beta_sq * scale_ * scale_ / V0  # (10^d · β/√V0)²
    return Fraction(isqrt(ratio.numerator // ratio.denominator), scale_)


def _dmpc(
    doc: Mapping[str, Any],
    form: Form,
    n: int,
    size: int,
    graph: Graph,
    x0: Matrix,
    common: tuple[Matrix | None, Matrix, tuple[Fraction, ...], Fraction] | None = None,
) -> tuple[Matrix | None, Fraction | None, tuple[Fraction, ...] | None, str, Fraction | None, dict[str, Any]]:
    for other in FORMS:
        if other.section is not None and other.section != form.section and other.section in doc:
            raise ScenarioError(f"[{other.section}]", f'only allowed with protocol = "{other.protocol}"')
    if form.section is None:
        return None, None, None, form.variant, None, {}
    dmpc = _section(doc, form.section, required=False)
    if dmpc is None:
        raise ScenarioError(
            f"[{form.section}]", f'missing section: protocol = "{form.protocol}" needs {", ".join(form.required)}'
        )
    variant = form.variant
    for k in form.required:
        if k not in dmpc:
            raise ScenarioError(f"{form.section}.{k}", "missing")
    for k, why in form.refused.items():
        if k in dmpc:
            raise ScenarioError(f"{form.section}.{k}", why)
    start = dmpc.get("reference_start", "mean")
    if start not in REFERENCE_STARTS:
        raise ScenarioError(
            "dmpc.reference_start", f"expected one of {', '.join(REFERENCE_STARTS)}, got {str(start)[:40]!r}"
        )
    S2 = _matrix(dmpc["S2"], "dmpc.S2", max_rows=MAX_STATE_DIM, max_cols=MAX_STATE_DIM)
    _shape(S2, "dmpc.S2", n, n, f"A is {n}×{n}")
    _symmetric(S2, "dmpc.S2")
    beta = _positive(dmpc["beta_s"], "dmpc.beta_s")
    if form.reference:
        if "theta" in dmpc:
            theta = exact_number(dmpc["theta"], "dmpc.theta")
            if not 0 <= theta <= 1:
                raise ScenarioError("dmpc.theta", f"must lie in [0, 1], got {format_rational(theta)}")
        else:
            theta = auto_theta(disagreement_value(graph, S2, x0), beta)
            if common is not None and common[0] is not None and inertia(S2)[0] == n:
                level = common_level_sq(common[0], S2, common[1], common[2], common[3])
                if level is not None:  # θ²·Σ(x_i − x̄)ᵀS2(x_i − x̄) ≤ β_c² as well
                    theta = min(theta, auto_theta_sq(disagreement_cost(x0, S2), level))
        canon = {
            "variant": variant,
            "S2": _fmt_matrix(S2),
            "beta_s": format_rational(beta),
            "theta": format_rational(theta),
        }
        if start != "mean":  # the default is left out, so that canonical forms stay unique
            canon["reference_start"] = start
        return S2, beta, None, variant, theta, canon
    if isinstance(dmpc["delta"], list):
        delta = _vector(dmpc["delta"], "dmpc.delta", size)
        for i, d in enumerate(delta):
            if d <= 0:
                raise ScenarioError(f"dmpc.delta[{i}]", f"must be positive, got {format_rational(d)}")
    else:
        delta = (_positive(dmpc["delta"], "dmpc.delta"),) * size
    canon = {"S2": _fmt_matrix(S2), "beta_s": format_rational(beta), "delta": [format_rational(d) for d in delta]}
    return S2, beta, delta, variant, None, canon


def _tube_radius(
    doc: Mapping[str, Any],
    form: Form,
    S2: Matrix | None,
    theta: Fraction | None,
    graph: Graph,
    x0: Matrix,
    rel_H: Matrix | None,
    rel_h: tuple[Fraction, ...] | None,
    pairs: Pairs,
    canon: dict[str, Any],
    switched: bool = False,
) -> tuple[Fraction, ...] | None:
    """The corrected variant's local tube radius ρ (docs/theory.md §6.6): given, or the
    largest common one that meets Theorem Rₛ's condition (R′ₛ's under arbitrary switching,
    ``switched``); stored in the canonical form."""
    if form.section is None or not form.reference:
        return None
    sec = doc.get(form.section) or {}
    n = len(x0[0])
    if rel_H is None or rel_h is None:
        if "rho" in sec:
            raise ScenarioError(
                f"{form.section}.rho", "goes with a relative state bound (bounds.relative_inf or relative_H)"
            )
        return None
    assert S2 is not None and theta is not None
    if "rho" in sec:
        raw = sec["rho"]
        rho = (
            _vector(raw, f"{form.section}.rho", n)
            if isinstance(raw, list)
            else (exact_number(raw, f"{form.section}.rho"),) * n
        )
        for c, v in enumerate(rho):
            if v < 0:
                raise ScenarioError(f"{form.section}.rho[{c}]", f"must be nonnegative, got {format_rational(v)}")
    else:
        R: Fraction | None
        if switched:  # Theorem R′ₛ (docs/theory.md §13.5): V_c(r(0)) and ‖e_i − e_j‖² = 2
            V0, R = theta * theta * disagreement_cost(x0, S2), SWITCHED_PAIR_FACTOR
        else:
            V0, R = theta * theta * disagreement_value(graph, S2, x0), resistance_bound(graph, pairs)
        rows = spread_rows(rel_H, S2, V0, R) if R is not None else None
        if rows is None:
            raise ScenarioError(
                f"{form.section}.rho",
                "missing, and S2 is not positive definite, so the default radius (docs/theory.md §6.6) cannot be "
                "computed: give rho",
            )
        rho = default_rho(rel_H, rel_h, rows)
    canon["rho"] = [format_rational(v) for v in rho]
    return rho


def _error_bound(sec: Mapping[str, Any], key: str, rel: str, nominal: Matrix, canon: dict[str, Any]) -> Matrix:
    """``uncertainty.A_abs`` (``B_abs``), or ``A_rel`` (``B_rel``) times |A| (|B|), or 0."""
    rows, cols = len(nominal), len(nominal[0])
    if key in sec and rel in sec:
        raise ScenarioError(f"uncertainty.{rel}", f"give {key} or {rel}, not both")
    if key in sec:
        M = _matrix(sec[key], f"uncertainty.{key}", max_rows=MAX_STATE_DIM, max_cols=MAX_STATE_DIM)
        _shape(M, f"uncertainty.{key}", rows, cols, f"{'A' if key == 'A_abs' else 'B'} is {rows}×{cols}")
        for r, row in enumerate(M):
            for c, v in enumerate(row):
                if v < 0:
                    raise ScenarioError(f"uncertainty.{key}[{r}][{c}]", f"must be nonnegative, got {format_rational(v)}")
        canon[key] = _fmt_matrix(M)
        return M
    if rel in sec:
        d = exact_number(sec[rel], f"uncertainty.{rel}")
        if d < 0:
            raise ScenarioError(f"uncertainty.{rel}", f"must be nonnegative, got {format_rational(d)}")
        canon[rel] = format_rational(d)
        return tuple(tuple(d * abs(v) for v in row) for row in nominal)
    return tuple(tuple(Fraction(0) for _ in range(cols)) for _ in range(rows))


def _uncertainty(
    doc: Mapping[str, Any],
    form: Form,
    A: Matrix,
    B: Matrix,
    u_H: Matrix,
    u_h: tuple[Fraction, ...],
    w_H: Matrix | None,
    w_h: tuple[Fraction, ...] | None,
    abs_H: Matrix | None,
    abs_h: tuple[Fraction, ...] | None,
    network: Network | None,
    fleet: Fleet = (),
) -> tuple[Uncertainty | None, dict[str, Any]]:
    """``[uncertainty]`` (or a heterogeneous fleet's ``agents.models``): the entrywise bounds
    of the agents' model error and the lumped disturbance box W̃ of Lemma H (docs/theory.md
    §15)."""
    given = _section(doc, "uncertainty", required=False)
    if given is None and not fleet:
        return None, {}
    if given is not None and fleet:
        raise ScenarioError("[uncertainty]", "give a fleet's models (agents.models) or bounds on the error, not both")
    where = "agents.models" if fleet else "[uncertainty]"
    if not (form.disturbed or form.disturbance_optional):
        raise ScenarioError(
            where,
            f'not certified by protocol = "{form.protocol}" with variant = "{form.variant}" (its scheme is '
            'undisturbed); [dmpc] variant = "corrected" tolerates model error as a disturbance',
        )
    if network is not None and not MODES[network.switching].members_certify:
        raise ScenarioError(
            where,
            'not yet certified under switching = "arbitrary" (Theorem H cites the feasibility lines, which the '
            'switching theorem carries there); use switching = "static"',
        )
    n, m = len(A), len(B[0])
    canon: dict[str, Any] = {}
    sec: dict[str, Any] = given or {}

    if fleet:  # the entrywise largest deviations from the nominal
        A_abs = tuple(tuple(max(abs(Ai[r][c] - A[r][c]) for Ai, _ in fleet) for c in range(n)) for r in range(n))
        B_abs = tuple(tuple(max(abs(Bi[r][c] - B[r][c]) for _, Bi in fleet) for c in range(m)) for r in range(n))
    else:
        A_abs = _error_bound(sec, "A_abs", "A_rel", A, canon)
        B_abs = _error_bound(sec, "B_abs", "B_rel", B, canon)
    scale = _positive(sec["scale"], "uncertainty.scale") if "scale" in sec else Fraction(1)
    if "scale" in sec:
        canon["scale"] = format_rational(scale)
    A_abs = tuple(tuple(scale * v for v in row) for row in A_abs)
    B_abs = tuple(tuple(scale * v for v in row) for row in B_abs)
    needs_states = any(v for row in A_abs for v in row)
    if needs_states and (abs_H is None or abs_h is None):
        raise ScenarioError(
            "agents.models" if fleet else "uncertainty.A_abs" if "A_abs" in sec else "uncertainty.A_rel",
            "an error in A enters as ΔA·x, which is bounded only with a proved absolute state bound: give bounds.x_inf "
            "(or x_H, x_h), or bound the error in B alone (docs/theory.md §15)",
        )
    w_hat = entry_bounds(w_H, w_h) if w_H is not None and w_h is not None else [Fraction(0)] * n
    x_hat = entry_bounds(abs_H, abs_h) if abs_H is not None and abs_h is not None else [Fraction(0)] * n
    lumped = lumped_box(A_abs, B_abs, w_hat, x_hat, entry_bounds(u_H, u_h))
    return Uncertainty(A_abs, B_abs, w_H, w_h, lumped, fleet), canon


def _local_gain(doc: Mapping[str, Any], form: Form, n: int, m: int, disturbed: bool, canon: dict[str, Any]) -> Matrix | None:
    """``[dmpc] K_local``, the gain of the local tubes (docs/theory.md §6.8), when given."""
    sec = doc.get(form.section) if form.section is not None else None
    if not isinstance(sec, Mapping) or "K_local" not in sec:
        return None
    if not disturbed:
        raise ScenarioError(f"{form.section}.K_local", "goes with a disturbance bound (bounds.w_inf or w_H, w_h)")
    K = _matrix(sec["K_local"], f"{form.section}.K_local", max_rows=MAX_STATE_DIM, max_cols=MAX_STATE_DIM)
    _shape(K, f"{form.section}.K_local", m, n, f"B is {n}×{m}")
    canon["K_local"] = _fmt_matrix(K)
    return K


def _simulation(doc: Mapping[str, Any], form: Form, disturbed: bool) -> tuple[int, list[str], int]:
    sim = _section(doc, "simulation", required=False) or {}
    steps = _integer(sim.get("steps", 60), "simulation.steps", minimum=1, maximum=MAX_STEPS)
    if not disturbed and sim.get("disturbances"):
        raise ScenarioError(
            "simulation.disturbances",
            f'not used by protocol = "{form.protocol}" without a disturbance bound (the scheme is undisturbed); remove it',
        )
    dist = sim.get("disturbances", list(DISTURBANCE_FAMILIES) if disturbed else [])
    if not isinstance(dist, list) or not all(isinstance(d, str) for d in dist):
        raise ScenarioError("simulation.disturbances", "expected a list of family names")
    for i, d in enumerate(dist):
        if d not in DISTURBANCE_FAMILIES:
            raise ScenarioError(
                f"simulation.disturbances[{i}]",
                f"unknown family {d[:40]!r} (expected {', '.join(DISTURBANCE_FAMILIES)})",
            )
    if len(set(dist)) != len(dist):
        raise ScenarioError("simulation.disturbances", "lists a family twice")
    seed = _integer(sim.get("seed", 0), "simulation.seed", minimum=0, maximum=2**63 - 1)
    return steps, list(dist), seed


def canonical_json(canonical: Mapping[str, Any]) -> str:
    """The canonical JSON text of a scenario (sorted keys, no spaces)."""
    return canonical_text(dict(canonical))


def scenario_sha256(canonical: Mapping[str, Any]) -> str:
    """sha256 hex digest of :func:`canonical_json`."""
    return sha256_of(dict(canonical))
